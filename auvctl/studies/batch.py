"""Many runs at once: a list of scenarios simulated across the machine's cores, metrics kept.

``simulate_many`` is what sweeps, Monte Carlo studies and tuning build on. ``LocalExecutor`` runs
each in a process of its own, so a run that crashes or hangs costs only itself; only the metrics
(not the signals) travel back. Controllers are compiled once in the parent first, so forked
workers start with compiled code.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field

from auvctl.analysis.metrics import DEFAULT_TRANSIENT, compute_metrics
from auvctl.config.scenario import Scenario


@dataclass
class BatchRun:
    """One scenario's outcome: status, reason and message as in a log, its metrics and statistics."""

    scenario: str
    controller: str
    status: str
    reason: str = ""
    message: str = ""
    metrics: dict[str, float | None] = field(default_factory=dict)
    stats: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the run finished successfully."""
        return self.status == "success"


def _one(scenario: Scenario, transient: float) -> BatchRun:
    """Simulate one scenario; any exception (a broken plugin, say) becomes a failed run."""
    from auvctl.simulation import simulate

    try:
        r = simulate(scenario)
    except Exception as exc:  # reported per run, like compare does
        return BatchRun(scenario.name, scenario.controller.name, "failed", "exception", f"{type(exc).__name__}: {exc}")
    return BatchRun(scenario.name, scenario.controller.name, r.status, r.reason, r.message,
                    compute_metrics(r, transient), r.stats)


def warm_up(scenarios: list[Scenario]) -> None:
    """Compile (or load from the cache) each distinct controller's engine in this process, on a
    0.1 s run of the first scenario that uses it (an exception there is left to the real run)."""
    seen = set()
    for sc in scenarios:
        key = (sc.controller.name, sc.integrator.method, sc.integrator.compiled)
        if key not in seen:
            seen.add(key)
            _one(sc.model_copy(update={"duration": min(sc.t_end, 0.1)}), 0.0)


def simulate_many(
    scenarios: list[Scenario], workers: int | None = None, transient: float = DEFAULT_TRANSIENT,
    progress: Callable[[int, int], None] | None = None,
) -> list[BatchRun]:
    """Simulate every scenario, in order, on ``workers`` processes (default: all cores).

    ``progress(done, total)`` is called as runs finish. Returns one ``BatchRun`` per scenario; a
    run whose process dies is a failed one (``worker_crashed``), the others are unaffected.
    """
    total = len(scenarios)
    warm_up(scenarios)
    results: list[BatchRun | None] = [None] * total
    tasks = [(str(i), (sc, transient)) for i, sc in enumerate(scenarios)]
    for done, (key, out) in enumerate(LocalExecutor(min(workers or os.cpu_count() or 1, total or 1)).run(
            _one, tasks, None), start=1):
        sc = scenarios[int(key)]
        results[int(key)] = out if isinstance(out, BatchRun) else BatchRun(
            sc.name, sc.controller.name, out["status"], out["reason"], out["message"])
        if progress is not None:
            progress(done, total)
    return results  # type: ignore[return-value]


def failure(reason: str, message: str) -> dict:
    """The outcome of a run that produced none: status failed, a reason code, a message, no metrics."""
    return {"status": "failed", "reason": reason, "message": message, "metrics": {}}


Task = tuple[str, tuple]  # (key, the arguments of the function run)


def _child(conn, fn: Callable, args: tuple) -> None:
    """Worker process body: run ``fn(*args)`` and send the outcome (or the exception) back."""
    try:
        out = fn(*args)
    except BaseException as exc:  # reported to the driver as this run's failure
        out = failure("exception", f"{type(exc).__name__}: {exc}")
    conn.send(out)
    conn.close()


class LocalExecutor:
    """One forked process per run, up to ``workers`` at once: a crash or a hang costs only its run."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)

    def run(self, fn: Callable, tasks: Iterable[Task], run_timeout: float | None,
            stop: Callable[[], bool] | None = None) -> Iterator[tuple[str, dict]]:
        """Run ``fn(*args)`` for every task; a run over ``run_timeout`` (+ 10 % and 5 s for start-up) is killed."""
        import multiprocessing
        from multiprocessing.connection import wait

        methods = multiprocessing.get_all_start_methods()
        ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
        pending = list(tasks)[::-1]
        active: dict[str, tuple] = {}
        limit = None if run_timeout is None else 1.1 * run_timeout + 5.0
        try:
            while pending or active:
                if stop and stop():  # the runs in progress are dropped (a resumed sweep reruns them)
                    return
                while pending and len(active) < self.workers:
                    key, args = pending.pop()
                    recv, send = ctx.Pipe(duplex=False)
                    proc = ctx.Process(target=_child, args=(send, fn, args), daemon=True)
                    proc.start()
                    send.close()
                    active[key] = (proc, recv, time.monotonic())
                if not active:
                    return
                ready = set(wait([a[1] for a in active.values()] + [a[0].sentinel for a in active.values()], timeout=0.2))
                now = time.monotonic()
                for key, (proc, recv, started) in list(active.items()):
                    out = None
                    if recv in ready or proc.sentinel in ready:
                        try:
                            out = recv.recv() if recv.poll() else None
                        except (EOFError, OSError):
                            out = None
                        proc.join()
                        if out is None:
                            code = proc.exitcode
                            how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                            out = failure("worker_crashed", f"the worker process died ({how})")
                    elif limit is not None and now - started > limit:
                        proc.kill()
                        proc.join()
                        out = failure("timeout", f"killed after {now - started:.1f} s (run timeout {run_timeout:g} s)")
                    if out is not None:
                        recv.close()
                        del active[key]
                        yield key, out
        finally:
            for proc, recv, _ in active.values():
                proc.kill()
                proc.join()
                recv.close()
