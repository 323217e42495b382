"""ROS34PW2 (Rang & Angermann 2005), an L-stable Rosenbrock-W method with step control, over the
closed loop: for the stiff observer, with the closed loop's Jacobian (by hand where the controller and the
vehicle give theirs, else by finite differences) kept across steps by a stated rule."""

from __future__ import annotations

import math

import numpy as np

from auvctl.engine.closed_loop import ClosedLoopJacobian, ClosedLoopRhs, JacobianWork, Params, Work
from auvctl.engine.kernels.linalg import (
    LUFactor,
    LUSolve,
    all_finite,
    copy_into,
    identity_minus,
    lu_factor,
    lu_solve,
)
from auvctl.engine.kernels.stats import (
    DONE,
    FAIL_T,
    H_LU,
    H_NOW,
    JAC_AGE,
    JAC_T,
    LU_SPARSE,
    N_JAC,
    N_LU,
    N_LU_PIVOTED,
    N_REJECTED,
    N_RHS,
    N_STEPS,
    NONFINITE,
    NONFINITE_RHS,
    P_NEXT,
    SEG,
    SEG_STEPS,
    STATUS,
    STEP_COLLAPSE,
    STORED,
    T_NOW,
)

# ROS34PW2 (Rang & Angermann 2005): 4 stages, order 3, embedded order 2, L-stable, a W-method.
GAMMA = 0.43586652150845900
A21 = 0.87173304301691801
A31, A32 = 0.84457060015369423, -0.11299064236484185
G21 = -0.87173304301691801
G31, G32 = -0.90338057013044082, 0.054180672388095326
G41, G42, G43 = 0.24212380706095346, -1.2232505839045147, 0.54526025533510214
B1, B2, B3, B4 = 0.24212380706095346, -1.2232505839045147, 1.5452602553351020, 0.43586652150845900
E1 = B1 - 0.37810903145819369  # b - b_hat: the error estimate's weights
E2 = B2 + 0.096042292212423178
E3 = B3 - 0.5
E4 = B4 - 0.21793326075422950
C2, C3 = A21, A31 + A32  # stage times; stage 4 is at t + h
GS2 = G21 + GAMMA  # row sums of Gamma, for the time derivative f_t
GS3 = G31 + G32 + GAMMA


def dense_coefficients() -> tuple[tuple[float, float, float], ...]:
    """The dense output's weights b_i(theta) = d_i1 theta + d_i2 theta^2 + d_i3 theta^3, one row per stage:
    the unique cubic weights for which x + sum_i b_i(theta) k_i matches the exact solution at t + theta h to
    third order (the four order conditions of a 4-stage Rosenbrock method, Hairer & Wanner II, Table IV.7.1,
    with theta^q / q! on the right): sum b_i = theta, sum b_i a_i = theta^2/2, sum b_i alpha_i^2 = theta^3/3,
    sum b_i c_i = theta^3/6. At theta = 1 they are the method's b_i."""
    A = np.array([[0.0, 0.0, 0.0, 0.0], [A21, 0.0, 0.0, 0.0], [A31, A32, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    G = np.array([[0.0, 0.0, 0.0, 0.0], [G21, 0.0, 0.0, 0.0], [G31, G32, 0.0, 0.0], [G41, G42, G43, 0.0]])
    beta = A + G
    alpha = A.sum(axis=1)
    a = beta.sum(axis=1) + GAMMA  # the stages' h^2 f'f coefficients
    c = beta @ a + GAMMA * a  # their h^3 f'f'f coefficients
    M_inv = np.linalg.inv(np.vstack([np.ones(4), a, alpha**2, c]))
    d = np.column_stack([M_inv[:, 0], M_inv[:, 1] / 2.0, M_inv[:, 2] / 3.0 + M_inv[:, 3] / 6.0])
    return tuple((float(row[0]), float(row[1]), float(row[2])) for row in d)


def transformed_coefficients() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The method in the stages u = Gamma k (Hairer & Wanner II, Sec. IV.7, eqs. 7.23-7.25), where each stage
    needs no product with J: (I - h gamma J) u_i = h gamma f(t + alpha_i h, x + sum_j a'_ij u_j)
    + gamma sum_j c_ij u_j + h^2 gamma gamma_i f_t. Returns (A' = A Gamma^-1, C = diag(1 / gamma) - Gamma^-1,
    the solution's weights b Gamma^-1, the error estimate's (b - b_hat) Gamma^-1, the dense output's per stage
    and power of theta, Gamma^-T ``dense_coefficients``): the same method, exactly, in other variables."""
    A = np.array([[0.0, 0.0, 0.0, 0.0], [A21, 0.0, 0.0, 0.0], [A31, A32, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    G = np.array([[GAMMA, 0.0, 0.0, 0.0], [G21, GAMMA, 0.0, 0.0], [G31, G32, GAMMA, 0.0], [G41, G42, G43, GAMMA]])
    G_inv = np.linalg.inv(G)
    return (A @ G_inv, np.diag(1.0 / np.diag(G)) - G_inv, np.array([B1, B2, B3, B4]) @ G_inv,
            np.array([E1, E2, E3, E4]) @ G_inv, G_inv.T @ np.array(dense_coefficients()))


_A, _C, _M, _E, _D = (np.asarray(a).tolist() for a in transformed_coefficients())
UA21 = _A[1][0]  # x + sum_j a'_ij u_j: the stages' arguments
UA31, UA32 = _A[2][0], _A[2][1]
UA41, UA42, UA43 = _A[3][0], _A[3][1], _A[3][2]
UC21 = _C[1][0]  # sum_j c_ij u_j: the stages' couplings
UC31, UC32 = _C[2][0], _C[2][1]
UC41, UC42, UC43 = _C[3][0], _C[3][1], _C[3][2]
UM1, UM2, UM3, UM4 = _M  # the step: x + sum_i m_i u_i
UE1, UE2, UE3, UE4 = _E  # the error estimate: sum_i e_i u_i
(UD11, UD12, UD13), (UD21, UD22, UD23), (UD31, UD32, UD33), (UD41, UD42, UD43) = _D


def ros_run(
    rhs: ClosedLoopRhs, jac: ClosedLoopJacobian, x: np.ndarray, seg_t0: np.ndarray, seg_t1: np.ndarray,
    seg_piece: np.ndarray, seg_lo: np.ndarray, seg_hi: np.ndarray, rtol: np.ndarray, atol: np.ndarray,
    max_step: float, jacobian_age: int, jacobian_interval: float, hold_growth: float, J: np.ndarray, ft: np.ndarray,
    W: np.ndarray, piv: np.ndarray, groups: np.ndarray, group_ptr: np.ndarray, col_ptr: np.ndarray,
    rows: np.ndarray, analytic: bool, jw: JacobianWork, pattern_factor: LUFactor, pattern_solve: LUSolve,
    t_log: np.ndarray, X_log: np.ndarray, params: Params, work: Work, stats: np.ndarray, quota: int,
) -> None:
    """ROS34PW2 with error control on the embedded pair, restarted on each segment, its Jacobian (``analytic``:
    ``jac``, the closed loop's by hand, with its buffers ``jw``; else differenced by the column groups of the
    closed loop's declared pattern: ``groups``, ``group_ptr``, ``col_ptr``, ``rows``, ``auvctl.engine.sparsity``;
    f_t differenced either way) kept across steps, which a W-method allows: its order conditions hold for any
    matrix W in I - h gamma W.

    The rule: a new Jacobian (and f_t) at each segment's first step (a trajectory join or disturbance step
    changes the right-hand side), after ``jacobian_age`` accepted steps on one or ``jacobian_interval`` [s] of
    simulated time since it was taken, and for the retry of a step rejected on a kept one, at the same size
    (the kept matrix, not the step, may be what failed); a step rejected on a new one is retried smaller. The
    LU of I - h gamma J (``lu_matrix``: on the declared pattern's symbolic LU by ``pattern_factor`` and
    ``pattern_solve``, ``auvctl.engine.pattern_lu``, else pivoted) is refactored only when J or h changed, and h is
    held where the error estimate would grow it by less than ``hold_growth``, so that the LU is kept across such
    steps. ``jacobian_age`` = 1, ``hold_growth`` = 1: a new Jacobian and LU every step, as before the rule.
    ``J``, ``ft``, ``W`` (the LU), ``piv`` and the stats' ``JAC_AGE``, ``JAC_T``, ``H_LU``, ``LU_SPARSE`` carry
    all this across calls, so that a chunked run steps as one call does. A log time inside a step is sampled by
    the method's dense output (``dense_output``, from the step's stages: no extra evaluation). Takes at most
    ``quota`` accepted steps per call (see ``auvctl.engine.kernels``)."""
    n = x.shape[0]
    f0 = np.empty(n)
    fy = np.empty(n)
    us = np.empty((4, n))
    y = np.empty(n)
    tmp = np.empty(n)
    xn = np.empty(n)
    h = stats[H_NOW]
    taken = 0
    while stats[SEG] < seg_t0.shape[0]:
        s = int(stats[SEG])
        t0, t1, piece = seg_t0[s], seg_t1[s], seg_piece[s]
        if stats[SEG_STEPS] > 0:
            t = stats[T_NOW]
            p = int(stats[P_NEXT])
        else:
            t = t0
            p = seg_lo[s]
            while p < seg_hi[s] and t_log[p] <= t0 + 1e-12:
                copy_into(X_log[p], x)
                stats[STORED] = p + 1
                p += 1
            if h <= 0.0:
                h = min(1e-3, t1 - t0)  # later segments start from the last step size
            stats[JAC_AGE] = jacobian_age  # a new segment's right-hand side: a new Jacobian
        while t < t1 - 1e-12 * max(1.0, abs(t1)):
            if taken >= quota:
                stats[T_NOW] = t
                stats[H_NOW] = h
                stats[P_NEXT] = p
                return
            h = min(h, max_step, t1 - t)
            rhs(t, x, piece, params, work, f0)
            stats[N_RHS] += 1
            fresh = stats[JAC_AGE] >= jacobian_age or t - stats[JAC_T] >= jacobian_interval
            retry = False
            while True:  # attempts at this step size
                if fresh:
                    if analytic:
                        if retry:  # jac reads the work buffers rhs leaves at (t, x): the stages overwrote them
                            rhs(t, x, piece, params, work, fy)
                            stats[N_RHS] += 1
                        jac(t, x, piece, params, work, J, jw)
                    else:
                        grouped_jacobian(rhs, t, x, f0, piece, J, fy, params, work, groups, group_ptr, col_ptr,
                                         rows, y, tmp)
                        stats[N_RHS] += group_ptr.shape[0] - 1
                    time_derivative(rhs, t, x, f0, piece, ft, fy, params, work)
                    stats[N_RHS] += 1
                    stats[N_JAC] += 1
                    stats[JAC_AGE] = 0
                    stats[JAC_T] = t
                singular = False
                if fresh or h != stats[H_LU]:
                    stats[H_LU] = h
                    stats[N_LU] += 1
                    kind = lu_matrix(J, h, W, piv, pattern_factor)
                    singular = kind == SINGULAR
                    stats[LU_SPARSE] = kind == SPARSE
                    stats[N_LU_PIVOTED] += kind == PIVOTED
                err = -1.0 if singular else ros_step(rhs, t, x, h, f0, ft, W, piv, stats[LU_SPARSE] > 0.0,
                                                     pattern_solve, us, y, fy, xn, rtol, atol, piece, params, work)
                stats[N_RHS] += 0 if singular else 3
                factor = 0.25 if err < 0.0 else 0.9 * (max(err, 1e-10) ** (-1.0 / 3.0))
                if 0.0 <= err <= 1.0:
                    break
                stats[N_REJECTED] += 1
                retry = True
                fresh = stats[JAC_AGE] > 0  # a step rejected on a kept Jacobian: retried at its size on a new one
                if not fresh:
                    h *= max(0.2, min(factor, 0.9))
                if h < 1e-12 * max(1.0, abs(t)):
                    stats[STATUS] = NONFINITE_RHS if err >= 1e10 else STEP_COLLAPSE
                    stats[FAIL_T] = t
                    return
            t_new = t + h
            if abs(t1 - t_new) <= 1e-12 * max(1.0, abs(t1)):
                t_new = t1
            taken += 1
            stats[N_STEPS] += 1
            stats[SEG_STEPS] += 1
            stats[JAC_AGE] += 1
            if not all_finite(xn):
                stats[STATUS] = NONFINITE
                stats[FAIL_T] = t_new
                return
            while p < seg_hi[s] and t_log[p] <= t_new + 1e-12:
                if t_log[p] >= t_new - 1e-12:
                    copy_into(X_log[p], xn)
                else:
                    dense_output(x, us, (t_log[p] - t) / (t_new - t), X_log[p])
                stats[STORED] = p + 1
                p += 1
            copy_into(x, xn)
            t = t_new
            factor = min(5.0, max(0.2, factor))
            if not 1.0 <= factor < hold_growth:  # else h is kept, and with it the LU
                h *= factor
        while p < seg_hi[s]:
            copy_into(X_log[p], x)
            stats[STORED] = p + 1
            p += 1
        stats[SEG] = s + 1
        stats[SEG_STEPS] = 0
        stats[T_NOW] = t1
    stats[H_NOW] = h
    stats[DONE] = 1.0


SINGULAR, SPARSE, PIVOTED = 0, 1, 2  # what lu_matrix left in W
PIVOT_THRESHOLD = 1e-6  # the smallest |pivot| / (largest entry it eliminates) the sparse LU takes


def lu_matrix(J: np.ndarray, h: float, W: np.ndarray, piv: np.ndarray, pattern_factor: LUFactor) -> int:
    """W = LU of I - h gamma J, the stages' matrix (``ros_step``): on the declared pattern's symbolic LU by
    ``pattern_factor`` (``auvctl.engine.pattern_lu``: ``SPARSE``), where every pivot passes ``PIVOT_THRESHOLD``,
    else (or with no structure) partially pivoted (``PIVOTED``, ``piv``); ``SINGULAR`` if it is singular."""
    if pattern_factor(J, h * GAMMA, W, PIVOT_THRESHOLD):
        return SPARSE
    identity_minus(J, h * GAMMA, W)
    return PIVOTED if lu_factor(W, piv) else SINGULAR


def solve(W: np.ndarray, piv: np.ndarray, sparse: bool, pattern_solve: LUSolve, b: np.ndarray) -> None:
    """b = (I - h gamma J)^-1 b, from the LU ``lu_matrix`` left in W (``sparse``: by ``pattern_solve``, the
    pattern's, else pivoted)."""
    if sparse:
        pattern_solve(W, b)
    else:
        lu_solve(W, piv, b)


def ros_step(
    rhs: ClosedLoopRhs, t: float, x: np.ndarray, h: float, f0: np.ndarray, ft: np.ndarray, W: np.ndarray,
    piv: np.ndarray, sparse: bool, pattern_solve: LUSolve, us: np.ndarray, y: np.ndarray, fy: np.ndarray,
    xn: np.ndarray, rtol: np.ndarray, atol: np.ndarray, piece: int, params: Params, work: Work,
) -> float:
    """One ROS34PW2 step of size h from (t, x), f0 = f(t, x), into ``xn``, its stages u_i into ``us``
    (``transformed_coefficients``: no product with J), with ``W`` the LU of I - h gamma J (``lu_matrix``, ``piv``,
    ``sparse``, ``pattern_solve``; J any: kept from an earlier step) and ``ft`` the time derivative; returns the
    error norm (RMS of the embedded estimate, each state weighed by its own tolerances ``rtol[i]``, ``atol[i]``;
    1e10 if non-finite)."""
    n = x.shape[0]
    u1, u2, u3, u4 = us[0], us[1], us[2], us[3]
    hg = h * GAMMA
    h2g = h * h * GAMMA
    # (I - h gamma J) u_i = h gamma f(t + alpha_i h, x + sum_j a'_ij u_j) + gamma sum_j c_ij u_j + h^2 gamma gamma_i f_t
    for i in range(n):
        u1[i] = hg * f0[i] + h2g * GAMMA * ft[i]
    solve(W, piv, sparse, pattern_solve, u1)
    for i in range(n):
        y[i] = x[i] + UA21 * u1[i]
    rhs(t + C2 * h, y, piece, params, work, fy)
    for i in range(n):
        u2[i] = hg * fy[i] + h2g * GS2 * ft[i] + GAMMA * UC21 * u1[i]
    solve(W, piv, sparse, pattern_solve, u2)
    for i in range(n):
        y[i] = x[i] + UA31 * u1[i] + UA32 * u2[i]
    rhs(t + C3 * h, y, piece, params, work, fy)
    for i in range(n):
        u3[i] = hg * fy[i] + h2g * GS3 * ft[i] + GAMMA * (UC31 * u1[i] + UC32 * u2[i])
    solve(W, piv, sparse, pattern_solve, u3)
    for i in range(n):
        y[i] = x[i] + UA41 * u1[i] + UA42 * u2[i] + UA43 * u3[i]
    rhs(t + h, y, piece, params, work, fy)  # stage 4 at t + h; its gamma_i is 0
    for i in range(n):
        u4[i] = hg * fy[i] + GAMMA * (UC41 * u1[i] + UC42 * u2[i] + UC43 * u3[i])
    solve(W, piv, sparse, pattern_solve, u4)
    err = 0.0
    for i in range(n):
        xn[i] = x[i] + UM1 * u1[i] + UM2 * u2[i] + UM3 * u3[i] + UM4 * u4[i]
        e = UE1 * u1[i] + UE2 * u2[i] + UE3 * u3[i] + UE4 * u4[i]
        sc = atol[i] + rtol[i] * max(abs(x[i]), abs(xn[i]))
        err += (e / sc) ** 2
    err = math.sqrt(err / n)
    return err if math.isfinite(err) else 1e10


def dense_output(x: np.ndarray, us: np.ndarray, theta: float, out: np.ndarray) -> None:
    """x(t + theta h) ~ x + sum_i b_i(theta) k_i from an accepted step's stages ``us`` (u = Gamma k), into ``out``
    (``dense_coefficients``, ``transformed_coefficients``: third order in theta h, b_i(1) = b_i). The stages are
    damped by (I - h gamma J)^-1, so the stiff observer states stay bounded inside a step, where a Hermite
    interpolant through the end slopes overshoots them by h |lambda| times their error."""
    w1 = theta * (UD11 + theta * (UD12 + theta * UD13))
    w2 = theta * (UD21 + theta * (UD22 + theta * UD23))
    w3 = theta * (UD31 + theta * (UD32 + theta * UD33))
    w4 = theta * (UD41 + theta * (UD42 + theta * UD43))
    for i in range(x.shape[0]):
        out[i] = x[i] + w1 * us[0, i] + w2 * us[1, i] + w3 * us[2, i] + w4 * us[3, i]


def jacobian(
    rhs: ClosedLoopRhs, t: float, x: np.ndarray, f0: np.ndarray, piece: int, J: np.ndarray, fy: np.ndarray,
    params: Params, work: Work,
) -> None:
    """J = df/dx by forward differences about (t, x), where f(t, x) = f0: the dense reference of
    ``grouped_jacobian`` (tests/engine/test_sparsity.py)."""
    n = x.shape[0]
    for j in range(n):
        dj = 1.4901161193847656e-08 * max(abs(x[j]), 1e-5)  # sqrt(machine epsilon) scaled
        saved = x[j]
        x[j] = saved + dj
        rhs(t, x, piece, params, work, fy)
        x[j] = saved
        for i in range(n):
            J[i, j] = (fy[i] - f0[i]) / dj


def grouped_jacobian(
    rhs: ClosedLoopRhs, t: float, x: np.ndarray, f0: np.ndarray, piece: int, J: np.ndarray, fy: np.ndarray,
    params: Params, work: Work, groups: np.ndarray, group_ptr: np.ndarray, col_ptr: np.ndarray,
    rows: np.ndarray, saved: np.ndarray, steps: np.ndarray,
) -> None:
    """``jacobian``'s J by column groups (Curtis, Powell & Reid 1974): the columns of a group share no row of the
    declared pattern, so one evaluation with all of them perturbed gives each its own rows; one evaluation per
    group. With one column a group and every row (a pair that declares nothing) it is ``jacobian``'s arithmetic
    exactly. Entries outside the pattern are left as they are (0). ``saved``, ``steps``: scratch."""
    for g in range(group_ptr.shape[0] - 1):
        for m in range(group_ptr[g], group_ptr[g + 1]):
            j = groups[m]
            steps[j] = 1.4901161193847656e-08 * max(abs(x[j]), 1e-5)  # sqrt(machine epsilon) scaled
            saved[j] = x[j]
            x[j] = saved[j] + steps[j]
        rhs(t, x, piece, params, work, fy)
        for m in range(group_ptr[g], group_ptr[g + 1]):
            j = groups[m]
            x[j] = saved[j]
            for q in range(col_ptr[j], col_ptr[j + 1]):
                i = rows[q]
                J[i, j] = (fy[i] - f0[i]) / steps[j]


def time_derivative(
    rhs: ClosedLoopRhs, t: float, x: np.ndarray, f0: np.ndarray, piece: int, ft: np.ndarray, fy: np.ndarray,
    params: Params, work: Work,
) -> None:
    """f_t = df/dt about (t, x), where f(t, x) = f0, by a forward difference (``jacobian``'s step)."""
    dt = 1.4901161193847656e-08 * max(abs(t), 1.0)
    rhs(t + dt, x, piece, params, work, fy)
    for i in range(x.shape[0]):
        ft[i] = (fy[i] - f0[i]) / dt
