"""Driving an integrator (``auvctl.engine.integrators``) over the closed loop: ``solve`` runs one, scipy's
implicit Radau/BDF stepped by hand, or a kernel of ``auvctl.engine.kernels`` (fixed-step RK4, the
Rosenbrock-W method ROS34PW2, sampled-data control) compiled by ``auvctl.engine.bind``, in chunks.

All integrate segment by segment between breakpoints (trajectory joins, disturbance steps), so
no step straddles a discontinuity, and all sample the state at the requested log times. None
trusts a solver's status alone: every accepted state is checked for finiteness, and the state
between kernel chunks (after every scipy step) against the divergence ``Bounds``.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol

import numpy as np

from auvctl.core.outcome import Ending, Reason, Status, failure
from auvctl.engine import bind as engine
from auvctl.engine.closed_loop import JacobianWork, Params, Work
from auvctl.engine.integrators import RK4, Integrator, KernelIntegrator, Rosenbrock, Sampled, ScipyImplicit
from auvctl.engine.kernels import stats as st
from auvctl.engine.kernels.linalg import Elimination
from auvctl.engine.pattern_lu import pattern_lu
from auvctl.physics.lumped import PLANT_STATES

SegmentRhs = Callable[[float, np.ndarray, int], np.ndarray]
Progress = Callable[[float], None]


@dataclass
class Outcome:
    """How an integration ended: status, reason code, the user's message, and statistics."""

    status: Status = Status.SUCCESS
    reason: Reason | None = None
    message: str = ""
    failure_time: float | None = None
    n_steps: int = 0
    n_jac: int = 0
    n_lu: int = 0
    n_lu_pivoted: int = 0  # of n_lu, the Rosenbrock kernel's that fell back to the pivoted dense LU
    wall_time: float = 0.0
    implicit: dict = field(default_factory=dict)  # the sampled kernel's implicit solves (``implicit_stats``)

    def fail(self, reason: Reason, message: str, t: float) -> None:
        """Mark the run failed at time ``t`` [s] with a reason code and a message."""
        self.status = Status.FAILED
        self.reason = reason
        self.message = message
        self.failure_time = float(t)

    def interrupt(self, message: str, t: float) -> None:
        """Mark the run stopped on request at time ``t`` [s]."""
        self.fail(Reason.INTERRUPTED, message, t)
        self.status = Status.INTERRUPTED

    def ending(self) -> Ending:
        """How the integration ended, for ``auvctl.core.outcome.combine`` with what the caller finds after it."""
        if self.reason is None:
            return Ending()
        assert self.failure_time is not None
        return failure(self.reason, self.message, self.failure_time)


@dataclass
class Segment:
    """One stretch [t0, t1] without discontinuities, on trajectory piece ``piece``."""

    t0: float
    t1: float
    piece: int
    log_index: np.ndarray  # indices into the log times that fall in this segment


U, V = PLANT_STATES.index("u"), PLANT_STATES.index("v")
UNBOUNDED = (PLANT_STATES.index("x"), PLANT_STATES.index("y"), U, V)  # positions: by the error; (u, v): by the speed


@dataclass(frozen=True)
class Bounds:
    """Beyond these the run is no longer a simulation and fails as diverged (the scenario's ``limits``,
    ``LimitsSpec``): the distance from the reference (errors/pos_err) [m], the speed hypot(u, v) [m/s],
    and the magnitude of every other state (psi, r, the actuators' and the controller's; mixed units).

    ``state_names`` names the columns of a state ("plant/psi", "controller/d1_hat", ...) for the message.
    """

    max_position_error: float
    max_speed: float
    max_state: float
    state_names: tuple[str, ...]

    @cached_property
    def others(self) -> np.ndarray:
        """The columns bounded by ``max_state``: all but the positions and (u, v)."""
        return np.array([j for j in range(len(self.state_names)) if j not in UNBOUNDED])

    def state_beyond(self, t: float, x: np.ndarray) -> str | None:
        """``first_beyond`` for one state ``x`` at time ``t`` [s] (between chunks): the message, or None."""
        if math.hypot(x[U], x[V]) <= self.max_speed and np.abs(x[self.others]).max() <= self.max_state:
            return None  # the common case, quickly
        beyond = self.first_beyond(np.array([t]), x[np.newaxis, :])
        return None if beyond is None else beyond[1]

    def first_beyond(self, t: np.ndarray, X: np.ndarray, pos_err: np.ndarray | None = None,
                     columns: np.ndarray | None = None) -> tuple[int, str] | None:
        """The first of the states ``X`` (one row per time ``t`` [s]; ``pos_err`` [m] per row where known)
        beyond a bound, as (row, a message naming the quantity, its value, the bound and its key); None if none is.
        ``columns``: ``X`` transposed into a state per contiguous row, where the caller has it (the recorder's):
        the reductions over it take a twelfth of their time over ``X``'s columns (~0.8 ms a run)."""
        C = np.ascontiguousarray(X.T) if columns is None else columns
        found = []  # (row, what reached which value, key, bound with its unit)
        if pos_err is not None and (i := first_above(pos_err, self.max_position_error)) is not None:
            found.append((i, f"the position error errors/pos_err reached {pos_err[i]:.6g} m", "max_position_error",
                          f"{self.max_position_error:g} m"))
        speed = np.hypot(C[U], C[V])
        if (i := first_above(speed, self.max_speed)) is not None:
            found.append((i, f"the speed hypot(u, v) reached {speed[i]:.6g} m/s", "max_speed",
                          f"{self.max_speed:g} m/s"))
        others = self.others
        # each state's largest |value| first (NaN skipped, as the rows' comparison below skips it), the rows only
        # where a state is beyond
        reach = np.fmax(-np.fmin.reduce(C, axis=1, initial=np.inf), np.fmax.reduce(C, axis=1, initial=-np.inf))
        magnitude = np.abs(X[:, others]) if np.fmax.reduce(reach[others], initial=0.0) > self.max_state else None
        if magnitude is not None and (i := first_above(magnitude.max(axis=1), self.max_state)) is not None:
            j = others[int(np.argmax(magnitude[i]))]
            found.append((i, f"the state {self.state_names[j]} reached {X[i, j]:.6g}", "max_state",
                          f"{self.max_state:g}"))
        if not found:
            return None
        i, what, key, bound = min(found, key=lambda row: row[0])  # the earliest; on a tie, the first listed
        return i, (f"{what} at t = {t[i]:.6g} s, beyond limits.{key} = {bound}: the closed loop diverged (raise "
                   f"limits.{key} in the scenario if this is meant)")


def first_above(value: np.ndarray, bound: float) -> int | None:
    """The index of the first entry of ``value`` above ``bound``, or None."""
    above = np.flatnonzero(value > bound)
    return int(above[0]) if len(above) else None


@dataclass
class Limits:
    """What may end a run early besides the numerics: a step budget, a wall-clock budget, a stop request,
    a state beyond the divergence ``bounds``.

    ``stop()`` returns why the run should stop now (for example "SIGINT"), or None to go on.
    """

    max_steps: int | None = None
    timeout: float | None = None  # [s] of wall-clock time from ``start``
    stop: Callable[[], str | None] | None = None
    start: float = field(default_factory=_time.perf_counter)  # time.perf_counter() when the run began
    bounds: Bounds | None = None

    def check(self, out: Outcome, t: float, n_steps: int, x: np.ndarray) -> bool:
        """Mark ``out`` failed or interrupted at time ``t`` [s], in state ``x``, if a limit is reached; True if so."""
        if self.stop is not None:
            why = self.stop()
            if why:
                out.interrupt(f"interrupted by {why} at t = {t:.6g} s", t)
                return True
        if self.bounds is not None:
            beyond = self.bounds.state_beyond(t, x)
            if beyond is not None:
                out.fail(Reason.DIVERGED, beyond, t)
                return True
        if self.max_steps is not None and n_steps >= self.max_steps:
            out.fail(Reason.STEP_BUDGET, f"the step budget of {self.max_steps} steps (integrator.max_steps) ran out "
                     f"at t = {t:.6g} s", t)
            return True
        if self.timeout is not None and _time.perf_counter() - self.start > self.timeout:
            out.fail(Reason.TIMEOUT, f"the wall-clock budget of {self.timeout:g} s ran out at t = {t:.6g} s", t)
            return True
        return False


class PackedLoop(Protocol):
    """What the drivers need of a packed scenario (``auvctl.engine.loop.ClosedLoop``)."""

    bindings: engine.Bindings
    n_rhs: int
    nonfinite_rhs_time: float | None
    jacobian_groups: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # auvctl.engine.sparsity.colouring
    jacobian_work: JacobianWork  # the buffers of the Jacobian by hand (closed_loop_jacobian)
    lu_elimination: Elimination  # the symbolic LU of the Rosenbrock step's matrix (auvctl.engine.sparsity)

    @property
    def params(self) -> Params: ...

    @property
    def work(self) -> Work: ...

    def rhs(self, t: float, X: np.ndarray, k: int) -> np.ndarray: ...

    def use_compiled(self) -> bool: ...

    def recorder_call(self) -> tuple[Callable, tuple]: ...


@dataclass
class Solution:
    """What a solve leaves: how it ended, the number of log samples stored, whether compiled code ran."""

    outcome: Outcome
    stored: int
    compiled: bool


CHUNK_SECONDS = 0.1  # wall time a kernel call aims at, so that progress, budgets and signals are seen
CHUNK_GROWTH = 64  # the most a chunk's steps grow by from one call to the next (each call costs numba's
# dispatch, ~0.2 ms: a Case-2 run went 16, 32, ..., 4096 steps, 9 calls; now 16, 1024, 65536: 3)


def solve(
    integrator: Integrator, loop: PackedLoop, segments: list[Segment], x0: np.ndarray, t_log: np.ndarray,
    X_log: np.ndarray, limits: Limits | None = None, progress: Progress | None = None,
) -> Solution:
    """Integrate ``loop`` from ``x0`` over ``segments`` with ``integrator``, sampling the state into ``X_log`` at
    ``t_log``: a kernel integrator by ``integrate_kernel``, scipy's by ``integrate_scipy``."""
    match integrator:
        case RK4() | Rosenbrock() | Sampled():
            return integrate_kernel(loop, segments, x0, t_log, X_log, integrator, limits, progress)
        case ScipyImplicit():
            compiled = integrator.compiled and loop.use_compiled()  # scipy steps in Python, calls the closed loop
            out, stored = integrate_scipy(loop.rhs, x0, segments, t_log, X_log, integrator.method, integrator.rtol,
                                          integrator.atol, integrator.max_step, progress, limits)
            if out.reason is Reason.STEP_SIZE and loop.nonfinite_rhs_time is not None:  # the cause, where known
                out.reason = Reason.NONFINITE
                out.message = (f"the right-hand side became non-finite at t = {loop.nonfinite_rhs_time:.6g} s "
                               f"and the solver's step size collapsed ({out.message})")
            return Solution(out, stored, compiled)
    raise TypeError(f"unknown integrator {integrator!r}")


def integrate_kernel(
    loop: PackedLoop, segments: list[Segment], x0: np.ndarray, t_log: np.ndarray, X_log: np.ndarray,
    integrator: KernelIntegrator, limits: Limits | None = None, progress: Progress | None = None,
) -> Solution:
    """The ``integrator``'s kernel (``auvctl.engine.kernels``) on a ``ClosedLoop``, compiled when it asks and
    the pair's code allows (else the pure-Python reference).

    Runs in chunks of about ``CHUNK_SECONDS``, checking ``limits`` and reporting ``progress`` between them.
    """
    limits = limits or Limits()
    times = (np.array([seg.t0 for seg in segments]), np.array([seg.t1 for seg in segments]),
             np.array([seg.piece for seg in segments], dtype=np.int64))
    seg_arrays: tuple[np.ndarray, ...] = times
    if integrator.per_segment_log:
        lo = np.array([int(seg.log_index[0]) if len(seg.log_index) else 0 for seg in segments], dtype=np.int64)
        hi = np.array([int(seg.log_index[-1]) + 1 if len(seg.log_index) else 0 for seg in segments], dtype=np.int64)
        seg_arrays = (*times, lo, hi)
    fn = integrator.kernel
    stats = np.zeros(st.N_STATS)
    x = x0.copy()
    structure: tuple = ()
    if isinstance(integrator, Rosenbrock):  # by hand where both sides give theirs and the scenario allows, else grouped
        analytic = integrator.jacobian == "auto" and loop.bindings.analytic
        lu = pattern_lu(loop.lu_elimination, integrator.compiled)
        structure = (*loop.jacobian_groups, analytic, loop.jacobian_work, lu.factor, lu.solve)
    args = (x, *seg_arrays, *integrator.controls(len(x0)), *structure, t_log, X_log, loop.params, loop.work, stats)
    out = Outcome()
    start = _time.perf_counter()
    quota = 16
    if limits.max_steps is not None:
        quota = min(quota, limits.max_steps)
    if limits.check(out, segments[0].t0, 0, x0):
        X_log[0] = x0  # the initial state, sampled at t = 0
        return Solution(out, 1, False)
    # the compiled kernel runs its first chunk as it compiles (on an empty cache a helper process compiles it, and the
    # recorder's kernel, beside the closed loop); the reference runs it here
    kernel = engine.compiled_first_call(fn, loop.bindings, (*args, quota), also=(loop.recorder_call(),)) \
        if integrator.compiled else None
    ran_compiled = kernel is not None
    if kernel is None:
        kernel = engine.bind(fn, loop.bindings, compiled=False)
        kernel(*args, quota)
    while stats[st.STATUS] == st.OK and not stats[st.DONE]:
        n_steps = int(stats[st.N_STEPS])
        if progress is not None:
            progress(float(stats[st.T_NOW]))
        if limits.check(out, float(stats[st.T_NOW]), n_steps, x):
            break
        chunk_start = _time.perf_counter()
        q = quota if limits.max_steps is None else min(quota, limits.max_steps - n_steps)
        kernel(*args, q)
        took = _time.perf_counter() - chunk_start
        if took < 0.5 * CHUNK_SECONDS:  # toward CHUNK_SECONDS a chunk, by at most CHUNK_GROWTH a call
            quota = min(quota * max(2, min(CHUNK_GROWTH, int(CHUNK_SECONDS / max(took, 1e-9)))), 1 << 24)
    out.wall_time = _time.perf_counter() - start
    out.n_steps = int(stats[st.N_STEPS])
    out.n_jac = int(stats[st.N_JAC])
    out.n_lu = int(stats[st.N_LU])
    out.n_lu_pivoted = int(stats[st.N_LU_PIVOTED])
    if isinstance(integrator, Sampled):
        out.implicit = implicit_stats(stats)
    loop.n_rhs += int(stats[st.N_RHS])
    status = int(stats[st.STATUS])
    if status == st.NONFINITE:
        t = stats[st.FAIL_T]
        out.fail(Reason.NONFINITE, f"the state became non-finite at t = {t:.6g} s", t)
    elif status == st.STEP_COLLAPSE:
        t = stats[st.FAIL_T]
        out.fail(Reason.STEP_SIZE, f"the step size collapsed at t = {t:.6g} s", t)
    elif status == st.NONFINITE_RHS:
        t = stats[st.FAIL_T]
        out.fail(Reason.NONFINITE,
                 f"the right-hand side became non-finite at t = {t:.6g} s and the step size collapsed", t)
    elif status == st.NOT_CONVERGED:
        t = stats[st.FAIL_T]
        residual = stats[st.FAIL_RESIDUAL]
        assert isinstance(integrator, Sampled)  # only the sampled kernel solves implicit updates
        out.fail(Reason.SOLVER_NOT_CONVERGED,
                 f"the implicit update did not converge at t = {t:.6g} s; residual {residual:.3g} (scaled; "
                 f"sampling.newton_tolerance = {integrator.newton_tolerance:g}) after "
                 f"{int(stats[st.MAX_ITERATIONS])} iterations at most", t)
    elif progress is not None and stats[st.DONE]:
        progress(float(stats[st.T_NOW]))
    return Solution(out, int(stats[st.STORED]), ran_compiled)


def implicit_stats(stats: np.ndarray) -> dict:
    """The implicit solves of a sampled run (backward_euler; zeros otherwise), for the log: how many, the
    Newton iterations in all and the most one step took, the steps that needed the line search, and the
    largest scaled residual accepted."""
    solves = int(stats[st.N_IMPLICIT])
    return {"implicit_steps": solves, "newton_iterations_total": int(stats[st.N_NEWTON]),
            "newton_iterations_max": int(stats[st.MAX_ITERATIONS]),
            "newton_iterations_mean": stats[st.N_NEWTON] / solves if solves else 0.0,
            "line_search_steps": int(stats[st.N_LINE_SEARCH]), "max_residual": float(stats[st.MAX_RESIDUAL])}


def integrate_scipy(
    f: SegmentRhs, x0: np.ndarray, segments: list[Segment], t_log: np.ndarray, X_log: np.ndarray,
    method: str, rtol: float, atol: float, max_step: float | None, progress: Progress | None = None,
    limits: Limits | None = None,
) -> tuple[Outcome, int]:
    """scipy's Radau or BDF, restarted on each segment, sampled by its dense output; ``limits``
    are checked after every step."""
    from scipy.integrate import BDF, Radau

    solver_class = {"radau": Radau, "bdf": BDF}[method]
    limits = limits or Limits()
    out = Outcome()
    start = _time.perf_counter()
    x = x0.copy()
    stored = 0
    for seg in segments:
        k = seg.piece
        solver = solver_class(
            lambda t, y, k=k: f(t, y, k), seg.t0, x, seg.t1, rtol=rtol, atol=atol,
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
                reason = Reason.STEP_SIZE if message and "step size" in message.lower() else Reason.SOLVER
                out.fail(reason, f"the solver failed at t = {solver.t:.6g} s: {message}", solver.t)
                break
            out.n_steps += 1
            if not np.all(np.isfinite(solver.y)):
                out.fail(Reason.NONFINITE, f"the state became non-finite at t = {solver.t:.6g} s", solver.t)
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
            if limits.check(out, solver.t, out.n_steps, solver.y):
                break
        out.n_jac += solver.njev
        out.n_lu += solver.nlu
        if not out.status.ok:
            break
        x = solver.y.copy()
    out.wall_time = _time.perf_counter() - start
    return out, stored
