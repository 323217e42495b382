"""Vehicle registry: the plants a scenario can simulate (built-ins, plugins from the entry-point
group ``auvctl.vehicles``, and ``module:attribute`` references, imported only while plugins are
allowed; see ``auvctl.core.registry``).

Built in: ``paper``, the lumped model of Li et al. (2023) with Table 2's numbers
(``auvctl.vehicles.paper``), and ``remus100``, the REMUS 100 in the horizontal plane with Prestero's
(2001) coefficients (``auvctl.vehicles.remus100``; every number's source in docs/vehicles.md).
"""

from __future__ import annotations

from auvctl.core.registry import Registry, UnknownNameError
from auvctl.vehicles.base import Mismatch, VehicleSpec
from auvctl.vehicles.check import check_vehicle
from auvctl.vehicles.paper import PAPER
from auvctl.vehicles.remus100 import REMUS100

__all__ = ["ENTRY_POINT_GROUP", "Mismatch", "UnknownVehicleError", "VehicleSpec", "built_in_vehicles",
           "check_vehicle", "check_vehicle_reference", "get_vehicle", "list_vehicles", "plugin_errors", "register",
           "temporary", "vehicle_source"]

ENTRY_POINT_GROUP = "auvctl.vehicles"


class UnknownVehicleError(UnknownNameError):
    """No vehicle can be found under the requested name."""

    kind = "vehicle"


# Every spec looked up is checked once (``check_vehicle``: its declarations and one run of its rhs).
REGISTRY: Registry[VehicleSpec] = Registry(VehicleSpec, ENTRY_POINT_GROUP, UnknownVehicleError, check_vehicle)

# The registry's operations under this kind's names, as in ``auvctl.controllers``.
(register, temporary, get_vehicle, check_vehicle_reference, vehicle_source, list_vehicles, built_in_vehicles,
 plugin_errors) = REGISTRY.operations()

for _spec in (PAPER, REMUS100):
    register(_spec, source="built-in")
