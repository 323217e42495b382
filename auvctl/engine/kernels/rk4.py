"""Classical fixed-step RK4 over the closed loop, segment by segment, logging at the exact log times."""

from __future__ import annotations

import math

import numpy as np

from auvctl.engine.closed_loop import ClosedLoopRhs, Params, Work
from auvctl.engine.kernels.linalg import all_finite, axpy, combine, copy_into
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


def rk4_run(
    rhs: ClosedLoopRhs, x: np.ndarray, seg_t0: np.ndarray, seg_t1: np.ndarray, seg_piece: np.ndarray,
    seg_lo: np.ndarray, seg_hi: np.ndarray, h: float, t_log: np.ndarray, X_log: np.ndarray, params: Params,
    work: Work, stats: np.ndarray, quota: int,
) -> None:
    """Classical RK4 on the closed loop ``rhs`` with a step <= h [s], equal within each segment; logs at the
    exact log times.

    Takes at most ``quota`` steps per call (see ``auvctl.engine.kernels``)."""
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
                    copy_into(X_log[p], x)
                else:
                    rk4_step(rhs, t, x, dt, piece, xs, k1, k2, k3, k4, xt, params, work)
                    copy_into(X_log[p], xs)
                    stats[N_RHS] += 4
                stats[STORED] = p + 1
                p += 1
            rk4_step(rhs, t, x, hs, piece, xs, k1, k2, k3, k4, xt, params, work)
            copy_into(x, xs)
            taken += 1
            stats[N_STEPS] += 1
            stats[N_RHS] += 4
            if not all_finite(x):
                stats[STATUS] = NONFINITE
                stats[FAIL_T] = t + hs
                return
        while p < seg_hi[s]:  # the segment's end time
            copy_into(X_log[p], x)
            stats[STORED] = p + 1
            p += 1
        stats[SEG] = s + 1
        stats[SEG_STEPS] = 0
        stats[T_NOW] = t1
    stats[DONE] = 1.0


def rk4_step(
    rhs: ClosedLoopRhs, t: float, x: np.ndarray, h: float, piece: int, out: np.ndarray, k1: np.ndarray, k2: np.ndarray,
    k3: np.ndarray, k4: np.ndarray, xt: np.ndarray, params: Params, work: Work,
) -> None:
    """One RK4 step of size h from (t, x) into ``out``, on the closed loop ``rhs``."""
    rhs(t, x, piece, params, work, k1)
    axpy(xt, x, 0.5 * h, k1)
    rhs(t + 0.5 * h, xt, piece, params, work, k2)
    axpy(xt, x, 0.5 * h, k2)
    rhs(t + 0.5 * h, xt, piece, params, work, k3)
    axpy(xt, x, h, k3)
    rhs(t + h, xt, piece, params, work, k4)
    combine(out, x, h / 6.0, k1, h / 3.0, k2, h / 3.0, k3, h / 6.0, k4)
