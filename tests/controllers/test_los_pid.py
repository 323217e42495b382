"""los_pid, the practitioner's baseline: its laws at given states, closing the loop on Case 1 and on a
REMUS line in a cross current (ILOS removes the offset plain LOS leaves), and anti-windup."""

from __future__ import annotations

import math

import numpy as np
import pytest

import auvctl
from auvctl.analysis.metrics import compute_metrics
from auvctl.controllers import check_controller, get_controller
from auvctl.controllers.los_pid import (
    LOS_PID,
    SIG,
    ST,
    LosPidGains,
    LosPidOptions,
    los_course,
    pi_with_back_calculation,
    speed_law,
)
from auvctl.engine.loop import ClosedLoop
from auvctl.physics.guidance import GuidanceParams
from auvctl.physics.lumped import ActuatorParams, VehicleParams
from tests.paths import SCENARIOS

LOS_PID_DEFAULTS = ["controller.name=los_pid", "controller.gains=null", "controller.options=null"]


def test_registered_and_conforms():
    assert get_controller("los_pid") is LOS_PID
    check_controller(LOS_PID)


def test_compiles():
    """The engine compiles it like the other built-ins (no pure-Python fallback)."""
    sc = auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", LOS_PID_DEFAULTS)
    assert ClosedLoop(sc).use_compiled()


def test_los_course_by_hand():
    # y_e = 3 m, Delta = 5 m, gamma_p = 0.2 rad; plain LOS: chi_d = 0.2 - atan(0.6), y_int' = 5*3/(25 + 9)
    chi_d, y_int_dot = los_course(-1.0, 3.0, 4.0, 0.2, 5.0, 0.0)
    assert chi_d == pytest.approx(-0.34041950027058415, abs=1e-14)
    assert y_int_dot == pytest.approx(15.0 / 34.0, abs=1e-14)
    # ILOS, sigma = 0.25 m/s, y_int = 4 s: y_e + sigma y_int = 4 m; chi_d = 0.2 - atan(0.8), y_int' = 15/(25 + 16)
    chi_d, y_int_dot = los_course(-1.0, 3.0, 4.0, 0.2, 5.0, 0.25)
    assert chi_d == pytest.approx(-0.47474094222355273, abs=1e-14)
    assert y_int_dot == pytest.approx(15.0 / 41.0, abs=1e-14)


def test_speed_law_by_hand():
    # 2 m ahead at U_ref = 1 m/s: 1 - 0.5 * 2 / sqrt(2^2 + 2^2)
    assert speed_law(2.0, 1.0, 0.5, 2.0, 0.05) == pytest.approx(0.6464466094067263, abs=1e-14)
    assert speed_law(-2.0, 1.0, 0.5, 2.0, 0.05) == pytest.approx(1.3535533905932737, abs=1e-14)
    # far ahead of a slow reference: the correction saturates at k_s and the floor u_min holds
    assert speed_law(100.0, 0.3, 0.5, 2.0, 0.05) == 0.05


def test_pi_with_back_calculation_by_hand():
    # unsaturated: v = 2 + 3 + 1 = 6 = u_d; tau = 0.2*4 + 2*(6 - 4) = 4.8; w = 4 + (4.8 - 0.8)/2 = 6: no correction
    assert pi_with_back_calculation(2.0, 3.0, 1.0, 10.0, 4.0, 0.2, 2.0, 10.0, 1.0) == pytest.approx(
        (6.0, 6.0, 4.8, 0.0))
    # saturated: v = 25 -> u_d = 10; tau = 0.8 + 2*(10 - 4) = 12.8 > 10; w = 4 + (10 - 0.8)/2 = 8.6; aw = 8.6 - 25
    assert pi_with_back_calculation(20.0, 5.0, 0.0, 10.0, 4.0, 0.2, 2.0, 10.0, 1.0) == pytest.approx(
        (25.0, 10.0, 12.8, -16.4))


def _rhs_at(options: LosPidOptions):
    """The right-hand side at one state of Case 1's start (paper vehicle, default gains)."""
    vp, ap, gp = VehicleParams().to_array(), ActuatorParams().to_array(), GuidanceParams().to_array()
    kp = LOS_PID.pack(LosPidGains(), options)
    xp = np.array([-2.0, 98.0, 0.1, 0.8, 0.05, 0.02, 10.0, 1.0])  # x, y, psi, u, v, r, T, tau_r
    ref = np.array([0.0, 100.0, 1.0, 0.0, 0.0, -0.01])  # Case 1 at t = 0
    xc = np.array([1.0, 0.5, 2.0])  # y_int [s], I_r [N m], I_u [N]
    cmd, dxc, sig = np.zeros(2), np.zeros(3), np.zeros(len(LOS_PID.signals))
    LOS_PID.rhs(0.0, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig)
    return cmd, dxc, sig


def test_rhs_by_hand():
    """Every law at one state, computed by hand (defaults: Delta 5, sigma 0.25, k_s 0.5, Delta_u 2, K_psi 0.3,
    Kp_r 50, Ki_r 2, Kp_u 20, Ki_u 5, k_a 2, k_aw 1; Table 2 vehicle, c = 0.2, tau1_max 10, tau2_max 2)."""
    cmd, dxc, sig = _rhs_at(LosPidOptions())
    # path along +x through (0, 100): x_e = -2, y_e = -2; gamma_p' = (1 * -0.01 - 0)/1
    assert (sig[SIG.gamma_p], sig[SIG.along_track], sig[SIG.cross_track]) == pytest.approx((0.0, -2.0, -2.0))
    # ILOS: y_e + sigma y_int = -1.75; chi_d = atan(0.35); y_int' = 5 * -2 / (25 + 1.75^2)
    assert sig[SIG.chi_d] == pytest.approx(0.33667481938672716, abs=1e-13)
    assert dxc[ST.y_int] == pytest.approx(-0.35634743875278396, abs=1e-13)
    # heading: e = 0.1 - chi_d; r_cmd = -0.01 - 0.3 e
    assert sig[SIG.course_err] == pytest.approx(-0.23667481938672716, abs=1e-13)
    assert sig[SIG.r_cmd] == pytest.approx(0.06100244581601814, abs=1e-13)
    # yaw-rate PI: 30 r_cmd + 50 (r_cmd - 0.02) + 0.5, within 10 N m; tau2 = 0.2*1 + 2 (tau_r_d - 1) above 2 N m/s
    assert sig[SIG.tau_r_pid] == pytest.approx(4.380195665281451, abs=1e-12)
    assert sig[SIG.tau_r_d] == pytest.approx(4.380195665281451, abs=1e-12)
    assert cmd[1] == pytest.approx(6.960391330562902, abs=1e-12)
    # back-calculation: w = 1 + (2 - 0.2)/2 = 1.9; I_r' = 2 (r_cmd - 0.02) + (1.9 - 4.3802)
    assert dxc[ST.I_r] == pytest.approx(-2.398190773649415, abs=1e-12)
    # speed law 1 + 0.5 * 2/sqrt(8); surge PI 20 u_cmd + 20 (u_cmd - 0.8) + 2, within 50 N; tau1 = 2 + 2 (T_d - 10)
    assert sig[SIG.u_cmd] == pytest.approx(1.3535533905932737, abs=1e-13)
    assert sig[SIG.T_pi] == pytest.approx(40.14213562373095, abs=1e-12)
    assert sig[SIG.T_d] == pytest.approx(40.14213562373095, abs=1e-12)
    assert cmd[0] == pytest.approx(62.2842712474619, abs=1e-12)
    # w = 10 + (10 - 2)/2 = 14; I_u' = 5 (u_cmd - 0.8) + (14 - 40.142)
    assert dxc[ST.I_u] == pytest.approx(-23.374368670764582, abs=1e-12)


def test_rhs_options_by_hand():
    # anti-windup off: the integrals see only their errors; the commands are unchanged
    cmd_aw, _, _ = _rhs_at(LosPidOptions())
    cmd, dxc, _ = _rhs_at(LosPidOptions(anti_windup=False))
    np.testing.assert_array_equal(cmd, cmd_aw)
    assert dxc[ST.I_r] == pytest.approx(2.0 * (0.06100244581601814 - 0.02), abs=1e-13)
    assert dxc[ST.I_u] == pytest.approx(5.0 * (1.3535533905932737 - 0.8), abs=1e-13)
    # sideslip compensation: the course psi + atan2(v, u) is steered instead of the heading
    _, _, sig = _rhs_at(LosPidOptions(sideslip=True))
    assert sig[SIG.course_err] == pytest.approx(0.1 + math.atan2(0.05, 0.8) - 0.33667481938672716, abs=1e-13)


def test_closes_the_loop_on_case1():
    """Case 1 with the defaults. Measured pos_err_rms_after 0.1024 m (t >= 20 s), a quarter of smc's
    0.403 m and a twentieth of neso_backstepping's 1.96 m (docs/controllers.md); checked to 0.5 % like the
    other controllers' observed values, and against a bound of 0.15 m (the 0.1 m class it belongs to)."""
    r = auvctl.simulate(auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", LOS_PID_DEFAULTS))
    assert r.ok, r.message
    m = compute_metrics(r)
    rms, e_max, sat_T, sat_r = (m[k] for k in ("pos_err_rms_after", "pos_err_max", "sat_frac_T", "sat_frac_tau_r"))
    assert rms is not None and sat_T is not None and sat_r is not None
    assert rms < 0.15
    assert rms == pytest.approx(0.1024, rel=5e-3)
    assert e_max == pytest.approx(3.88, rel=5e-3)  # the transient from 2.83 m and u(0) = 0.5 m/s
    assert sat_T < 0.05 and sat_r < 0.05


def _steady_cross_track(sigma: float) -> tuple[float, float]:
    """Mean and largest |cross-track error| [m] over the last 100 s of remus_current_los with this sigma."""
    sc = auvctl.load_scenario(SCENARIOS / "remus_current_los.yaml", [f"controllers.los_pid.gains.sigma={sigma}"])
    r = auvctl.simulate(sc.with_controller("los_pid"))
    assert r.ok, r.message
    y_e = r["controller/cross_track"][r.time >= r.time[-1] - 100.0]
    return float(np.mean(y_e)), float(np.max(np.abs(y_e)))


def test_ilos_removes_the_cross_track_offset_that_los_leaves():
    """A REMUS 100 on a line at 1.5 m/s across a 0.2 m/s current. The crab angle is asin(0.2/1.51) = 0.133 rad,
    so plain LOS settles where atan(y_e/Delta) supplies it: y_e = 5 tan(0.133) = 0.67 m (measured 0.674 m).
    ILOS's integral supplies it instead (y_int -> 0.67/sigma = 2.7 s): measured |mean| 0.0004 m."""
    mean_los, _ = _steady_cross_track(0.0)
    mean_ilos, max_ilos = _steady_cross_track(0.25)
    assert mean_los == pytest.approx(0.674, rel=2e-2)
    assert mean_los > 0.6
    assert abs(mean_ilos) < 0.01 and max_ilos < 0.05


# A reference far beyond the actuators for 100 s on the paper's vehicle (|T| <= 50 N, |tau_r| <= 10 N m), then an
# easy line: surge at 4 m/s (50 N hold only 2.5 m/s), yaw on a circle of 2 m at 0.5 rad/s (15 N m needed).
FAST_LINE = ("trajectory={pieces: [{type: line, start: [0.0, 100.0], velocity: [4.0, 0.0], duration: 100.0}, "
             "{type: line, velocity: [1.0, 0.0], duration: 100.0}]}")
TIGHT_CIRCLE = ("trajectory={allow_kinks: true, pieces: [{type: arc, centre: [0.0, 98.0], radius: 2.0, "
                "phase: 1.5707963267948966, rate: -0.5, duration: 100.0}, "
                "{type: line, velocity: [1.0, 0.0], duration: 100.0}]}")


def _saturated_run(trajectory: str, anti_windup: bool):
    sets = ["controller.name=los_pid", "controller.gains=null", "duration=200", trajectory,
            f"controller.options={{anti_windup: {str(anti_windup).lower()}}}"]
    r = auvctl.simulate(auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", sets))
    assert r.ok, r.message
    return r


def test_anti_windup_bounds_the_surge_integral():
    """Thrust pinned at its limit for 100 s: without anti-windup I_u runs away at Ki_u (u_cmd - u) ~ 11 N/s
    (measured 1121 N at t = 100 s, still growing); with it I_u settles where the PI output sits at the limit,
    50 - 20 u_cmd - 20 (u_cmd - u) + Ki_u (u_cmd - u)/k_aw ~ -72 N (measured |I_u| <= 119 N)."""
    on, off = _saturated_run(FAST_LINE, True), _saturated_run(FAST_LINE, False)
    hold = on.time <= 100.0
    assert np.mean(on["inputs/sat_tau1"][hold]) > 0.9 and np.mean(off["inputs/sat_tau1"][hold]) > 0.9
    i_on, i_off = on["controller/I_u"][hold], off["controller/I_u"][hold]
    assert np.max(np.abs(i_on)) < 150.0
    assert i_off[-1] > 1000.0
    half = off.time[hold] >= 50.0
    assert i_off[-1] > 1.8 * i_off[~half][-1]  # still growing linearly: a run-away
    assert abs(i_on[-1] - i_on[~half][-1]) < 5.0  # settled


def test_anti_windup_bounds_the_yaw_integral_and_recovers():
    """A turn the rudder cannot make for 100 s: without anti-windup I_r reaches -94 N m and the vehicle leaves
    the following line by 46 m at t = 150 s while it unwinds; with it |I_r(100)| = 8.8 N m and 2.1 m."""
    on, off = _saturated_run(TIGHT_CIRCLE, True), _saturated_run(TIGHT_CIRCLE, False)
    at_100 = np.searchsorted(on.time, 100.0)
    assert abs(off["controller/I_r"][at_100]) > 80.0
    assert abs(on["controller/I_r"][at_100]) < 20.0
    at_150 = np.searchsorted(on.time, 150.0)
    assert on["errors/pos_err"][at_150] < 5.0
    assert off["errors/pos_err"][at_150] > 20.0
