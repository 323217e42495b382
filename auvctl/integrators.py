"""Integrators for the closed loop: scipy's implicit Radau/BDF, stepped by hand, and the kernels of
``auvctl.kernels`` (fixed-step RK4, the Rosenbrock-W method ROS34PW2), compiled by ``auvctl.engine``.

All integrate segment by segment between breakpoints (trajectory joins, disturbance steps), so
no step straddles a discontinuity, and all sample the state at the requested log times. None
trusts a solver's status alone: every accepted state is checked for finiteness.
"""

from __future__ import annotations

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


def integrate_kernel(
    loop, segments: list[Segment], x0: np.ndarray, t_log: np.ndarray, X_log: np.ndarray, method: str,
    h: float, rtol: float, atol: float, max_step: float | None, compiled: bool,
) -> tuple[Outcome, int, bool]:
    """RK4 or ROS34PW2 from ``auvctl.kernels`` on a ``ClosedLoop``, compiled when asked and possible.

    Returns the outcome, the number of log samples stored, and whether the compiled engine ran.
    """
    from auvctl import engine, kernels

    fn = kernels.rk4_run if method == "rk4" else kernels.ros_run
    lo = np.array([int(seg.log_index[0]) if len(seg.log_index) else 0 for seg in segments], dtype=np.int64)
    hi = np.array([int(seg.log_index[-1]) + 1 if len(seg.log_index) else 0 for seg in segments], dtype=np.int64)
    seg_arrays = (
        np.array([seg.t0 for seg in segments]), np.array([seg.t1 for seg in segments]),
        np.array([seg.piece for seg in segments], dtype=np.int64), lo, hi,
    )
    controls = (h,) if method == "rk4" else (rtol, atol, np.inf if max_step is None else max_step)
    stats = np.zeros(kernels.N_STATS)
    x = x0.copy()
    args = (x, *seg_arrays, *controls, t_log, X_log, *loop.packed(), stats)
    out = Outcome()
    start = _time.perf_counter()
    ran_compiled = compiled and engine.run(fn, loop.spec.name, loop.spec.rhs, args)
    if not ran_compiled:
        engine.bind(fn, loop.spec.name, loop.spec.rhs, compiled=False)(*args)
    out.wall_time = _time.perf_counter() - start
    out.n_steps = int(stats[kernels.N_STEPS])
    out.n_jac = int(stats[kernels.N_JAC])
    loop.n_rhs += int(stats[kernels.N_RHS])
    status = int(stats[kernels.STATUS])
    if status == kernels.NONFINITE:
        t = stats[kernels.FAIL_T]
        out.fail("nonfinite", f"the state became non-finite at t = {t:.6g} s", t)
    elif status == kernels.STEP_COLLAPSE:
        t = stats[kernels.FAIL_T]
        out.fail("step_size", f"the step size collapsed at t = {t:.6g} s", t)
    elif status == kernels.NONFINITE_RHS:
        t = stats[kernels.FAIL_T]
        out.fail("nonfinite", f"the right-hand side became non-finite at t = {t:.6g} s and the step size collapsed", t)
    return out, int(stats[kernels.STORED]), ran_compiled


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
