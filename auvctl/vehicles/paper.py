"""The paper's vehicle (Li et al. 2023, eqs. 1-2, 29): the lumped 3-DOF model of
``auvctl.physics.lumped`` as a plant, with first-order actuators and hard saturation.

State order (``PLANT_STATES``): earth-frame position x, y [m], yaw psi [rad], body-frame surge u
and sway v [m/s], yaw rate r [rad/s], and the actuator outputs T [N] and tau_r [N m].
The right-hand side is a plain function over floats and float arrays (numba's subset).
"""

from __future__ import annotations

import numpy as np

from auvctl.physics.kinematics import planar_kinematics, planar_kinematics_jacobian
from auvctl.physics.lumped import A12, A13, A23, C1, C2, M1, M2, M3, NR, TAU1_MAX, TAU2_MAX, XU, YV, VehicleParams
from auvctl.physics.saturation import sat, sat_slope
from auvctl.vehicles.base import JP, Mismatch, VehicleSpec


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


def plant_jacobian(
    xp: np.ndarray, tau1: float, tau2: float, d1: float, d2: float,
    vp: np.ndarray, ap: np.ndarray, jp: np.ndarray,
) -> None:
    """The partials of ``plant_rhs`` over the plant state, tau1, tau2, d1, d2 (``JP``) into ``jp`` (zeroed)."""
    planar_kinematics_jacobian(xp, jp)  # eq. (1)
    u = xp[3]
    v = xp[4]
    r = xp[5]
    m1, m2, m3 = vp[M1], vp[M2], vp[M3]
    jp[3, JP.u] = -m1 * vp[XU]  # eq. (2): u' = M1 (-Xu u + a23 v r + T + d1)
    jp[3, JP.v] = m1 * vp[A23] * r
    jp[3, JP.r] = m1 * vp[A23] * v
    jp[3, JP.T] = m1
    jp[3, JP.d1] = m1
    jp[4, JP.u] = -m2 * vp[A13] * r  # v' = M2 (-Yv v - a13 u r)
    jp[4, JP.v] = -m2 * vp[YV]
    jp[4, JP.r] = -m2 * vp[A13] * u
    jp[5, JP.u] = m3 * vp[A12] * v  # r' = M3 (-Nr r + a12 u v + tau_r + d2)
    jp[5, JP.v] = m3 * vp[A12] * u
    jp[5, JP.r] = -m3 * vp[NR]
    jp[5, JP.tau_r] = m3
    jp[5, JP.d2] = m3
    jp[6, JP.T] = -ap[C1]  # eq. (29)
    jp[6, JP.tau1] = sat_slope(tau1, ap[TAU1_MAX])
    jp[7, JP.tau_r] = -ap[C2]
    jp[7, JP.tau2] = sat_slope(tau2, ap[TAU2_MAX])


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
    jacobian=plant_jacobian,
    nominal=lambda params: params,  # the lumped model is this vehicle
    apply_mismatch=_paper_mismatch,
    scenario_section="vehicle",
)
