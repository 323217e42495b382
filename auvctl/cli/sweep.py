"""``auvctl sweep``: a parameter sweep or Monte Carlo study, every finished run kept as it arrives."""

from __future__ import annotations

import time
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any, assert_never

import typer

from auvctl.analysis import render
from auvctl.cli.console import EXIT_SIM_FAILED, STOPPED, Signals, fail, progress, tell
from auvctl.cli.help import examples
from auvctl.cli.options import AllowPluginsOption, SetOption, choices, comma_list, key_values
from auvctl.core.errors import AuvctlError

EPILOG = examples(
    "auvctl sweep scenarios/sweeps/paper_case2_robustness.yaml",
    "auvctl sweep scenarios/paper_case2.yaml --grid disturbances.items.0.amplitude=0.5,1,2 "
    "--random initial_state.x=uniform(-5,5) --samples 10 --seed 1 -c neso_backstepping,smc",
    "auvctl sweep study.yaml --resume --executor dask --scheduler tcp://10.0.0.5:8786",
    "auvctl report runs/sweeps/paper_case2_robustness",
)


class Executor(StrEnum):
    local = "local"
    dask = "dask"


def sweep(
    source: Annotated[
        Path, typer.Argument(metavar="FILE",
                             help="Sweep YAML file, or a scenario YAML file swept by the options.", show_default=False)
    ],
    grid: Annotated[
        list[str] | None,
        typer.Option("--grid", "-g", metavar="KEY.PATH=V1,V2,...",
                     help="A grid axis (repeatable); axes form a Cartesian product."),
    ] = None,
    random_: Annotated[
        list[str] | None,
        typer.Option("--random", "-r", metavar="KEY.PATH=DIST",
                     help="A random axis (repeatable): uniform(a,b), normal(mean,std) or choice(v1,v2,...)."),
    ] = None,
    samples: Annotated[
        int | None, typer.Option(metavar="N", help="Random draws per grid point and controller.", min=1)
    ] = None,
    seed: Annotated[int | None, typer.Option(metavar="N", help="Seed of the random draws.", min=0)] = None,
    controllers_: Annotated[
        str | None,
        typer.Option("--controllers", "-c", metavar="NAMES",
                     help="Comma-separated controllers (default: the scenario's)."),
    ] = None,
    overrides: SetOption = None,
    out_dir: Annotated[
        Path | None, typer.Option("--out", "-o", metavar="DIR", help="Output folder (default: runs/sweeps/NAME).")
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(metavar="N", help="Local worker processes, or local Dask workers (default: all cores).", min=1),
    ] = None,
    executor: Annotated[
        Executor, typer.Option(metavar=choices(Executor), help="Where runs execute: local processes, or Dask.")
    ] = Executor.local,
    scheduler: Annotated[
        str | None,
        typer.Option(metavar="ADDRESS",
                     help="With --executor dask: address of an existing scheduler, e.g. tcp://host:8786 "
                     "(default: start a local cluster)."),
    ] = None,
    run_timeout: Annotated[
        float | None,
        typer.Option("--run-timeout", metavar="SECONDS", min=0.0,
                     help="Wall-clock budget per run; a run over it is recorded as failed."),
    ] = None,
    transient: Annotated[
        float | None, typer.Option(metavar="SECONDS",
                                   help="Seconds excluded from the '_after' metrics (default 20).", min=0.0)
    ] = None,
    logs: Annotated[
        bool | None, typer.Option("--logs/--no-logs", help="Keep one HDF5 log per run (default: yes).")
    ] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue the sweep in --out: run only what has no manifest line.")
    ] = False,
    allow_plugins: AllowPluginsOption = False,
) -> None:
    """Run a parameter sweep or Monte Carlo study; every finished run is kept as it arrives.

    Runs are controller x grid point x sample. Each finished run's log goes to OUT/runs/ and a line
    to OUT/manifest.jsonl; a run that raises, crashes its worker or exceeds --run-timeout is
    recorded as failed and the sweep goes on (exit 3 at the end). Ctrl-C stops it (exit 130);
    --resume continues. `auvctl report OUT` gives the statistics.
    """
    from auvctl.studies.executors import DaskExecutor, LocalExecutor
    from auvctl.studies.folders import default_sweep_folder
    from auvctl.studies.sweep import is_sweep_file, load_sweep, run_sweep, sweep_from_scenario

    extra: dict[str, Any] = {}
    if grid:
        from auvctl.config.strict_yaml import load_value

        extra["grid"] = {k: [load_value(v.strip(), key_path=k) for v in text.split(",")]
                         for k, text in key_values(grid, "--grid").items()}
    if random_:
        extra["random"] = key_values(random_, "--random")
    for key, value in (("samples", samples), ("seed", seed), ("run_timeout", run_timeout), ("transient", transient),
                       ("logs", logs)):
        if value is not None:
            extra[key] = value
    if controllers_ is not None:
        extra["controllers"] = comma_list(controllers_)
    if overrides:
        extra["set"] = list(overrides)
    try:
        if is_sweep_file(source):
            spec, base_dir = load_sweep(source, extra)
        else:
            spec, base_dir = sweep_from_scenario(source, extra), Path.cwd()
        folder = out_dir if out_dir is not None else default_sweep_folder(source)
        match executor:
            case Executor.local:
                runner: LocalExecutor | DaskExecutor = LocalExecutor(workers)
            case Executor.dask:
                runner = DaskExecutor(scheduler, workers)
            case _:
                assert_never(executor)
    except AuvctlError as exc:
        fail(exc)
    started = time.perf_counter()

    def line(done: int, failed: int, total: int, now: int) -> str:
        return render.sweep_progress(done, failed, total, now, time.perf_counter() - started)

    try:
        with Signals() as signals, progress("sweep", "{task.description}", total=None,
                                            description="starting") as update:
            show = None if update is None else lambda done, failed, total, now: update(
                completed=done, total=total, description=line(done, failed, total, now))
            outcome = run_sweep(spec, base_dir, folder, runner, resume, show, signals.stopped)
    except AuvctlError as exc:
        fail(exc)
    finally:
        if isinstance(runner, DaskExecutor):
            runner.close()
    n_failed = len(outcome.failed)
    tell(render.sweep_outcome(folder, outcome.total, outcome.skipped, len(outcome.executed), n_failed,
                              outcome.wall_time))
    if outcome.interrupted:
        tell(("interrupted", STOPPED), "; continue with --resume")
        raise typer.Exit(signals.exit_code)
    if n_failed:
        raise typer.Exit(EXIT_SIM_FAILED)
