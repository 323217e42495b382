"""Reading scenario files: their text (``auvctl.core.files.read_input``, as UTF-8), the line and column
of each key, and parsing and loading them into a validated ``Scenario``, every problem at
FILE:LINE:COLUMN: key.path (``--set`` overrides applied on the way: ``auvctl.config.overrides``).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from pathlib import Path

import yaml
from pydantic import ValidationError

from auvctl.config.errors import validation_errors
from auvctl.config.overrides import (
    apply_overrides,
    drop_foreign_parameters,
    name_changed,
    override_label,
    switch_controller,
)
from auvctl.config.scenario import Scenario
from auvctl.config.strict_yaml import gc_paused, unshare
from auvctl.config.strict_yaml import load as load_yaml
from auvctl.core.errors import ScenarioError, shown
from auvctl.core.files import read_input
from auvctl.core.strict_json import dumps, loads

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"  # the first 8 bytes of an HDF5 file (an auvctl log)


def read_scenario_text(path: str | Path) -> str:
    """The text of a scenario (or sweep, tune, overlay) file: ``read_input``, decoded as UTF-8."""
    name = str(path)
    raw = read_input(path)
    if raw.startswith(HDF5_SIGNATURE):
        raise ScenarioError(name, "this is an HDF5 file (an auvctl log?), not a scenario",
                            hint=f"read a log with: auvctl report {shown(name)}, or auvctl plot {shown(name)}")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line_start = raw.rfind(b"\n", 0, exc.start) + 1
        raise ScenarioError(
            name, f"not a text file (not UTF-8): byte 0x{raw[exc.start]:02x} cannot be decoded",
            line=raw.count(b"\n", 0, exc.start) + 1, column=exc.start - line_start + 1,
            hint="save the file as UTF-8",
        ) from None
    return text


def node_marks(node: yaml.Node, path: tuple = (), marks: dict | None = None) -> dict[tuple, tuple[int, int]]:
    """Map each key path of a composed YAML tree to the 1-based (line, column) of its value.

    Keys themselves are recorded under ``("<key>",) + path`` for errors about the key (unknown keys).
    """
    if marks is None:
        marks = {}
    marks[path] = (node.start_mark.line + 1, node.start_mark.column + 1)
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            key = key_node.value
            marks[("<key>",) + path + (key,)] = (key_node.start_mark.line + 1, key_node.start_mark.column + 1)
            node_marks(value_node, path + (key,), marks)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            node_marks(item, path + (i,), marks)
    return marks


def parse_scenario(
    text: str, file: str = "<string>", overrides: list[str] | tuple[str, ...] = (), base_dir: Path | None = None,
    import_plugins: bool = True, controller: str | None = None, notes: list[str] | None = None,
    override_labels: Sequence[str] | None = None,
) -> Scenario:
    """Validate scenario YAML ``text``; errors name ``file``, the line and the key path, or the override
    (by its label in ``override_labels``, default ``--set key.path=value``).

    ``controller`` (``--controller NAME``) runs the scenario with that controller from its defaults (or
    the scenario's ``controllers.NAME`` entry) before the overrides apply. An override of
    ``controller.name`` leaves out the file's gains and options that the new controller does not have,
    with a line appended to ``notes`` (when given) naming them.
    A ``module:attribute`` name (controller, vehicle, ``controllers:`` key) is an error unless plugins
    are allowed (``auvctl.core.registry.allow_plugins``); then its module is imported, from ``base_dir``
    first. ``import_plugins=False`` (validate) imports nothing: a reference's syntax is checked, and the
    gains, options or parameters that its spec would validate are left unchecked (None).
    """
    data, marks = composed(text, file)
    data = unshare(data)  # the overrides below write into it; the cached tree stays as read
    if not isinstance(data, dict):
        raise ScenarioError(file, "a scenario must be a YAML mapping of keys (name, trajectory, ...)", line=1, column=1)
    if data and not set(data) & set(Scenario.model_fields):  # some other file: its keys (its lines) are not echoed
        raise ScenarioError(file, f"not a scenario: none of its {len(data)} top-level keys is a scenario key "
                            "(name, trajectory, ...)", line=1, column=1)
    labels: dict[str, str] = {}
    if controller is not None:
        labels["controller"] = f"--controller {shown(controller)}"
        data = switch_controller(data, controller, labels["controller"])
    before = unshare(data.get("controller"))
    data = apply_overrides(data, overrides, override_labels)
    labels.update({o.split("=", 1)[0].strip(): override_label(o) if override_labels is None else override_labels[i]
                   for i, o in enumerate(overrides)})
    dropped = drop_foreign_parameters(before, data, overrides, base_dir, import_plugins)
    if dropped is not None and notes is not None:
        notes.append(f"{labels['controller.name']}: {dropped}" if "controller.name" in labels else dropped)
    hint = None
    if "controller.name" in labels and name_changed(before, data.get("controller")):
        name = data["controller"]["name"]
        hint = (f"the controller is {shown(name)} ({labels['controller.name']}); --controller {shown(name)} "
                "starts from its own gains and options")
    try:
        with gc_paused():
            return Scenario.model_validate(data, context={"base_dir": base_dir, "import_plugins": import_plugins})
    except ValidationError as exc:
        raise validation_errors(exc, file, marks, labels, data, base_dir=base_dir, hint=hint) from None


@functools.lru_cache(maxsize=8)
def composed(text: str, file: str) -> tuple[object, dict]:
    """``text``'s data and key marks (``load_yaml``, ``node_marks``), once per text: a tune applies each of its
    parameter sets to the same YAML, whose compose was ~3/4 of a set's 2.4 ms. Shared: read them, never write
    them (``parse_scenario`` copies the data). The node tree is not kept: only its marks are read again."""
    node, data = load_yaml(text, file)
    with gc_paused():  # a large file makes some 100,000 objects; see strict_yaml.gc_paused
        marks = node_marks(node) if node is not None else {}
    return data, marks


def scenario_values(scenario: Scenario) -> str:
    """``scenario``'s values as JSON text (the data its ``to_yaml`` writes): what a study's run sends its worker,
    which reads it with ``scenario_from_values``."""
    return dumps(scenario.model_dump(mode="json"), refuse_nonfinite=True)


def scenario_from_values(values: str, base_dir: Path | None = None) -> Scenario:
    """The scenario of ``scenario_values`` text (a study's run, validated in its driver), validated again as
    ``parse_scenario`` validates its YAML (``module:attribute`` references imported, from ``base_dir`` first),
    without a YAML parse and its node marks: 0.5 ms of a worker's run, not 1.7 (strict JSON both ways)."""
    with gc_paused():
        return Scenario.model_validate(loads(values), context={"base_dir": base_dir, "import_plugins": True})


def load_scenario(
    path: str | Path, overrides: list[str] | tuple[str, ...] = (), import_plugins: bool = True,
    controller: str | None = None, notes: list[str] | None = None,
) -> Scenario:
    """Read and validate the scenario file at ``path``, run with ``controller`` if given, applying
    ``key.path=value`` overrides (``import_plugins``, ``notes``: see ``parse_scenario``; references are
    looked for beside the file first)."""
    path = Path(path)
    return parse_scenario(read_scenario_text(path), str(path), overrides, base_dir=path.resolve().parent,
                          import_plugins=import_plugins, controller=controller, notes=notes)
