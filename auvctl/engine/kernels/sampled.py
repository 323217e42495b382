"""Sampled-data control: the controller every sampling period (zero-order hold), the plant on RK4 between.

Over each step T = period/substeps the controller's states x (plant reading held) advance by one of
three discretisations of x' = f(x) (``DISCRETISATIONS``, the scenario's ``sampling.discretisation``):

- euler: x+ = x + T f(x) (forward Euler);
- backward_euler: x+ = x + T f(x+) (implicit), solved by Newton on the controller's states with a
  finite-difference Jacobian of f and a backtracking line search on the residual (in the Newton
  metric), to the scaled
  tolerance ``newton_tolerance``; a step that does not converge within ``newton_iterations`` iterations
  (a safety net, not the usual exit) stops the run with the status ``NOT_CONVERGED``, its time and residual;
- zoh: x+ = x + T phi1(T A) f(x) with A = df/dx at x and phi1(Z) = Z^-1 (e^Z - I) (exponential Euler:
  the exact zero-order hold of the linearisation), from the exponential of [[T A, T f], [0, 0]].
"""

from __future__ import annotations

import math

import numpy as np

from auvctl.engine.closed_loop import N_PLANT, ControllerEval, Params, PlantArrays, Work
from auvctl.engine.kernels.expm import expm
from auvctl.engine.kernels.linalg import all_finite, axpy, combine, copy_into, lu_factor, lu_solve
from auvctl.engine.kernels.stats import (
    DONE,
    FAIL_RESIDUAL,
    FAIL_T,
    MAX_ITERATIONS,
    MAX_RESIDUAL,
    N_IMPLICIT,
    N_JAC,
    N_LINE_SEARCH,
    N_NEWTON,
    N_RHS,
    N_STEPS,
    NONFINITE,
    NOT_CONVERGED,
    P_NEXT,
    SEG,
    SEG_STEPS,
    STATUS,
    STORED,
    T_NOW,
)

EULER, BACKWARD_EULER, ZOH = 0, 1, 2
DISCRETISATIONS = {"euler": EULER, "backward_euler": BACKWARD_EULER, "zoh": ZOH}  # the kernel's codes
FD_RELATIVE, FD_FLOOR = 1e-7, 1e-3  # finite-difference step FD_RELATIVE * max(|x_j|, FD_FLOOR)
LAMBDA_MIN = 1e-10  # the smallest line-search factor tried before the solve is declared not converged


def fd_step(xj: float) -> float:
    """The finite-difference step for a state of value ``xj`` (Jacobians of the controller)."""
    return FD_RELATIVE * max(abs(xj), FD_FLOOR)


def controller_jacobian(controller: ControllerEval, t: float, x: np.ndarray, k: int, params: Params, work: Work,
                        f: np.ndarray, dX: np.ndarray, J: np.ndarray) -> int:
    """J = df/dx_c, the controller's state derivatives f = dX[N_PLANT:] with respect to its own states, by
    forward differences at x (plant held; f = f(x) given); x is restored. Returns the evaluations."""
    n = x.shape[0]
    for j in range(N_PLANT, n):
        xj = x[j]
        dj = fd_step(xj)
        x[j] = xj + dj
        controller(t, x, k, params, work, dX)
        x[j] = xj
        for i in range(N_PLANT, n):
            J[i - N_PLANT, j - N_PLANT] = (dX[i] - f[i - N_PLANT]) / dj
    return n - N_PLANT


def scaled_norm(v: np.ndarray, x0: np.ndarray, nc: int) -> float:
    """max_i |v_i| / (1 + |x0_i|) over the controller's nc states: the solve's scaled infinity norm (NaN if
    any entry is)."""
    size = 0.0
    for i in range(nc):
        a = abs(v[i]) / (1.0 + abs(x0[i]))
        if not a <= size:  # a larger entry, or NaN (kept: NaN compares false)
            size = a
    return size


def scaled_rms(v: np.ndarray, x0: np.ndarray, nc: int) -> float:
    """sqrt(mean (v_i / (1 + |x0_i|))^2): the scaled 2-norm the damping measures its steps in."""
    acc = 0.0
    for i in range(nc):
        w = v[i] / (1.0 + abs(x0[i]))
        acc += w * w
    return math.sqrt(acc / nc)


def backward_euler_step(controller: ControllerEval, t: float, x: np.ndarray, k: int, params: Params, work: Work,
                        step: float, iterations: int, tolerance: float, f: np.ndarray, dX: np.ndarray,
                        J: np.ndarray, piv: np.ndarray, xn: np.ndarray, delta: np.ndarray, r: np.ndarray,
                        xi: np.ndarray, bar: np.ndarray) -> tuple[int, int, float, bool, bool]:
    """x_c+ = x_c + step f(x_c+) in place of the controller's states of x: the root of the residual
    r(y) = y - x_c - step f(y), by damped Newton from x_c (f = f(x_c) given; overwritten).

    Each iteration solves M delta = r(y), M = I - step J, J = df/dy at the iterate (forward differences),
    and takes y - lam delta with a backtracking line search on the residual measured in the Newton metric
    (Deuflhard's restricted monotonicity test, "Newton Methods for Nonlinear Problems" 2004, 3.3: NLEQ):
    a trial is accepted when |M^-1 r(y - lam delta)| <= (1 - lam/4) |delta| (scaled 2-norms), else lam
    falls to min(lam/2, 1/h) (at least lam/100), h = 2 |M^-1 r(y - lam delta) - (1 - lam) delta| / (lam^2 |delta|) (the
    curvature the trial shows); the next iteration starts from min(1, 2 lam). Globally convergent where
    Newton alone cycles (across the NESO's steep tanh, linear only for |e| < 2.5e-4); the same test on
    |r| itself (Armijo) took 3x the iterations there (the residual's components are scaled unlike).
    Scaled norms weigh state i by 1/(1 + |x_c,i|). Converged when max |r_i| / (1 + |x_c,i|) <=
    ``tolerance``, or when the Newton step, scaled alike, is (the distance to the root; it is then taken
    in full): the NESO's residual cannot fall below its rounding, step g^2 k12 kth eps |x^11| ~ 5e-10 N
    at 20 Hz, where its step can. Not converged after ``iterations`` iterations (a safety net), on a
    singular M, or when lam falls below LAMBDA_MIN. Returns (evaluations, iterations, the scaled residual
    at the last iterate, whether the line search backtracked, converged)."""
    n = x.shape[0]
    nc = n - N_PLANT
    for i in range(nc):
        xn[i] = x[N_PLANT + i]
        r[i] = -step * f[i]
    res = scaled_norm(r, xn, nc)
    evals = 0
    it = 0
    searched = False
    lam = 1.0
    while True:
        if res <= tolerance:
            return evals, it, res, searched, True
        if it >= iterations or not math.isfinite(res):
            return evals, it, res, searched, False
        it += 1
        evals += controller_jacobian(controller, t, x, k, params, work, f, dX, J)
        for i in range(nc):
            delta[i] = r[i]
            xi[i] = x[N_PLANT + i]
            for c in range(nc):
                J[i, c] = (1.0 if i == c else 0.0) - step * J[i, c]
        if not lu_factor(J, piv):
            return evals, it, res, searched, False
        lu_solve(J, piv, delta)
        small = scaled_norm(delta, xn, nc) <= tolerance  # at the root to the tolerance: the full step, and done
        size = scaled_rms(delta, xn, nc)
        lam = 1.0 if small or it == 1 else min(1.0, 2.0 * lam)
        while True:  # the line search: y = xi - lam delta
            for i in range(nc):
                x[N_PLANT + i] = xi[i] - lam * delta[i]
            controller(t, x, k, params, work, dX)
            evals += 1
            for i in range(nc):
                f[i] = dX[N_PLANT + i]
                r[i] = x[N_PLANT + i] - xn[i] - step * f[i]
                bar[i] = r[i]
            if small:
                break
            lu_solve(J, piv, bar)  # the simplified Newton correction at the trial
            theta = scaled_rms(bar, xn, nc) / size
            if theta <= 1.0 - 0.25 * lam:
                break
            for i in range(nc):
                bar[i] -= (1.0 - lam) * delta[i]
            h = 2.0 * scaled_rms(bar, xn, nc) / (lam * lam * size)
            lam = max(0.01 * lam, min(0.5 * lam, 1.0 / h)) if h > 0.0 else 0.5 * lam  # NaN h (a NaN trial): halved
            searched = True
            if not lam >= LAMBDA_MIN:
                return evals, it, scaled_norm(r, xn, nc), True, False
        res = scaled_norm(r, xn, nc)
        if small and math.isfinite(res):
            return evals, it, res, searched, True


def zoh_step(controller: ControllerEval, t: float, x: np.ndarray, k: int, params: Params, work: Work, step: float,
             f: np.ndarray, dX: np.ndarray, J: np.ndarray, Z: np.ndarray, E: np.ndarray, power: np.ndarray,
             num: np.ndarray, den: np.ndarray, piv: np.ndarray, col: np.ndarray) -> int:
    """x_c+ = x_c + step phi1(step A) f(x_c) in place, A = df/dx at x (f = f(x_c) given): the last column of
    e^Z, Z = [[step A, step f], [0, 0]], is (step phi1(step A) f, 1). Returns the evaluations."""
    nc = x.shape[0] - N_PLANT
    evals = controller_jacobian(controller, t, x, k, params, work, f, dX, J)
    for i in range(nc + 1):
        for c in range(nc + 1):
            Z[i, c] = 0.0
    for i in range(nc):
        for c in range(nc):
            Z[i, c] = step * J[i, c]
        Z[i, nc] = step * f[i]
    expm(Z, E, power, num, den, piv, col)
    for i in range(nc):
        x[N_PLANT + i] += E[i, nc]
    return evals


def sampled_run(
    controller: ControllerEval, plant: PlantArrays, x: np.ndarray, seg_t0: np.ndarray, seg_t1: np.ndarray,
    seg_piece: np.ndarray, period: float, substeps: int, discretisation: int, newton_iterations: int,
    newton_tolerance: float, h: float,
    t_log: np.ndarray, X_log: np.ndarray, params: Params, work: Work, stats: np.ndarray, quota: int,
) -> None:
    """Sampled-data control: at t_k = k period the controller reads the plant state and its commands
    are held (zero-order hold) until t_k+1; its own states advance by ``substeps`` steps of
    period/substeps of ``discretisation`` (a code of ``DISCRETISATIONS``) with that reading held (backward
    Euler's solve: at most ``newton_iterations`` iterations to ``newton_tolerance``; one that does not
    converge stops the run, status ``NOT_CONVERGED`` at the sample time with its residual); the
    plant is integrated by RK4 with the held commands, in equal steps <= h per interval. The log times
    are sample times (each sample logged before its update, so a logged command is the one held from then on).

    Takes at most ``quota`` sample intervals per call (see ``auvctl.engine.kernels``)."""
    n = x.shape[0]
    nc = n - N_PLANT
    dX = np.zeros(n)
    f = np.empty(nc)  # the controller's implicit and exponential steps: work arrays, allocated once a call
    J = np.empty((nc, nc))
    xn = np.empty(nc)
    delta = np.empty(nc)
    r = np.empty(nc)
    xi = np.empty(nc)
    bar = np.empty(nc)
    Z = np.empty((nc + 1, nc + 1))
    E = np.empty((nc + 1, nc + 1))
    power = np.empty((nc + 1, nc + 1))
    num = np.empty((nc + 1, nc + 1))
    den = np.empty((nc + 1, nc + 1))
    piv = np.empty(nc + 1, dtype=np.int64)
    col = np.empty(nc + 1)
    k1 = np.empty(N_PLANT)
    k2 = np.empty(N_PLANT)
    k3 = np.empty(N_PLANT)
    k4 = np.empty(N_PLANT)
    xt = np.empty(N_PLANT)
    xs = np.empty(N_PLANT)
    cmd = work.cmd
    dist, cur, vp_plant, vp_model, ap = params.dist, params.cur, params.vp_plant, params.vp_model, params.ap
    t_end = seg_t1[seg_t1.shape[0] - 1]
    n_samples = int(math.floor(t_end / period + 1e-9))
    m = max(1, int(math.ceil(period / h - 1e-9)))
    hp = period / m
    dc = period / substeps
    k = int(stats[SEG_STEPS])
    s = int(stats[SEG])
    p = int(stats[P_NEXT])
    taken = 0
    while True:
        t = k * period
        if taken >= quota:
            stats[SEG_STEPS] = k
            stats[SEG] = s
            stats[P_NEXT] = p
            stats[T_NOW] = t
            return
        while s < seg_t0.shape[0] - 1 and t >= seg_t1[s] - 1e-9 * period:
            s += 1
        while p < t_log.shape[0] and t_log[p] <= t + 1e-9 * period:
            copy_into(X_log[p], x)
            stats[STORED] = p + 1
            p += 1
        if k >= n_samples:
            break
        xp = x[:N_PLANT]
        for j in range(substeps):  # the controller, its reading of the plant held over the interval
            controller(t, x, seg_piece[s], params, work, dX)
            if j == 0:
                tau1 = cmd[0]
                tau2 = cmd[1]
            if discretisation == EULER:
                for i in range(N_PLANT, n):
                    x[i] += dc * dX[i]
            elif discretisation == BACKWARD_EULER:
                for i in range(nc):
                    f[i] = dX[N_PLANT + i]
                evals, its, res, searched, converged = backward_euler_step(
                    controller, t, x, seg_piece[s], params, work, dc, newton_iterations, newton_tolerance, f, dX, J,
                    piv, xn, delta, r, xi, bar)
                stats[N_RHS] += evals
                stats[N_NEWTON] += its
                stats[N_JAC] += its  # one controller Jacobian per Newton iteration
                stats[N_IMPLICIT] += 1
                stats[MAX_ITERATIONS] = max(stats[MAX_ITERATIONS], its)
                if searched:
                    stats[N_LINE_SEARCH] += 1
                if not converged:
                    stats[STATUS] = NOT_CONVERGED if math.isfinite(res) else NONFINITE
                    stats[FAIL_T] = t
                    stats[FAIL_RESIDUAL] = res
                    stats[SEG_STEPS] = k
                    stats[T_NOW] = t
                    return
                stats[MAX_RESIDUAL] = max(stats[MAX_RESIDUAL], res)
            elif discretisation == ZOH:
                for i in range(nc):
                    f[i] = dX[N_PLANT + i]
                stats[N_JAC] += 1
                stats[N_RHS] += zoh_step(controller, t, x, seg_piece[s], params, work, dc, f, dX, J, Z, E, power, num,
                                         den, piv, col)
            else:
                raise ValueError("unknown sampling discretisation code (auvctl.engine.kernels.sampled.DISCRETISATIONS)")
        stats[N_RHS] += substeps
        for i in range(m):  # the plant, with the commands held
            ti = t + i * hp
            plant(ti, xp, tau1, tau2, dist, cur, vp_plant, vp_model, ap, k1)
            axpy(xt, xp, 0.5 * hp, k1)
            plant(ti + 0.5 * hp, xt, tau1, tau2, dist, cur, vp_plant, vp_model, ap, k2)
            axpy(xt, xp, 0.5 * hp, k2)
            plant(ti + 0.5 * hp, xt, tau1, tau2, dist, cur, vp_plant, vp_model, ap, k3)
            axpy(xt, xp, hp, k3)
            plant(ti + hp, xt, tau1, tau2, dist, cur, vp_plant, vp_model, ap, k4)
            combine(xs, xp, hp / 6.0, k1, hp / 3.0, k2, hp / 3.0, k3, hp / 6.0, k4)
            copy_into(xp, xs)
        stats[N_RHS] += 4 * m
        k += 1
        taken += 1
        stats[N_STEPS] += 1
        if not all_finite(x):
            stats[STATUS] = NONFINITE
            stats[FAIL_T] = k * period
            return
    stats[T_NOW] = t_end
    stats[DONE] = 1.0
