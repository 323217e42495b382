"""The lumped 3-DOF horizontal-plane model of Li et al. (2023, eq. 2), the model every controller
designs on, and the first-order actuators (eq. 29): parameters, packed indices, the plant state.

State order (``PLANT_STATES``): earth-frame position x, y [m], yaw psi [rad], body-frame surge u
and sway v [m/s], yaw rate r [rad/s], and the actuator outputs T [N] and tau_r [N m]. The paper's
vehicle as a plant is ``auvctl.vehicles.paper``.
"""

from __future__ import annotations

import numpy as np
from pydantic import ConfigDict, Field

from auvctl.core.slots import slots
from auvctl.core.strict import StrictModel

PLANT_STATES = ("x", "y", "psi", "u", "v", "r", "T", "tau_r")
PLANT_UNITS = ("m", "m", "rad", "m/s", "m/s", "rad/s", "N", "N m")
PX = slots("PlantStateSlots", PLANT_STATES)  # positions in the plant state, by name


class VehicleParams(StrictModel):
    """Lumped model coefficients of eq. (2); defaults are Table 2 exactly as printed.

    Table 2 contradicts the paper's own definitions (M1 = 1/(m - X_udot), a12, a13, a23 from m and the added masses);
    the printed numbers are used as they are, as in the paper's simulations.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    M1: float = Field(0.25, gt=0, description="inverse surge inertia [1/kg]")
    M2: float = Field(0.2, gt=0, description="inverse sway inertia [1/kg]")
    M3: float = Field(0.2, gt=0, description="inverse yaw inertia [1/(kg m^2)]")
    Xu: float = Field(20.0, description="surge linear damping [kg/s]")
    Yv: float = Field(45.0, gt=0, description="sway linear damping [kg/s]")
    Nr: float = Field(30.0, description="yaw linear damping [kg m^2/s]")
    a12: float = Field(20.0, description="Munk moment coefficient in r' [kg]")
    a13: float = Field(40.0, description="coupling coefficient in v' [kg]")
    a23: float = Field(60.0, description="coupling coefficient in u' [kg]")


class ActuatorParams(StrictModel):
    """First-order actuators u_i' = -c_i u_i + sat(tau_i) (eq. 29) with hard limits on the commands."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    c1: float = Field(0.2, gt=0, description="surge actuator pole [1/s]")
    c2: float = Field(0.2, gt=0, description="yaw actuator pole [1/s]")
    tau1_max: float = Field(10.0, gt=0, description="limit on |tau1| [N/s]; steady |T| <= tau1_max/c1")
    tau2_max: float = Field(2.0, gt=0, description="limit on |tau2| [N m/s]; steady |tau_r| <= tau2_max/c2")


# Indices into the packed vehicle and actuator parameter arrays (``to_array``: field order).
_VP = slots("VehicleSlots", tuple(VehicleParams.model_fields))
M1, M2, M3, XU, YV, NR, A12, A13, A23 = _VP.M1, _VP.M2, _VP.M3, _VP.Xu, _VP.Yv, _VP.Nr, _VP.a12, _VP.a13, _VP.a23
_AP = slots("ActuatorSlots", tuple(ActuatorParams.model_fields))
C1, C2, TAU1_MAX, TAU2_MAX = _AP.c1, _AP.c2, _AP.tau1_max, _AP.tau2_max


def lumped_disturbance(X: np.ndarray, dX: np.ndarray, vp_model: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The disturbances (d1 [N], d2 [N m]) that the controller's nominal model (eq. 2) needs to
    explain the plant's true surge and yaw accelerations: what its observer should estimate.

    d1 = u'/M1 - (-Xu u + a23 v r + T), d2 = r'/M3 - (-Nr r + a12 u v + tau_r), with the model's
    coefficients; on the paper's plant without mismatch they equal d1 and d2 (to rounding).
    """
    u, v, r, T, tau_r = X[:, 3], X[:, 4], X[:, 5], X[:, 6], X[:, 7]
    d1 = dX[:, 3] / vp_model[M1] - (-vp_model[XU] * u + vp_model[A23] * v * r + T)
    d2 = dX[:, 5] / vp_model[M3] - (-vp_model[NR] * r + vp_model[A12] * u * v + tau_r)
    return d1, d2
