"""Edits of a scenario's raw data before it is validated: ``--set key.path=value`` overrides and
``--controller NAME`` (the controller switched, the previous controller's gains and options left out).

Every problem is a ``ScenarioError`` naming the override by its label (``--set key.path=value``).
Tuned-value files of such overrides are ``auvctl.config.overlay``.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from auvctl.config.errors import value_kind
from auvctl.config.scenario import ControllerConfig
from auvctl.config.strict_yaml import load_value
from auvctl.controllers import get_controller
from auvctl.core.errors import AuvctlError, ScenarioError, shown
from auvctl.core.registry import is_reference


def _set_path(data: dict, dotted: str, value: Any) -> None:
    """Set ``a.b.0.c`` in nested dicts/lists, creating mappings as needed."""
    keys = dotted.split(".")
    target: Any = data
    for key in keys[:-1]:
        if isinstance(target, list):
            target = target[int(key)]
        else:
            target = target.setdefault(key, {})
            if not isinstance(target, (dict, list)):
                raise KeyError(key)
    last = keys[-1]
    if isinstance(target, list):
        target[int(last)] = value
    else:
        target[last] = value


def override_label(item: str) -> str:
    """How errors name an override by default: ``--set`` and its text, ``--set controler.name=x``."""
    return f"--set {shown(item)}"


def apply_overrides(data: dict, overrides: list[str] | tuple[str, ...], labels: Sequence[str] | None = None) -> dict:
    """Apply ``key.path=value`` overrides to raw scenario data; an error names the override by its label
    (``labels``, one per override; default ``override_label``).

    Values are read as YAML, in the dialect of scenario files (``auvctl.config.strict_yaml``); a value that
    is not valid YAML is taken as text.
    """
    for i, item in enumerate(overrides):
        label = override_label(item) if labels is None else labels[i]
        if "=" not in item:
            raise ScenarioError(label, "is not key.path=value")
        dotted, text = item.split("=", 1)
        dotted = dotted.strip()
        if not dotted:
            raise ScenarioError(label, "the key path is empty")
        value = load_value(text, label, dotted) if text.strip() else ""
        try:
            _set_path(data, dotted, value)
        except (KeyError, IndexError, ValueError, TypeError):
            raise ScenarioError(label, "no such place in the scenario", key_path=dotted,
                                hint=_place_hint(data, dotted)) from None
    return data


def _place_hint(data: dict, dotted: str) -> str | None:
    """Where an override could not be set: the first key of its path that the scenario does not have."""
    keys = dotted.split(".")
    target: Any = data
    for depth, key in enumerate(keys):
        if isinstance(target, list):
            if not re.fullmatch(r"-?[0-9]+", key) or not -len(target) <= int(key) < len(target):
                return f"{'.'.join(keys[:depth]) or 'the scenario'} is a list of {len(target)} item(s)"
            target = target[int(key)]
        elif isinstance(target, dict):
            target = target.get(key)
        else:
            return f"{'.'.join(keys[:depth])} is {value_kind(target)}, not a mapping or a list"
    return None


def switch_controller(data: dict, name: str, label: str) -> dict:
    """The raw scenario ``data`` run with controller ``name`` from its defaults (``--controller NAME``): the
    ``controller`` section replaced by ``name`` and the scenario's ``controllers.NAME`` entry, if any."""
    entries = data.get("controllers")
    entry = entries.get(name) if isinstance(entries, dict) else None
    if entry is not None and not isinstance(entry, dict):
        raise ScenarioError(label, f"the scenario's controllers.{shown(name)} entry is not a mapping")
    data["controller"] = {**(entry or {}), "name": name}
    return data


def name_changed(before: Any, after: Any) -> bool:
    """Whether the ``controller`` section ``after`` names another controller than ``before`` did."""
    default = ControllerConfig.model_fields["name"].default
    old = before.get("name", default) if isinstance(before, dict) else default
    return isinstance(after, dict) and isinstance(after.get("name"), str) and after["name"] != old


def drop_foreign_parameters(before: Any, data: dict, overrides: list[str] | tuple[str, ...], base_dir: Path | None,
                            import_plugins: bool) -> str | None:
    """After overrides that changed ``controller.name``, leave out the gains and options that the file
    gave the previous controller (``before``: a copy of the file's ``controller`` section) and the new one
    does not have; overridden ones stay (and are checked). Returns a one-line note naming them, or None."""
    section = data.get("controller")
    if not isinstance(before, dict) or not isinstance(section, dict):
        return None
    if not name_changed(before, section):
        return None
    old, new = before.get("name", ControllerConfig.model_fields["name"].default), section["name"]
    if is_reference(new) and not import_plugins:
        return None
    try:
        spec = get_controller(new, base_dir)
    except AuvctlError:  # reported by the name's own validation
        return None
    keys = {o.split("=", 1)[0].strip() for o in overrides}
    dropped = []
    for part, model in (("gains", spec.gains), ("options", spec.options)):
        given, mine = before.get(part), section.get(part)
        if not isinstance(given, dict) or not isinstance(mine, dict) or keys & {"controller", f"controller.{part}"}:
            continue  # the file gave none, or an override replaced them all
        foreign = [k for k in mine
                   if k in given and k not in model.model_fields and f"controller.{part}.{k}" not in keys]
        for key in foreign:
            del mine[key]
        if foreign:
            dropped.append(f"{part} {', '.join(shown(k) for k in foreign)}")
    if not dropped:
        return None
    return (f"left out the file's {shown(old)} {' and '.join(dropped)}, which {shown(new)} does not have "
            f"(--controller {shown(new)} resets every gain and option)")
