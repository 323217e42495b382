"""A boundary-layer sliding-mode baseline on the paper's guidance targets (this project's design).

The paper compares against "the sliding mode control of [35]" without printing it. This baseline
uses the same guidance (Prop. 1), the same actuators and saturation, and the standard
equivalent-control-plus-switching law with a boundary layer (docs/controllers.md):

    surge:  s1 = u_e,            T_d     = (-f_u + u_d' - eta1 sat(s1/phi1) - lam1 s1) / M1
    yaw:    s2 = r - r_s,        tau_r_d = (-f_r + r_s' - eta2 sat(s2/phi2) - lam2 s2) / M3
            r_s = -kr gamma_e + gamma_d',   r_s' ~ -kr (r - gamma_d')   (beta', gamma_d'' neglected)

and the first-order actuators (eq. 29) are driven to the desired force and moment by
tau1 = c1 T + kT (T_d - T), tau2 = c2 tau_r + kT (tau_r_d - tau_r). It has no internal states.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from auvctl.controllers.base import ControllerGains, ControllerOptions, ControllerSpec, field_indices
from auvctl.core.slots import slots
from auvctl.physics.guidance import GAMMA_D_DOT, GAMMA_E, GUIDANCE_SIGNALS, GUIDANCE_UNITS, U_D_DOT, U_E, guidance_eval
from auvctl.physics.lumped import A12, A23, C1, C2, M1, M3, NR, XU
from auvctl.physics.saturation import sat


class SmcGains(ControllerGains):
    """Sliding-surface, reaching-law and actuator-tracking gains; reasoning in docs/controllers.md."""

    kr: float = Field(0.7, gt=0, description="course-error gain in the yaw surface's r_s [1/s] (Table 3's kr)")
    eta1: float = Field(0.5, ge=0, description="surge switching gain [m/s^2]; >= the bound of M1 |d1|")
    phi1: float = Field(0.05, gt=0, description="surge boundary-layer width [m/s]")
    lam1: float = Field(1.0, ge=0, description="surge linear reaching gain [1/s]")
    eta2: float = Field(0.1, ge=0, description="yaw switching gain [rad/s^2]; >= the bound of M3 |d2|")
    phi2: float = Field(0.05, gt=0, description="yaw boundary-layer width [rad/s]")
    lam2: float = Field(1.0, ge=0, description="yaw linear reaching gain [1/s]")
    kT: float = Field(2.0, gt=0, description="actuator tracking gain: T -> T_d, tau_r -> tau_r_d [1/s]")


class SmcOptions(ControllerOptions):
    """The sliding-mode baseline has no switches."""


SIGNALS = GUIDANCE_SIGNALS + ("s1", "s2", "r_s", "T_d", "tau_r_d", "tau1", "tau2")
SIGNAL_UNITS = GUIDANCE_UNITS + ("m/s", "rad/s", "rad/s", "N", "N m", "N/s", "N m/s")
SHARED = GUIDANCE_SIGNALS + ("tau1", "tau2")  # logged by the simulator (guidance/, errors/, inputs/)
SIG = slots("SmcSignals", SIGNALS)  # positions in sig, by name
_K = field_indices(SmcGains)
KR, ETA1, PHI1, LAM1, ETA2, PHI2, LAM2, KT = (
    _K[n] for n in ("kr", "eta1", "phi1", "lam1", "eta2", "phi2", "lam2", "kT")
)


def smc_rhs(
    t: float, xp: np.ndarray, ref: np.ndarray, vp: np.ndarray, ap: np.ndarray, gp: np.ndarray,
    kp: np.ndarray, xc: np.ndarray, cmd: np.ndarray, dxc: np.ndarray, sig: np.ndarray,
) -> None:
    """Boundary-layer SMC commands (tau1, tau2); no states."""
    guidance_eval(xp, ref, gp, vp, sig)
    u, v, r, T, tau_r = xp[3], xp[4], xp[5], xp[6], xp[7]
    kr = kp[KR]
    gamma_d_dot = sig[GAMMA_D_DOT]

    s1 = sig[U_E]
    f_u = vp[M1] * (-vp[XU] * u + vp[A23] * v * r)
    T_d = (-f_u + sig[U_D_DOT] - kp[ETA1] * sat(s1 / kp[PHI1], 1.0) - kp[LAM1] * s1) / vp[M1]

    r_s = -kr * sig[GAMMA_E] + gamma_d_dot
    s2 = r - r_s
    r_s_dot = -kr * (r - gamma_d_dot)
    f_r = vp[M3] * (-vp[NR] * r + vp[A12] * u * v)
    tau_r_d = (-f_r + r_s_dot - kp[ETA2] * sat(s2 / kp[PHI2], 1.0) - kp[LAM2] * s2) / vp[M3]

    tau1 = ap[C1] * T + kp[KT] * (T_d - T)
    tau2 = ap[C2] * tau_r + kp[KT] * (tau_r_d - tau_r)
    cmd[0] = tau1
    cmd[1] = tau2
    sig[SIG.s1] = s1
    sig[SIG.s2] = s2
    sig[SIG.r_s] = r_s
    sig[SIG.T_d] = T_d
    sig[SIG.tau_r_d] = tau_r_d
    sig[SIG.tau1] = tau1
    sig[SIG.tau2] = tau2


def smc_initial_state(t, xp, ref, vp, ap, gp, kp) -> np.ndarray:
    """No internal states."""
    return np.zeros(0)


SMC = ControllerSpec(
    name="smc",
    description="Boundary-layer sliding-mode baseline on the same guidance targets (this project's design)",
    version="1.0",
    gains=SmcGains,
    options=SmcOptions,
    states=(),
    state_units=(),
    signals=SIGNALS,
    signal_units=SIGNAL_UNITS,
    rhs=smc_rhs,
    initial_state=smc_initial_state,
    shared=SHARED,
    reads={  # smc_rhs: the guidance errors read the kinematic states; each channel its own actuator state
        "tau1": ("x", "y", "psi", "u", "v", "r", "T"), "tau2": ("x", "y", "psi", "u", "v", "r", "tau_r"),
    },
)
