"""The paper's vehicle (Li et al. 2023, eqs. 1-2, 29): the lumped 3-DOF model of
``auvctl.physics.lumped`` as a plant, with first-order actuators and hard saturation.

State order (``PLANT_STATES``): earth-frame position x, y [m], yaw psi [rad], body-frame surge u
and sway v [m/s], yaw rate r [rad/s], and the actuator outputs T [N] and tau_r [N m].
The right-hand side is a plain function over floats and float arrays (numba's subset).
"""

from __future__ import annotations

import numpy as np

from auvctl.physics.kinematics import planar_kinematics
from auvctl.physics.lumped import A12, A13, A23, C1, C2, M1, M2, M3, NR, TAU1_MAX, TAU2_MAX, XU, YV, VehicleParams
from auvctl.physics.saturation import sat
from auvctl.vehicles.base import Mismatch, VehicleSpec


def plant_rhs(
    xp: np.ndarray, tau1: float, tau2: float, d1: float, d2: float,
    vp: np.ndarray, ap: np.ndarray, dxp: np.ndarray,
) -> None:
    """Write d/dt of the plant state ``xp`` into ``dxp`` for commands tau1, tau2 and disturbances d1 [N], d2 [N m]."""
    planar_kinematics(xp, dxp)  # eq. (1)
    u = xp[3]
    v = xp[4]
    r = xp[5]
    T = xp[6]
    tau_r = xp[7]
    dxp[3] = vp[M1] * (-vp[XU] * u + vp[A23] * v * r + T + d1)  # eq. (2)
    dxp[4] = vp[M2] * (-vp[YV] * v - vp[A13] * u * r)
    dxp[5] = vp[M3] * (-vp[NR] * r + vp[A12] * u * v + tau_r + d2)
    dxp[6] = -ap[C1] * T + sat(tau1, ap[TAU1_MAX])  # eq. (29)
    dxp[7] = -ap[C2] * tau_r + sat(tau2, ap[TAU2_MAX])


def _paper_mismatch(params: VehicleParams, mismatch: Mismatch) -> VehicleParams:
    """Mass and inertia (1 + mass): the inverse inertias M1..M3 divide by it and the coupling
    coefficients a12, a13, a23 (mass differences) scale with it; damping Xu, Yv, Nr scale by (1 + damping)."""
    m, d = 1.0 + mismatch.mass, 1.0 + mismatch.damping
    p = params
    return VehicleParams(M1=p.M1 / m, M2=p.M2 / m, M3=p.M3 / m, Xu=p.Xu * d, Yv=p.Yv * d, Nr=p.Nr * d,
                         a12=p.a12 * m, a13=p.a13 * m, a23=p.a23 * m)


PAPER = VehicleSpec(
    name="paper",
    description="Li et al. (2023) lumped 3-DOF model, Table 2 as printed (eqs. 1-2, 29)",
    version="1.0",
    params=VehicleParams,
    rhs=plant_rhs,
    reads={  # plant_rhs, eqs. (1), (2), (29), term by term
        "x": ("psi", "u", "v"), "y": ("psi", "u", "v"), "psi": ("r",),
        "u": ("u", "v", "r", "T", "d1"), "v": ("u", "v", "r"), "r": ("u", "v", "r", "tau_r", "d2"),
        "T": ("T", "tau1"), "tau_r": ("tau_r", "tau2"),
    },
    nominal=lambda params: params,  # the lumped model is this vehicle
    apply_mismatch=_paper_mismatch,
    scenario_section="vehicle",
)
