"""Sampled-data control: the controller every sampling period (zero-order hold), the plant on RK4 between."""

from __future__ import annotations

import math

import numpy as np

from auvctl.engine.closed_loop import N_PLANT, Params, Work, controller_eval, plant_loop_rhs
from auvctl.engine.kernels.linalg import axpy, combine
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


def sampled_run(
    x: np.ndarray, seg_t0: np.ndarray, seg_t1: np.ndarray, seg_piece: np.ndarray, period: float, substeps: int,
    h: float, t_log: np.ndarray, X_log: np.ndarray, params: Params, work: Work, stats: np.ndarray, quota: int,
) -> None:
    """Sampled-data control: at t_k = k period the controller reads the plant state and its commands
    are held (zero-order hold) until t_k+1; its own states advance by ``substeps`` forward-Euler
    steps of period/substeps with that reading held; the plant is integrated by RK4 with the held
    commands, in equal steps <= h per interval. The log times are sample times (each sample logged
    before its update, so a logged command is the one held from then on).

    Takes at most ``quota`` sample intervals per call (see ``auvctl.engine.kernels``)."""
    n = x.shape[0]
    dX = np.zeros(n)
    k1 = np.empty(N_PLANT)
    k2 = np.empty(N_PLANT)
    k3 = np.empty(N_PLANT)
    k4 = np.empty(N_PLANT)
    xt = np.empty(N_PLANT)
    xs = np.empty(N_PLANT)
    cmd = work.cmd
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
            controller_eval(t, x, seg_piece[s], params, work, dX)
            if j == 0:
                tau1 = cmd[0]
                tau2 = cmd[1]
            for i in range(N_PLANT, n):
                x[i] += dc * dX[i]
        stats[N_RHS] += substeps
        for i in range(m):  # the plant, with the commands held
            ti = t + i * hp
            plant_loop_rhs(ti, xp, tau1, tau2, params, k1)
            axpy(xt, xp, 0.5 * hp, k1)
            plant_loop_rhs(ti + 0.5 * hp, xt, tau1, tau2, params, k2)
            axpy(xt, xp, 0.5 * hp, k2)
            plant_loop_rhs(ti + 0.5 * hp, xt, tau1, tau2, params, k3)
            axpy(xt, xp, hp, k3)
            plant_loop_rhs(ti + hp, xt, tau1, tau2, params, k4)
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
