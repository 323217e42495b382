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


def guidance_jacobian(xp: np.ndarray, ref: np.ndarray, gp: np.ndarray, vp: np.ndarray, dout: np.ndarray) -> None:
    """The partials of ``guidance_eval``'s signals over x, y, psi, u, v, r (the plant state's first six) into
    columns 0-5 of ``dout``, one row per signal (``GUIDANCE_SIGNALS``); the reference is a function of time only.
    Each line differentiates the line of ``guidance_eval`` it names; the branches are the same."""
    x, y, psi, u, v, r = xp[0], xp[1], xp[2], xp[3], xp[4], xp[5]
    kx = gp[KX]
    ky = gp[KY]
    u_min = gp[U_MIN]
    xe = x - ref[0]
    ye = y - ref[1]
    c = math.cos(psi)
    s = math.sin(psi)
    xe_dot = u * c - v * s - ref[2]
    ye_dot = u * s + v * c - ref[3]
    xe_dot_psi, xe_dot_u, xe_dot_v = -u * s - v * c, c, -s  # eq. (4)
    ye_dot_psi, ye_dot_u, ye_dot_v = u * c - v * s, s, c
    tx = math.tanh(xe)
    ty = math.tanh(ye)
    sx = 1.0 - tx * tx  # d tanh(xe)/d xe
    sy = 1.0 - ty * ty
    xd_dot = -kx * tx + ref[2]  # eq. (5); d/dx:
    yd_dot = -ky * ty + ref[3]
    xd_dot_x = -kx * sx
    yd_dot_y = -ky * sy
    xd_ddot = -kx * sx * xe_dot + ref[4]
    yd_ddot = -ky * sy * ye_dot + ref[5]
    xd_ddot_x = 2.0 * kx * tx * sx * xe_dot
    xd_ddot_psi, xd_ddot_u, xd_ddot_v = -kx * sx * xe_dot_psi, -kx * sx * xe_dot_u, -kx * sx * xe_dot_v
    yd_ddot_y = 2.0 * ky * ty * sy * ye_dot
    yd_ddot_psi, yd_ddot_u, yd_ddot_v = -ky * sy * ye_dot_psi, -ky * sy * ye_dot_u, -ky * sy * ye_dot_v
    v_dot = vp[M2] * (-vp[YV] * v - vp[A13] * u * r)  # eq. (2)
    v_dot_u, v_dot_v, v_dot_r = -vp[M2] * vp[A13] * r, -vp[M2] * vp[YV], -vp[M2] * vp[A13] * u
    speed2 = xd_dot * xd_dot + yd_dot * yd_dot
    speed2_x = 2.0 * xd_dot * xd_dot_x
    speed2_y = 2.0 * yd_dot * yd_dot_y
    s_u = speed2 - v * v
    for j in range(6):
        dout[U_D, j] = 0.0
        dout[U_D_DOT, j] = 0.0
    if s_u > u_min * u_min:  # eq. (7)
        u_d = math.sqrt(s_u)
        num = xd_dot * xd_ddot + yd_dot * yd_ddot - v * v_dot
        u_d_dot = num / u_d
        dout[U_D, 0] = speed2_x / (2.0 * u_d)
        dout[U_D, 1] = speed2_y / (2.0 * u_d)
        dout[U_D, 4] = -v / u_d
        num_x = xd_dot_x * xd_ddot + xd_dot * xd_ddot_x
        num_y = yd_dot_y * yd_ddot + yd_dot * yd_ddot_y
        num_psi = xd_dot * xd_ddot_psi + yd_dot * yd_ddot_psi
        num_u = xd_dot * xd_ddot_u + yd_dot * yd_ddot_u - v * v_dot_u
        num_v = xd_dot * xd_ddot_v + yd_dot * yd_ddot_v - v_dot - v * v_dot_v
        num_r = -v * v_dot_r
        dout[U_D_DOT, 0] = (num_x - u_d_dot * dout[U_D, 0]) / u_d
        dout[U_D_DOT, 1] = (num_y - u_d_dot * dout[U_D, 1]) / u_d
        dout[U_D_DOT, 2] = num_psi / u_d
        dout[U_D_DOT, 3] = num_u / u_d
        dout[U_D_DOT, 4] = (num_v - u_d_dot * dout[U_D, 4]) / u_d
        dout[U_D_DOT, 5] = num_r / u_d
    for j in range(6):
        dout[GAMMA_D, j] = 0.0
        dout[GAMMA_D_DOT, j] = 0.0
    if speed2 > 1e-12:
        dout[GAMMA_D, 0] = -yd_dot * xd_dot_x / speed2  # d atan2(yd', xd')
        dout[GAMMA_D, 1] = xd_dot * yd_dot_y / speed2
        gamma_d_dot = (xd_dot * yd_ddot - yd_dot * xd_ddot) / speed2
        dout[GAMMA_D_DOT, 0] = (xd_dot_x * yd_ddot - yd_dot * xd_ddot_x - gamma_d_dot * speed2_x) / speed2
        dout[GAMMA_D_DOT, 1] = (xd_dot * yd_ddot_y - yd_dot_y * xd_ddot - gamma_d_dot * speed2_y) / speed2
        dout[GAMMA_D_DOT, 2] = (xd_dot * yd_ddot_psi - yd_dot * xd_ddot_psi) / speed2
        dout[GAMMA_D_DOT, 3] = (xd_dot * yd_ddot_u - yd_dot * xd_ddot_u) / speed2
        dout[GAMMA_D_DOT, 4] = (xd_dot * yd_ddot_v - yd_dot * xd_ddot_v) / speed2
    w = u * u + v * v
    beta_u = -v / w if w > 0.0 else 0.0  # d atan2(v, u)
    beta_v = u / w if w > 0.0 else 0.0
    pos_err = math.hypot(xe, ye)
    for j in range(6):
        dout[XE, j] = 0.0
        dout[YE, j] = 0.0
        dout[POS_ERR, j] = 0.0
        dout[BETA, j] = 0.0
        dout[GAMMA_E, j] = -dout[GAMMA_D, j]  # eq. (8): psi + beta - gamma_d (the wrap is a constant shift)
        dout[U_E, j] = -dout[U_D, j]  # u - u_d
    dout[XE, 0] = 1.0
    dout[YE, 1] = 1.0
    if pos_err > 0.0:
        dout[POS_ERR, 0] = xe / pos_err
        dout[POS_ERR, 1] = ye / pos_err
    dout[BETA, 3] = beta_u
    dout[BETA, 4] = beta_v
    dout[GAMMA_E, 2] += 1.0
    dout[GAMMA_E, 3] += beta_u
    dout[GAMMA_E, 4] += beta_v
    dout[U_E, 3] += 1.0
