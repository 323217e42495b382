"""The sampled controller's discretisations (``sampling.discretisation``, auvctl/engine/kernels/sampled.py):
each against a hand-stepped update (a linear first-order observer in closed form, the paper's
controller against a numpy/scipy reference step), converging to the continuous controller as the
period shrinks, and the pre-run stability report of each."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
import scipy.linalg
from pydantic import Field

import auvctl
from auvctl.config.scenario import SamplingSpec
from auvctl.controllers import ControllerSpec, temporary
from auvctl.controllers.base import ControllerGains, ControllerOptions
from auvctl.controllers.smc import SMC
from auvctl.core.errors import ScenarioErrors
from auvctl.engine.closed_loop import N_PLANT
from auvctl.engine.kernels.expm import expm
from auvctl.engine.kernels.sampled import DISCRETISATIONS, fd_step
from auvctl.engine.loop import ClosedLoop
from auvctl.physics.lumped import PLANT_STATES
from auvctl.simulation import sampling_stability
from tests.paths import SCENARIOS

CASE2 = SCENARIOS / "paper_case2.yaml"
U = PLANT_STATES.index("u")


def case2(*overrides: str, duration: float = 20.0):
    return auvctl.load_scenario(CASE2, [f"duration={duration}", *overrides])


# ---------------------------------------------------------------------------------------------
# A linear first-order observer x' = -a x + b u (u the measured surge speed): every update in closed form


class LinearGains(ControllerGains):
    a: float = Field(4.0, gt=0, description="observer pole [1/s]")
    b: float = Field(0.5, description="input gain [1/s]")


def linear_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    cmd[0] = 2.0  # a constant thrust: the plant's u changes over the run
    cmd[1] = 0.0
    for i in range(sig.shape[0]):
        sig[i] = 0.0
    dxc[0] = -kp[0] * xc[0] + kp[1] * xp[3]


def linear_initial_state(t, xp, ref, vp, ap, gp, kp):
    return np.array([1.5])


LINEAR = ControllerSpec(name="test_linear_observer", description="x' = -a x + b u (tests)", version="0",
                        gains=LinearGains, options=ControllerOptions, states=("x_obs",), state_units=("m/s",),
                        signals=SMC.signals, signal_units=SMC.signal_units, rhs=linear_rhs,
                        initial_state=linear_initial_state, shared=SMC.shared)
A, B = 4.0, 0.5
RTOL = 1e-8  # zoh's A is a forward difference: rounding leaves ~1e-9 relative in it (backward Euler's Newton
# converges past it: its solution does not depend on the Jacobian)


@pytest.fixture
def linear_observer():
    with temporary(LINEAR):
        yield


def linear_run(discretisation: str, period: float, *overrides: str):
    sc = case2("controller.name=test_linear_observer", "controller.gains=null", "controller.options=null",
               f"sampling.period={period}", f"sampling.discretisation={discretisation}",
               f"logging.interval={period}", *overrides, duration=40 * period)
    r = auvctl.simulate(sc)
    assert r.ok, r.message
    return r


def hand_step(discretisation: str, x: np.ndarray, u: np.ndarray, T: float) -> np.ndarray:
    """x_k+1 from x_k and the reading u_k held over the period, in closed form."""
    if discretisation == "euler":
        return x + T * (-A * x + B * u)
    if discretisation == "backward_euler":
        return (x + T * B * u) / (1.0 + T * A)
    if discretisation == "zoh":
        return math.exp(-A * T) * x + (1.0 - math.exp(-A * T)) * B * u / A
    raise ValueError(discretisation)


@pytest.mark.parametrize("discretisation", sorted(DISCRETISATIONS))
@pytest.mark.parametrize("period", [0.05, 0.4])  # a T = 0.2 and 1.6 (forward Euler: smooth, then oscillating)
def test_a_linear_observer_steps_as_by_hand(discretisation, period, linear_observer):
    r = linear_run(discretisation, period, "sampling.substeps=1")
    x, u = r["controller/x_obs"], r["plant/u"]
    assert np.ptp(u) > 0.05  # the reading changes from sample to sample
    np.testing.assert_allclose(x[1:], hand_step(discretisation, x[:-1], u[:-1], period), rtol=RTOL, atol=1e-12)
    assert x[0] == 1.5


@pytest.mark.parametrize("discretisation", sorted(DISCRETISATIONS))
def test_substeps_step_the_held_reading_several_times(discretisation, linear_observer):
    r = linear_run(discretisation, 0.2, "sampling.substeps=4")
    x, u = r["controller/x_obs"], r["plant/u"]
    expected = x[:-1]
    for _ in range(4):
        expected = hand_step(discretisation, expected, u[:-1], 0.05)
    np.testing.assert_allclose(x[1:], expected, rtol=RTOL, atol=1e-12)


@pytest.mark.parametrize("discretisation", ["backward_euler", "zoh"])
def test_the_pure_python_reference_steps_as_the_compiled_kernel(discretisation, linear_observer):
    compiled = linear_run(discretisation, 0.1)
    python = linear_run(discretisation, 0.1, "integrator.compiled=false")
    assert compiled.stats["compiled"] and not python.stats["compiled"]
    np.testing.assert_allclose(python["controller/x_obs"], compiled["controller/x_obs"], rtol=1e-13)
    np.testing.assert_allclose(python["plant/x"], compiled["plant/x"], rtol=1e-13)


def test_an_unknown_discretisation_is_refused():
    with pytest.raises(ScenarioErrors, match=r"sampling.discretisation"):
        case2("sampling.period=0.01", "sampling.discretisation=tustin")
    assert SamplingSpec().discretisation == "euler" and SamplingSpec().newton_iterations == 50


# ---------------------------------------------------------------------------------------------
# The paper's controller: one step against a numpy/scipy reference


def first_step(discretisation: str, period: float) -> tuple[np.ndarray, np.ndarray, Callable]:
    """(x0, the kernel's controller states at t = period, f: the controller's derivative at t = 0, plant held)."""
    sc = case2(f"sampling.period={period}", f"sampling.discretisation={discretisation}",
               f"logging.interval={period}", duration=2 * period)
    loop = ClosedLoop(sc)
    x0 = loop.initial_state()
    k = loop.trajectory.piece_index(0.0)

    def f(xc: np.ndarray) -> np.ndarray:
        return loop.rhs(0.0, np.concatenate([x0[:N_PLANT], xc]), k)[N_PLANT:]

    r = auvctl.simulate(sc)
    assert r.ok, r.message
    names = [f"controller/{n}" for n in loop.state_names[N_PLANT:]]
    return x0[N_PLANT:], np.array([r[n][1] for n in names]), f


def fd_jacobian(f, x: np.ndarray) -> np.ndarray:
    """df/dx by the kernel's forward differences."""
    f0 = f(x)
    J = np.empty((len(x), len(x)))
    for j in range(len(x)):
        xj = x.copy()
        dj = fd_step(x[j])
        xj[j] += dj
        J[:, j] = (f(xj) - f0) / dj
    return J


@pytest.mark.parametrize("period", [1e-3, 0.05])
def test_backward_euler_step_of_the_neso_solves_the_implicit_equation(period):
    x0, x1, f = first_step("backward_euler", period)
    y = x0.copy()  # the reference: Newton to convergence on y - x0 - T f(y) = 0
    for _ in range(60):
        residual = y - x0 - period * f(y)
        y = y - np.linalg.solve(np.eye(len(y)) - period * fd_jacobian(f, y), residual)
    assert np.max(np.abs(y - x0 - period * f(y))) < 1e-9 * (1 + np.max(np.abs(y)))
    np.testing.assert_allclose(x1, y, rtol=1e-8, atol=1e-8)
    assert np.max(np.abs(x1 - x0)) > 1e-3  # the step moved the observer


@pytest.mark.parametrize("period", [1e-3, 0.05])
def test_zoh_step_of_the_neso_is_the_exponential_euler_step(period):
    x0, x1, f = first_step("zoh", period)
    n = len(x0)
    Z = period * fd_jacobian(f, x0)  # phi1(Z) = Z^-1 (e^Z - I): the upper right block of e^[[Z, I], [0, 0]]
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n] = Z
    big[:n, n:] = np.eye(n)
    phi1 = scipy.linalg.expm(big)[:n, n:]
    expected = x0 + period * phi1 @ f(x0)
    np.testing.assert_allclose(x1, expected, rtol=1e-8, atol=1e-8 * np.max(np.abs(expected)))


def test_the_pade_exponential_agrees_with_scipy():
    rng = np.random.default_rng(4)
    for a in [rng.normal(size=(5, 5)), 30 * rng.normal(size=(16, 16)) - 200 * np.eye(16), np.diag([-4e6, -1.0, 0.0]),
              np.array([[-200.0, 200.0], [-3.2e6, 0.0]]), np.zeros((1, 1))]:
        n = a.shape[0]
        out, power, num, den = (np.empty((n, n)) for _ in range(4))
        expm(a.copy(), out, power, num, den, np.empty(n, dtype=np.int64), np.empty(n))
        ref = scipy.linalg.expm(a)
        squarings = max(0, math.ceil(math.log2(max(np.max(np.sum(np.abs(a), axis=1)), 1e-300) / 0.5)))
        tol = 4 * n * np.finfo(float).eps * 2**squarings  # each squaring doubles the rounding error
        assert np.max(np.abs(out - ref)) <= tol * max(1.0, np.max(np.abs(ref)))


def test_a_non_finite_matrix_gives_a_nan_exponential():
    a = np.array([[np.inf, 0.0], [0.0, 1.0]])
    out = np.zeros((2, 2))
    expm(a, out, np.empty((2, 2)), np.empty((2, 2)), np.empty((2, 2)), np.empty(2, dtype=np.int64), np.empty(2))
    assert np.all(np.isnan(out))


# ---------------------------------------------------------------------------------------------
# Convergence to the continuous controller as the period shrinks (Case 2, first 2 s)


@pytest.fixture(scope="module")
def continuous():
    return auvctl.simulate(case2("integrator.rtol=1e-10", "integrator.atol=1e-12", duration=2.0))


def gap(discretisation: str, period: float, continuous) -> tuple[float, float]:
    """Largest differences from the continuous run: in errors/pos_err [m] and in the estimate d1_hat [N]."""
    r = auvctl.simulate(case2(f"sampling.period={period}", f"sampling.discretisation={discretisation}",
                              duration=2.0))
    assert r.ok and r.stats["sampling"]["stable"], r.message
    return (float(np.max(np.abs(r["errors/pos_err"] - continuous["errors/pos_err"]))),
            float(np.max(np.abs(r["controller/d1_hat"] - continuous["controller/d1_hat"]))))


@pytest.mark.parametrize("discretisation", ["euler", "backward_euler"])
def test_euler_and_backward_euler_converge_at_first_order(discretisation, continuous):
    # observed over 5 s: ratios 2.00-2.01 (euler), 1.91-2.01 (backward_euler) per halving; backward Euler's
    # errors are ~30x forward Euler's: its reading is held at the interval's start while its states are
    # evaluated at the end, a lag of T times the observer gain g k11 = 4000 1/s
    gaps = [gap(discretisation, period, continuous) for period in (2e-4, 1e-4, 5e-5)]
    for coarse, fine in zip(gaps, gaps[1:], strict=False):
        assert 1.7 < coarse[0] / fine[0] < 2.3 and 1.7 < coarse[1] / fine[1] < 2.3
    assert gaps[-1][0] < 1e-3  # [m]


def test_zoh_converges_as_the_period_shrinks(continuous):
    # observed: pos_err gaps 1.69e-3, 1.30e-3, 5.09e-4, 4.65e-5 m, orders 0.38, 1.35, 3.45 per halving (not yet
    # asymptotic: the linearisation is unfaithful while the tanh stays saturated over a step), 1.73 on average
    gaps = [gap("zoh", period, continuous) for period in (4e-4, 2e-4, 1e-4, 5e-5)]
    assert all(a[0] > b[0] and a[1] > b[1] for a, b in zip(gaps, gaps[1:], strict=False))
    assert math.log2(gaps[0][0] / gaps[-1][0]) / 3 > 1.0  # at least first order on average, as the hold of the reading
    assert gaps[-1][0] < 1e-4  # [m]


# ---------------------------------------------------------------------------------------------
# The pre-run stability report of each discretisation


def test_backward_euler_and_zoh_of_the_stable_observer_are_stable_at_any_period():
    loop = ClosedLoop(case2())
    x0 = loop.initial_state()
    for step in (1e-4, 0.01, 0.1):
        euler = sampling_stability(loop, x0, step, "euler")
        implicit = sampling_stability(loop, x0, step, "backward_euler")
        zoh = sampling_stability(loop, x0, step, "zoh")
        assert euler["largest_stable_step"] == pytest.approx(3.13e-4, rel=0.01)
        assert euler["stable"] is (step < 3.13e-4)
        assert implicit["stable"] and zoh["stable"]
        assert implicit["largest_stable_step"] == math.inf and zoh["largest_stable_step"] == math.inf
        # the radius is that of the slowest mode: lambda ~ -0.1/s gives 1/(1 + 0.1 T) and e^(-0.1 T)
        assert zoh["radius"] < implicit["radius"] < 1.0


def test_the_radius_per_discretisation_by_hand(linear_observer):
    loop = ClosedLoop(case2("controller.name=test_linear_observer", "controller.gains=null",
                            "controller.options=null"))
    x0 = loop.initial_state()
    T = 0.8  # a T = 3.2: forward Euler unstable (|1 - 3.2| = 2.2)
    assert sampling_stability(loop, x0, T, "euler")["radius"] == pytest.approx(abs(1 - A * T), rel=1e-6)
    assert sampling_stability(loop, x0, T, "euler")["largest_stable_step"] == pytest.approx(2 / A, rel=1e-6)
    assert sampling_stability(loop, x0, T, "backward_euler")["radius"] == pytest.approx(1 / (1 + A * T), rel=1e-6)
    assert sampling_stability(loop, x0, T, "zoh")["radius"] == pytest.approx(math.exp(-A * T), rel=1e-6)
    with pytest.raises(ValueError, match="unknown sampling discretisation 'tustin'"):
        sampling_stability(loop, x0, T, "tustin")


def test_an_unstable_euler_rate_is_reported_and_the_implicit_one_runs(linear_observer):
    bad = auvctl.simulate(case2("controller.name=test_linear_observer", "controller.gains=null",
                                "controller.options=null", "sampling.period=0.8", "logging.interval=0.8",
                                duration=8.0))
    assert bad.reason == "unstable_sampling" and "euler step 0.8 s" in bad.message
    assert "stable below 0.5 s" in bad.message
    r = linear_run("backward_euler", 0.8)
    assert r.stats["sampling"]["discretisation"] == "backward_euler" and r.stats["sampling"]["stable"]
    assert r.stats["sampling"]["newton_iterations"] == 50
