"""The paper's NESO-based command-filtered backstepping controller (Sec. 3, eqs. 29-57), and its no-NESO variant.

Surge loop (eqs. 29-38): the virtual control alpha1co for the actuator state u1 = T is filtered to
(alpha1c, alpha1c'); tau1 drives u1 to it; the compensators xi1, xi2 absorb the filter error and the
saturation excess D1 = sat(tau1) - tau1. Yaw loop (eqs. 30, 46-57): r_s, v_s shape the sway/yaw
target; alpha2co (for r_c) and alpha3co (for u2 = tau_r) are filtered, tau2 drives u2, and xi3..xi5
compensate. The disturbance estimates come from NESO1/NESO2 (eqs. 12-13); the no-NESO variant is the
same law with d1^ = d2^ = 0 and no observer states.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from auvctl.controllers.base import CMD_ROWS, ControllerGains, ControllerOptions, ControllerSpec, field_indices
from auvctl.core.slots import slots
from auvctl.physics.command_filter import FilterParams, command_filter_partials, command_filter_rhs
from auvctl.physics.guidance import (
    GAMMA_D_DOT,
    GAMMA_E,
    GUIDANCE_SIGNALS,
    GUIDANCE_UNITS,
    U_D_DOT,
    U_E,
    U_MIN,
    guidance_eval,
    guidance_jacobian,
)
from auvctl.physics.lumped import A12, A13, A23, C1, C2, M1, M2, M3, NR, PX, TAU1_MAX, TAU2_MAX, XU, YV
from auvctl.physics.neso import NesoParams, neso1_partials, neso1_rhs, neso2_partials, neso2_rhs
from auvctl.physics.saturation import sat, sat_slope


class BacksteppingGains(FilterParams, ControllerGains):
    """Control-law gains of Table 3 and the command-filter parameters (shared by all three filters)."""

    kr: float = Field(0.7, gt=0, description="course-error gain in r_s [1/s]")
    k1: float = Field(10.0, gt=0, description="surge-speed error gain [1/s]")
    k2: float = Field(0.1, gt=0, description="surge actuator-error gain [1/s]")
    k3: float = Field(10.0, gt=0, description="sway-error gain [1/s]")
    k4: float = Field(20.0, gt=0, description="yaw-rate error gain [1/s]")
    k5: float = Field(0.1, gt=0, description="yaw actuator-error gain [1/s]")


class NesoBacksteppingGains(NesoParams, BacksteppingGains):
    """Backstepping gains plus Table 3's NESO gains."""


class BacksteppingOptions(ControllerOptions):
    """Choices the paper's text leaves open (see "Reconstruction choices" in docs/scenario.md)."""

    beta_dot_in_rs: bool = Field(
        False, description="include -beta' in r_s as printed in eq. (30); unstable with Table 2"
    )
    implicit_d_term: bool = Field(
        False, description="add the computable part of (M-1) D to tau1, tau2 (eqs. 38, 57), solved exactly"
    )


class NesoBacksteppingOptions(BacksteppingOptions):
    """Backstepping options plus the NESO1 scaling choice."""

    neso1_m1_scaling: bool = Field(
        True, description="M1 multiplies x^12 in NESO1 so d1^ estimates d1 (as printed: without it)"
    )


STATES_BS = (
    "alpha1c", "alpha1c_dot", "alpha2c", "alpha2c_dot", "alpha3c", "alpha3c_dot",
    "xi1", "xi2", "xi3", "xi4", "xi5",
)
UNITS_BS = ("N", "N/s", "rad/s", "rad/s^2", "N m", "N m/s", "m/s", "N", "m/s", "rad/s", "N m")
STATES_NESO = ("x11_hat", "d1_hat", "x21_hat", "d2_hat")  # d^_i = x^_i2
UNITS_NESO = ("m/s", "N", "rad/s", "N m")
SIGNALS = GUIDANCE_SIGNALS + (
    "r_s", "v_s", "v_c", "r_c", "alpha1co", "alpha2co", "alpha3co",
    "z1", "z2", "z3", "tau1", "tau2", "D1", "D2",
)
SIGNAL_UNITS = GUIDANCE_UNITS + (
    "rad/s", "m/s", "m/s", "rad/s", "N", "rad/s", "N m",
    "N", "rad/s", "N m", "N/s", "N m/s", "N/s", "N m/s",
)
SHARED = GUIDANCE_SIGNALS + ("tau1", "tau2")  # logged by the simulator (guidance/, errors/, inputs/)
# Positions by name: in sig; in xc of the observer states, and of the law's states from its offset o.
SIG = slots("BacksteppingSignals", SIGNALS)
NESO = slots("NesoStates", STATES_NESO)
BS = slots("BacksteppingStates", STATES_BS)
N_NESO = len(STATES_NESO)  # the law's states' offset in xc (a module constant: numba compiles it in)

# Positions in kp (gains, then options). NESO gains follow the backstepping gains, so the law reads
# both controllers' kp with the same indices; only the options' offset differs.
_BS = field_indices(BacksteppingGains)
_NB = field_indices(NesoBacksteppingGains)
assert all(_NB[name] == i for name, i in _BS.items())
KR, K1, K2, K3, K4, K5 = (_BS[n] for n in ("kr", "k1", "k2", "k3", "k4", "k5"))
XI, WN, HM, HR = (_BS[n] for n in ("xi", "wn", "H_M", "H_R"))
G, KTH, K11, K12, K21, K22 = (_NB[n] for n in ("g", "kth", "k11", "k12", "k21", "k22"))
BS_OPTIONS = len(_BS)  # offset of the options in no_neso's kp
NB_OPTIONS = len(_NB)  # offset of the options in neso_backstepping's kp
_OPT = field_indices(NesoBacksteppingOptions)
BETA_DOT_IN_RS, IMPLICIT_D_TERM, NESO1_M1_SCALING = (
    _OPT[n] for n in ("beta_dot_in_rs", "implicit_d_term", "neso1_m1_scaling")
)


def implicit_tau(a: float, m: float, limit: float) -> float:
    """Solve tau = a + (m - 1)(sat(tau) - tau) exactly for tau (the computable part of eqs. 38, 57).

    Unsaturated (|a| <= limit) it is a; otherwise m tau = a + (m - 1) sign(a) limit. sat(tau) = sat(a).
    """
    if abs(a) <= limit:
        return a
    return (a + (m - 1.0) * math.copysign(limit, a)) / m


def backstepping_law(
    xp: np.ndarray, ref: np.ndarray, vp: np.ndarray, ap: np.ndarray, gp: np.ndarray,
    kp: np.ndarray, opt: int, d1h: float, d2h: float,
    xc: np.ndarray, o: int, cmd: np.ndarray, dxc: np.ndarray, sig: np.ndarray,
) -> None:
    """Both loops for given estimates d1h [N], d2h [N m].

    Options start at kp[opt]; the filter and compensator states start at xc[o].
    """
    kr, k1, k2, k3, k4, k5 = kp[KR], kp[K1], kp[K2], kp[K3], kp[K4], kp[K5]
    xi, wn, amp_M, amp_R = kp[XI], kp[WN], kp[HM], kp[HR]
    beta_dot_in_rs = kp[opt + BETA_DOT_IN_RS] != 0.0
    implicit_d_term = kp[opt + IMPLICIT_D_TERM] != 0.0
    guidance_eval(xp, ref, gp, vp, sig)
    u, v, r, u1, u2 = xp[3], xp[4], xp[5], xp[6], xp[7]
    u_e = sig[U_E]
    u_d_dot = sig[U_D_DOT]
    gamma_e = sig[GAMMA_E]
    alpha1c, alpha1c_dot = xc[o + BS.alpha1c], xc[o + BS.alpha1c_dot]
    alpha2c, alpha2c_dot = xc[o + BS.alpha2c], xc[o + BS.alpha2c_dot]
    alpha3c, alpha3c_dot = xc[o + BS.alpha3c], xc[o + BS.alpha3c_dot]
    xi1, xi2, xi3 = xc[o + BS.xi1], xc[o + BS.xi2], xc[o + BS.xi3]
    xi4, xi5 = xc[o + BS.xi4], xc[o + BS.xi5]
    m1 = vp[M1]
    m3 = vp[M3]
    c1 = ap[C1]
    c2 = ap[C2]

    # Surge loop, eqs. (29)-(38).
    f_u = m1 * (-vp[XU] * u + vp[A23] * v * r)
    alpha1co = (-k1 * u_e - f_u - m1 * d1h + u_d_dot) / m1  # eq. (37)
    z1 = u1 - alpha1c  # eq. (32)
    v1 = u_e - xi1  # eq. (33)
    tau1 = c1 * u1 - k2 * z1 + alpha1c_dot - m1 * v1  # eq. (38) without (M1 - 1) D1
    if implicit_d_term:
        tau1 = implicit_tau(tau1, m1, ap[TAU1_MAX])
    D1 = sat(tau1, ap[TAU1_MAX]) - tau1
    dxc[o + BS.xi1] = -k1 * xi1 + m1 * (alpha1c - alpha1co) + m1 * xi2  # eq. (35)
    dxc[o + BS.xi2] = -k2 * xi2 + D1  # eq. (36)

    # Yaw loop, eqs. (30), (46)-(57).
    r_s = -kr * gamma_e + sig[GAMMA_D_DOT]  # eq. (30) without -beta'
    if beta_dot_in_rs:
        u_dot = m1 * (-vp[XU] * u + vp[A23] * v * r + u1 + d1h)
        v_dot = vp[M2] * (-vp[YV] * v - vp[A13] * u * r)
        speed2 = u * u + v * v
        if speed2 > 1e-12:
            r_s -= (u * v_dot - v * u_dot) / speed2
    v_s = -vp[A13] * u * r_s / vp[YV]  # eq. (46)
    v_c = v - v_s  # eq. (48)
    r_c = r - r_s
    u_min = gp[U_MIN]
    u_g = u if abs(u) >= u_min else math.copysign(u_min, u)
    g_v = -vp[M2] * vp[YV]  # eq. (47)
    g_r = -vp[M2] * vp[A13] * u_g
    alpha2co = -(k3 + g_v) * v_c / g_r  # eq. (55)
    z2 = r_c - alpha2c  # eq. (48)
    v3 = v_c - xi3  # eq. (49)
    f_r = m3 * (-vp[NR] * r + vp[A12] * u * v)
    alpha3co = (-k4 * z2 - f_r - m3 * d2h + alpha2c_dot - g_r * v3) / m3  # eq. (56)
    z3 = u2 - alpha3c  # eq. (48)
    v4 = z2 - xi4  # eq. (50)
    tau2 = c2 * u2 - k5 * z3 + alpha3c_dot - m3 * v4  # eq. (57) without (M3 - 1) D2
    if implicit_d_term:
        tau2 = implicit_tau(tau2, m3, ap[TAU2_MAX])
    D2 = sat(tau2, ap[TAU2_MAX]) - tau2
    dxc[o + BS.xi3] = -k3 * xi3 + g_r * (alpha2c - alpha2co) + g_r * xi4  # eq. (52)
    dxc[o + BS.xi4] = -k4 * xi4 + m3 * (alpha3c - alpha3co) + m3 * xi5  # eq. (53)
    dxc[o + BS.xi5] = -k5 * xi5 + D2  # eq. (54)

    # Command integral filters, eq. (23).
    dxc[o + BS.alpha1c], dxc[o + BS.alpha1c_dot] = command_filter_rhs(
        alpha1co, alpha1c, alpha1c_dot, xi, wn, amp_M, amp_R)
    dxc[o + BS.alpha2c], dxc[o + BS.alpha2c_dot] = command_filter_rhs(
        alpha2co, alpha2c, alpha2c_dot, xi, wn, amp_M, amp_R)
    dxc[o + BS.alpha3c], dxc[o + BS.alpha3c_dot] = command_filter_rhs(
        alpha3co, alpha3c, alpha3c_dot, xi, wn, amp_M, amp_R)

    cmd[0] = tau1
    cmd[1] = tau2
    sig[SIG.r_s] = r_s
    sig[SIG.v_s] = v_s
    sig[SIG.v_c] = v_c
    sig[SIG.r_c] = r_c
    sig[SIG.alpha1co] = alpha1co
    sig[SIG.alpha2co] = alpha2co
    sig[SIG.alpha3co] = alpha3co
    sig[SIG.z1] = z1
    sig[SIG.z2] = z2
    sig[SIG.z3] = z3
    sig[SIG.tau1] = tau1
    sig[SIG.tau2] = tau2
    sig[SIG.D1] = D1
    sig[SIG.D2] = D2


def backstepping_law_jacobian(
    xp: np.ndarray, ref: np.ndarray, vp: np.ndarray, ap: np.ndarray, gp: np.ndarray,
    kp: np.ndarray, opt: int, d1h: float, d2h: float, c_d1h: int, c_d2h: int,
    xc: np.ndarray, o: int, sig: np.ndarray, jc: np.ndarray, dsig: np.ndarray,
) -> None:
    """The partials of ``backstepping_law`` (after it ran: ``sig`` holds its signals) into ``jc``: rows tau1,
    tau2, then xc's derivatives (``CMD_ROWS`` on); columns the plant state, then xc. The estimates d1h, d2h are
    the states in columns ``c_d1h``, ``c_d2h`` (-1: constants). ``dsig`` receives its signals' partials. Each
    block differentiates the equation it names."""
    nx = xp.shape[0]
    n = jc.shape[1]
    kr, k1, k2, k3, k4, k5 = kp[KR], kp[K1], kp[K2], kp[K3], kp[K4], kp[K5]
    xi, wn, amp_M, amp_R = kp[XI], kp[WN], kp[HM], kp[HR]
    beta_dot_in_rs = kp[opt + BETA_DOT_IN_RS] != 0.0
    implicit_d_term = kp[opt + IMPLICIT_D_TERM] != 0.0
    guidance_jacobian(xp, ref, gp, vp, dsig)
    u, v, r, u1, u2 = xp[3], xp[4], xp[5], xp[6], xp[7]
    alpha1c, alpha1c_dot = xc[o + BS.alpha1c], xc[o + BS.alpha1c_dot]
    alpha2c = xc[o + BS.alpha2c]
    alpha3c, alpha3c_dot = xc[o + BS.alpha3c], xc[o + BS.alpha3c_dot]
    xi1, xi3, xi4 = xc[o + BS.xi1], xc[o + BS.xi3], xc[o + BS.xi4]
    c_a1, c_a1d = nx + o + BS.alpha1c, nx + o + BS.alpha1c_dot  # columns of the law's states
    c_a2, c_a2d = nx + o + BS.alpha2c, nx + o + BS.alpha2c_dot
    c_a3, c_a3d = nx + o + BS.alpha3c, nx + o + BS.alpha3c_dot
    c_xi1, c_xi2, c_xi3 = nx + o + BS.xi1, nx + o + BS.xi2, nx + o + BS.xi3
    c_xi4, c_xi5 = nx + o + BS.xi4, nx + o + BS.xi5
    row = CMD_ROWS + o  # the law's states' rows
    m1 = vp[M1]
    m3 = vp[M3]
    c1 = ap[C1]
    c2 = ap[C2]

    # Surge loop, eqs. (29)-(38).
    a1 = dsig[SIG.alpha1co]  # eq. (37), with f_u = m1 (-Xu u + a23 v r)
    inv_m1 = 1.0 / m1  # (the loops multiply: a division per element costs several times more)
    for j in range(n):
        a1[j] = (-k1 * dsig[U_E, j] + dsig[U_D_DOT, j]) * inv_m1
    a1[PX.u] += vp[XU]
    a1[PX.v] -= vp[A23] * r
    a1[PX.r] -= vp[A23] * v
    if c_d1h >= 0:
        a1[c_d1h] -= 1.0
    t1 = jc[0]  # eq. (38): c1 u1 - k2 (u1 - alpha1c) + alpha1c' - m1 (u_e - xi1)
    for j in range(n):
        t1[j] = -m1 * dsig[U_E, j]
    t1[PX.T] += c1 - k2
    t1[c_a1] += k2
    t1[c_a1d] += 1.0
    t1[c_xi1] += m1
    tau1_law = c1 * u1 - k2 * (u1 - alpha1c) + alpha1c_dot - m1 * (sig[U_E] - xi1)
    if implicit_d_term and abs(tau1_law) > ap[TAU1_MAX]:  # implicit_tau's saturated branch: slope 1 / m
        for j in range(n):
            t1[j] *= inv_m1
    s1 = sat_slope(sig[SIG.tau1], ap[TAU1_MAX]) - 1.0  # dD1 = (sat' - 1) dtau1
    for j in range(n):
        jc[row + BS.xi1, j] = -m1 * a1[j]  # eq. (35)
        jc[row + BS.xi2, j] = s1 * t1[j]  # eq. (36)
    jc[row + BS.xi1, c_xi1] -= k1
    jc[row + BS.xi1, c_a1] += m1
    jc[row + BS.xi1, c_xi2] += m1
    jc[row + BS.xi2, c_xi2] -= k2

    # Yaw loop, eqs. (30), (46)-(57).
    rs = dsig[SIG.r_s]  # eq. (30)
    for j in range(n):
        rs[j] = -kr * dsig[GAMMA_E, j] + dsig[GAMMA_D_DOT, j]
    if beta_dot_in_rs:  # r_s -= q, q = (u v' - v u') / (u^2 + v^2)
        u_dot = m1 * (-vp[XU] * u + vp[A23] * v * r + u1 + d1h)
        v_dot = vp[M2] * (-vp[YV] * v - vp[A13] * u * r)
        speed2 = u * u + v * v
        if speed2 > 1e-12:
            q = (u * v_dot - v * u_dot) / speed2
            rs[PX.u] -= (v_dot - u * vp[M2] * vp[A13] * r + v * m1 * vp[XU] - 2.0 * u * q) / speed2
            rs[PX.v] -= (-u * vp[M2] * vp[YV] - u_dot - v * m1 * vp[A23] * r - 2.0 * v * q) / speed2
            rs[PX.r] -= (-u * vp[M2] * vp[A13] * u - v * m1 * vp[A23] * v) / speed2
            rs[PX.T] -= -v * m1 / speed2
            if c_d1h >= 0:
                rs[c_d1h] -= -v * m1 / speed2
    r_s = sig[SIG.r_s]
    vs = dsig[SIG.v_s]  # eq. (46): -a13 u r_s / Yv
    vc = dsig[SIG.v_c]  # eq. (48): v - v_s, r - r_s
    rc = dsig[SIG.r_c]
    v_s_r_s = -vp[A13] * u / vp[YV]  # d v_s / d r_s
    for j in range(n):
        vs[j] = v_s_r_s * rs[j]
        vc[j] = -vs[j]
        rc[j] = -rs[j]
    vs[PX.u] -= vp[A13] * r_s / vp[YV]
    vc[PX.u] += vp[A13] * r_s / vp[YV]
    vc[PX.v] += 1.0
    rc[PX.r] += 1.0
    u_min = gp[U_MIN]
    u_g = u if abs(u) >= u_min else math.copysign(u_min, u)
    g_v = -vp[M2] * vp[YV]  # eq. (47)
    g_r = -vp[M2] * vp[A13] * u_g
    g_r_u = -vp[M2] * vp[A13] if abs(u) >= u_min else 0.0
    v_c = sig[SIG.v_c]
    a2 = dsig[SIG.alpha2co]  # eq. (55): -(k3 + g_v) v_c / g_r
    z2 = dsig[SIG.z2]  # eq. (48): r_c - alpha2c
    a2_v_c = -(k3 + g_v) / g_r  # d alpha2co / d v_c
    for j in range(n):
        a2[j] = a2_v_c * vc[j]
        z2[j] = rc[j]
    a2[PX.u] += (k3 + g_v) * v_c / (g_r * g_r) * g_r_u
    z2[c_a2] -= 1.0
    v3 = v_c - xi3  # eq. (49)
    a3 = dsig[SIG.alpha3co]  # eq. (56), with f_r = m3 (-Nr r + a12 u v)
    inv_m3 = 1.0 / m3
    for j in range(n):
        a3[j] = (-k4 * z2[j] - g_r * vc[j]) * inv_m3
    a3[PX.r] += vp[NR]
    a3[PX.u] -= vp[A12] * v + g_r_u * v3 / m3
    a3[PX.v] -= vp[A12] * u
    if c_d2h >= 0:
        a3[c_d2h] -= 1.0
    a3[c_a2d] += 1.0 / m3
    a3[c_xi3] += g_r / m3
    t2 = jc[1]  # eq. (57): c2 u2 - k5 (u2 - alpha3c) + alpha3c' - m3 (z2 - xi4)
    for j in range(n):
        t2[j] = -m3 * z2[j]
    t2[PX.tau_r] += c2 - k5
    t2[c_a3] += k5
    t2[c_a3d] += 1.0
    t2[c_xi4] += m3
    tau2_law = c2 * u2 - k5 * (u2 - alpha3c) + alpha3c_dot - m3 * (sig[SIG.z2] - xi4)
    if implicit_d_term and abs(tau2_law) > ap[TAU2_MAX]:
        for j in range(n):
            t2[j] *= inv_m3
    s2 = sat_slope(sig[SIG.tau2], ap[TAU2_MAX]) - 1.0
    for j in range(n):
        jc[row + BS.xi3, j] = -g_r * a2[j]  # eq. (52)
        jc[row + BS.xi4, j] = -m3 * a3[j]  # eq. (53)
        jc[row + BS.xi5, j] = s2 * t2[j]  # eq. (54)
    jc[row + BS.xi3, PX.u] += g_r_u * (alpha2c - sig[SIG.alpha2co] + xi4)
    jc[row + BS.xi3, c_xi3] -= k3
    jc[row + BS.xi3, c_a2] += g_r
    jc[row + BS.xi3, c_xi4] += g_r
    jc[row + BS.xi4, c_xi4] -= k4
    jc[row + BS.xi4, c_a3] += m3
    jc[row + BS.xi4, c_xi5] += m3
    jc[row + BS.xi5, c_xi5] -= k5

    # Command integral filters, eq. (23).
    filter_jacobian(sig[SIG.alpha1co], xc[o + BS.alpha1c], a1, xi, wn, amp_M, amp_R, c_a1, c_a1d,
                    jc[row + BS.alpha1c], jc[row + BS.alpha1c_dot])
    filter_jacobian(sig[SIG.alpha2co], alpha2c, a2, xi, wn, amp_M, amp_R, c_a2, c_a2d,
                    jc[row + BS.alpha2c], jc[row + BS.alpha2c_dot])
    filter_jacobian(sig[SIG.alpha3co], alpha3c, a3, xi, wn, amp_M, amp_R, c_a3, c_a3d,
                    jc[row + BS.alpha3c], jc[row + BS.alpha3c_dot])


def filter_jacobian(
    alpha: float, zeta1: float, d_alpha: np.ndarray, xi: float, wn: float, amp_M: float, amp_R: float,
    c_zeta1: int, c_zeta2: int, row_zeta1: np.ndarray, row_zeta2: np.ndarray,
) -> None:
    """The rows of one command filter (eq. 23) over the state, for its input alpha with partials ``d_alpha``
    and its states in columns ``c_zeta1``, ``c_zeta2``."""
    p_alpha, p_zeta1, p_zeta2 = command_filter_partials(alpha, zeta1, xi, wn, amp_M, amp_R)
    for j in range(d_alpha.shape[0]):
        row_zeta2[j] = p_alpha * d_alpha[j]
    row_zeta1[c_zeta2] = 1.0
    row_zeta2[c_zeta1] += p_zeta1
    row_zeta2[c_zeta2] += p_zeta2


def neso_backstepping_rhs(
    t: float, xp: np.ndarray, ref: np.ndarray, vp: np.ndarray, ap: np.ndarray, gp: np.ndarray,
    kp: np.ndarray, xc: np.ndarray, cmd: np.ndarray, dxc: np.ndarray, sig: np.ndarray,
) -> None:
    """NESO1/NESO2 (eqs. 12-13) feeding the backstepping law; states: STATES_NESO + STATES_BS."""
    x11h, d1h, x21h, d2h = xc[NESO.x11_hat], xc[NESO.d1_hat], xc[NESO.x21_hat], xc[NESO.d2_hat]
    backstepping_law(xp, ref, vp, ap, gp, kp, NB_OPTIONS, d1h, d2h, xc, N_NESO, cmd, dxc, sig)
    u, v, r, T, tau_r = xp[3], xp[4], xp[5], xp[6], xp[7]
    g = kp[G]
    kth = kp[KTH]
    f_u_plus_T = vp[M1] * (-vp[XU] * u + vp[A23] * v * r + T)
    dxc[NESO.x11_hat], dxc[NESO.d1_hat] = neso1_rhs(
        x11h, d1h, sig[U_E], f_u_plus_T, sig[U_D_DOT], vp[M1],
        g, kth, kp[K11], kp[K12], kp[NB_OPTIONS + NESO1_M1_SCALING] != 0.0,
    )
    dxc[NESO.x21_hat], dxc[NESO.d2_hat] = neso2_rhs(
        x21h, d2h, r, vp[M3] * (vp[A12] * u * v + tau_r), vp[M3], vp[NR],
        g, kth, kp[K21], kp[K22],
    )


def neso_backstepping_jacobian(
    t: float, xp: np.ndarray, ref: np.ndarray, vp: np.ndarray, ap: np.ndarray, gp: np.ndarray,
    kp: np.ndarray, xc: np.ndarray, sig: np.ndarray, jc: np.ndarray, dsig: np.ndarray,
) -> None:
    """The partials of ``neso_backstepping_rhs`` (``ControllerSpec.jacobian``): the law's, then NESO1/NESO2's
    (eqs. 12-13)."""
    nx = xp.shape[0]
    c_x11, c_d1, c_x21, c_d2 = nx + NESO.x11_hat, nx + NESO.d1_hat, nx + NESO.x21_hat, nx + NESO.d2_hat
    backstepping_law_jacobian(xp, ref, vp, ap, gp, kp, NB_OPTIONS, xc[NESO.d1_hat], xc[NESO.d2_hat], c_d1, c_d2,
                              xc, N_NESO, sig, jc, dsig)
    u, v, r = xp[3], xp[4], xp[5]
    g = kp[G]
    p11, p12, p21 = neso1_partials(xc[NESO.x11_hat], sig[U_E], vp[M1], g, kp[KTH], kp[K11], kp[K12],
                                   kp[NB_OPTIONS + NESO1_M1_SCALING] != 0.0)
    x11, d1 = jc[CMD_ROWS + NESO.x11_hat], jc[CMD_ROWS + NESO.d1_hat]
    for j in range(jc.shape[1]):
        x11[j] = -p11 * dsig[U_E, j] - dsig[U_D_DOT, j]  # eq. (12): x~11 = x^11 - u_e, and -u_d'
        d1[j] = -p21 * dsig[U_E, j]
    x11[c_x11] += p11
    x11[c_d1] += p12
    x11[PX.u] -= vp[M1] * vp[XU]  # f_u_plus_T = M1 (-Xu u + a23 v r + T)
    x11[PX.v] += vp[M1] * vp[A23] * r
    x11[PX.r] += vp[M1] * vp[A23] * v
    x11[PX.T] += vp[M1]
    d1[c_x11] += p21
    q11, q12, q21 = neso2_partials(xc[NESO.x21_hat], r, vp[M3], vp[NR], g, kp[KTH], kp[K21], kp[K22])
    x21, d2 = jc[CMD_ROWS + NESO.x21_hat], jc[CMD_ROWS + NESO.d2_hat]
    x21[c_x21] = q11  # eq. (13): x~21 = x^21 - r, m_uv_plus_tau = M3 (a12 u v + tau_r)
    x21[c_d2] = q12
    x21[PX.r] = g * kp[K21]
    x21[PX.u] = vp[M3] * vp[A12] * v
    x21[PX.v] = vp[M3] * vp[A12] * u
    x21[PX.tau_r] = vp[M3]
    d2[c_x21] = q21
    d2[PX.r] = -q21


def no_neso_rhs(
    t: float, xp: np.ndarray, ref: np.ndarray, vp: np.ndarray, ap: np.ndarray, gp: np.ndarray,
    kp: np.ndarray, xc: np.ndarray, cmd: np.ndarray, dxc: np.ndarray, sig: np.ndarray,
) -> None:
    """The backstepping law with d1^ = d2^ = 0 and no observer; states: STATES_BS."""
    backstepping_law(xp, ref, vp, ap, gp, kp, BS_OPTIONS, 0.0, 0.0, xc, 0, cmd, dxc, sig)


def no_neso_jacobian(
    t: float, xp: np.ndarray, ref: np.ndarray, vp: np.ndarray, ap: np.ndarray, gp: np.ndarray,
    kp: np.ndarray, xc: np.ndarray, sig: np.ndarray, jc: np.ndarray, dsig: np.ndarray,
) -> None:
    """The partials of ``no_neso_rhs`` (``ControllerSpec.jacobian``): the law's with constant estimates."""
    backstepping_law_jacobian(xp, ref, vp, ap, gp, kp, BS_OPTIONS, 0.0, 0.0, -1, -1, xc, 0, sig, jc, dsig)


def _settle_filters(rhs, offset: int, t, xp, ref, vp, ap, gp, kp, xc) -> np.ndarray:
    """Set each filter's zeta1 to its virtual control at t (iterating the chain), zeta2 = 0."""
    cmd = np.zeros(2)
    dxc = np.zeros_like(xc)
    sig = np.zeros(len(SIGNALS))
    filters = ((BS.alpha1c, BS.alpha1c_dot, SIG.alpha1co), (BS.alpha2c, BS.alpha2c_dot, SIG.alpha2co),
               (BS.alpha3c, BS.alpha3c_dot, SIG.alpha3co))
    for _ in range(5):  # alpha3co depends on alpha2c; a few passes reach the fixed point
        rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig)
        for zeta1, zeta2, virtual in filters:
            xc[offset + zeta1] = sig[virtual]
            xc[offset + zeta2] = 0.0
    return xc


def neso_backstepping_initial_state(t, xp, ref, vp, ap, gp, kp) -> np.ndarray:
    """x^11 = u_e(0), x^21 = r(0), d^ = 0, filters at their inputs, compensators at 0."""
    xc = np.zeros(len(STATES_NESO) + len(STATES_BS))
    sig = np.zeros(len(SIGNALS))
    guidance_eval(xp, ref, gp, vp, sig)
    xc[NESO.x11_hat] = sig[U_E]
    xc[NESO.x21_hat] = xp[5]
    return _settle_filters(neso_backstepping_rhs, N_NESO, t, xp, ref, vp, ap, gp, kp, xc)


def no_neso_initial_state(t, xp, ref, vp, ap, gp, kp) -> np.ndarray:
    """Filters at their inputs, compensators at 0."""
    xc = np.zeros(len(STATES_BS))
    return _settle_filters(no_neso_rhs, 0, t, xp, ref, vp, ap, gp, kp, xc)


def backstepping_reads(d1h: tuple[str, ...], d2h: tuple[str, ...]) -> dict[str, tuple[str, ...]]:
    """Which inputs each output of ``backstepping_law`` reads, with the estimates d1^, d2^ read from ``d1h``,
    ``d2h`` (no states without the observer): followed through eqs. (30)-(57) and the filters of eq. (23)."""
    kin = {"x", "y", "psi", "u", "v", "r"}  # the guidance (eqs. 3-8) reads the kinematic states
    alpha1co = kin | set(d1h)  # eq. (37)
    tau1 = kin | {"T", "alpha1c", "alpha1c_dot", "xi1"}  # eq. (38), D1 alike
    r_s = kin | {"T"} | set(d1h)  # eq. (30), with beta' (u1, d1^) as an option
    alpha2co = r_s  # eqs. (46)-(48), (55)
    z2 = r_s | {"alpha2c"}
    alpha3co = z2 | {"alpha2c_dot", "xi3"} | set(d2h)  # eq. (56)
    tau2 = z2 | {"tau_r", "alpha3c", "alpha3c_dot", "xi4"}  # eq. (57), D2 alike
    reads = {
        "tau1": tau1, "tau2": tau2,
        "xi1": alpha1co | {"xi1", "alpha1c", "xi2"}, "xi2": tau1 | {"xi2"},  # eqs. (35), (36)
        "xi3": alpha2co | {"xi3", "alpha2c", "xi4"}, "xi4": alpha3co | {"xi4", "alpha3c", "xi5"},  # (52), (53)
        "xi5": tau2 | {"xi5"},  # eq. (54)
    }
    for i, virtual in ((1, alpha1co), (2, alpha2co), (3, alpha3co)):  # eq. (23): zeta1' = zeta2
        reads[f"alpha{i}c"] = {f"alpha{i}c_dot"}
        reads[f"alpha{i}c_dot"] = virtual | {f"alpha{i}c", f"alpha{i}c_dot"}
    return {name: tuple(sorted(names)) for name, names in reads.items()}


NESO_READS = {
    **backstepping_reads(("d1_hat",), ("d2_hat",)),
    **dict.fromkeys(("x11_hat", "d1_hat"), ("x", "y", "psi", "u", "v", "r", "T", "x11_hat", "d1_hat")),  # eq. (12)
    **dict.fromkeys(("x21_hat", "d2_hat"), ("u", "v", "r", "tau_r", "x21_hat", "d2_hat")),  # eq. (13)
}


NESO_BACKSTEPPING = ControllerSpec(
    name="neso_backstepping",
    description="Li et al. (2023): NESO disturbance observers + command-filtered backstepping with compensation",
    version="1.0",
    gains=NesoBacksteppingGains,
    options=NesoBacksteppingOptions,
    states=STATES_NESO + STATES_BS,
    state_units=UNITS_NESO + UNITS_BS,
    signals=SIGNALS,
    signal_units=SIGNAL_UNITS,
    rhs=neso_backstepping_rhs,
    jacobian=neso_backstepping_jacobian,
    initial_state=neso_backstepping_initial_state,
    shared=SHARED,
    reads=NESO_READS,
)

NO_NESO = ControllerSpec(
    name="no_neso",
    description="The same backstepping design without the observer (d1^ = d2^ = 0)",
    version="1.0",
    gains=BacksteppingGains,
    options=BacksteppingOptions,
    states=STATES_BS,
    state_units=UNITS_BS,
    signals=SIGNALS,
    signal_units=SIGNAL_UNITS,
    rhs=no_neso_rhs,
    jacobian=no_neso_jacobian,
    initial_state=no_neso_initial_state,
    shared=SHARED,
    reads=backstepping_reads((), ()),
)
