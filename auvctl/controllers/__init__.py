"""Controller registry: built-ins, plugins from the entry-point group ``auvctl.controllers``, and
``module:attribute`` references to a ``ControllerSpec`` in an unpackaged local file.

Names are looked up in that order; an unknown name gets a did-you-mean suggestion. Plugins are
loaded on first need, and one that fails to load is reported, not fatal.
"""

from __future__ import annotations

import difflib
import importlib
import sys
from importlib.metadata import entry_points
from pathlib import Path

from auvctl.errors import AuvctlError
from auvctl.controllers.base import ControllerGains, ControllerOptions, ControllerSpec
from auvctl.controllers.check import check_controller
from auvctl.controllers.neso_backstepping import NESO_BACKSTEPPING, NO_NESO
from auvctl.controllers.smc import SMC

__all__ = [
    "ENTRY_POINT_GROUP", "ControllerGains", "ControllerOptions", "ControllerSpec", "UnknownControllerError",
    "check_controller", "get_controller", "list_controllers", "plugin_errors", "register",
]

ENTRY_POINT_GROUP = "auvctl.controllers"

_REGISTRY: dict[str, ControllerSpec] = {}
_SOURCES: dict[str, str] = {}  # name -> "built-in", "entry point NAME = VALUE" or the module:attribute text
_PLUGIN_ERRORS: dict[str, str] = {}
_plugins_loaded = False


class UnknownControllerError(AuvctlError, KeyError):
    """No controller can be found under the requested name."""

    def __init__(self, name: str, known: list[str], detail: str | None = None) -> None:
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        why = f" ({detail})" if detail else f" (registered: {', '.join(sorted(known))})"
        AuvctlError.__init__(self, f"unknown controller '{name}'{hint}{why}")


def register(spec: ControllerSpec, *, replace: bool = False, source: str = "registered at run time") -> ControllerSpec:
    """Add ``spec`` to the registry under ``spec.name``; refuses to shadow a name unless ``replace``."""
    if not isinstance(spec, ControllerSpec):
        raise TypeError(f"expected a ControllerSpec, got {type(spec).__name__}")
    if spec.name in _REGISTRY and not replace:
        raise ValueError(f"a controller named '{spec.name}' is already registered ({_SOURCES[spec.name]})")
    _REGISTRY[spec.name] = spec
    _SOURCES[spec.name] = source
    return spec


def _load_plugins() -> None:
    """Register every entry point of ENTRY_POINT_GROUP once; remember the ones that fail."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in _REGISTRY:
            _PLUGIN_ERRORS[ep.name] = f"entry point {ep.name} = {ep.value}: ignored, the name is taken ({_SOURCES[ep.name]})"
            continue
        try:
            spec = ep.load()
            if not isinstance(spec, ControllerSpec):
                raise TypeError(f"{ep.value} is a {type(spec).__name__}, not a ControllerSpec")
            if spec.name != ep.name:
                raise ValueError(f"its spec is named '{spec.name}', not '{ep.name}'")
            register(spec, source=f"entry point {ep.name} = {ep.value}")
        except Exception as exc:  # a broken plugin must not break the tool
            _PLUGIN_ERRORS[ep.name] = f"entry point {ep.name} = {ep.value}: {type(exc).__name__}: {exc}"


def _resolve_reference(ref: str, search_dir: Path | None) -> ControllerSpec:
    """Import ``module:attribute`` (looking in ``search_dir`` first) and return its ControllerSpec."""
    module_name, _, attr = ref.partition(":")
    if not module_name or not attr:
        raise UnknownControllerError(ref, list(_REGISTRY), "a reference must look like module:attribute")
    added = search_dir is not None and str(search_dir) not in sys.path
    if added:
        sys.path.insert(0, str(search_dir))
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:
        raise UnknownControllerError(ref, [], f"cannot import module '{module_name}': {type(exc).__name__}: {exc}") from None
    finally:
        if added:
            sys.path.remove(str(search_dir))
    obj = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise UnknownControllerError(ref, [], f"module '{module_name}' has no attribute '{attr}'")
        obj = getattr(obj, part)
    if not isinstance(obj, ControllerSpec):
        raise UnknownControllerError(ref, [], f"'{ref}' is a {type(obj).__name__}, not a ControllerSpec")
    return obj


def get_controller(name: str, search_dir: Path | None = None) -> ControllerSpec:
    """The spec for ``name``: a registered name, a plugin's, or a ``module:attribute`` reference.

    ``search_dir`` (for references) is where an unpackaged module is looked for first, usually
    the scenario file's folder. A resolved reference is cached under its text.
    """
    if name in _REGISTRY:
        return _REGISTRY[name]
    if ":" in name:
        spec = _resolve_reference(name, search_dir)
        _REGISTRY[name] = spec
        _SOURCES[name] = name
        return spec
    _load_plugins()
    if name in _REGISTRY:
        return _REGISTRY[name]
    detail = _PLUGIN_ERRORS.get(name)
    raise UnknownControllerError(name, [n for n in _REGISTRY if ":" not in n], detail and f"failed to load: {detail}")


def controller_source(name: str) -> str:
    """Where the controller registered under ``name`` came from."""
    get_controller(name)
    return _SOURCES[name]


def list_controllers() -> list[ControllerSpec]:
    """All registered specs (plugins included; references excluded), sorted by name."""
    _load_plugins()
    return [_REGISTRY[k] for k in sorted(_REGISTRY) if ":" not in k]


def plugin_errors() -> dict[str, str]:
    """Entry points that failed to load, with the reason."""
    _load_plugins()
    return dict(_PLUGIN_ERRORS)


for _spec in (NESO_BACKSTEPPING, NO_NESO, SMC):
    register(_spec, source="built-in")
