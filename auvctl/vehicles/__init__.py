"""Vehicle registry: the plants a scenario can simulate (built-ins, plugins from the entry-point
group ``auvctl.vehicles``, and ``module:attribute`` references, imported only while plugins are
allowed; see ``auvctl.core.registry``).

Built in: ``paper``, the lumped model of Li et al. (2023) with Table 2's numbers
(``auvctl.vehicles.paper``), and ``remus100``, the REMUS 100 in the horizontal plane with Prestero's
(2001) coefficients (``auvctl.vehicles.remus100``; every number's source in docs/vehicles.md).
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from pathlib import Path

from auvctl.core.registry import Registry, UnknownNameError
from auvctl.vehicles.base import Mismatch, VehicleSpec
from auvctl.vehicles.check import check_vehicle
from auvctl.vehicles.paper import PAPER
from auvctl.vehicles.remus100 import REMUS100

__all__ = ["ENTRY_POINT_GROUP", "Mismatch", "UnknownVehicleError", "VehicleSpec", "check_vehicle",
           "check_vehicle_reference", "get_vehicle", "list_vehicles", "plugin_errors", "register", "temporary"]

ENTRY_POINT_GROUP = "auvctl.vehicles"


class UnknownVehicleError(UnknownNameError):
    """No vehicle can be found under the requested name."""

    kind = "vehicle"


_REGISTRY: Registry[VehicleSpec] = Registry(VehicleSpec, ENTRY_POINT_GROUP, UnknownVehicleError)


def register(spec: VehicleSpec, *, replace: bool = False, source: str = "registered at run time") -> VehicleSpec:
    """Add ``spec`` to the registry under ``spec.name``; refuses to shadow a name unless ``replace``."""
    return _REGISTRY.register(spec, replace=replace, source=source)


def temporary(*specs: VehicleSpec, replace: bool = False) -> AbstractContextManager[None]:
    """Register ``specs`` inside a ``with`` block only (tests, one-off studies); the registry is
    restored exactly afterwards, also on error."""
    return _REGISTRY.temporary(*specs, replace=replace)


def get_vehicle(name: str, search_dir: Path | None = None) -> VehicleSpec:
    """The spec for ``name``: a registered name, a plugin's, or a ``module:attribute`` reference
    (imported only while plugins are allowed, looked for in ``search_dir`` first)."""
    return _REGISTRY.get(name, search_dir)


def check_vehicle_reference(name: str) -> None:
    """Check a ``module:attribute`` vehicle reference (its syntax, plugins allowed) without importing it."""
    _REGISTRY.check_reference(name)


def list_vehicles() -> list[VehicleSpec]:
    """All registered vehicles (plugins included), sorted by name."""
    return _REGISTRY.all()


def plugin_errors() -> dict[str, str]:
    """Entry points that failed to load, with the reason."""
    return _REGISTRY.plugin_errors()


for _spec in (PAPER, REMUS100):
    register(_spec, source="built-in")
