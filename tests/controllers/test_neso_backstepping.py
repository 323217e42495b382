"""NESO1/NESO2 in closed loop: with constant disturbances the estimates converge to the true values.

Scenario: straight line along x at 1 m/s, vehicle starting 2 m behind and to the side, surge
disturbance d1 = 1.5 N and yaw disturbance d2 = 0.3 N m (constants), neso_backstepping with
Table 3 gains, Radau at its default tolerances, 40 s.

Observed (Radau, rtol 1e-6, atol 1e-8): the estimates start at 0 and converge within about
0.02 s (observer poles near -2000 +/- 2000j, -2003 +/- 2964j 1/s); after t = 0.1 s,
max |d1^ - 1.5| ~ 4e-8 N and max |d2^ - 0.3| ~ 3e-11 N m. The tolerance chosen, TOL = 1e-4 for
t >= 0.5 s, leaves a wide margin for integrator settings and is still far below any structural
error (without the M1 factor in NESO1, d1^ settles at M1 d1 = 0.375, off by 1.125 N).
"""

from __future__ import annotations

import numpy as np
import pytest

from auvctl.config.scenario import Scenario
from auvctl.simulation import simulate

D1, D2 = 1.5, 0.3
TOL = 1e-4  # [N], [N m] for t >= SETTLE
SETTLE = 0.5  # [s]
M1 = 0.25  # Table 2


def scenario_data(duration=40.0, options=None, surge=None, yaw=None, integrator=None):
    data = {
        "name": "neso_convergence",
        "duration": duration,
        "logging": {"interval": 0.05},
        "initial_state": {"x": -2.0, "y": -2.0, "psi": 0.0, "u": 0.5},
        "trajectory": {"pieces": [
            {"type": "line", "start": [0.0, 0.0], "velocity": [1.0, 0.0], "duration": duration}]},
        "disturbances": {
            "surge": surge if surge is not None else [{"type": "constant", "value": D1}],
            "yaw": yaw if yaw is not None else [{"type": "constant", "value": D2}],
        },
        "controller": {"name": "neso_backstepping", "options": options or {}},
    }
    if integrator is not None:
        data["integrator"] = integrator
    return data


def run(data):
    scenario = Scenario.model_validate(data)
    result = simulate(scenario)
    assert result.ok, result.message
    return result


@pytest.fixture(scope="module")
def constant_run():
    return run(scenario_data())


def test_true_disturbance_is_applied(constant_run):
    res = constant_run
    assert res.time[-1] == pytest.approx(40.0)
    assert np.all(res["disturbance/d1"] == D1)
    assert np.all(res["disturbance/d2"] == D2)


def test_estimates_start_at_zero(constant_run):
    assert constant_run["controller/d1_hat"][0] == 0.0
    assert constant_run["controller/d2_hat"][0] == 0.0


def test_estimates_converge_to_constant_disturbances(constant_run):
    res = constant_run
    late = res.time >= SETTLE
    err1 = np.abs(res["controller/d1_hat"][late] - D1)
    err2 = np.abs(res["controller/d2_hat"][late] - D2)
    assert err1.max() < TOL, f"max |d1^ - d1| = {err1.max():.3g} N after {SETTLE} s"
    assert err2.max() < TOL, f"max |d2^ - d2| = {err2.max():.3g} N m after {SETTLE} s"
    # and the observed outputs track the measurements: x^11 -> u_e, x^21 -> r
    assert np.max(np.abs(res["controller/x11_hat"][late] - res["guidance/u_e"][late])) < 1e-4
    assert np.max(np.abs(res["controller/x21_hat"][late] - res["plant/r"][late])) < 1e-4


def test_closed_loop_stays_bounded(constant_run):
    # not a tracking-performance claim: the run with the observer stays bounded and heads back
    res = constant_run
    assert np.all(np.isfinite(res["errors/pos_err"]))
    assert res["errors/pos_err"].max() < 20.0
    assert abs(res["guidance/u_e"][-1]) < 0.1


def test_printed_neso1_estimates_m1_d1():
    # NESO1 as printed (no M1 on x^12): x^12 converges to M1 d1 = 0.375 instead of d1
    res = run(scenario_data(duration=5.0, options={"neso1_m1_scaling": False}))
    late = res.time >= SETTLE
    assert np.max(np.abs(res["controller/d1_hat"][late] - M1 * D1)) < TOL
    assert np.max(np.abs(res["controller/d2_hat"][late] - D2)) < TOL


def test_estimates_follow_a_step():
    # surge step 0 -> 1.5 N at t = 3 s, yaw constant -0.3: d1^ is ~0 before and 1.5 after the step
    res = run(scenario_data(
        duration=6.0,
        surge=[{"type": "step", "value": D1, "time": 3.0}],
        yaw=[{"type": "constant", "value": -D2}],
    ))
    t = res.time
    before = (t >= SETTLE) & (t < 3.0)
    after = t >= 3.0 + SETTLE
    assert np.max(np.abs(res["controller/d1_hat"][before])) < TOL
    assert np.max(np.abs(res["controller/d1_hat"][after] - D1)) < TOL
    assert np.max(np.abs(res["controller/d2_hat"][t >= SETTLE] + D2)) < TOL
