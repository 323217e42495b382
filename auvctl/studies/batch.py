"""Many runs at once: a list of scenarios simulated across the machine's cores, metrics kept.

``simulate_many`` is what sweeps, Monte Carlo studies and tuning build on. It runs each scenario in
a process of its own (``auvctl.studies.executors.LocalExecutor``), so a run that crashes or hangs
costs only itself; only the records (metrics, not signals) travel back. Controllers are compiled
once in the parent first, so forked workers start with compiled code.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable

from auvctl.analysis.metrics import DEFAULT_TRANSIENT
from auvctl.config.scenario import Scenario
from auvctl.result import RunRecord
from auvctl.studies.executors import LocalExecutor
from auvctl.studies.runs import guarded_run


def simulate_one(scenario: Scenario, transient: float) -> RunRecord:
    """Simulate one scenario into its record (run id: the scenario's name); any exception (a broken
    plugin, say) becomes a failed run (``auvctl.studies.runs.guarded_run``)."""
    result, metrics = guarded_run(scenario, transient)
    return RunRecord.from_result(result, metrics, run_id=scenario.name, controller=scenario.controller.name)


def warm_up(scenarios: list[Scenario]) -> None:
    """Compile (or load from the cache) each distinct controller's engine in this process, on a
    0.1 s run of the first scenario that uses it (an exception there is left to the real run)."""
    seen = set()
    for sc in scenarios:
        key = (sc.controller.name, sc.integrator.method, sc.integrator.compiled)
        if key not in seen:
            seen.add(key)
            simulate_one(sc.model_copy(update={"duration": min(sc.t_end, 0.1)}), 0.0)


class BatchStopped(Exception):
    """``stop()`` ended a batch before all its runs had finished (their records are dropped)."""


def simulate_many(
    scenarios: list[Scenario], workers: int | None = None, transient: float = DEFAULT_TRANSIENT,
    progress: Callable[[int, int], None] | None = None, stop: Callable[[], bool] | None = None,
) -> list[RunRecord]:
    """Simulate every scenario, in order, on ``workers`` processes (default: all cores).

    ``progress(done, total)`` is called as runs finish. Returns one ``RunRecord`` per scenario (run
    id: its name); a run whose process dies is a failed one (``worker_crashed``), the others are unaffected.
    ``stop()`` is polled while the runs execute; ``BatchStopped`` when it returned True.
    """
    total = len(scenarios)
    warm_up(scenarios)
    records: dict[int, RunRecord] = {}
    tasks = [(str(i), (sc, transient)) for i, sc in enumerate(scenarios)]
    executor = LocalExecutor(min(workers or os.cpu_count() or 1, total or 1))
    for done, (key, record) in enumerate(executor.run(simulate_one, tasks, None, stop), start=1):
        sc = scenarios[int(key)]
        records[int(key)] = dataclasses.replace(record, run_id=sc.name, scenario=sc.name, controller=sc.controller.name)
        if progress is not None:
            progress(done, total)
    if len(records) < total:  # the executor returns early only when stop() says so
        raise BatchStopped
    return [records[i] for i in range(total)]
