"""Many runs at once: a list of scenarios simulated across the machine's cores, metrics kept.

``simulate_many`` is what ``auvctl batch`` and tuning build on. It runs the scenarios on warm
worker processes (``auvctl.studies.executors.LocalExecutor``: a run that crashes or hangs costs only
itself) or on any other executor (Dask); only the records (metrics, not signals) travel back. For
local workers the controllers are compiled once in the parent first, so forked workers start with
compiled code; other executors get each scenario as YAML text with its folder, as a sweep's runs.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from auvctl.analysis.metrics import DEFAULT_TRANSIENT
from auvctl.config.scenario import Scenario
from auvctl.result import RunRecord
from auvctl.studies.executors import Executor, LocalExecutor, Task
from auvctl.studies.runs import RunRequest, execute


def simulate_one(scenario: Scenario, transient: float) -> RunRecord:
    """Simulate one scenario into its record (run id: the scenario's name); any exception (a broken
    plugin, say) becomes a failed run (``auvctl.studies.runs.execute``)."""
    return execute(RunRequest(scenario, transient=transient))


def simulate_text(scenario_yaml: str, base_dir: str, transient: float) -> RunRecord:
    """``simulate_one`` of a scenario given as its YAML text and folder: what travels to a remote
    worker, which resolves a module:attribute controller beside the scenario, as a sweep's runs do."""
    from auvctl.config.reading import parse_scenario

    return simulate_one(parse_scenario(scenario_yaml, "<batch run>", base_dir=Path(base_dir)), transient)


WARM: set[tuple] = set()  # the engines ``warm_up`` compiled (or loaded) in this process, by ``engine_key``


def engine_key(sc: Scenario) -> tuple:
    """What selects a scenario's compiled engine: controller, vehicle, kernel (integrator or sampled) and
    whether it is compiled."""
    from auvctl.engine.integrators import integrator_for

    return sc.controller.name, sc.plant.vehicle, integrator_for(sc).name, sc.integrator.compiled


def warm_up(scenarios: list[Scenario]) -> None:
    """Compile (or load from the cache) each distinct engine in this process, on a 0.1 s run of the
    first scenario that uses it, once per process (an exception there is left to the real run)."""
    for sc in scenarios:
        key = engine_key(sc)
        if key not in WARM:
            WARM.add(key)
            simulate_one(sc.model_copy(update={"duration": min(sc.t_end, 0.1)}), 0.0)


class BatchStopped(Exception):
    """``stop()`` ended a batch before all its runs had finished (their records are dropped)."""


def simulate_many(
    scenarios: list[Scenario], workers: int | None = None, transient: float = DEFAULT_TRANSIENT,
    progress: Callable[[int, int], None] | None = None, stop: Callable[[], bool] | None = None,
    executor: Executor | None = None, folders: list[Path] | None = None,
) -> list[RunRecord]:
    """Simulate every scenario, in order, on ``executor`` (default: ``workers`` local processes, all
    cores by default).

    ``folders``: each scenario's folder, where a worker other than a local one resolves its
    module:attribute references (default: the current folder). ``progress(done, total)`` is called as
    runs finish. Returns one ``RunRecord`` per scenario (run id: its name); a run whose worker dies is a
    failed one (``worker_crashed``), the others are unaffected. ``stop()`` is polled while the runs
    execute; ``BatchStopped`` when it returned True.
    """
    total = len(scenarios)
    records: dict[int, RunRecord] = {}
    executor = executor or LocalExecutor(min(workers or os.cpu_count() or 1, total or 1))
    fn: Callable[..., RunRecord]
    tasks: list[Task]
    if isinstance(executor, LocalExecutor):  # forked workers inherit what is compiled here
        warm_up(scenarios)
        fn, tasks = simulate_one, [(str(i), (sc, transient)) for i, sc in enumerate(scenarios)]
    else:
        where = [str(f) for f in folders] if folders else [str(Path.cwd())] * total
        fn, tasks = simulate_text, [(str(i), (sc.to_yaml(), where[i], transient)) for i, sc in enumerate(scenarios)]
    for done, (key, record) in enumerate(executor.run(fn, tasks, None, stop), start=1):
        sc = scenarios[int(key)]
        records[int(key)] = record.replace(run_id=sc.name, scenario=sc.name, controller=sc.controller.name)
        if progress is not None:
            progress(done, total)
    if len(records) < total:  # the executor returns early only when stop() says so
        raise BatchStopped
    return [records[i] for i in range(total)]
