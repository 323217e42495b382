"""The sampled controller's implicit update converges or fails the run (``sampling.discretisation =
backward_euler``, auvctl/engine/kernels/sampled.py), checked against independent solves of the NESO's
implicit equations; what a sampled controller sees; and the other iterative numerics (the zoh update
of a saturating observer, scipy's Radau/BDF status) that must not report success for a method not
carried out."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import Field

import auvctl
from auvctl.controllers import ControllerSpec, temporary
from auvctl.controllers.base import ControllerGains, ControllerOptions
from auvctl.controllers.smc import SMC
from auvctl.core.outcome import Reason, Status
from auvctl.engine.closed_loop import N_PLANT
from auvctl.engine.drivers import Segment, integrate_scipy
from auvctl.engine.loop import ClosedLoop
from auvctl.io.log import read_log, write_log
from tests.conftest import invoke_cli
from tests.paths import SCENARIOS

CASE2 = SCENARIOS / "paper_case2.yaml"
PERIOD = 0.05  # [s]: 20 Hz, where plain Newton two-cycled across the NESO's tanh


def case2(*overrides: str, duration: float = 20.0, case=CASE2):
    return auvctl.load_scenario(case, [f"duration={duration}", *overrides])


def sampled(*overrides: str, duration: float = 20.0, period: float = PERIOD, case=CASE2):
    """A backward-Euler sampled run, logged at every sample (each logged state is one before its update)."""
    return auvctl.simulate(case2(f"sampling.period={period}", "sampling.discretisation=backward_euler",
                                 f"logging.interval={period}", *overrides, duration=duration, case=case))


def logged_states(r, loop: ClosedLoop) -> np.ndarray:
    """The logged closed-loop states, one row per sample."""
    names = [f"plant/{n}" for n in loop.state_names[:N_PLANT]] + [f"controller/{n}" for n in
                                                                   loop.state_names[N_PLANT:]]
    return np.column_stack([r[n] for n in names])


# ---------------------------------------------------------------------------------------------
# Case 2 at 20 Hz: the solve converges, and the estimate no longer alternates


def test_case2_at_20_hz_converges_every_step_and_the_estimate_no_longer_alternates():
    r = sampled()
    assert r.ok, r.message
    s = r.stats["sampling"]
    assert s["implicit_steps"] == 400 and 2 <= s["newton_iterations_mean"] < 20  # measured: 12.8 (the transient)
    assert s["newton_iterations_max"] < s["newton_iterations"] == 50  # the cap is a safety net, not the exit
    assert 0 < s["line_search_steps"] < 400 and s["max_residual"] < 1e-9
    # the old, unconverged update alternated d1^ between ~15 N and ~415 N from sample to sample (g k12 T = 400 N)
    d1 = r["controller/d1_hat"]
    assert np.max(np.abs(np.diff(d1[20:]))) < 5.0  # [N]
    continuous = auvctl.simulate(case2("logging.interval=0.05"))
    gap = np.max(np.abs(r["errors/pos_err"] - continuous["errors/pos_err"]))
    assert gap < 0.1 * np.max(continuous["errors/pos_err"])


def test_an_implicit_update_that_does_not_converge_fails_the_run_and_its_log_says_so(tmp_path):
    r = sampled("sampling.newton_iterations=2", duration=5.0)
    assert (r.status, r.reason) == (Status.FAILED, Reason.SOLVER_NOT_CONVERGED)
    assert r.message.startswith(f"the implicit update did not converge at t = {r.failure_time:.6g} s; residual ")
    assert "try a shorter sampling.period" in r.message
    residual = float(r.message.split("residual ")[1].split(" ")[0])
    assert residual > 1e-10  # what was not accepted: above the tolerance
    assert r.time[-1] == pytest.approx(r.failure_time)  # the log ends at the sample whose update failed
    assert r.stats["sampling"]["newton_iterations_max"] == 2
    back = read_log(write_log(r, tmp_path / "failed.h5"))
    assert (back.status, back.reason) == ("failed", "solver_not_converged")
    assert back.stats["sampling"]["newton_iterations_max"] == 2
    assert "try" in Reason.SOLVER_NOT_CONVERGED.message


def test_the_cli_run_of_an_unconverged_update_exits_3_and_keeps_its_log(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text(CASE2.read_text().replace("duration: 400.0", "duration: 2.0"))
    log = tmp_path / "run.h5"
    r = invoke_cli("run", str(path), "-o", str(log), "--set", f"sampling.period={PERIOD}",
                   "--set", "sampling.discretisation=backward_euler", "--set", "sampling.newton_iterations=1")
    assert r.returncode == 3, r.stderr
    assert "the implicit update did not converge at t = " in r.stderr
    assert read_log(log).reason == "solver_not_converged"


def test_old_scenarios_with_newton_iterations_still_load():
    sc = case2("sampling.period=0.05", "sampling.discretisation=backward_euler", "sampling.newton_iterations=8")
    assert sc.sampling.newton_iterations == 8 and sc.sampling.newton_tolerance == 1e-10


# ---------------------------------------------------------------------------------------------
# An independent solve: each NESO channel's implicit equation is a scalar monotone one


def bisect(phi, lo: float, hi: float) -> float:
    """The root of an increasing phi in [lo, hi] (phi(lo) < 0 < phi(hi)), to the last bit."""
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if phi(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


def channel_solve(f, x: np.ndarray, i: int, j: int, T: float) -> tuple[float, float]:
    """Backward Euler of one NESO channel: the output estimate x_i and disturbance estimate x_j (controller
    indices) with x_j' = -g k tanh(g kth (x_i - y)) depending on x_i alone and x_i' on (x_i, x_j) alone:
    x_j+ = x_j + T f_j(x_i+) substituted into x_i+ = x_i + T f_i(x_i+, x_j+) leaves one equation in x_i+,
    increasing (1 + T g k11 plus T^2 g^2 k12 kth sech^2 > 0), solved by bisection: no Jacobian, no Newton."""

    def at(xi: float) -> tuple[float, np.ndarray]:
        y = x.copy()
        y[i] = xi
        y[j] = x[j] + T * f(y)[j]  # f_j depends on x_i alone
        return y[j], y

    def phi(xi: float) -> float:
        _, y = at(xi)
        return xi - x[i] - T * f(y)[i]

    width = 1.0
    while phi(x[i] - width) >= 0 or phi(x[i] + width) <= 0:
        width *= 2.0
    root = bisect(phi, x[i] - width, x[i] + width)
    return root, at(root)[0]


def test_the_per_channel_monotone_solve_agrees_with_the_generic_solver():
    r = sampled(duration=6.0)
    assert r.ok, r.message
    loop = ClosedLoop(case2(f"sampling.period={PERIOD}", duration=6.0))
    X = logged_states(r, loop)
    names = loop.state_names[N_PLANT:]
    channels = [(names.index("x11_hat"), names.index("d1_hat")), (names.index("x21_hat"), names.index("d2_hat"))]
    jumps = 0
    for k in range(len(r.time) - 1):
        t = r.time[k]
        piece = loop.trajectory.piece_index(t)

        def f(xc: np.ndarray, k_row=X[k], t=t, piece=piece) -> np.ndarray:
            return loop.rhs(t, np.concatenate([k_row[:N_PLANT], xc]), piece)[N_PLANT:]

        for i, j in channels:
            xi, xj = channel_solve(f, X[k, N_PLANT:], i, j, PERIOD)
            assert X[k + 1, N_PLANT + i] == pytest.approx(xi, rel=1e-9, abs=1e-9)
            assert X[k + 1, N_PLANT + j] == pytest.approx(xj, rel=1e-9, abs=1e-7)
            jumps += abs(X[k + 1, N_PLANT + j] - X[k, N_PLANT + j]) > 1.0
    assert jumps > 0  # the estimates moved: a real check, not a fixed point


# ---------------------------------------------------------------------------------------------
# The compiled kernel and its pure-Python reference, on the NESO


def test_the_pure_python_reference_of_the_sampled_kernel_solves_as_the_compiled_one():
    compiled = sampled(duration=1.0)
    python = sampled("integrator.compiled=false", duration=1.0)
    assert compiled.stats["compiled"] and not python.stats["compiled"]
    for name in ("controller/d1_hat", "controller/x11_hat", "controller/d2_hat", "plant/x", "plant/psi"):
        np.testing.assert_allclose(python[name], compiled[name], rtol=1e-9, atol=1e-9)
    for key in ("implicit_steps", "newton_iterations_max"):
        assert python.stats["sampling"][key] == compiled.stats["sampling"][key]


# ---------------------------------------------------------------------------------------------
# A property: a successful run accepted no unconverged implicit step


@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(case=st.sampled_from(["paper_case2", "remus_case2"]),
       controller=st.sampled_from(["neso_backstepping", "no_neso", "los_pid"]),
       rate=st.sampled_from([5, 10, 20, 40, 100]), g=st.floats(1.5, 60.0))
def test_every_step_of_a_successful_run_solves_its_implicit_equation(case, controller, rate, g):
    period = 1.0 / rate
    gains = [f"controller.gains.g={g:.6g}"] if controller == "neso_backstepping" else []
    sc = case2(f"sampling.period={period}", "sampling.discretisation=backward_euler", f"logging.interval={period}",
               *gains, duration=40 * period, case=SCENARIOS / f"{case}.yaml").with_controller(controller)
    r = auvctl.simulate(sc)
    assert r.reason is not Reason.EXCEPTION, r.message  # a failed run is allowed: the property is about successes
    if not r.ok:
        return
    loop = ClosedLoop(sc)
    X = logged_states(r, loop)
    assert r.stats["sampling"]["implicit_steps"] == len(r.time) - 1
    worst = 0.0
    for k in range(len(r.time) - 1):  # r = x+ - x - T f(x+, y_k): recomputed from the log, outside the kernel
        y = np.concatenate([X[k, :N_PLANT], X[k + 1, N_PLANT:]])
        f = loop.rhs(r.time[k], y, loop.trajectory.piece_index(r.time[k]))[N_PLANT:]
        residual = X[k + 1, N_PLANT:] - X[k, N_PLANT:] - period * f
        worst = max(worst, float(np.max(np.abs(residual) / (1.0 + np.abs(X[k, N_PLANT:])))))
    assert worst < 1e-7


# ---------------------------------------------------------------------------------------------
# What a sampled controller sees: the reading held, the command computed once per sample and held


def test_the_plant_sees_the_same_held_command_under_every_discretisation():
    runs = {d: auvctl.simulate(case2(f"sampling.period={PERIOD}", f"sampling.discretisation={d}",
                                     f"logging.interval={PERIOD}", duration=4 * PERIOD))
            for d in ("euler", "backward_euler", "zoh")}
    assert all(len(r.time) == 5 for r in runs.values())  # (forward Euler's is then failed as unstable_sampling)
    d1 = {d: r["controller/d1_hat"][1] for d, r in runs.items()}
    assert len({round(v, 6) for v in d1.values()}) == 3  # the controller's update differs...
    for name in ("plant/x", "plant/y", "plant/psi", "plant/u", "plant/T", "plant/tau_r"):  # ...the plant's interval not
        assert runs["euler"][name][1] == runs["backward_euler"][name][1] == runs["zoh"][name][1], name
    for d, r in runs.items():  # the logged command of a sample is that of the states before their update
        assert r["inputs/tau1"][0] == runs["euler"]["inputs/tau1"][0], d


# ---------------------------------------------------------------------------------------------
# zoh on a saturating observer: exact for the linearisation, not for the tanh outside its linear band


class TanhGains(ControllerGains):
    b: float = Field(20.0, gt=0, description="correction gain [(m/s)/s]")
    s: float = Field(100.0, gt=0, description="tanh slope [s/m]")


def tanh_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    cmd[0] = 2.0
    cmd[1] = 0.0
    for i in range(sig.shape[0]):
        sig[i] = 0.0
    dxc[0] = -kp[0] * math.tanh(kp[1] * (xc[0] - xp[3]))  # x' = -b tanh(s (x - u)): the NESO's correction


def tanh_initial_state(t, xp, ref, vp, ap, gp, kp):
    return np.array([xp[3] + 0.05])  # e0 = 0.05 m/s: s e0 = 5, deep in the saturated part


TANH = ControllerSpec(name="test_tanh_observer", description="x' = -b tanh(s (x - u)) (tests)", version="0",
                      gains=TanhGains, options=ControllerOptions, states=("x_obs",), state_units=("m/s",),
                      signals=SMC.signals, signal_units=SMC.signal_units, rhs=tanh_rhs,
                      initial_state=tanh_initial_state, shared=SMC.shared)


def exact_error(e0: float, b: float, s: float, T: float) -> float:
    """e(T) of e' = -b tanh(s e), e(0) = e0 (u held): sinh(s e) decays as e^(-b s t)."""
    return math.asinh(math.sinh(s * e0) * math.exp(-b * s * T)) / s


@pytest.mark.parametrize("T, faithful", [(1e-4, True), (0.05, False)])
def test_zoh_of_a_saturating_observer_is_faithful_only_while_the_error_stays_in_the_linear_band(T, faithful):
    with temporary(TANH):
        runs = {d: auvctl.simulate(case2("controller.name=test_tanh_observer", "controller.gains=null",
                                         "controller.options=null", f"sampling.period={T}",
                                         f"sampling.discretisation={d}", f"logging.interval={T}",
                                         "integrator.compiled=false", duration=2 * T))
                for d in ("zoh", "backward_euler")}
    b, s = 20.0, 100.0
    e = {d: r["controller/x_obs"][1] - r["plant/u"][0] for d, r in runs.items()}
    exact = exact_error(0.05, b, s, T)
    if faithful:  # b s T = 0.2: the error stays saturated over the step, the linearisation holds
        assert e["zoh"] == pytest.approx(exact, rel=1e-3)
    else:  # b s T = 100: the exact error decays to ~0 within the step; zoh integrates the saturated slope
        assert abs(exact) < 1e-6
        a = -b * s / math.cosh(5.0) ** 2  # the linearisation at e0: tanh's slope there is 1.8e-4 of its slope at 0
        assert e["zoh"] == pytest.approx(0.05 + math.expm1(T * a) / a * (-b * math.tanh(5.0)), rel=1e-6)
        assert e["zoh"] < -0.9  # overshot past the root by 19 e0
        assert 0 < e["backward_euler"] < 1e-3  # the implicit update lands on the right side, near the root


# ---------------------------------------------------------------------------------------------
# scipy's Radau and BDF: a failed solver is a failed run


@pytest.mark.parametrize("method", ["radau", "bdf"])
def test_a_scipy_solver_that_fails_fails_the_run_with_its_message(method):
    def blow_up(t, y, k):
        return y * y  # y(t) = 1/(1 - t): the step size collapses before t = 1

    t_log = np.linspace(0.0, 2.0, 21)
    X_log = np.full((21, 1), np.nan)
    segment = Segment(0.0, 2.0, 0, np.arange(21))
    out, stored = integrate_scipy(blow_up, np.array([1.0]), [segment], t_log, X_log, method, 1e-6, 1e-8, None)
    assert out.status is Status.FAILED and out.reason in (Reason.STEP_SIZE, Reason.NONFINITE), out.message
    assert out.failure_time is not None and 0.9 < out.failure_time < 1.001
    assert stored <= 11 and np.all(np.isfinite(X_log[:stored]))  # up to t = 1, where the solver stopped


# ---------------------------------------------------------------------------------------------
# The Rosenbrock kernel's step-size floor: a step no size can make accurate fails the run


class NoiseGains(ControllerGains):
    amplitude: float = Field(1e9, description="[m/s]")


def noise_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    cmd[0] = 2.0
    cmd[1] = 0.0
    for i in range(sig.shape[0]):
        sig[i] = 0.0
    dxc[0] = kp[0] * math.sin(1e15 * t)  # changes by 1e3 rad between stages even 1e-12 s apart: no accurate step


def noise_initial_state(t, xp, ref, vp, ap, gp, kp):
    return np.array([0.0])


NOISE = ControllerSpec(name="test_noise", description="x' = A sin(1e15 t) (tests)", version="0", gains=NoiseGains,
                       options=ControllerOptions, states=("x_n",), state_units=("m",), signals=SMC.signals,
                       signal_units=SMC.signal_units, rhs=noise_rhs, initial_state=noise_initial_state,
                       shared=SMC.shared)


def test_a_step_no_size_makes_accurate_fails_the_run_at_the_step_size_floor():
    with temporary(NOISE):  # the kernel's pure-Python reference (the same source; compiling a test pair costs 8 s)
        r = auvctl.simulate(case2("controller.name=test_noise", "controller.gains=null", "controller.options=null",
                                  "integrator.method=rosenbrock", "integrator.compiled=false", duration=1.0))
    assert (r.status, r.reason) == (Status.FAILED, Reason.STEP_SIZE), r.message
    assert r.failure_time < 1e-6 and ("step size collapsed" in r.message or "step size" in r.message)
