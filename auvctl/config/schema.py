"""JSON Schemas (draft 2020-12) of the scenario, sweep and tune files, generated from their models, so
that editors complete and check keys (``auvctl schema``; the shipped files name ``schemas/*.json``).

Every key carries its model's description (units in brackets) and every object forbids other keys,
as the models do. A controller's gains and options depend on ``controller.name``, and a vehicle's
parameters on ``plant.vehicle``: each registered controller and vehicle adds an ``if``/``then`` on
that name (the default applies when the name is left out). Any other name must be a
``module:attribute`` reference, whose gains, options or parameters the schema leaves unchecked.
Validating against the schema is a help for editors; ``auvctl validate`` stays the full check (it
also knows cross-key rules, finite numbers and sizes).
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel
from pydantic.json_schema import GenerateJsonSchema, models_json_schema
from pydantic_core import CoreSchema

from auvctl.config.scenario import ControllerConfig, PlantConfig, Scenario
from auvctl.controllers import ControllerSpec, list_controllers
from auvctl.vehicles import list_vehicles
from auvctl.vehicles.base import VehicleSpec

DIALECT = "https://json-schema.org/draft/2020-12/schema"
# A module:attribute reference: dotted Python names on both sides (auvctl.core.registry.Registry.check_reference).
REFERENCE_PATTERN = r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$"
REFERENCE = {"type": "string", "pattern": REFERENCE_PATTERN, "description": "a module:attribute reference"}
NULL = {"type": "null"}
Refs = dict[type[BaseModel], dict]  # a model's {"$ref": "#/$defs/NAME"}


class FileSchemaGenerator(GenerateJsonSchema):
    """Pydantic's generator without the titles it derives from field names ("Tau1 Max"): a key's
    description says what it is."""

    def field_title_should_be_set(self, schema: CoreSchema) -> bool:
        """Never: fields are described, not titled."""
        return False


def definitions(models: list[type[BaseModel]]) -> tuple[list[dict], dict[str, Any]]:
    """The reference to each of ``models`` (``{"$ref": ...}``) and the shared ``$defs`` they point into."""
    refs, top = models_json_schema([(m, "validation") for m in models], schema_generator=FileSchemaGenerator)
    return [refs[(m, "validation")] for m in models], top.get("$defs", {})


def def_name(ref: dict) -> str:
    """The ``$defs`` name of a ``{"$ref": "#/$defs/NAME"}``."""
    return ref["$ref"].removeprefix("#/$defs/")


def nullable(schema: dict, description: str) -> dict:
    """``schema`` or null (a section left as ``key:``, read as its defaults), described."""
    return {"anyOf": [schema, NULL], "description": description}


def registered_name(names: list[str], description: str, default: str) -> dict:
    """A registry name: one of ``names`` (completed by editors) or a module:attribute reference."""
    return {"anyOf": [{"enum": names}, REFERENCE], "description": description, "default": default}


def on_name(key: str, name: str, default: str, then: dict) -> dict:
    """``then`` applies where ``key`` is ``name``, or is left out and ``name`` is the default."""
    condition: dict[str, Any] = {"properties": {key: {"const": name}}}
    if name != default:
        condition["required"] = [key]
    return {"if": condition, "then": {"properties": then}}


def controller_parts(spec: ControllerSpec, refs: Refs) -> dict:
    """The gains and options of ``spec`` as properties."""
    return {"gains": nullable(refs[spec.gains], f"the gains of {spec.name}"),
            "options": nullable(refs[spec.options], f"the options of {spec.name}")}


def controller_section(section: dict, specs: list[ControllerSpec], refs: Refs) -> dict:
    """``controller:``: the name, and the gains and options of the named controller."""
    fields = ControllerConfig.model_fields
    default = fields["name"].default
    properties = {
        "name": registered_name([s.name for s in specs], fields["name"].description or "", default),
        "gains": {"type": ["object", "null"], "description": fields["gains"].description},
        "options": {"type": ["object", "null"], "description": fields["options"].description},
    }
    branches = [on_name("name", s.name, default, controller_parts(s, refs)) for s in specs]
    return {**section, "properties": properties, "allOf": branches}


def controllers_map(entry: dict, specs: list[ControllerSpec], refs: Refs) -> dict:
    """``controllers:``: gains and options by controller name, the key naming the controller (its own
    ``name`` may be left out); keys other than the registered names must be references."""

    def entry_of(name: dict, parts: dict, description: str) -> dict:
        name_key = {**name, "description": "may be left out: the key names the controller"}
        keys = {"type": "object", "additionalProperties": False, "properties": {"name": name_key, **parts}}
        return nullable(keys, description)

    unchecked = {"type": ["object", "null"], "description": "not checked here: the reference's own"}
    named = {s.name: entry_of({"const": s.name}, controller_parts(s, refs),
                              f"the gains and options of {s.name} when the scenario runs with it") for s in specs}
    reference = entry_of({"type": "string"}, {"gains": unchecked, "options": unchecked},
                         "the gains and options of a module:attribute controller")
    return {"description": entry.get("description"), "type": "object", "properties": named,
            "patternProperties": {REFERENCE_PATTERN: reference}, "additionalProperties": False}


def vehicle_params(spec: VehicleSpec, refs: Refs) -> dict:
    """``plant.params`` for ``spec``: its parameters, or nothing when they are a top-level section."""
    if spec.scenario_section is None:
        return {"params": nullable(refs[spec.params], f"the parameters of the {spec.name} vehicle")}
    return {"params": {"anyOf": [NULL, {"type": "object", "maxProperties": 0}],
                       "description": f"the {spec.name} vehicle's parameters are the top-level "
                                      f"{spec.scenario_section} section; leave plant.params out"}}


def plant_section(section: dict, specs: list[VehicleSpec], refs: Refs) -> dict:
    """``plant:``: the vehicle's name, its parameters by name, its mismatch."""
    fields = PlantConfig.model_fields
    default = fields["vehicle"].default
    properties = {
        **section["properties"],
        "vehicle": registered_name([s.name for s in specs], fields["vehicle"].description or "", default),
        "params": {"type": ["object", "null"], "description": fields["params"].description},
    }
    branches = [on_name("vehicle", s.name, default, vehicle_params(s, refs)) for s in specs]
    return {**section, "properties": properties, "allOf": branches}


def referenced(node: Any, found: set[str]) -> set[str]:
    """The ``$defs`` names that ``node`` refers to, anywhere inside it."""
    if isinstance(node, dict):
        if isinstance(node.get("$ref"), str):
            found.add(def_name(node))
        for value in node.values():
            referenced(value, found)
    elif isinstance(node, list):
        for value in node:
            referenced(value, found)
    return found


def with_items(node: Any) -> Any:
    """A tuple's ``prefixItems`` (2020-12) also as ``items`` where all are alike, for editors that read
    draft 7 (VS Code's YAML extension); a no-op in 2020-12, ``maxItems`` being the tuple's length."""
    if isinstance(node, dict):
        node = {key: with_items(value) for key, value in node.items()}
        prefix = node.get("prefixItems")
        if prefix and "items" not in node and all(item == prefix[0] for item in prefix):
            node["items"] = prefix[0]
        return node
    if isinstance(node, list):
        return [with_items(value) for value in node]
    return node


def document(root: dict, defs: dict[str, Any], kind: str) -> dict:
    """The schema file: the dialect, a title, the root model's schema, and the definitions it uses."""
    used = referenced(root, set())
    pending = list(used)
    while pending:  # definitions used by the used ones
        for name in referenced(defs[pending.pop()], set()) - used:
            used.add(name)
            pending.append(name)
    return with_items({
        "$schema": DIALECT,
        "$comment": f"generated by `auvctl schema --kind {kind}`: regenerate it, do not edit it",
        **root,
        "title": f"auvctl {kind} file",
        "$defs": {name: defs[name] for name in sorted(used)},
    })


def scenario_schema() -> dict:
    """The schema of scenario files, with the gains and options of every registered controller and the
    parameters of every registered vehicle."""
    controllers, vehicles = list_controllers(), list_vehicles()
    parts: list[type[BaseModel]] = [m for s in controllers for m in (s.gains, s.options)]
    parts += [s.params for s in vehicles if s.scenario_section is None]
    parts = list(dict.fromkeys(parts))  # a model shared by two specs, once
    ref_list, defs = definitions([Scenario, *parts])
    refs: Refs = dict(zip(parts, ref_list[1:], strict=True))
    root = defs.pop(def_name(ref_list[0]))
    properties = root["properties"]
    controller, plant = def_name(properties["controller"]), def_name(properties["plant"])
    defs[controller] = controller_section(defs[controller], controllers, refs)
    defs[plant] = plant_section(defs[plant], vehicles, refs)
    properties["controllers"] = controllers_map(properties["controllers"], controllers, refs)
    return document(root, defs, "scenario")


def model_schema(model: type[BaseModel], kind: str) -> dict:
    """The schema of the files that ``model`` validates (sweep and tune files)."""
    (ref,), defs = definitions([model])
    return document(defs.pop(def_name(ref)), defs, kind)
