"""Integrators for the closed loop: scipy's implicit Radau/BDF, stepped by hand, and fixed-step RK4.

Both integrate segment by segment between breakpoints (trajectory joins, disturbance steps), so
no step straddles a discontinuity, and both sample the state at the requested log times. Neither
trusts a solver's status alone: every accepted state is checked for finiteness.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

SegmentRhs = Callable[[float, np.ndarray, int], np.ndarray]
Progress = Callable[[float], None]

SUCCESS = "success"
FAILED = "failed"


@dataclass
class Outcome:
    """How an integration ended: status, reason code, the user's message, and statistics."""

    status: str = SUCCESS
    reason: str = ""
    message: str = ""
    failure_time: float | None = None
    n_steps: int = 0
    n_jac: int = 0
    n_lu: int = 0
    wall_time: float = 0.0

    def fail(self, reason: str, message: str, t: float) -> None:
        """Mark the run failed at time ``t`` [s] with a reason code and a message."""
        self.status = FAILED
        self.reason = reason
        self.message = message
        self.failure_time = float(t)


@dataclass
class Segment:
    """One stretch [t0, t1] without discontinuities, on trajectory piece ``piece``."""

    t0: float
    t1: float
    piece: int
    log_index: np.ndarray  # indices into the log times that fall in this segment


def rk4_step(f: SegmentRhs, t: float, x: np.ndarray, h: float, k: int) -> np.ndarray:
    """One classical fourth-order Runge-Kutta step of size ``h`` [s]."""
    k1 = f(t, x, k)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1, k)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2, k)
    k4 = f(t + h, x + h * k3, k)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def integrate_rk4(
    f: SegmentRhs, x0: np.ndarray, segments: list[Segment], t_log: np.ndarray, X_log: np.ndarray,
    h: float, progress: Progress | None = None,
) -> tuple[Outcome, int]:
    """Fixed-step RK4 (step <= h, equal within each segment). Returns the outcome and samples stored."""
    out = Outcome()
    start = _time.perf_counter()
    x = x0.copy()
    stored = 0
    for seg in segments:
        n = max(1, math.ceil((seg.t1 - seg.t0) / h - 1e-9))
        hs = (seg.t1 - seg.t0) / n
        pending = list(seg.log_index)
        p = 0
        for i in range(n):
            t = seg.t0 + i * hs
            while p < len(pending) and t_log[pending[p]] < t + hs - 1e-12:
                dt = t_log[pending[p]] - t
                X_log[pending[p]] = x if dt <= 1e-12 else rk4_step(f, t, x, dt, seg.piece)
                stored = pending[p] + 1
                p += 1
            x = rk4_step(f, t, x, hs, seg.piece)
            out.n_steps += 1
            if not np.all(np.isfinite(x)):
                out.fail("nonfinite", f"the state became non-finite at t = {t + hs:.6g} s", t + hs)
                break
            if progress is not None and out.n_steps % 2000 == 0:
                progress(t + hs)
        if out.status == FAILED:
            break
        for idx in pending[p:]:  # the final time, when it ends this segment
            X_log[idx] = x
            stored = idx + 1
    out.wall_time = _time.perf_counter() - start
    return out, stored


def integrate_scipy(
    f: SegmentRhs, x0: np.ndarray, segments: list[Segment], t_log: np.ndarray, X_log: np.ndarray,
    method: str, rtol: float, atol: float, max_step: float | None, progress: Progress | None = None,
) -> tuple[Outcome, int]:
    """scipy's Radau or BDF, restarted on each segment, sampled by its dense output."""
    from scipy.integrate import BDF, Radau

    solver_class = {"radau": Radau, "bdf": BDF}[method]
    out = Outcome()
    start = _time.perf_counter()
    x = x0.copy()
    stored = 0
    for seg in segments:
        k = seg.piece
        solver = solver_class(
            lambda t, y: f(t, y, k), seg.t0, x, seg.t1, rtol=rtol, atol=atol,
            max_step=np.inf if max_step is None else max_step,
        )
        pending = list(seg.log_index)
        p = 0
        while p < len(pending) and t_log[pending[p]] <= seg.t0 + 1e-12:
            X_log[pending[p]] = x
            stored = pending[p] + 1
            p += 1
        while solver.status == "running":
            message = solver.step()
            if solver.status == "failed":
                reason = "step_size" if message and "step size" in message.lower() else "solver"
                out.fail(reason, f"the solver failed at t = {solver.t:.6g} s: {message}", solver.t)
                break
            out.n_steps += 1
            if not np.all(np.isfinite(solver.y)):
                out.fail("nonfinite", f"the state became non-finite at t = {solver.t:.6g} s", solver.t)
                break
            q = p
            while q < len(pending) and t_log[pending[q]] <= solver.t + 1e-12:
                q += 1
            if q > p:
                dense = solver.dense_output()
                idx = pending[p:q]
                X_log[idx] = dense(t_log[idx]).T
                stored = idx[-1] + 1
                p = q
            if progress is not None:
                progress(solver.t)
        out.n_jac += solver.njev
        out.n_lu += solver.nlu
        if out.status == FAILED:
            break
        x = solver.y.copy()
    out.wall_time = _time.perf_counter() - start
    return out, stored
