"""Divergence (issue 14, class 2): a run whose states or position error go beyond the scenario's
``limits.max_position_error``, ``max_speed`` or ``max_state`` fails with reason diverged at the first
log sample beyond the bound (or where the driver saw it, between samples), its log kept up to there;
no shipped scenario comes near the default bounds.
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest

import auvctl
from auvctl.config.scenario import LimitsSpec, Scenario
from auvctl.controllers import get_controller
from auvctl.core.errors import ScenarioErrors
from auvctl.core.outcome import Reason, Status
from auvctl.engine.drivers import Bounds, Limits, Outcome
from auvctl.io.log import read_log
from auvctl.result import SimulationResult
from tests.paths import SCENARIOS

CASE2 = SCENARIOS / "paper_case2.yaml"
RAISED = ["limits.max_position_error=1e300", "limits.max_speed=1e300", "limits.max_state=1e300"]
DEFAULTS = LimitsSpec()


def case2(*overrides: str, duration: float = 10.0) -> Scenario:
    return auvctl.load_scenario(CASE2, [f"duration={duration}", *overrides])


def assert_diverged(r: SimulationResult, key: str) -> None:
    """Failed as diverged on ``limits.KEY``, with a finite log that ends at or before the failure time."""
    assert (r.status, r.reason) == (Status.FAILED, Reason.DIVERGED), r.message
    assert f"beyond limits.{key} = " in r.message and f"raise limits.{key} in the scenario" in r.message, r.message
    assert len(r.time) >= 1 and r.time[-1] <= r.failure_time
    for name in r.names():
        assert np.all(np.isfinite(r[name])), name


# ---------------------------------------------------------------------------------------------
# The class: runs that blow up, by several routes, on every integrator


@pytest.mark.parametrize("overrides, key", [
    (["integrator.method=rk4", "integrator.step=5"], "max_state"),  # the issue's example
    (["sampling.period=2e-3"], "max_state"),  # the observer's forward Euler unstable
    (["controller.name=no_neso", "sampling.period=0.1", "logging.interval=0.1"], "max_state"),  # 10 Hz
    (["controller.name=no_neso", "controller.gains.k1=1e5", "integrator.method=rk4"], "max_state"),  # a gain
    (["vehicle.Xu=-20"], "max_speed"),  # a plant that runs away (negative surge damping), rosenbrock
    (["vehicle.Xu=-20", "integrator.method=radau"], "max_speed"),
    (["vehicle.Xu=-20", "integrator.method=bdf"], "max_speed"),
    (["vehicle.Xu=-20", "sampling.period=0.01", "controller.name=smc"], "max_speed"),
], ids=["rk4-step-5", "period-observer", "period-10Hz", "gain", "runaway", "runaway-radau", "runaway-bdf",
        "runaway-sampled"])
def test_a_run_that_blows_up_fails_as_diverged_with_its_log(overrides, key):
    r = auvctl.simulate(case2(*overrides))
    assert_diverged(r, key)
    assert r.failure_time < 6.0  # stopped where it blew up, not at the end


def test_the_issue_example_was_a_silent_success_and_is_now_a_failure_at_the_crossing():
    raised = auvctl.simulate(case2("integrator.method=rk4", "integrator.step=5", *RAISED))
    assert raised.ok and raised["errors/pos_err"][-1] > 1e60  # what the bounds catch: "success" at 2e75 m
    r = auvctl.simulate(case2("integrator.method=rk4", "integrator.step=5"))
    assert_diverged(r, "max_state")
    assert "6.5e-4" in r.message  # the RK4 hint stays
    states = np.column_stack([r[f"controller/{n}"] for n in ("x11_hat", "d1_hat", "x21_hat", "d2_hat")])
    assert np.max(np.abs(states[-1])) > DEFAULTS.max_state >= np.max(np.abs(states[:-1]))  # ends at the crossing
    assert r.failure_time == r.time[-1]
    assert np.array_equal(r.time, raised.time[:len(r.time)])
    assert np.array_equal(r["plant/x"], raised["plant/x"][:len(r.time)])  # the same run, cut there


def test_the_driver_stops_a_blow_up_between_log_samples():
    r = auvctl.simulate(case2("controller.name=no_neso", "controller.gains.k1=1e5", "integrator.method=rk4",
                              duration=30.0))
    assert_diverged(r, "max_state")
    assert r.stats["n_steps"] < 1000 < 30.0 / 5e-4  # a chunk of steps, not the whole run
    scipy = auvctl.simulate(case2("vehicle.Xu=-20", "integrator.method=radau"))
    assert_diverged(scipy, "max_speed")
    assert scipy.time[-1] < scipy.failure_time < scipy.time[-1] + 0.05  # seen after a step, before the next sample


# ---------------------------------------------------------------------------------------------
# A bound set in the scenario: the failed run is the successful one cut at its first crossing


CONTROLLER_STATES = get_controller("neso_backstepping").states
QUANTITY = {
    "max_position_error": lambda r: r["errors/pos_err"],
    "max_speed": lambda r: np.hypot(r["plant/u"], r["plant/v"]),
    "max_state": lambda r: np.max(np.abs(np.column_stack(
        [r[f"plant/{n}"] for n in ("psi", "r", "T", "tau_r")] + [r[f"controller/{n}"] for n in CONTROLLER_STATES])),
        axis=1),
}
BOUND = {"max_position_error": 10.0, "max_speed": 1.2, "max_state": 100.0}  # crossed at 19 s, 14 s, 50.05 s
METHODS = {"rosenbrock": [], "rk4": ["integrator.method=rk4"], "sampled": ["sampling.period=1e-4"],
           "radau": ["integrator.method=radau"]}
_full: dict[str, SimulationResult] = {}


def full_run(method: str) -> SimulationResult:
    """Case 2's first 60 s by ``method``, within the default bounds."""
    if method not in _full:
        _full[method] = auvctl.simulate(case2(*METHODS[method], duration=60.0))
        assert _full[method].ok
    return _full[method]


@pytest.mark.parametrize("method, key, bound", [(m, k, b) for m in ("rosenbrock", "rk4", "sampled")
                                                for k, b in BOUND.items()]
                         + [("radau", "max_speed", 1.2), ("rosenbrock", "max_state", 40.0)])  # the last at t = 0
def test_a_bound_set_in_the_scenario_fails_the_run_at_its_first_crossing(method, key, bound):
    full = full_run(method)
    beyond = np.flatnonzero(QUANTITY[key](full) > bound)
    assert len(beyond), "the bound must be crossed for the test to mean anything"
    i = int(beyond[0])
    r = auvctl.simulate(case2(*METHODS[method], f"limits.{key}={bound}", duration=60.0))
    assert_diverged(r, key)
    assert (full.time[i - 1] if i else -1.0) < r.failure_time <= full.time[i]  # the crossing sample, or just before
    assert len(r.time) in (i, i + 1)
    for name in ("plant/x", "plant/u", "errors/pos_err", "controller/d1_hat"):
        np.testing.assert_allclose(r[name], full[name][:len(r.time)], rtol=1e-12, atol=0, err_msg=name)
    if len(r.time) == i + 1:  # the log ends with the first sample beyond the bound, which the message quotes
        assert f"at t = {full.time[i]:.6g} s" in r.message


def test_a_bound_is_validated():
    for bad in ("0", "-1", ".inf", "nan"):
        with pytest.raises(ScenarioErrors, match="limits.max_speed"):
            case2(f"limits.max_speed={bad}")
    assert case2("limits.max_state=1e9").limits.max_state == 1e9


# ---------------------------------------------------------------------------------------------
# The bounds themselves


BOUNDS = Bounds(max_position_error=10.0, max_speed=5.0, max_state=100.0,
                state_names=("plant/x", "plant/y", "plant/psi", "plant/u", "plant/v", "plant/r", "plant/T",
                             "plant/tau_r", "controller/d1_hat"))


def states(n: int = 4) -> np.ndarray:
    return np.zeros((n, 9))


def beyond(t: np.ndarray, X: np.ndarray, pos_err: np.ndarray | None = None) -> tuple[int, str]:
    found = BOUNDS.first_beyond(t, X, pos_err)
    assert found is not None
    return found


def test_bounds_name_the_first_quantity_beyond_its_bound():
    t = np.array([0.0, 0.5, 1.0, 1.5])
    X = states()
    X[:, 0] = 1e9  # positions are bounded through the error, not by max_state
    assert BOUNDS.first_beyond(t, X, np.zeros(4)) is None
    X[2, 3], X[2, 4] = 4.0, 3.0  # speed 5: on the bound, not beyond
    assert BOUNDS.first_beyond(t, X) is None
    X[3, 3], X[3, 4] = 4.0, 3.5
    assert beyond(t, X)[0] == 3
    X[2, 8] = -101.0
    i, message = beyond(t, X)
    assert i == 2 and message.startswith("the state controller/d1_hat reached -101 at t = 1 s, beyond "
                                         "limits.max_state = 100: the closed loop diverged")
    i, message = beyond(t, X, np.array([0.0, 0.0, 11.0, 0.0]))  # a tie: the position error first
    assert i == 2 and message.startswith("the position error errors/pos_err reached 11 m at t = 1 s, beyond "
                                         "limits.max_position_error = 10 m")
    i, message = beyond(t, X, np.array([0.0, 11.0, 0.0, 0.0]))
    assert i == 1 and "raise limits.max_position_error in the scenario" in message
    assert BOUNDS.first_beyond(t[:0], X[:0], np.zeros(0)) is None  # a run with no samples
    X = states()
    X[0, 8] = np.nan  # a non-finite entry (reported as such elsewhere) hides no other state beyond its bound
    X[3, 5] = 250.0
    i, message = beyond(t, X)
    assert i == 3 and message.startswith("the state plant/r reached 250 at t = 1.5 s")


def first_beyond_row_by_row(X: np.ndarray, pos_err: np.ndarray | None) -> tuple[int, str] | None:
    """The oracle: each row in turn, each quantity in ``first_beyond``'s order (a comparison with NaN is false, and a
    row's largest |state| is NaN where one of them is): the first row beyond a bound and that bound's key."""
    others = BOUNDS.others
    for i, x in enumerate(X):
        for key, value, bound in (("max_position_error", np.nan if pos_err is None else pos_err[i], 10.0),
                                  ("max_speed", np.hypot(x[3], x[4]), 5.0),
                                  ("max_state", np.max(np.abs(x[others])), 100.0)):
            if value > bound:
                return i, key
    return None


def test_the_bounds_find_the_first_sample_from_the_states_by_column_as_row_by_row():
    """``columns`` (the states a state per row, as the recorder has them) is only a faster route: at random
    states, some beyond a bound, some NaN, the same row and bound as a loop over the rows finds, and the same
    message with or without ``columns``."""
    rng = np.random.default_rng(17)
    t = np.linspace(0.0, 10.0, 50)
    seen = set()
    for trial in range(60):
        X = rng.normal(0.0, 30.0 if trial % 3 else 1.0, size=(50, 9))
        if trial % 3 == 1:
            X[:, 3:5] *= 0.05  # slow: the first beyond is a state's magnitude
            X[:, 5:] *= 3.0
        X[rng.random(X.shape) < 0.02] = np.nan
        pos_err = np.abs(rng.normal(0.0, 4.0, size=50)) if trial % 2 else None
        got = BOUNDS.first_beyond(t, X, pos_err, np.ascontiguousarray(X.T))
        assert got == BOUNDS.first_beyond(t, X, pos_err)
        want = first_beyond_row_by_row(X, pos_err)
        assert (None if got is None else (got[0], got[1].split("beyond limits.")[1].split(" ")[0])) == want, trial
        seen.add(None if want is None else want[1])
    assert {"max_position_error", "max_speed", "max_state"} <= seen
    assert BOUNDS.first_beyond(t, np.zeros((50, 9)), columns=np.zeros((9, 50))) is None


def test_limits_check_fails_the_outcome_as_diverged_and_a_stop_request_wins():
    x = states(1)[0]
    out = Outcome()
    assert not Limits(bounds=BOUNDS).check(out, 0.3, 10, x) and out.status is Status.SUCCESS
    x[5] = 1e3
    assert Limits(bounds=BOUNDS).check(out, 0.3, 10, x)
    assert (out.status, out.reason, out.failure_time) == (Status.FAILED, Reason.DIVERGED, 0.3)
    assert "the state plant/r reached 1000 at t = 0.3 s" in out.message
    stopped = Outcome()
    assert Limits(bounds=BOUNDS, stop=lambda: "SIGTERM").check(stopped, 0.3, 10, x)
    assert stopped.status is Status.INTERRUPTED
    assert "limits.max_state" in Reason.DIVERGED.message and Reason("diverged") is Reason.DIVERGED


# ---------------------------------------------------------------------------------------------
# No false positives: the shipped scenarios stay far inside the default bounds


@pytest.mark.parametrize("name", ["paper_case1", "paper_case2", "paper_case2_printed", "remus_case1", "remus_case2",
                                  "remus_current_noise", "remus_lawnmower_current"])
@pytest.mark.parametrize("controller", ["neso_backstepping", "no_neso", "smc"])
def test_shipped_scenarios_stay_a_tenth_inside_the_default_bounds(name, controller):
    sc = auvctl.load_scenario(SCENARIOS / f"{name}.yaml").with_controller(controller)
    r = auvctl.simulate(sc.model_copy(update={"duration": min(sc.t_end, 100.0)}))
    assert r.ok, r.message
    assert np.max(r["errors/pos_err"]) < DEFAULTS.max_position_error / 10
    assert np.max(np.hypot(r["plant/u"], r["plant/v"])) < DEFAULTS.max_speed / 10
    others = [r[f"plant/{n}"] for n in ("psi", "r", "T", "tau_r")]
    others += [r[f"controller/{n}"] for n in get_controller(controller).states]
    assert np.max(np.abs(np.column_stack(others))) < DEFAULTS.max_state / 10


# ---------------------------------------------------------------------------------------------
# Through the CLI


def test_cli_run_of_a_diverging_scenario_exits_3_and_keeps_its_log(tmp_path, auvctl_cli):
    log = tmp_path / "div.h5"
    r = auvctl_cli("run", str(CASE2), "--set", "duration=10", "--set", "integrator.method=rk4", "--set",
                   "integrator.step=5", "--out", str(log))
    assert r.returncode == 3, r.stderr
    assert "Traceback" not in r.stderr and "beyond limits.max_state = 1e+06" in r.stderr
    back = read_log(log)
    assert (back.status, back.reason) == ("failed", "diverged") and len(back.time) >= 1
    assert back.failure_time is not None and back.time[-1] <= back.failure_time < 1.0
    with h5py.File(log) as f:
        assert f.attrs["reason"] == "diverged"
    r = auvctl_cli("run", str(CASE2), "--set", "duration=10", "--set", "limits.max_position_error=10", "--out",
                   str(tmp_path / "early.h5"), "--json")
    assert r.returncode == 3 and '"reason": "diverged"' in r.stdout, r.stdout + r.stderr
