"""``simulate``: one run of a scenario, from the packed closed loop to a ``SimulationResult``.

``simulate`` packs a scenario (``auvctl.engine.loop.ClosedLoop``), integrates it segment by
segment with the engine's drivers, checks what came out (finite states and signals, states and
position error within the scenario's divergence bounds, the sampled controller's stability) and
returns a ``SimulationResult``.
The numerical core never prints: progress is reported through an injected callback (the one
exception is ``auvctl.engine.bind``'s one-line notice on stderr for a controller it cannot compile).
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable

import numpy as np

from auvctl.config.scenario import Scenario
from auvctl.controllers import controller_source
from auvctl.core.outcome import Reason, combine, failure
from auvctl.engine.closed_loop import N_PLANT
from auvctl.engine.drivers import Bounds, Limits, Outcome, Solution, solve
from auvctl.engine.integrators import Sampled, integrator_for, statistics
from auvctl.engine.kernels.sampled import DISCRETISATIONS, fd_step
from auvctl.engine.loop import ClosedLoop
from auvctl.result import SimulationResult


def sampling_stability(loop: ClosedLoop, x0: np.ndarray, step: float, discretisation: str = "euler") -> dict:
    """Is ``discretisation`` with ``step`` [s] stable for the controller's internal dynamics, linearised
    (finite differences, plant held) at the initial state? The spectral radius of one step on the
    linearisation's eigenvalues lambda: euler max |1 + step lambda|, backward_euler max |1/(1 - step lambda)|,
    zoh max |e^{step lambda}|. The largest stable step: euler min over the eigenvalues of
    -2 Re(lambda)/|lambda|^2; backward_euler and zoh are stable at any step (inf) where every Re(lambda) <= 0,
    and 0 where one is positive (the linearisation itself is unstable). ``stable`` is None (not judged)
    where the linearisation is non-finite."""
    n = loop.n_states
    if n == N_PLANT:
        return {"discretisation": discretisation, "step": step, "radius": 0.0, "stable": True,
                "largest_stable_step": math.inf}
    k = loop.trajectory.piece_index(0.0)
    f0 = loop.rhs(0.0, x0, k)[N_PLANT:]
    J = np.empty((n - N_PLANT, n - N_PLANT))
    for j in range(N_PLANT, n):
        x = x0.copy()
        dj = fd_step(x[j])
        x[j] += dj
        J[:, j - N_PLANT] = (loop.rhs(0.0, x, k)[N_PLANT:] - f0) / dj
    if not np.all(np.isfinite(J)):  # a non-finite initial state or right-hand side: not judged (the run fails on it)
        return {"discretisation": discretisation, "step": step, "radius": None, "stable": None,
                "largest_stable_step": None}
    lam = np.linalg.eigvals(J)
    if discretisation == "euler":
        radius = float(np.max(np.abs(1.0 + step * lam)))
        damped = lam[lam.real < 0]
        largest = float(np.min(-2.0 * damped.real / np.abs(damped) ** 2)) if len(damped) == len(lam) else 0.0
    elif discretisation == "backward_euler":
        radius = float(np.max(np.abs(1.0 / (1.0 - step * lam))))
        largest = math.inf if np.all(lam.real <= 0) else 0.0
    elif discretisation == "zoh":
        radius = float(np.max(np.abs(np.exp(step * lam))))
        largest = math.inf if np.all(lam.real <= 0) else 0.0
    else:
        raise ValueError(f"unknown sampling discretisation {discretisation!r}; known: {', '.join(DISCRETISATIONS)}")
    return {"discretisation": discretisation, "step": step, "radius": radius, "stable": radius <= 1.0,
            "largest_stable_step": largest}


def divergence_bounds(scenario: Scenario, loop: ClosedLoop) -> Bounds:
    """The scenario's divergence bounds (``limits.max_position_error``, ``max_speed``, ``max_state``), with the
    closed loop's states named as in the log."""
    lim = scenario.limits
    names = tuple(f"plant/{n}" for n in loop.state_names[:N_PLANT]) + tuple(
        f"controller/{n}" for n in loop.state_names[N_PLANT:])
    return Bounds(lim.max_position_error, lim.max_speed, lim.max_state, names)


def log_times(t_end: float, interval: float) -> np.ndarray:
    """Sample times 0, interval, 2 interval, ... and t_end itself [s]."""
    n = int(math.floor(t_end / interval + 1e-9))
    t = np.arange(n + 1) * interval
    if t_end - t[-1] > 1e-9:
        t = np.append(t, t_end)
    return t


def first_nonfinite(arrays: list[np.ndarray]) -> int | None:
    """The index of the first of ``arrays`` holding a NaN or an infinity; None where none does. An array's sum is
    finite exactly when its entries are, unless finite ones overflow (then they are looked at one by one): one pass,
    no array of flags (a Case-2 run's states and 70 signals: 0.45-0.71 -> 0.23 ms, in one process)."""
    with np.errstate(over="ignore", invalid="ignore"):
        for k, x in enumerate(arrays):
            if not math.isfinite(x.sum()) and not np.all(np.isfinite(x)):
                return k
    return None


def simulate(
    scenario: Scenario, progress: Callable[[float], None] | None = None, timeout: float | None = None,
    stop: Callable[[], str | None] | None = None,
) -> SimulationResult:
    """Run ``scenario`` and return its result, also when the run fails or is stopped: then with
    ``status`` "failed" or "interrupted", a reason, and the samples up to that moment.

    ``progress(t)`` is called now and then with the simulated time reached [s]. ``timeout`` [s]
    bounds the run's wall time, compiling included (reason "timeout"); ``stop()`` is polled as often and
    ends the run as interrupted when it returns a reason (e.g. "SIGINT"); the scenario's
    ``integrator.max_steps`` bounds the steps (reason "step_budget"). A run fails as diverged at the first
    log sample (or chunk of steps) where a state or the position error is beyond its bound in the
    scenario's ``limits`` (``divergence_bounds``), before any later failure; its log ends with that sample.
    """
    start = _time.perf_counter()
    loop = ClosedLoop(scenario)
    integrator = integrator_for(scenario)
    bounds = divergence_bounds(scenario, loop)
    limits = Limits(max_steps=scenario.integrator.max_steps, timeout=timeout, stop=stop, start=start, bounds=bounds)
    t_log = log_times(loop.t_end, scenario.logging.interval)
    X_log = np.full((len(t_log), loop.n_states), np.nan)
    with np.errstate(all="ignore"):  # an overflowing initial state is a failed run (below), not a warning
        x0 = loop.initial_state()
    segments = loop.segments(t_log)
    with np.errstate(all="ignore"):  # overflow is detected below, as a failed run, not warned about
        if np.all(np.isfinite(x0)):
            solution = solve(integrator, loop, segments, x0, t_log, X_log, limits, progress)
        else:
            solution = Solution(Outcome(), 0, False)
            solution.outcome.fail(Reason.NONFINITE, "the initial state is non-finite", 0.0)
    outcome, stored = solution.outcome, solution.stored
    ending = outcome.ending()  # what is found below combines with it by auvctl.core.outcome.combine
    if first_nonfinite([X_log[:stored]]) is not None:
        bad = int(np.argmin(np.all(np.isfinite(X_log[:stored]), axis=1)))
        ending = combine(ending, failure(Reason.NONFINITE, f"a logged state is non-finite at t = {t_log[bad]:.6g} s",
                                         t_log[bad]))
        stored = bad  # the log ends before the first non-finite sample
    t_kept = t_log[:stored]
    with np.errstate(all="ignore"):
        columns = np.ascontiguousarray(X_log[:stored].T)  # a state per row: the recorder's and the bounds'
        signals, units = loop.record(t_kept, X_log[:stored], solution.compiled, columns)
        beyond = bounds.first_beyond(t_kept, X_log[:stored], signals["errors"]["pos_err"], columns)
    if beyond is not None:
        i, message = beyond
        ending = combine(ending, failure(Reason.DIVERGED, message, t_kept[i]))
        if ending.reason is Reason.DIVERGED:  # the log ends with the first sample beyond the bound
            t_kept = t_kept[:i + 1]
            signals = {group: {name: x[:i + 1] for name, x in sigs.items()} for group, sigs in signals.items()}
    stability: dict = {}
    if isinstance(integrator, Sampled):
        with np.errstate(all="ignore"):
            stability = sampling_stability(loop, x0, integrator.controller_step, integrator.discretisation)
        if stability["stable"] is False:
            where = (f"stable below {stability['largest_stable_step']:.3g} s, i.e. period/substeps"
                     if stability["largest_stable_step"] > 0 else "its linearisation itself is unstable")
            note = (f"the controller's internal dynamics are unstable at this sampling ({integrator.discretisation} "
                    f"step {stability['step']:g} s: spectral radius {stability['radius']:.3g} > 1 at t = 0; {where})")
            ending = combine(ending, failure(Reason.UNSTABLE_SAMPLING, note, t_kept[-1] if len(t_kept) else 0.0))
    if ending.reason in (Reason.NONFINITE, Reason.DIVERGED) and integrator.failure_note():
        ending = ending.noted(integrator.failure_note())
    for group, sigs in signals.items():
        k = first_nonfinite(list(sigs.values()))
        if k is not None:
            name = list(sigs)[k]
            i = int(np.argmin(np.isfinite(sigs[name])))
            ending = combine(ending, failure(
                Reason.NONFINITE, f"the signal {group}/{name} is non-finite at t = {t_kept[i]:.6g} s", t_kept[i]))
            break
    stats = statistics(
        integrator, compiled=solution.compiled, n_steps=outcome.n_steps, n_rhs=loop.n_rhs, n_jac=outcome.n_jac,
        n_lu=outcome.n_lu, n_lu_pivoted=outcome.n_lu_pivoted, n_segments=len(segments),
        integration_time=outcome.wall_time, wall_time=_time.perf_counter() - start,
        sampling={**stability, **outcome.implicit},
    )
    result = SimulationResult(
        time=t_kept,
        signals=signals,
        units=units,
        scenario_name=scenario.name,
        scenario_yaml="",
        controller={
            "name": loop.spec.name,
            "version": loop.spec.version,
            "source": controller_source(scenario.controller.name),
            **scenario.controller.model_dump_params(),
            "spec": loop.spec.describe(),
        },
        status=ending.status,
        reason=ending.reason or "",
        message=ending.message,
        failure_time=ending.time,
        stats=stats,
        path=loop.trajectory,
    )
    result.defer_scenario_yaml(scenario.to_yaml)  # made where first read: a batch's or a tune's run never does
    return result
