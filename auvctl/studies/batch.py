"""Many runs at once: a list of scenarios simulated across the machine's cores, metrics kept.

``simulate_many`` is what ``auvctl batch`` builds on, ``simulate_stream`` (each record as its run ends) what
tuning does. They run the scenarios on warm worker processes (``auvctl.studies.executors.LocalExecutor``: a
run that crashes or hangs costs only itself) or on any other executor (Dask); only the records (metrics, not
signals) travel back. For local workers the controllers are compiled once in the parent first, so forked
workers start with compiled code; other executors get each scenario as YAML text with its folder, as a
sweep's runs.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Generator
from contextlib import closing
from pathlib import Path

from auvctl.analysis.metrics import DEFAULT_TRANSIENT
from auvctl.config.scenario import Scenario
from auvctl.result import RunRecord
from auvctl.studies.executors import Executor, LocalExecutor, Task, reading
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


def simulate_stream(
    scenarios: list[Scenario], workers: int | None = None, transient: float = DEFAULT_TRANSIENT,
    stop: Callable[[], bool] | None = None, executor: Executor | None = None, folders: list[Path] | None = None,
) -> Generator[tuple[int, RunRecord], None, None]:
    """Simulate every scenario on ``executor`` (default: ``workers`` local processes, all cores by default),
    yielding each one's index in ``scenarios`` and its ``RunRecord`` (run id: its name) as it finishes, in
    whatever order they do; it ends early, having yielded fewer, when ``stop()`` (polled while the runs
    execute) returns True. ``folders``: each scenario's folder, where a worker other than a local one resolves
    its module:attribute references (default: the current folder). A run whose worker dies is a failed one
    (``worker_crashed``), the others are unaffected. A caller that stops reading closes it (``contextlib.closing``):
    the runs still in progress end then, not when the generator is collected."""
    total = len(scenarios)
    executor = executor or LocalExecutor(min(workers or os.cpu_count() or 1, total or 1))
    fn: Callable[..., RunRecord]
    tasks: list[Task]
    if isinstance(executor, LocalExecutor):  # forked workers inherit what is compiled here
        warm_up(scenarios)
        fn, tasks = simulate_one, [(str(i), (sc, transient)) for i, sc in enumerate(scenarios)]
    else:
        where = [str(f) for f in folders] if folders else [str(Path.cwd())] * total
        fn, tasks = simulate_text, [(str(i), (sc.to_yaml(), where[i], transient)) for i, sc in enumerate(scenarios)]
    with reading(executor.run(fn, tasks, None, stop)) as runs:  # closed with this generator: the runs end with it
        for key, record in runs:
            sc = scenarios[int(key)]
            yield int(key), record.replace(run_id=sc.name, scenario=sc.name, controller=sc.controller.name)


def simulate_many(
    scenarios: list[Scenario], workers: int | None = None, transient: float = DEFAULT_TRANSIENT,
    progress: Callable[[int, int], None] | None = None, stop: Callable[[], bool] | None = None,
    executor: Executor | None = None, folders: list[Path] | None = None,
) -> list[RunRecord]:
    """``simulate_stream``'s records, one per scenario, in order; ``progress(done, total)`` is called as runs
    finish; ``BatchStopped`` when ``stop()`` returned True before every run had finished."""
    records: dict[int, RunRecord] = {}
    with closing(simulate_stream(scenarios, workers, transient, stop, executor, folders)) as stream:
        for done, (i, record) in enumerate(stream, start=1):
            records[i] = record
            if progress is not None:
                progress(done, len(scenarios))
    if len(records) < len(scenarios):  # the executor returns early only when stop() says so
        raise BatchStopped
    return [records[i] for i in range(len(scenarios))]
