"""Sampled-data control: the controller every sampling period (zero-order hold), the plant on RK4 between.

Over each step T = period/substeps the controller's states x (plant reading held) advance by one of
three discretisations of x' = f(x) (``DISCRETISATIONS``, the scenario's ``sampling.discretisation``):

- euler: x+ = x + T f(x) (forward Euler);
- backward_euler: x+ = x + T f(x+) (implicit), solved by Newton on the controller's states with a
  finite-difference Jacobian of f, at most ``newton_iterations`` iterations;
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
    FAIL_T,
    N_RHS,
    N_STEPS,
    NONFINITE,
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
NEWTON_RTOL = 1e-12  # Newton stops once its correction is below NEWTON_RTOL (1 + |x|), inf norms: at rounding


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


def backward_euler_step(controller: ControllerEval, t: float, x: np.ndarray, k: int, params: Params, work: Work,
                        step: float, iterations: int, f: np.ndarray, dX: np.ndarray, J: np.ndarray, piv: np.ndarray,
                        xn: np.ndarray, delta: np.ndarray) -> int:
    """x_c+ = x_c + step f(x_c+) in place of the controller's states of x, by Newton from x_c (f = f(x_c)
    given; overwritten): each iteration solves (I - step J) delta = x - x_c - step f(x) with J = df/dx at
    the iterate. A singular Newton matrix leaves NaN states (the run then fails). Returns the evaluations."""
    n = x.shape[0]
    nc = n - N_PLANT
    for i in range(nc):
        xn[i] = x[N_PLANT + i]
    evals = 0
    for it in range(iterations):
        if it > 0:
            controller(t, x, k, params, work, dX)
            evals += 1
            for i in range(nc):
                f[i] = dX[N_PLANT + i]
        evals += controller_jacobian(controller, t, x, k, params, work, f, dX, J)
        for i in range(nc):
            delta[i] = x[N_PLANT + i] - xn[i] - step * f[i]
            for c in range(nc):
                J[i, c] = (1.0 if i == c else 0.0) - step * J[i, c]
        if not lu_factor(J, piv):
            for i in range(nc):
                x[N_PLANT + i] = math.nan
            return evals
        lu_solve(J, piv, delta)
        size = 0.0
        scale = 0.0
        for i in range(nc):
            x[N_PLANT + i] -= delta[i]
            size = max(size, abs(delta[i]))
            scale = max(scale, abs(x[N_PLANT + i]))
        if not size > NEWTON_RTOL * (1.0 + scale):  # converged (or NaN: the run fails on it)
            break
    return evals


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
    seg_piece: np.ndarray, period: float, substeps: int, discretisation: int, newton_iterations: int, h: float,
    t_log: np.ndarray, X_log: np.ndarray, params: Params, work: Work, stats: np.ndarray, quota: int,
) -> None:
    """Sampled-data control: at t_k = k period the controller reads the plant state and its commands
    are held (zero-order hold) until t_k+1; its own states advance by ``substeps`` steps of
    period/substeps of ``discretisation`` (a code of ``DISCRETISATIONS``) with that reading held; the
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
                stats[N_RHS] += backward_euler_step(controller, t, x, seg_piece[s], params, work, dc, newton_iterations,
                                                    f, dX, J, piv, xn, delta)
            elif discretisation == ZOH:
                for i in range(nc):
                    f[i] = dX[N_PLANT + i]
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
