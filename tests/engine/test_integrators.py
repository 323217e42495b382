"""The engine's entry as objects: integrators built once from a scenario (``integrator_for``), the one schema
of a run's statistics (``statistics``), and the one rule by which a run's endings combine
(``auvctl.core.outcome.combine``): its precedence table as properties, and messages from the enum.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import auvctl
from auvctl.core.outcome import RANK, Ending, Reason, Status, combine, failure
from auvctl.engine.integrators import RK4, Rosenbrock, Sampled, ScipyImplicit, integrator_for, statistics
from auvctl.engine.kernels.rk4 import rk4_run
from auvctl.engine.kernels.rosenbrock import ros_run
from auvctl.engine.kernels.sampled import sampled_run
from auvctl.studies.runs import failed_result
from tests.paths import SCENARIOS

CASE2 = SCENARIOS / "paper_case2.yaml"


# ---------------------------------------------------------------------------------------------
# integrator_for: one object per scenario, carrying its kernel and name


@pytest.mark.parametrize(("overrides", "expected", "kernel", "name"), [
    ([], Rosenbrock(1e-5, 1e-6, None, True, jacobian_age=1, jacobian_interval=0.1,
                                                 hold_growth=1.0), ros_run, "rosenbrock"),
    (["integrator.method=rk4", "integrator.step=1e-4"], RK4(1e-4, True), rk4_run, "rk4"),
    (["integrator.method=radau", "integrator.max_step=0.5", "integrator.compiled=false"],
     ScipyImplicit("radau", 1e-5, 1e-6, 0.5, False), None, "radau"),
    (["integrator.method=bdf", "integrator.rtol=1e-4"], ScipyImplicit("bdf", 1e-4, 1e-6, None, True), None, "bdf"),
    (["sampling.period=0.05", "sampling.substeps=4", "sampling.discretisation=backward_euler",
      "integrator.method=radau"],  # a sampling period overrides the method: the plant on RK4 steps
     Sampled(0.05, 4, "backward_euler", 1e-10, 50, 5e-4, True), sampled_run, "sampled"),
])
def test_integrator_for_builds_the_object_the_scenario_asks_for(overrides, expected, kernel, name):
    integrator = integrator_for(auvctl.load_scenario(CASE2, overrides))
    assert integrator == expected and integrator.name == name
    assert getattr(integrator, "kernel", None) is kernel


def test_sampled_controls_are_the_kernels_arguments_in_order():
    s = Sampled(0.1, 2, "zoh", 1e-9, 7, 1e-3)
    assert s.controls(23) == (0.1, 2, 2, 7, 1e-9, 1e-3)  # zoh's code is 2 (kernels.sampled.DISCRETISATIONS)
    assert s.controller_step == pytest.approx(0.05)
    rtol, atol, max_step, age, interval, hold, J, ft, W, piv = Rosenbrock(1e-4, 1e-5).controls(10)
    assert rtol.tolist() == [1e-4] * 10 and atol.tolist() == [1e-5] * 10 and max_step == np.inf
    assert (age, interval, hold) == (1, np.inf, 1.0)  # the reference: a new Jacobian and LU every step
    assert J.shape == W.shape == (10, 10) and ft.shape == piv.shape == (10,) and piv.dtype == np.int64
    rtol, atol, *_ = Rosenbrock(1e-4, 1e-5, 0.1, True, controller_atol=1e-2).controls(10)  # 8 plant states
    assert rtol.tolist() == [1e-4] * 10 and atol.tolist() == [1e-5] * 8 + [1e-2] * 2


# ---------------------------------------------------------------------------------------------
# One stats schema: a run that did work and one that failed before its first sample


def test_a_failed_result_and_a_simulated_run_share_one_stats_schema():
    sc = auvctl.load_scenario(CASE2, ["duration=0.2", "integrator.method=rk4", "integrator.compiled=false"])
    r = auvctl.simulate(sc)
    f = failed_result("s", "name: s\n", "neso_backstepping", Reason.EXCEPTION, "boom", integrator_for(sc), 1.5)
    assert list(r.stats) == list(f.stats) == list(statistics(None))
    assert (f.stats["method"], f.stats["step"], f.stats["n_steps"], f.stats["wall_time"]) == ("rk4", 5e-4, 0, 1.5)
    assert (r.stats["method"], r.stats["step"], r.stats["rtol"]) == ("rk4", 5e-4, None)
    assert r.stats["n_steps"] == 400  # 0.2 s at 5e-4 s


def test_a_sampled_runs_statistics_complete_its_sampling_record():
    s = Sampled(0.05, 1, "euler", 1e-10, 50, 5e-4)
    stats = statistics(s, sampling={"stable": True, "implicit_steps": 0})
    assert stats["sampling"] == {"period": 0.05, "substeps": 1, "newton_iterations": 50, "newton_tolerance": 1e-10,
                                 "stable": True, "implicit_steps": 0}
    assert (stats["step"], stats["rtol"]) == (5e-4, None)  # the plant's RK4 step, no tolerances


# ---------------------------------------------------------------------------------------------
# One outcome rule


endings = st.one_of(
    st.just(Ending()),
    st.builds(failure, st.sampled_from(list(Reason)), st.sampled_from(["a", "b", "c"]),
              st.sampled_from([0.0, 1.0, 2.5])),
)


@settings(max_examples=300, derandomize=True, deadline=None)
@given(endings, endings, endings)
def test_combine_is_associative(a, b, c):
    assert combine(combine(a, b), c) == combine(a, combine(b, c))


@settings(max_examples=100, derandomize=True, deadline=None)
@given(endings)
def test_combine_is_idempotent_and_success_is_its_identity(a):
    assert combine(a, a) == a
    assert combine(Ending(), a) == a and combine(a, Ending()) == a


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.lists(endings, min_size=1, max_size=6))
def test_the_ending_of_many_is_the_highest_rank_then_the_earliest(events):
    end = functools.reduce(combine, events)
    best = max(RANK[e.reason] for e in events)
    first = min((e.time if e.time is not None else np.inf) for e in events if RANK[e.reason] == best)
    assert RANK[end.reason] == best and (end.time if end.time is not None else np.inf) == first


def test_the_precedence_table():
    late_failure = failure(Reason.NONFINITE, "the state became non-finite at t = 5 s", 5.0)
    diverged = failure(Reason.DIVERGED, "beyond limits.max_state", 4.0)
    # diverged before a later failure: the divergence is what the user reads, whichever was found first
    assert combine(late_failure, diverged).reason is Reason.DIVERGED
    assert combine(diverged, late_failure).reason is Reason.DIVERGED
    # interrupted beats failed, also a divergence found in the log afterwards
    stop = failure(Reason.INTERRUPTED, "interrupted by SIGINT at t = 4.5 s", 4.5)
    assert combine(stop, diverged).status is Status.INTERRUPTED
    assert combine(late_failure, stop).status is Status.INTERRUPTED
    # among failures of one rank, the earlier
    early = failure(Reason.STEP_SIZE, "the step size collapsed at t = 1 s", 1.0)
    assert combine(late_failure, early).reason is Reason.STEP_SIZE
    # an unstable sampling verdict fails a run that succeeded, and is a note on one that failed otherwise
    unstable = failure(Reason.UNSTABLE_SAMPLING, "unstable at this sampling", 0.0)
    assert combine(Ending(), unstable).reason is Reason.UNSTABLE_SAMPLING
    noted = combine(late_failure, unstable)
    assert noted.reason is Reason.NONFINITE and "unstable at this sampling" in noted.message


def test_the_message_is_the_detail_then_the_enums_remedy_once():
    e = failure(Reason.STEP_BUDGET, "the step budget of 5 steps ran out at t = 1 s", 1.0)
    assert e.message == f"the step budget of 5 steps ran out at t = 1 s; {Reason.STEP_BUDGET.remedy}"
    assert combine(e, e).message == e.message
    assert Ending().message == "completed"
    assert failure(Reason.INTERRUPTED, "interrupted by SIGINT", 0.0).message == "interrupted by SIGINT"
    for reason in Reason:  # every reason's message ends with its remedy, where it has one
        assert reason.message.endswith(reason.remedy)


def test_a_simulated_failure_carries_its_reasons_remedy():
    r = auvctl.simulate(auvctl.load_scenario(CASE2, ["duration=1", "integrator.method=rk4", "integrator.max_steps=5",
                                                      "integrator.compiled=false"]))
    assert r.reason is Reason.STEP_BUDGET and r.message.endswith(Reason.STEP_BUDGET.remedy)
    assert r.message.count(Reason.STEP_BUDGET.remedy) == 1


# ---------------------------------------------------------------------------------------------
# Per-component tolerances (issue 27 item 2): the controller's states weighed by their own rtol/atol


def test_controller_tolerances_equal_to_the_plants_are_the_scalar_norm_and_looser_ones_take_fewer_steps():
    base = ["duration=20", "logging.interval=0.5"]
    default = auvctl.simulate(auvctl.load_scenario(CASE2, base))
    same = auvctl.simulate(auvctl.load_scenario(CASE2, [*base, "integrator.controller_rtol=1e-5",
                                                        "integrator.controller_atol=1e-6"]))
    assert same.stats["n_steps"] == default.stats["n_steps"]
    for name in default.names():
        np.testing.assert_array_equal(same[name], default[name])  # bitwise: the same weights
    loose = auvctl.simulate(auvctl.load_scenario(CASE2, [*base, "integrator.controller_atol=1e-2"]))
    assert loose.ok and loose.stats["n_steps"] < default.stats["n_steps"]
    # the plant is still integrated to its own tolerance: its path stays within a few mm of the default's
    assert np.max(np.abs(loose["plant/x"] - default["plant/x"])) < 5e-3
