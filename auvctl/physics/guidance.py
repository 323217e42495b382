"""Guidance by desired velocities (Proposition 1, eqs. 3-8).

Desired earth-frame velocities xd' = -kx tanh(xe) + xt', yd' = -ky tanh(ye) + yt' (eq. 5) give the
desired surge speed u_d and course gamma_d (eq. 7); the tracking errors are u_e = u - u_d and
gamma_e = psi + beta - gamma_d (eq. 8). u_d' and gamma_d' are computed analytically from the
reference's first and second derivatives and the measured state, with v' from the model.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import ConfigDict, Field

from auvctl.core.slots import slots
from auvctl.core.strict import StrictModel
from auvctl.physics.lumped import A13, M2, YV

GUIDANCE_SIGNALS = ("xe", "ye", "pos_err", "u_d", "u_d_dot", "gamma_d", "gamma_d_dot", "gamma_e", "beta", "u_e")
GUIDANCE_UNITS = ("m", "m", "m", "m/s", "m/s^2", "rad", "rad/s", "rad", "rad", "m/s")
# Indices into the guidance output, by name.
_OUT = slots("GuidanceSignals", GUIDANCE_SIGNALS)
XE, YE, POS_ERR, U_D, U_D_DOT = _OUT.xe, _OUT.ye, _OUT.pos_err, _OUT.u_d, _OUT.u_d_dot
GAMMA_D, GAMMA_D_DOT, GAMMA_E, BETA, U_E = _OUT.gamma_d, _OUT.gamma_d_dot, _OUT.gamma_e, _OUT.beta, _OUT.u_e


class GuidanceParams(StrictModel):
    """Gains of Proposition 1 (Table 3) and the floor on the desired surge speed."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    kx: float = Field(0.1, gt=0, description="x convergence gain [m/s]")
    ky: float = Field(0.1, gt=0, description="y convergence gain [m/s]")
    u_min: float = Field(0.05, gt=0, description="floor on u_d, and on |u| where the controller divides by u [m/s]")


# Indices into the packed guidance parameter array (``to_array``: field order).
_GP = slots("GuidanceSlots", tuple(GuidanceParams.model_fields))
KX, KY, U_MIN = _GP.kx, _GP.ky, _GP.u_min


def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi) [rad]."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def guidance_eval(xp: np.ndarray, ref: np.ndarray, gp: np.ndarray, vp: np.ndarray, out: np.ndarray) -> None:
    """Write the guidance signals (``GUIDANCE_SIGNALS``) for plant state ``xp`` and reference ``ref`` into ``out``.

    ``vp`` is the model the guidance assumes for v' (the controller's nominal model).
    """
    x, y, psi, u, v, r = xp[0], xp[1], xp[2], xp[3], xp[4], xp[5]
    kx = gp[KX]
    ky = gp[KY]
    u_min = gp[U_MIN]
    xe = x - ref[0]  # eq. (3)
    ye = y - ref[1]
    c = math.cos(psi)
    s = math.sin(psi)
    xe_dot = u * c - v * s - ref[2]  # eq. (4)
    ye_dot = u * s + v * c - ref[3]
    tx = math.tanh(xe)
    ty = math.tanh(ye)
    xd_dot = -kx * tx + ref[2]  # eq. (5)
    yd_dot = -ky * ty + ref[3]
    xd_ddot = -kx * (1.0 - tx * tx) * xe_dot + ref[4]
    yd_ddot = -ky * (1.0 - ty * ty) * ye_dot + ref[5]
    v_dot = vp[M2] * (-vp[YV] * v - vp[A13] * u * r)  # eq. (2), model sway
    speed2 = xd_dot * xd_dot + yd_dot * yd_dot
    s_u = speed2 - v * v
    if s_u > u_min * u_min:  # eq. (7); u_d' = 0 while floored
        u_d = math.sqrt(s_u)
        u_d_dot = (xd_dot * xd_ddot + yd_dot * yd_ddot - v * v_dot) / u_d
    else:
        u_d = u_min
        u_d_dot = 0.0
    gamma_d = math.atan2(yd_dot, xd_dot)
    gamma_d_dot = (xd_dot * yd_ddot - yd_dot * xd_ddot) / speed2 if speed2 > 1e-12 else 0.0
    beta = math.atan2(v, u)
    out[XE] = xe
    out[YE] = ye
    out[POS_ERR] = math.hypot(xe, ye)
    out[U_D] = u_d
    out[U_D_DOT] = u_d_dot
    out[GAMMA_D] = gamma_d
    out[GAMMA_D_DOT] = gamma_d_dot
    out[GAMMA_E] = wrap_angle(psi + beta - gamma_d)  # eq. (8)
    out[BETA] = beta
    out[U_E] = u - u_d
