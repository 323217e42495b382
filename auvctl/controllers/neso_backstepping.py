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

from auvctl.controllers.base import ControllerGains, ControllerOptions, ControllerSpec, field_indices
from auvctl.core.slots import slots
from auvctl.physics.command_filter import FilterParams, command_filter_rhs
from auvctl.physics.guidance import (
    GAMMA_D_DOT,
    GAMMA_E,
    GUIDANCE_SIGNALS,
    GUIDANCE_UNITS,
    U_D_DOT,
    U_E,
    U_MIN,
    guidance_eval,
)
from auvctl.physics.lumped import A12, A13, A23, C1, C2, M1, M2, M3, NR, TAU1_MAX, TAU2_MAX, XU, YV
from auvctl.physics.neso import NesoParams, neso1_rhs, neso2_rhs
from auvctl.physics.saturation import sat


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


def no_neso_rhs(
    t: float, xp: np.ndarray, ref: np.ndarray, vp: np.ndarray, ap: np.ndarray, gp: np.ndarray,
    kp: np.ndarray, xc: np.ndarray, cmd: np.ndarray, dxc: np.ndarray, sig: np.ndarray,
) -> None:
    """The backstepping law with d1^ = d2^ = 0 and no observer; states: STATES_BS."""
    backstepping_law(xp, ref, vp, ap, gp, kp, BS_OPTIONS, 0.0, 0.0, xc, 0, cmd, dxc, sig)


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
    initial_state=no_neso_initial_state,
    shared=SHARED,
    reads=backstepping_reads((), ()),
)
