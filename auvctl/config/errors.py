"""Error translation: pydantic's errors on scenario and spec files as located one-line messages.

``validation_errors`` turns a ``ValidationError`` into ``FILE:LINE:COLUMN: key.path: message`` (or the
``--set`` override that set the key), says what was given where that helps (a quoted number, a YAML 1.1
boolean) and suggests the closest allowed key for an unknown one (``core.errors.did_you_mean``).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from types import UnionType
from typing import Annotated, Any, Union, get_args, get_origin

from pydantic import BaseModel, ValidationError
from pydantic_core import ErrorDetails

from auvctl.config.scenario import ControllerConfig, PlantConfig, Scenario
from auvctl.controllers import get_controller
from auvctl.core.errors import AuvctlError, LocatedError, ScenarioError, ScenarioErrors, did_you_mean
from auvctl.core.registry import is_reference
from auvctl.physics.disturbances import TERM_NAMES
from auvctl.physics.trajectory import PIECE_NAMES
from auvctl.vehicles import get_vehicle


def _clean_loc(loc: tuple) -> tuple:
    """Drop pydantic's discriminator tags from an error location so it matches the YAML key path."""
    tags = {*PIECE_NAMES, *TERM_NAMES}
    out = []
    for i, part in enumerate(loc):
        if isinstance(part, str) and part in tags and i > 0 and isinstance(loc[i - 1], int):
            continue
        out.append(part)
    return tuple(out)


def value_kind(value: Any) -> str:
    """What a YAML value is, in the words of an error message."""
    if value is None:
        return "null"
    words = ((bool, "a boolean"), ((int, float), "a number"), (str, "a string"), (list, "a list"), (dict, "a mapping"))
    for types_, word in words:
        if isinstance(value, types_):
            return word
    return type(value).__name__


_YAML11_BOOLS = {"yes", "no", "on", "off", "y", "n"}
_SEXAGESIMAL = re.compile(r"[-+]?[0-9][0-9_]*(:[0-5]?[0-9])+(\.[0-9_]*)?\Z")


# The lists whose items are chosen by their 'type', and the choices (for "the key 'type' is missing").
_DISCRIMINATED = {"pieces": ", ".join(PIECE_NAMES), "surge": ", ".join(TERM_NAMES), "yaw": ", ".join(TERM_NAMES)}


def _number_hint(text: str) -> str | None:
    if _SEXAGESIMAL.match(text):
        return f"YAML 1.2 reads {text} as text, not as a base-60 number; write the number in decimal"
    if re.match(r"[-+]?0[bBoOxX]", text):
        return "YAML 1.2 integers are decimal (010 is ten), 0o octal (0o17) or 0x hexadecimal (0x1F)"
    try:
        float(text)
    except ValueError:
        return None
    return "a quoted number is text; remove the quotes"


def _message(err: ErrorDetails, loc: tuple) -> tuple[str, str | None]:
    """The message (and hint) for one pydantic error on scenario data: say what was given where it helps.

    Models are strict (``auvctl.core.strict``), so text is never taken for a number or a boolean.
    """
    kind, value = err["type"], err.get("input")
    if kind in ("float_type", "int_type"):
        want = "a valid number" if kind == "float_type" else "a valid integer"
        if isinstance(value, int) and not isinstance(value, bool) and kind == "float_type":
            return "number too large", None  # an int beyond the range of a float
        if isinstance(value, str):
            return f"Input should be {want}, not a string", _number_hint(value)
        if isinstance(value, float) and kind == "int_type":
            return f"Input should be {want}, not {value!r}", "write a whole number, without a point or an exponent"
        return f"Input should be {want}, not {value_kind(value)}", None
    if kind == "bool_type":
        hint = None
        if isinstance(value, str) and value.lower() in _YAML11_BOOLS:
            hint = f"YAML 1.2 reads {value} as text"
        return f"Input should be a valid boolean, `true` or `false`, not {value_kind(value)}", hint
    if kind == "string_type":
        hint = "put it in quotes to make it text" if isinstance(value, (bool, int, float)) or value is None else None
        return f"Input should be a valid string, not {value_kind(value)}", hint
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        hint = "leave the key out, or write {} for all defaults" if value is None else None
        return f"Input should be a mapping of keys, not {value_kind(value)}", hint
    if kind in ("list_type", "tuple_type"):
        return f"Input should be a list, not {value_kind(value)}", None
    if kind == "too_long" and isinstance(value, (list, tuple)):
        return f"too many items: at most {err['ctx']['max_length']}, not {len(value)}", None
    if kind == "union_tag_not_found":
        kinds = next((_DISCRIMINATED[p] for p in reversed(loc) if p in _DISCRIMINATED), None)
        choice = f" (one of: {kinds})" if kinds else ""
        return f"the key '{err['ctx']['discriminator'].strip(chr(39))}' is missing{choice}", None
    return err["msg"], None


def _validated_as(annotation: Any, value: Any) -> Any:
    """The type a raw ``value`` of a field declared ``annotation`` is validated as: ``Annotated`` and
    ``Optional`` unwrapped, a union of models resolved by the value's ``type`` key; None when unknown."""
    origin = get_origin(annotation)
    if origin is Annotated:
        return _validated_as(get_args(annotation)[0], value)
    if origin in (Union, UnionType):
        members = [_validated_as(a, value) for a in get_args(annotation) if a is not type(None)]
        if len(members) == 1:
            return members[0]
        tag = value.get("type") if isinstance(value, dict) else None
        return next((m for m in members if isinstance(m, type) and issubclass(m, BaseModel)
                     and "type" in m.model_fields and tag in get_args(m.model_fields["type"].annotation)), None)
    return annotation


def _registered_part(model: type[BaseModel], part: str, value: Any, base_dir: Path | None) -> Any:
    """The model of a controller's gains or options, or of a vehicle's parameters, named in ``value``;
    None when the name is unknown or a reference (nothing is imported to suggest a key)."""
    if model is ControllerConfig:
        name = value.get("name", model.model_fields["name"].default) if isinstance(value, dict) else None
        lookup: Any = get_controller
    else:
        name = value.get("vehicle", model.model_fields["vehicle"].default) if isinstance(value, dict) else None
        lookup = get_vehicle
    if not isinstance(name, str) or is_reference(name):
        return None
    try:
        spec = lookup(name, base_dir)
    except AuvctlError:
        return None
    return getattr(spec, part, None)


def allowed_keys(loc: tuple, data: Any, root: type[BaseModel] | None = None, base_dir: Path | None = None) -> list[str]:
    """The keys that the mapping at key path ``loc`` of raw ``data`` (a ``root`` file: a scenario by
    default) may hold, for a did-you-mean; empty where that is not known."""
    kind: Any = Scenario if root is None else root
    value = data
    for part in loc:
        kind = _validated_as(kind, value)
        if isinstance(kind, type) and issubclass(kind, BaseModel):
            if not isinstance(part, str) or part not in kind.model_fields:
                return []
            registered = (kind is ControllerConfig and part in ("gains", "options")
                          or kind is PlantConfig and part == "params")
            kind = _registered_part(kind, part, value, base_dir) if registered else kind.model_fields[part].annotation
        elif get_origin(kind) is list and isinstance(part, int):
            kind = get_args(kind)[0]
        elif get_origin(kind) is dict:
            kind = get_args(kind)[1]
        else:
            return []
        value = value.get(part) if isinstance(value, dict) else (
            value[part] if isinstance(value, list) and isinstance(part, int) and -len(value) <= part < len(value)
            else None)
    kind = _validated_as(kind, value)
    return list(kind.model_fields) if isinstance(kind, type) and issubclass(kind, BaseModel) else []


def _blamed(key_path: str, labels: Mapping[str, str]) -> str | None:
    """The label of the override (or option) that set ``key_path``, a key above it or below it: the
    most specific one, the later of equals; None when the file gave it."""
    found, depth = None, -1
    for path, label in labels.items():
        related = key_path == path or key_path.startswith(path + ".") or path.startswith(key_path + ".")
        if related and len(path) >= depth:
            found, depth = label, len(path)
    return found


def validation_errors(
    exc: ValidationError, file: str, marks: dict[tuple, tuple[int, int]], labels: Mapping[str, str],
    data: Any = None, root: type[BaseModel] | None = None, base_dir: Path | None = None, hint: str | None = None,
) -> ScenarioErrors:
    """Turn a pydantic error into located messages: ``FILE:LINE:COLUMN: key.path: message``, or
    ``--set key.path=value: key.path: message`` for a key that an override (``labels``: by key path, the
    label to blame) set; an unknown key of raw ``data`` (a ``root`` file) gets a did-you-mean, and an
    unknown gain or option the ``hint`` given for them (a switched controller)."""
    errors: list[ScenarioError] = []
    seen: set[str] = set()
    for err in exc.errors():
        ctx_err = (err.get("ctx") or {}).get("error")
        err_hint = None
        if isinstance(ctx_err, LocatedError):
            loc, msg = ctx_err.loc, ctx_err.message
        else:
            loc = _clean_loc(err["loc"])
            msg, err_hint = _message(err, loc)
            if err["type"] == "missing" and loc and isinstance(loc[-1], int):  # a short (x, y) pair
                loc, msg = loc[:-1], "too few items"
            if msg.startswith("Value error, "):
                msg = msg[len("Value error, "):]
            if err["type"] == "extra_forbidden":
                msg = "unknown key" + did_you_mean(str(loc[-1]), allowed_keys(loc[:-1], data, root, base_dir))
                if loc[:1] == ("controller",) and loc[1:2] in (("gains",), ("options",)):
                    err_hint = hint
        key_path = ".".join(str(p) for p in loc)
        source = _blamed(key_path, labels) or file
        probe = tuple(loc)
        if err["type"] == "extra_forbidden" and ("<key>",) + probe in marks:
            probe = ("<key>",) + probe
        while probe and probe not in marks:
            probe = probe[:-1]
        line, column = marks.get(probe, (None, None)) if source == file else (None, None)
        error = ScenarioError(source, msg, line=line, column=column, key_path=key_path or None, hint=err_hint)
        if str(error) not in seen:
            seen.add(str(error))
            errors.append(error)
    return ScenarioErrors(errors)


