"""Integrator loops over the closed loop, written in the subset numba compiles: fixed-step RK4,
ROS34PW2 (an L-stable Rosenbrock-W method with step control for the stiff observer), and
sampled-data control (``sampled_run``: the controller every period, the plant on RK4 between).

They run every segment between breakpoints (joins, disturbance steps) and write the state at the
log times into ``X_log``. They call ``auvctl.engine.closed_loop.closed_loop_rhs`` (or its two halves),
whose controller and plant ``auvctl.engine.bind.bind`` sets (compiled or plain Python): the same source
is therefore the compiled engine and its pure-Python reference.

``stats`` (float64, length ``N_STATS``) returns: status (0 ok, 1 non-finite state, 2 step size
collapsed, 3 step size collapsed on a non-finite right-hand side), accepted steps, rejected steps,
right-hand-side evaluations, Jacobians, failure time, and the number of log samples stored.

Both loops run in chunks: a call takes at most ``quota`` steps and returns, keeping where it is in
``stats`` (segment, steps taken in it, time, step size, next log sample); calling again with the
same arrays continues exactly where it stopped (the results do not depend on the chunking), until
``stats[DONE]`` is 1. Between chunks the caller reports progress and checks budgets and signals.
"""

from __future__ import annotations

import math

import numpy as np

from auvctl.engine.closed_loop import N_PLANT, closed_loop_rhs, controller_eval, plant_loop_rhs
from auvctl.physics.guidance import guidance_eval

OK, NONFINITE, STEP_COLLAPSE, NONFINITE_RHS = 0, 1, 2, 3
STATUS, N_STEPS, N_REJECTED, N_RHS, N_JAC, FAIL_T, STORED = 0, 1, 2, 3, 4, 5, 6
SEG, SEG_STEPS, T_NOW, H_NOW, P_NEXT, DONE = 7, 8, 9, 10, 11, 12  # where a chunked run stands
N_STATS = 13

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


def rk4_run(
    x: np.ndarray, seg_t0: np.ndarray, seg_t1: np.ndarray, seg_piece: np.ndarray, seg_lo: np.ndarray,
    seg_hi: np.ndarray, h: float, t_log: np.ndarray, X_log: np.ndarray,
    table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig, stats: np.ndarray, quota: int,
) -> None:
    """Classical RK4 with a step <= h [s], equal within each segment; logs at the exact log times.

    Takes at most ``quota`` steps per call (see the module's docstring)."""
    n = x.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    xs = np.empty(n)
    taken = 0
    while stats[SEG] < seg_t0.shape[0]:
        s = int(stats[SEG])
        t0, t1, piece = seg_t0[s], seg_t1[s], seg_piece[s]
        m = max(1, int(math.ceil((t1 - t0) / h - 1e-9)))
        hs = (t1 - t0) / m
        p = int(stats[P_NEXT]) if stats[SEG_STEPS] > 0 else seg_lo[s]
        for i in range(int(stats[SEG_STEPS]), m):
            t = t0 + i * hs
            if taken >= quota:
                stats[SEG_STEPS] = i
                stats[T_NOW] = t
                stats[P_NEXT] = p
                return
            while p < seg_hi[s] and t_log[p] < t + hs - 1e-12:  # a log time inside this step
                dt = t_log[p] - t
                if dt <= 1e-12:
                    X_log[p, :] = x
                else:
                    rk4_step(t, x, dt, piece, xs, k1, k2, k3, k4, xt, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig)
                    X_log[p, :] = xs
                    stats[N_RHS] += 4
                stats[STORED] = p + 1
                p += 1
            rk4_step(t, x, hs, piece, xs, k1, k2, k3, k4, xt, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig)
            x[:] = xs
            taken += 1
            stats[N_STEPS] += 1
            stats[N_RHS] += 4
            if not np.all(np.isfinite(x)):
                stats[STATUS] = NONFINITE
                stats[FAIL_T] = t + hs
                return
        while p < seg_hi[s]:  # the segment's end time
            X_log[p, :] = x
            stats[STORED] = p + 1
            p += 1
        stats[SEG] = s + 1
        stats[SEG_STEPS] = 0
        stats[T_NOW] = t1
    stats[DONE] = 1.0


def rk4_step(t, x, h, piece, out, k1, k2, k3, k4, xt, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig) -> None:
    """One RK4 step of size h from (t, x) into ``out``."""
    closed_loop_rhs(t, x, piece, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig, k1)
    axpy(xt, x, 0.5 * h, k1)
    closed_loop_rhs(t + 0.5 * h, xt, piece, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig, k2)
    axpy(xt, x, 0.5 * h, k2)
    closed_loop_rhs(t + 0.5 * h, xt, piece, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig, k3)
    axpy(xt, x, h, k3)
    closed_loop_rhs(t + h, xt, piece, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig, k4)
    combine(out, x, h / 6.0, k1, h / 3.0, k2, h / 3.0, k3, h / 6.0, k4)


def axpy(out, x, a, v) -> None:
    """out = x + a v, element by element."""
    for i in range(x.shape[0]):
        out[i] = x[i] + a * v[i]


def combine(out, x, a1, v1, a2, v2, a3, v3, a4, v4) -> None:
    """out = x + a1 v1 + a2 v2 + a3 v3 + a4 v4, element by element (no temporaries when compiled)."""
    for i in range(x.shape[0]):
        out[i] = x[i] + a1 * v1[i] + a2 * v2[i] + a3 * v3[i] + a4 * v4[i]


def sampled_run(
    x: np.ndarray, seg_t0: np.ndarray, seg_t1: np.ndarray, seg_piece: np.ndarray, period: float, substeps: int,
    h: float, t_log: np.ndarray, X_log: np.ndarray,
    table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig, stats: np.ndarray, quota: int,
) -> None:
    """Sampled-data control: at t_k = k period the controller reads the plant state and its commands
    are held (zero-order hold) until t_k+1; its own states advance by ``substeps`` forward-Euler
    steps of period/substeps with that reading held; the plant is integrated by RK4 with the held
    commands, in equal steps <= h per interval. The log times are sample times (each sample logged
    before its update, so a logged command is the one held from then on).

    Takes at most ``quota`` sample intervals per call (see the module's docstring)."""
    n = x.shape[0]
    dX = np.zeros(n)
    k1 = np.empty(N_PLANT)
    k2 = np.empty(N_PLANT)
    k3 = np.empty(N_PLANT)
    k4 = np.empty(N_PLANT)
    xt = np.empty(N_PLANT)
    xs = np.empty(N_PLANT)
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
            X_log[p, :] = x
            stats[STORED] = p + 1
            p += 1
        if k >= n_samples:
            break
        xp = x[:N_PLANT]
        for j in range(substeps):  # the controller, its reading of the plant held over the interval
            controller_eval(t, x, seg_piece[s], table, noise, vp_model, ap, gp, kp, ref, xm, cmd, sig, dX)
            if j == 0:
                tau1 = cmd[0]
                tau2 = cmd[1]
            for i in range(N_PLANT, n):
                x[i] += dc * dX[i]
        stats[N_RHS] += substeps
        for i in range(m):  # the plant, with the commands held
            ti = t + i * hp
            plant_loop_rhs(ti, xp, tau1, tau2, dist, cur, vp_plant, vp_model, ap, k1)
            axpy(xt, xp, 0.5 * hp, k1)
            plant_loop_rhs(ti + 0.5 * hp, xt, tau1, tau2, dist, cur, vp_plant, vp_model, ap, k2)
            axpy(xt, xp, 0.5 * hp, k2)
            plant_loop_rhs(ti + 0.5 * hp, xt, tau1, tau2, dist, cur, vp_plant, vp_model, ap, k3)
            axpy(xt, xp, hp, k3)
            plant_loop_rhs(ti + hp, xt, tau1, tau2, dist, cur, vp_plant, vp_model, ap, k4)
            combine(xs, xp, hp / 6.0, k1, hp / 3.0, k2, hp / 3.0, k3, hp / 6.0, k4)
            xp[:] = xs
        stats[N_RHS] += 4 * m
        k += 1
        taken += 1
        stats[N_STEPS] += 1
        if not np.all(np.isfinite(x)):
            stats[STATUS] = NONFINITE
            stats[FAIL_T] = k * period
            return
    stats[T_NOW] = t_end
    stats[DONE] = 1.0


def record_run(
    t_log: np.ndarray, X_log: np.ndarray, pieces: np.ndarray, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp,
    ref_log: np.ndarray, xm_log: np.ndarray, cmd_log: np.ndarray, sig_log: np.ndarray, gd_log: np.ndarray,
    d_log: np.ndarray, dX_log: np.ndarray,
) -> None:
    """Every logged signal at each sample: reference, commands, controller signals, guidance,
    disturbances, and the state derivative (for the disturbance the controller's model sees)."""
    for i in range(t_log.shape[0]):
        d1, d2 = closed_loop_rhs(t_log[i], X_log[i], pieces[i], table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp,
                                 ref_log[i], xm_log[i], cmd_log[i], sig_log[i], dX_log[i])
        d_log[i, 0] = d1
        d_log[i, 1] = d2
        guidance_eval(X_log[i, :N_PLANT], ref_log[i], gp, vp_model, gd_log[i])


def lu_factor(a: np.ndarray, piv: np.ndarray) -> bool:
    """In-place LU with partial pivoting (a = P L U); False if a pivot is zero."""
    n = a.shape[0]
    for j in range(n):
        best = j
        for i in range(j + 1, n):
            if abs(a[i, j]) > abs(a[best, j]):
                best = i
        piv[j] = best
        if a[best, j] == 0.0:
            return False
        if best != j:
            for c in range(n):
                tmp = a[j, c]
                a[j, c] = a[best, c]
                a[best, c] = tmp
        inv = 1.0 / a[j, j]
        for i in range(j + 1, n):
            a[i, j] *= inv
            lij = a[i, j]
            if lij != 0.0:
                for c in range(j + 1, n):
                    a[i, c] -= lij * a[j, c]
    return True


def lu_solve(lu: np.ndarray, piv: np.ndarray, b: np.ndarray) -> None:
    """Solve (P L U) x = b in place of b."""
    n = lu.shape[0]
    for j in range(n):
        p = piv[j]
        if p != j:
            tmp = b[j]
            b[j] = b[p]
            b[p] = tmp
    for i in range(n):
        acc = b[i]
        for c in range(i):
            acc -= lu[i, c] * b[c]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for c in range(i + 1, n):
            acc -= lu[i, c] * b[c]
        b[i] = acc / lu[i, i]


def ros_run(
    x: np.ndarray, seg_t0: np.ndarray, seg_t1: np.ndarray, seg_piece: np.ndarray, seg_lo: np.ndarray,
    seg_hi: np.ndarray, rtol: float, atol: float, max_step: float, t_log: np.ndarray, X_log: np.ndarray,
    table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig, stats: np.ndarray, quota: int,
) -> None:
    """ROS34PW2 with a finite-difference Jacobian each step and error control on the embedded pair,
    restarted on each segment. A log time inside a step gets its own shorter step from the step's
    start with the same Jacobian (interpolating would misrepresent the observer's fast states).
    Takes at most ``quota`` accepted steps per call (see the module's docstring).

    (Keeping the Jacobian for several steps, which a W-method allows, was tried on Case 2 and
    saved nothing: the extra rejected steps cost what the skipped Jacobians saved.)"""
    n = x.shape[0]
    J = np.empty((n, n))
    W = np.empty((n, n))
    piv = np.empty(n, dtype=np.int64)
    f0 = np.empty(n)
    ft = np.empty(n)
    fy = np.empty(n)
    ks = np.empty((4, n))
    y = np.empty(n)
    tmp = np.empty(n)
    xn = np.empty(n)
    xs = np.empty(n)
    zero = np.zeros(n)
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
                X_log[p, :] = x
                stats[STORED] = p + 1
                p += 1
            if h <= 0.0:
                h = min(1e-3, t1 - t0)  # later segments start from the last step size
        while t < t1 - 1e-12 * max(1.0, abs(t1)):
            if taken >= quota:
                stats[T_NOW] = t
                stats[H_NOW] = h
                stats[P_NEXT] = p
                return
            h = min(h, max_step, t1 - t)
            closed_loop_rhs(t, x, piece, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig, f0)
            jacobian(t, x, f0, piece, J, ft, fy, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig)
            stats[N_RHS] += n + 2
            stats[N_JAC] += 1
            while True:  # attempts at this step size
                err = ros_step(t, x, h, f0, ft, J, W, piv, ks, y, tmp, fy, zero, xn, rtol, atol, piece,
                               table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig)
                stats[N_RHS] += 3
                factor = 0.25 if err < 0.0 else 0.9 * (max(err, 1e-10) ** (-1.0 / 3.0))
                if 0.0 <= err <= 1.0:
                    break
                stats[N_REJECTED] += 1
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
            if not np.all(np.isfinite(xn)):
                stats[STATUS] = NONFINITE
                stats[FAIL_T] = t_new
                return
            while p < seg_hi[s] and t_log[p] <= t_new + 1e-12:
                if t_log[p] >= t_new - 1e-12:
                    X_log[p, :] = xn
                else:  # its own step from t, with this step's Jacobian
                    ros_step(t, x, t_log[p] - t, f0, ft, J, W, piv, ks, y, tmp, fy, zero, xs, rtol, atol, piece,
                             table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig)
                    stats[N_RHS] += 3
                    X_log[p, :] = xs
                stats[STORED] = p + 1
                p += 1
            x[:] = xn
            t = t_new
            h *= min(5.0, max(0.2, factor))
        while p < seg_hi[s]:
            X_log[p, :] = x
            stats[STORED] = p + 1
            p += 1
        stats[SEG] = s + 1
        stats[SEG_STEPS] = 0
        stats[T_NOW] = t1
    stats[H_NOW] = h
    stats[DONE] = 1.0


def ros_step(
    t: float, x: np.ndarray, h: float, f0: np.ndarray, ft: np.ndarray, J: np.ndarray, W: np.ndarray,
    piv: np.ndarray, ks: np.ndarray, y: np.ndarray, tmp: np.ndarray, fy: np.ndarray, zero: np.ndarray,
    xn: np.ndarray, rtol: float, atol: float, piece: int, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig,
) -> float:
    """One ROS34PW2 step of size h from (t, x), f0 = f(t, x), into ``xn``; returns the error norm
    (weighted RMS of the embedded estimate; 1e10 if non-finite, -1 if I - h gamma J is singular)."""
    n = x.shape[0]
    for i in range(n):
        for j in range(n):
            W[i, j] = -h * GAMMA * J[i, j]
        W[i, i] += 1.0
    if not lu_factor(W, piv):
        return -1.0
    k1, k2, k3, k4 = ks[0], ks[1], ks[2], ks[3]
    # (I - h gamma J) k_i = h f(t + c_i h, x + sum_j a_ij k_j) + h J sum_j g_ij k_j + h^2 gamma_i f_t
    combine(k1, zero, h, f0, h * h * GAMMA, ft, 0.0, ft, 0.0, ft)
    lu_solve(W, piv, k1)
    axpy(y, x, A21, k1)
    closed_loop_rhs(t + C2 * h, y, piece, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig, fy)
    axpy(tmp, zero, G21, k1)
    combine(k2, zero, h, fy, h * h * GS2, ft, 0.0, ft, 0.0, ft)
    add_matvec(J, tmp, h, k2)
    lu_solve(W, piv, k2)
    combine(y, x, A31, k1, A32, k2, 0.0, k2, 0.0, k2)
    closed_loop_rhs(t + C3 * h, y, piece, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig, fy)
    combine(tmp, zero, G31, k1, G32, k2, 0.0, k2, 0.0, k2)
    combine(k3, zero, h, fy, h * h * GS3, ft, 0.0, ft, 0.0, ft)
    add_matvec(J, tmp, h, k3)
    lu_solve(W, piv, k3)
    axpy(y, x, 1.0, k3)  # stage 4: x + k3 at t + h; its Gamma row sums to 0
    closed_loop_rhs(t + h, y, piece, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig, fy)
    combine(tmp, zero, G41, k1, G42, k2, G43, k3, 0.0, k3)
    axpy(k4, zero, h, fy)
    add_matvec(J, tmp, h, k4)
    lu_solve(W, piv, k4)
    combine(xn, x, B1, k1, B2, k2, B3, k3, B4, k4)
    err = 0.0
    for i in range(n):
        e = E1 * k1[i] + E2 * k2[i] + E3 * k3[i] + E4 * k4[i]
        sc = atol + rtol * max(abs(x[i]), abs(xn[i]))
        err += (e / sc) ** 2
    err = math.sqrt(err / n)
    return err if math.isfinite(err) else 1e10


def add_matvec(a: np.ndarray, v: np.ndarray, scale: float, out: np.ndarray) -> None:
    """out += scale * (a @ v), without allocating."""
    n = a.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(a.shape[1]):
            acc += a[i, j] * v[j]
        out[i] += scale * acc


def jacobian(t, x, f0, piece, J, ft, fy, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig) -> None:
    """J = df/dx by forward differences about (t, x), where f(t, x) = f0, and f_t likewise."""
    n = x.shape[0]
    for j in range(n):
        dj = 1.4901161193847656e-08 * max(abs(x[j]), 1e-5)  # sqrt(machine epsilon) scaled
        saved = x[j]
        x[j] = saved + dj
        closed_loop_rhs(t, x, piece, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig, fy)
        x[j] = saved
        for i in range(n):
            J[i, j] = (fy[i] - f0[i]) / dj
    dt = 1.4901161193847656e-08 * max(abs(t), 1.0)
    closed_loop_rhs(t + dt, x, piece, table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp, ref, xm, cmd, sig, fy)
    for i in range(n):
        ft[i] = (fy[i] - f0[i]) / dt
