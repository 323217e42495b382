"""The vehicle interface: a spec that declares a plant's parameters, its right-hand side, the
lumped model a controller designs on, and how parametric mismatch changes it.

A plant's right-hand side has the signature of ``auvctl.physics.lumped.plant_rhs``

    rhs(xp, tau1, tau2, d1, d2, vp, ap, dxp) -> None

over floats and float arrays (numba's subset): plant state xp (``PLANT_STATES``: x, y, psi, u, v,
r, T, tau_r; u, v are velocities through the water), the controller's commands tau1, tau2, the
disturbances d1 [N], d2 [N m], its packed parameters vp and the actuator parameters ap; it writes
d/dt of xp into dxp. Ocean currents are added to the position rates by the closed loop.

A vehicle may also give its Jacobian, ``jacobian(xp, tau1, tau2, d1, d2, vp, ap, jp) -> None``: the partials of
``rhs``'s outputs over ``PLANT_JACOBIAN_COLUMNS`` (the plant state, then tau1, tau2, d1, d2) into ``jp``
(zeroed by the caller), by hand, checked against finite differences (tests/engine/test_jacobian.py); the
Rosenbrock integrator then uses it in place of differencing (``auvctl.engine.closed_loop.closed_loop_jacobian``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from pydantic import Field

from auvctl.core.slots import slots
from auvctl.core.strict import StrictModel
from auvctl.physics.lumped import PLANT_STATES, VehicleParams

PlantRhs = Callable[..., None]
PlantJacobian = Callable[..., None]
PLANT_INPUTS = ("tau1", "tau2", "d1", "d2")  # what a plant's right-hand side reads besides its state
PLANT_JACOBIAN_COLUMNS = PLANT_STATES + PLANT_INPUTS  # the columns of a vehicle's ``jacobian`` output
JP = slots("PlantJacobianColumns", PLANT_JACOBIAN_COLUMNS)  # JP.u == PX.u: the plant state first


class Mismatch(StrictModel):
    """Relative differences of the plant from the vehicle's published parameters (which the
    controller's nominal model keeps): 0.2 is +20 %."""

    mass: float = Field(0.0, gt=-1, description="relative change of mass and inertia (rigid body) [-]")
    damping: float = Field(0.0, gt=-1, description="relative change of every damping (and lift) coefficient [-]")

    @property
    def none(self) -> bool:
        """True when the plant is the published vehicle."""
        return self.mass == 0.0 and self.damping == 0.0


@dataclass(frozen=True)
class VehicleSpec:
    """What the registry knows of a plant vehicle; written into every log.

    Its parameters are the scenario's ``plant.params``, packed by ``params.to_array()`` (the ``vp``
    of its right-hand side); a spec with ``scenario_section`` reads them from that top-level section
    of the scenario instead (the paper vehicle's are ``vehicle:``, the scenario format's original place).
    """

    name: str
    description: str
    version: str
    params: type[StrictModel]
    rhs: PlantRhs = field(repr=False)
    # Both take an instance of ``params`` (typed Any: a callable cannot be typed by a field's value).
    nominal: Callable[[Any], VehicleParams] = field(repr=False)  # the lumped model of eq. (2)
    apply_mismatch: Callable[[Any, Mismatch], StrictModel] = field(repr=False)
    scenario_section: str | None = None
    # Which inputs each state derivative of ``rhs`` reads: for each of ``PLANT_STATES``, the plant states and the
    # inputs "tau1", "tau2" (the commands), "d1", "d2" (the disturbances) it depends on. The engine's Jacobian is
    # differenced by it (``auvctl.engine.sparsity``); None: every derivative reads every input.
    reads: Mapping[str, tuple[str, ...]] | None = field(default=None, repr=False)
    # The partials of ``rhs`` by hand (the module's docstring); None: the engine differences ``rhs``.
    jacobian: PlantJacobian | None = field(default=None, repr=False)

    def describe(self) -> dict:
        """A JSON-able description: name, version, parameters with defaults and descriptions."""
        return {
            "name": self.name,
            "version": self.version,
            "description": self.description,
            "params": {n: {"default": f.default, "description": f.description or ""}
                       for n, f in self.params.model_fields.items()},
        }
