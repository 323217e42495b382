"""Controller registry: specs by name, with did-you-mean suggestions for unknown names."""

from __future__ import annotations

import difflib

from auvctl.controllers.base import ControllerGains, ControllerOptions, ControllerSpec
from auvctl.controllers.neso_backstepping import NESO_BACKSTEPPING, NO_NESO

__all__ = [
    "ControllerGains", "ControllerOptions", "ControllerSpec", "UnknownControllerError",
    "get_controller", "list_controllers", "register",
]

_REGISTRY: dict[str, ControllerSpec] = {}


class UnknownControllerError(KeyError):
    """No controller is registered under the requested name."""

    def __init__(self, name: str, known: list[str]) -> None:
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        self.message = f"unknown controller '{name}'{hint} (registered: {', '.join(sorted(known))})"
        super().__init__(self.message)

    def __str__(self) -> str:
        return self.message


def register(spec: ControllerSpec, *, replace: bool = False) -> ControllerSpec:
    """Add ``spec`` to the registry under ``spec.name``; refuses to shadow a name unless ``replace``."""
    if spec.name in _REGISTRY and not replace:
        raise ValueError(f"a controller named '{spec.name}' is already registered")
    _REGISTRY[spec.name] = spec
    return spec


def get_controller(name: str) -> ControllerSpec:
    """The spec registered under ``name``."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise UnknownControllerError(name, list(_REGISTRY)) from None


def list_controllers() -> list[ControllerSpec]:
    """All registered specs, sorted by name."""
    return [_REGISTRY[k] for k in sorted(_REGISTRY)]


register(NESO_BACKSTEPPING)
register(NO_NESO)
