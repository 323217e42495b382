"""Controller registry: built-ins, plugins from the entry-point group ``auvctl.controllers``, and
``module:attribute`` references to a ``ControllerSpec`` in an unpackaged local file
(``auvctl.core.registry``: looked up in that order, did-you-mean for unknown names, broken plugins
reported, not fatal). References are imported only inside ``allow_plugins()`` (or with
``AUVCTL_ALLOW_PLUGINS=1``); installed entry points need no opt-in.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from pathlib import Path

from auvctl.controllers.base import ControllerGains, ControllerOptions, ControllerSpec
from auvctl.controllers.check import check_controller
from auvctl.controllers.los_pid import LOS_PID
from auvctl.controllers.neso_backstepping import NESO_BACKSTEPPING, NO_NESO
from auvctl.controllers.smc import SMC
from auvctl.core.registry import Registry, UnknownNameError, allow_plugins

__all__ = [
    "ENTRY_POINT_GROUP", "ControllerGains", "ControllerOptions", "ControllerSpec", "UnknownControllerError",
    "allow_plugins", "check_controller", "check_controller_reference", "get_controller", "list_controllers",
    "plugin_errors", "register", "temporary",
]

ENTRY_POINT_GROUP = "auvctl.controllers"


class UnknownControllerError(UnknownNameError):
    """No controller can be found under the requested name."""

    kind = "controller"


_REGISTRY: Registry[ControllerSpec] = Registry(ControllerSpec, ENTRY_POINT_GROUP, UnknownControllerError)


def register(spec: ControllerSpec, *, replace: bool = False, source: str = "registered at run time") -> ControllerSpec:
    """Add ``spec`` to the registry under ``spec.name``; refuses to shadow a name unless ``replace``."""
    return _REGISTRY.register(spec, replace=replace, source=source)


def temporary(*specs: ControllerSpec, replace: bool = False) -> AbstractContextManager[None]:
    """Register ``specs`` inside a ``with`` block only (tests, one-off studies); the registry is
    restored exactly afterwards, also on error."""
    return _REGISTRY.temporary(*specs, replace=replace)


def get_controller(name: str, search_dir: Path | None = None) -> ControllerSpec:
    """The spec for ``name``: a registered name, a plugin's, or a ``module:attribute`` reference
    (imported only while plugins are allowed, looked for in ``search_dir`` first, usually the
    scenario file's folder)."""
    return _REGISTRY.get(name, search_dir)


def check_controller_reference(name: str) -> None:
    """Check a ``module:attribute`` controller reference (its syntax, plugins allowed) without
    importing it: what ``auvctl validate`` does."""
    _REGISTRY.check_reference(name)


def controller_source(name: str) -> str:
    """Where the controller registered under ``name`` came from."""
    return _REGISTRY.source(name)


def list_controllers() -> list[ControllerSpec]:
    """All registered specs (plugins included; references excluded), sorted by name."""
    return _REGISTRY.all()


def plugin_errors() -> dict[str, str]:
    """Entry points that failed to load, with the reason."""
    return _REGISTRY.plugin_errors()


for _spec in (NESO_BACKSTEPPING, NO_NESO, SMC, LOS_PID):
    register(_spec, source="built-in")
