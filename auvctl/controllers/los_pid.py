"""The practitioner's baseline: (integral) line-of-sight guidance with PID autopilots (docs/controllers.md).

Guidance along the time-parameterised reference (Fossen 2021, ch. 12; ILOS: Borhaug, Pavlov and
Pettersen 2008): path tangent gamma_p from (xt', yt'), along- and cross-track errors x_e, y_e in the
path frame at the reference point, desired course chi_d = gamma_p - atan((y_e + sigma y_int)/Delta)
with y_int' = Delta y_e / (Delta^2 + (y_e + sigma y_int)^2) (sigma = 0: plain LOS), and a speed law
u_cmd = max(u_min, U_ref - k_s x_e / sqrt(Delta_u^2 + x_e^2)) that closes the along-track error.

Autopilots: a heading P loop r_cmd = gamma_p' - K_psi e_chi on e_chi = psi - chi_d (psi + beta - chi_d with
the ``sideslip`` option, beta from the measured u, v) feeding a yaw-rate PI loop, and a surge PI loop, each with the
nominal model's linear damping as feedforward, give the desired actuator outputs T_d, tau_r_d, held
within what the actuator can sustain (|T| <= tau1_max/c1, |tau_r| <= tau2_max/c2). The first-order
actuators (eq. 29) are driven to them by tau_i = c_i u_i + k_a (u_i,d - u_i). Anti-windup by
back-calculation: each integral is pulled towards the output the saturated actuator actually delivers.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from auvctl.controllers.base import ControllerGains, ControllerOptions, ControllerSpec, field_indices
from auvctl.core.slots import slots
from auvctl.physics.guidance import U_MIN, wrap_angle
from auvctl.physics.lumped import C1, C2, NR, TAU1_MAX, TAU2_MAX, XU
from auvctl.physics.saturation import sat


class LosPidGains(ControllerGains):
    """LOS/ILOS guidance, speed-law, autopilot and actuator gains; reasoning in docs/controllers.md."""

    Delta: float = Field(5.0, gt=0, description="LOS lookahead distance [m]; cross-track pole U/Delta")
    sigma: float = Field(
        0.25, ge=0, description="ILOS integral gain [m/s]; 0 is plain LOS; <= U/4 keeps the cross-track loop damped"
    )
    k_s: float = Field(0.5, ge=0, description="largest along-track correction of the speed law [m/s]")
    Delta_u: float = Field(2.0, gt=0, description="along-track length scale of the speed law [m]")
    K_psi: float = Field(0.3, gt=0, description="heading (course) loop gain: r_cmd = gamma_p' - K_psi e_chi [1/s]")
    Kp_r: float = Field(50.0, ge=0, description="yaw-rate proportional gain [N m s/rad]")
    Ki_r: float = Field(2.0, ge=0, description="yaw-rate integral gain [N m/rad]")
    Kp_u: float = Field(20.0, ge=0, description="surge-speed proportional gain [N s/m]")
    Ki_u: float = Field(5.0, ge=0, description="surge-speed integral gain [N/m]")
    k_a: float = Field(2.0, gt=0, description="actuator tracking gain: T -> T_d, tau_r -> tau_r_d [1/s]")
    k_aw: float = Field(1.0, ge=0, description="anti-windup back-calculation gain [1/s]")


class LosPidOptions(ControllerOptions):
    """The anti-windup switch (off only to show what it prevents)."""

    anti_windup: bool = Field(True, description="back-calculate the integrals against the actuator limits")
    sideslip: bool = Field(False, description="steer psi + beta (beta = atan2(v, u)) instead of the heading psi")


STATES = ("y_int", "I_r", "I_u")
STATE_UNITS = ("s", "N m", "N")
SIGNALS = (
    "gamma_p", "along_track", "cross_track", "chi_d", "course_err", "r_cmd", "u_cmd",
    "tau_r_pid", "T_pi", "tau_r_d", "T_d",
)
SIGNAL_UNITS = ("rad", "m", "m", "rad", "rad", "rad/s", "m/s", "N m", "N", "N m", "N")
SIG = slots("LosPidSignals", SIGNALS)  # positions in sig, by name
ST = slots("LosPidStates", STATES)  # positions in xc, by name
_K = field_indices(LosPidGains, LosPidOptions)  # positions in kp
DELTA, SIGMA, K_S, DELTA_U, K_PSI, KP_R, KI_R, KP_U, KI_U, K_A, K_AW = (
    _K[n] for n in ("Delta", "sigma", "k_s", "Delta_u", "K_psi", "Kp_r", "Ki_r", "Kp_u", "Ki_u", "k_a", "k_aw")
)
ANTI_WINDUP, SIDESLIP = _K["anti_windup"], _K["sideslip"]


def los_course(x_e: float, y_e: float, y_int: float, gamma_p: float, delta: float, sigma: float) -> tuple[float, float]:
    """ILOS desired course chi_d [rad] and y_int' [-] (Borhaug et al. 2008); sigma = 0 is plain LOS."""
    y_eff = y_e + sigma * y_int
    chi_d = gamma_p - math.atan(y_eff / delta)
    return chi_d, delta * y_e / (delta * delta + y_eff * y_eff)


def speed_law(x_e: float, u_ref: float, k_s: float, delta_u: float, u_min: float) -> float:
    """Desired surge speed [m/s]: the reference speed less a saturated along-track correction, >= u_min."""
    return max(u_min, u_ref - k_s * x_e / math.sqrt(delta_u * delta_u + x_e * x_e))


def pi_with_back_calculation(
    ff: float, kp_err: float, integral: float, limit: float, u: float, c: float, k_a: float, rate_limit: float,
    k_aw: float,
) -> tuple[float, float, float, float]:
    """One PI loop through a first-order actuator u' = -c u + sat(tau): returns (v, u_d, tau, aw).

    v = ff + kp_err + integral is the PI output, u_d = sat(v, limit) the desired actuator output,
    tau = c u + k_a (u_d - u) the actuator command, and aw = k_aw (w - v) the back-calculation term for
    the integral, where w = u + (sat(tau, rate_limit) - c u) / k_a is the output the applied command
    aims at (w = u_d while tau is within its limit).
    """
    v = ff + kp_err + integral
    u_d = sat(v, limit)
    tau = c * u + k_a * (u_d - u)
    w = u + (sat(tau, rate_limit) - c * u) / k_a
    return v, u_d, tau, k_aw * (w - v)


def los_pid_rhs(
    t: float, xp: np.ndarray, ref: np.ndarray, vp: np.ndarray, ap: np.ndarray, gp: np.ndarray,
    kp: np.ndarray, xc: np.ndarray, cmd: np.ndarray, dxc: np.ndarray, sig: np.ndarray,
) -> None:
    """ILOS guidance, heading P + yaw-rate PI and surge PI autopilots; states: y_int, I_r, I_u."""
    x, y, psi, u, v, r, T, tau_r = xp[0], xp[1], xp[2], xp[3], xp[4], xp[5], xp[6], xp[7]
    xt_dot, yt_dot = ref[2], ref[3]
    y_int, I_r, I_u = xc[ST.y_int], xc[ST.I_r], xc[ST.I_u]
    aw_on = 1.0 if kp[ANTI_WINDUP] != 0.0 else 0.0

    # Path frame at the reference point: tangent, along-track (ahead > 0) and cross-track (left > 0).
    gamma_p = math.atan2(yt_dot, xt_dot)
    u_ref2 = xt_dot * xt_dot + yt_dot * yt_dot
    r_p = (xt_dot * ref[5] - yt_dot * ref[4]) / u_ref2 if u_ref2 > 1e-12 else 0.0  # gamma_p'
    c, s = math.cos(gamma_p), math.sin(gamma_p)
    dx, dy = x - ref[0], y - ref[1]
    x_e = c * dx + s * dy
    y_e = -s * dx + c * dy
    chi_d, y_int_dot = los_course(x_e, y_e, y_int, gamma_p, kp[DELTA], kp[SIGMA])

    # Heading P loop on the course error, then the yaw-rate PI loop -> tau_r_d.
    beta = math.atan2(v, u) if kp[SIDESLIP] != 0.0 else 0.0
    course_err = wrap_angle(psi + beta - chi_d)
    r_cmd = r_p - kp[K_PSI] * course_err
    tau_r_pid, tau_r_d, tau2, aw_r = pi_with_back_calculation(
        vp[NR] * r_cmd, kp[KP_R] * (r_cmd - r), I_r, ap[TAU2_MAX] / ap[C2], tau_r, ap[C2], kp[K_A], ap[TAU2_MAX],
        kp[K_AW])

    # Speed law, then the surge PI loop -> T_d.
    u_cmd = speed_law(x_e, math.sqrt(u_ref2), kp[K_S], kp[DELTA_U], gp[U_MIN])
    T_pi, T_d, tau1, aw_u = pi_with_back_calculation(
        vp[XU] * u_cmd, kp[KP_U] * (u_cmd - u), I_u, ap[TAU1_MAX] / ap[C1], T, ap[C1], kp[K_A], ap[TAU1_MAX],
        kp[K_AW])

    cmd[0] = tau1
    cmd[1] = tau2
    dxc[ST.y_int] = y_int_dot
    dxc[ST.I_r] = kp[KI_R] * (r_cmd - r) + aw_on * aw_r
    dxc[ST.I_u] = kp[KI_U] * (u_cmd - u) + aw_on * aw_u
    sig[SIG.gamma_p] = gamma_p
    sig[SIG.along_track] = x_e
    sig[SIG.cross_track] = y_e
    sig[SIG.chi_d] = chi_d
    sig[SIG.course_err] = course_err
    sig[SIG.r_cmd] = r_cmd
    sig[SIG.u_cmd] = u_cmd
    sig[SIG.tau_r_pid] = tau_r_pid
    sig[SIG.T_pi] = T_pi
    sig[SIG.tau_r_d] = tau_r_d
    sig[SIG.T_d] = T_d


def los_pid_initial_state(t, xp, ref, vp, ap, gp, kp) -> np.ndarray:
    """All integrals start at zero."""
    return np.zeros(len(STATES))


_COURSE = ("x", "y", "y_int", "psi", "u", "v")  # the course error: LOS on the path-frame errors, the sideslip
_YAW = (*_COURSE, "r", "I_r", "tau_r")  # the yaw-rate PI loop
_SURGE = ("x", "y", "u", "I_u", "T")  # the speed law on the along-track error, the surge PI loop
LOS_PID_READS = {"tau1": _SURGE, "tau2": _YAW, "y_int": ("x", "y", "y_int"), "I_r": _YAW, "I_u": _SURGE}


LOS_PID = ControllerSpec(
    name="los_pid",
    description="Integral LOS guidance, heading/yaw-rate PID and surge PI autopilots (the practitioner's baseline)",
    version="1.0",
    gains=LosPidGains,
    options=LosPidOptions,
    states=STATES,
    state_units=STATE_UNITS,
    signals=SIGNALS,
    signal_units=SIGNAL_UNITS,
    rhs=los_pid_rhs,
    initial_state=los_pid_initial_state,
    reads=LOS_PID_READS,
)
