"""The Rosenbrock kernel's step and dense output (auvctl.engine.kernels.rosenbrock): the step against the
tableau as printed, and what the log samples inside a step are. Oracles: the tableau written out, the method's
own weights at theta = 1, the exact solutions of a smooth and a stiff scalar equation, and a tight-tolerance run
of Case 2."""

import math

import numpy as np
import pytest

import auvctl
from auvctl.engine.kernels import rosenbrock as ros
from auvctl.engine.kernels import stats as st
from auvctl.engine.pattern_lu import pattern_lu
from auvctl.engine.sparsity import elimination
from tests.paths import SCENARIOS

GAMMA_MATRIX = np.array([[ros.GAMMA, 0.0, 0.0, 0.0], [ros.G21, ros.GAMMA, 0.0, 0.0],
                         [ros.G31, ros.G32, ros.GAMMA, 0.0], [ros.G41, ros.G42, ros.G43, ros.GAMMA]])


def tableau_step(f, J: np.ndarray, ft: np.ndarray, t: float, y: np.ndarray, h: float) -> np.ndarray:
    """One ROS34PW2 step of y' = f(t, y) (a vector) written out from the method's tableau as Rang & Angermann
    print it, with its products by J: (I - h gamma J) k_i = h f(t + alpha_i h, y + sum_j a_ij k_j)
    + h J sum_j gamma_ij k_j + h^2 gamma_i f_t. Its four stages k_i (the step's result is y + sum b_i k_i)."""
    w = np.eye(len(y)) - h * ros.GAMMA * J
    k1 = np.linalg.solve(w, h * f(t, y) + h * h * ros.GAMMA * ft)
    k2 = np.linalg.solve(w, h * f(t + ros.C2 * h, y + ros.A21 * k1) + h * J @ (ros.G21 * k1) + h * h * ros.GS2 * ft)
    k3 = np.linalg.solve(w, h * f(t + ros.C3 * h, y + ros.A31 * k1 + ros.A32 * k2)
                         + h * J @ (ros.G31 * k1 + ros.G32 * k2) + h * h * ros.GS3 * ft)
    k4 = np.linalg.solve(w, h * f(t + h, y + k3) + h * J @ (ros.G41 * k1 + ros.G42 * k2 + ros.G43 * k3))
    return np.array([k1, k2, k3, k4])


def step(f, dfdy, dfdt, t: float, y: float, h: float) -> np.ndarray:
    """``tableau_step`` of a scalar equation (exact Jacobian and time derivative)."""
    return tableau_step(lambda t, z: np.array([f(t, z[0])]), np.array([[dfdy(t, y)]]), np.array([dfdt(t, y)]), t,
                        np.array([y]), h)


def dense(y: float, ks: np.ndarray, theta: float) -> float:
    """The kernel's dense output from the tableau's stages k (it takes u = Gamma k)."""
    out = np.empty(1)
    ros.dense_output(np.array([y]), GAMMA_MATRIX @ ks, theta, out)
    return float(out[0])


@pytest.mark.parametrize(("structured", "compiled"), [(False, False), (True, False), (True, True)])
def test_the_kernels_step_is_the_tableaus(structured, compiled):
    """``ros_step`` (stages u = Gamma k, no product with J) against the tableau written out (``tableau_step``), on a
    nonlinear, time-dependent system with a Jacobian that is not its own (a W-method's J is any matrix): the same
    step, its error estimate sum (b_i - b_hat_i) k_i weighed as the kernel does, to rounding. ``structured``: J
    sparse, its LU on its pattern's symbolic LU (``sparsity.elimination``; ``compiled``: its straight-line code,
    ``auvctl.engine.pattern_lu``), not pivoted."""
    rng = np.random.default_rng(5)
    n = 5
    a = rng.normal(size=(n, n)) - 30.0 * np.eye(n)

    def f(t, z):
        return a @ z + np.sin(z) * math.cos(t) + t

    J, ft = a + 0.1 * rng.normal(size=(n, n)), rng.normal(size=n)
    P = np.ones((n, n), dtype=bool)
    if structured:
        P = (rng.random((n, n)) < 0.4) | np.eye(n, dtype=bool)
        J = np.where(P, J, 0.0)
    x, h, t = rng.normal(size=n), 0.05, 0.3
    ks = tableau_step(f, J, ft, t, x, h)
    expected = x + np.array([ros.B1, ros.B2, ros.B3, ros.B4]) @ ks
    estimate = np.array([ros.E1, ros.E2, ros.E3, ros.E4]) @ ks

    def rhs(t, z, piece, params, work, out):
        out[:] = f(t, z)

    W, piv, lu = np.empty((n, n)), np.zeros(n, dtype=np.int64), pattern_lu(elimination(P), compiled)
    kind = ros.lu_matrix(J, h, W, piv, lu.factor)
    assert kind == (ros.SPARSE if structured else ros.PIVOTED)
    us, xn, tol = np.empty((4, n)), np.empty(n), np.full(n, 1e-3)
    err = ros.ros_step(rhs, t, x, h, f(t, x), ft, W, piv, kind == ros.SPARSE, lu.solve, us, np.empty(n),
                       np.empty(n), xn, tol, tol, 0, None, None)
    np.testing.assert_allclose(xn, expected, rtol=0, atol=1e-14)
    np.testing.assert_allclose(us, GAMMA_MATRIX @ ks, rtol=0, atol=1e-14)
    scale = tol + tol * np.maximum(np.abs(x), np.abs(expected))
    assert err == pytest.approx(math.sqrt(np.mean((estimate / scale) ** 2)), rel=1e-12)


def test_dense_output_ends_on_the_step():
    """At theta = 1 the weights are the method's b_i, at theta = 0 they vanish."""
    b = [sum(row) for row in ros.dense_coefficients()]
    assert b == pytest.approx([ros.B1, ros.B2, ros.B3, ros.B4], abs=1e-14)
    ks = np.arange(8.0).reshape(4, 2)
    out = np.empty(2)
    ros.dense_output(np.array([1.0, -2.0]), ks, 0.0, out)
    assert out.tolist() == [1.0, -2.0]
    ros.dense_output(np.array([1.0, -2.0]), GAMMA_MATRIX @ ks, 1.0, out)  # the step's own end
    np.testing.assert_allclose(out, np.array([1.0, -2.0]) + np.array([ros.B1, ros.B2, ros.B3, ros.B4]) @ ks,
                               rtol=0, atol=1e-13)


@pytest.mark.parametrize("theta", [0.25, 0.5, 0.8])
def test_dense_output_is_third_order_inside_the_step(theta):
    """y' = y^2 + t from y(0) = 0.5 (no closed form needed: the reference is the same equation stepped
    finely with RK4): the error at t = theta h falls like h^4 (local error of a third-order interpolant)."""
    f, dfdy, dfdt = (lambda t, y: y * y + t), (lambda t, y: 2.0 * y), (lambda t, y: 1.0)

    def exact(t_end: float) -> float:
        n, y, t = 2000, 0.5, 0.0
        h = t_end / n
        for _ in range(n):
            a = f(t, y)
            b = f(t + h / 2, y + h / 2 * a)
            c = f(t + h / 2, y + h / 2 * b)
            d = f(t + h, y + h * c)
            y, t = y + h / 6 * (a + 2 * b + 2 * c + d), t + h
        return y

    errors = [abs(dense(0.5, step(f, dfdy, dfdt, 0.0, 0.5, h), theta) - exact(theta * h)) for h in (0.1, 0.05)]
    assert errors[0] / errors[1] > 12.0  # 16 in the limit; a second-order interpolant would give 8


def test_dense_output_stays_bounded_on_a_stiff_state():
    """y' = lambda (y - cos t) - sin t, lambda = -1e4, from y(0) = 1 + delta: the deviation decays within
    1e-4 s, a step of 0.1 s (h lambda = -1000) jumps over it. Inside the step the dense output stays within
    about delta of cos t; an interpolant through the end slopes would be off by ~theta h |lambda| delta = 50 delta."""
    lam, delta, h = -1e4, 1e-3, 0.1

    def f(t: float, y: float) -> float:
        return lam * (y - math.cos(t)) - math.sin(t)

    ks = step(f, lambda t, y: lam, lambda t, y: lam * math.sin(t) - math.cos(t), 0.0, 1.0 + delta, h)
    for theta in (0.1, 0.3, 0.5, 0.7, 0.9):
        assert abs(dense(1.0 + delta, ks, theta) - math.cos(theta * h)) < 2.0 * delta, theta


def test_log_inside_steps_is_as_accurate_as_the_steps():
    """Case 2's first 60 s (a velocity jump at 50 s) at rtol = atol = 1e-4 with a 20 Hz log, nearly every sample
    inside a step, against the same run at rtol = 1e-10: every plant and controller state within a few tolerance
    units of the reference (measured: at most 12.3, either Jacobian), except in the 1.5 s after the jump, where
    the steps' own global error, not controlled per step, dominates (the command filters' rates: 9 units on the
    differenced Jacobian, 60 on the exact one, 64 on either at 1e-6). A dense output that lost its orders (the
    step's ends interpolated linearly) is 117 units off before the jump."""
    def run(tol: float):
        sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", [
            "duration=60", f"integrator.rtol={tol}", f"integrator.atol={tol}"])
        return auvctl.simulate(sc)

    loose, tight = run(1e-4), run(1e-10)
    assert loose.ok and tight.ok and loose.stats["n_steps"] < len(loose.time) / 2  # most samples inside steps
    states = [("plant", name) for name in tight.signals["plant"]] + [
        ("controller", name) for name in auvctl.get_controller("neso_backstepping").states]
    after_jump = (tight.time >= 50.0) & (tight.time <= 51.5)
    for group, name in states:
        ref = tight.signals[group][name]
        units = np.abs(loose.signals[group][name] - ref) / (1e-4 * (1.0 + np.abs(ref)))
        assert np.max(units[~after_jump]) < 30.0, f"{group}/{name}"
        assert np.max(units[after_jump]) < 100.0, f"{group}/{name}"


# ---------------------------------------------------------------------------------------------
# The Jacobian kept across steps (issue 27): a W-method's order holds for any matrix in I - h gamma W


def scalar_run(f, t_end: float, y0: float, jacobian_age: int, hold_growth: float, quota: int = 1 << 20,
               tol: float = 1e-6, interval: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
    """The uncompiled kernel on a scalar y' = f(t, y) over one segment [0, t_end], its end sampled (its Jacobian
    differenced, dense 'pattern': one group, one row): (y at t_end, the stats), in calls of at most ``quota``
    steps."""
    def rhs(t, x, piece, params, work, out):
        out[0] = f(t, x[0])

    x, stats = np.array([y0]), np.zeros(st.N_STATS)
    one, ptr = np.array([0]), np.array([0, 1])
    t_log, X_log = np.array([0.0, t_end]), np.full((2, 1), np.nan)
    lu = pattern_lu(elimination(np.ones((1, 1), dtype=bool)), compiled=False)
    args = (rhs, None, x, np.array([0.0]), np.array([t_end]), np.array([0]), np.array([0]), np.array([2]),
            np.array([tol]), np.array([tol]), np.inf, jacobian_age, interval, hold_growth, np.zeros((1, 1)),
            np.zeros(1), np.zeros((1, 1)), np.zeros(1, dtype=np.int64), one, ptr, ptr, one, False, None,
            lu.factor, lu.solve, t_log, X_log, None, None, stats)
    while not stats[st.DONE] and stats[st.STATUS] == st.OK:
        ros.ros_run(*args, quota)
    return X_log[1], stats


def test_a_step_rejected_on_a_kept_jacobian_is_retried_on_a_new_one_and_stays_stable():
    """y' = -lambda(t) (y - cos t), lambda rising from 1 to 1e5 around t = 1 (a logistic of width 0.01 s):
    from there y is pinned to cos t within |sin t| / lambda. A Jacobian kept from before the rise (-1) makes
    a stiff step blow up; the rejected step's retry on a new Jacobian is L-stable, so the run ends on cos 5
    in a few hundred steps (kept for 1000 steps, the old one would need steps of 1e-5 s), on fewer Jacobians
    than a new one every step."""
    def f(t, y):
        return -(1.0 + (1e5 - 1.0) / (1.0 + math.exp(-(t - 1.0) / 0.01))) * (y - math.cos(t))

    y, stats = scalar_run(f, 5.0, 0.0, jacobian_age=1000, hold_growth=1.0)
    _, fresh = scalar_run(f, 5.0, 0.0, jacobian_age=1, hold_growth=1.0)
    assert stats[st.STATUS] == st.OK and y[0] == pytest.approx(math.cos(5.0), abs=1e-4)
    assert stats[st.N_REJECTED] >= 1 and stats[st.N_JAC] >= 2  # the first Jacobian and at least one refresh
    assert stats[st.N_JAC] < fresh[st.N_JAC] and stats[st.N_STEPS] < 1000


def test_a_kept_jacobian_serves_many_steps_with_a_fresh_ones_accuracy():
    """y' = -y + sin t from y(0) = 1, exactly y = (sin t - cos t) / 2 + 3/2 e^-t. With
    one Jacobian for 50 steps the end value is as accurate as with a new one every step (both within a few
    tolerances of the exact one), for far fewer Jacobians."""
    def f(t, y):
        return -y + math.sin(t)

    exact = (math.sin(10.0) - math.cos(10.0)) / 2.0 + 1.5 * math.exp(-10.0)
    kept, kept_stats = scalar_run(f, 10.0, 1.0, jacobian_age=50, hold_growth=1.2)
    fresh, fresh_stats = scalar_run(f, 10.0, 1.0, jacobian_age=1, hold_growth=1.0)
    assert fresh_stats[st.N_JAC] == fresh_stats[st.N_STEPS]  # age 1: a new Jacobian every accepted step
    assert kept_stats[st.N_JAC] < kept_stats[st.N_STEPS] / 10
    assert kept_stats[st.N_LU] < kept_stats[st.N_STEPS]  # held step sizes keep their LU
    for y in (kept, fresh):
        assert y[0] == pytest.approx(exact, abs=2e-5)


def test_a_jacobian_serves_at_most_its_interval_of_simulated_time():
    """y' = -y + sin t over 10 s (261 steps), one Jacobian for up to 1000 steps: with an interval of 0.5 s a new
    one is taken at least every half second of simulated time (20 at least), with 1 s at least every second;
    without one only after rejected steps (9 in all)."""
    def f(t, y):
        return -y + math.sin(t)

    jacobians = [scalar_run(f, 10.0, 1.0, jacobian_age=1000, hold_growth=1.0, interval=interval)[1][st.N_JAC]
                 for interval in (math.inf, 1.0, 0.5)]
    assert jacobians[0] < jacobians[1] < jacobians[2] and jacobians[1] >= 10 and jacobians[2] >= 20


def test_a_chunked_run_steps_as_one_call_does():
    """The kept Jacobian, LU and step size survive the kernel's returns (the driver's chunks, whose sizes
    follow the wall clock): calls of 3 steps give the one-call answer bit for bit, step for step."""
    def f(t, y):
        return -50.0 * (y - math.cos(t))

    one, one_stats = scalar_run(f, 3.0, 0.0, jacobian_age=10, hold_growth=1.3)
    chunked, chunked_stats = scalar_run(f, 3.0, 0.0, jacobian_age=10, hold_growth=1.3, quota=3)
    assert chunked[0] == one[0]
    for k in (st.N_STEPS, st.N_JAC, st.N_LU, st.N_RHS, st.N_REJECTED):
        assert chunked_stats[k] == one_stats[k]


def test_case2_on_kept_jacobians_tracks_as_on_new_ones():
    """Case 2's first 100 s (two trajectory joins) with one differenced Jacobian for up to 20 steps (jacobian_age
    20, hold 1.2), against a new one and LU every step (the default rule): far fewer Jacobians than steps, fewer
    evaluations, and the path and the tracking error within the accuracy rule's 1 mm of it. (On the Jacobian by
    hand, one evaluation each, its time derivative, keeping one saves nothing: 5989 evaluations kept against 5578
    new, measured.)"""
    def run(extra: list[str]):
        return auvctl.simulate(auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", [
            "duration=100", "integrator.jacobian=finite_difference", *extra]))

    kept, fresh = run(["integrator.jacobian_age=20", "integrator.hold_growth=1.2"]), run([])
    assert kept.ok and fresh.ok
    assert fresh.stats["n_jac"] == fresh.stats["n_steps"]
    assert kept.stats["n_jac"] < 0.7 * kept.stats["n_steps"] and kept.stats["n_rhs"] < fresh.stats["n_rhs"]
    for name in ("plant/x", "plant/y", "errors/pos_err"):
        assert np.max(np.abs(kept[name] - fresh[name])) < 1e-3, name
