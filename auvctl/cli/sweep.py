"""``auvctl sweep``: a parameter sweep or Monte Carlo study, every finished run kept as it arrives."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from auvctl.analysis import render
from auvctl.cli.console import EXIT_SIM_FAILED, STOPPED, Signals, fail, progress, tell, warning
from auvctl.cli.help import examples
from auvctl.cli.notices import lint, uncompiled_warnings
from auvctl.cli.options import (
    AllowPluginsOption,
    Executor,
    ExecutorOption,
    SchedulerOption,
    SetOption,
    WorkersOption,
    comma_list,
    executor_for,
    key_values,
)
from auvctl.core.errors import AuvctlError

EPILOG = examples(
    "auvctl sweep scenarios/sweeps/paper_case2_robustness.yaml",
    "auvctl sweep scenarios/paper_case2.yaml --grid disturbances.surge.1.amplitude=0.3,0.6,0.9 "
    "--random 'initial_state.x=uniform(-5,5)' --samples 10 --seed 1 -c neso_backstepping,smc",
    "auvctl sweep study.yaml --resume --executor dask --scheduler tcp://10.0.0.5:8786",
    "auvctl report runs/sweeps/paper_case2_robustness",
)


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
    workers: WorkersOption = None,
    executor: ExecutorOption = Executor.local,
    scheduler: SchedulerOption = None,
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
    from auvctl.studies.sweep import SweepRequest, plan_sweep, run_sweep

    request = SweepRequest(source, key_values(grid or [], "--grid"), key_values(random_ or [], "--random"), samples,
                           seed, None if controllers_ is None else comma_list(controllers_), list(overrides or []),
                           run_timeout, transient, logs, out_dir)
    try:
        plan = plan_sweep(request, loaded=lint)
    except AuvctlError as exc:
        fail(exc)
    for text in plan.warnings:
        warning(text)
    started = time.perf_counter()

    def line(done: int, failed: int, total: int, now: int) -> str:
        return render.sweep_progress(done, failed, total, now, time.perf_counter() - started)

    try:
        with (executor_for(executor, scheduler, workers) as runner, Signals() as signals, uncompiled_warnings(),
              progress("sweep", "{task.description}", total=None, description="starting") as update):
            show = None if update is None else lambda done, failed, total, now: update(
                completed=done, total=total, description=line(done, failed, total, now))
            outcome = run_sweep(plan.spec, plan.base_dir, plan.folder, runner, resume, show, signals.stopped)
    except AuvctlError as exc:
        fail(exc)
    n_failed = len(outcome.failed)
    tell(render.sweep_outcome(plan.folder, outcome.total, outcome.skipped, len(outcome.executed), n_failed,
                              outcome.wall_time))
    if outcome.interrupted:
        tell(("interrupted", STOPPED), "; continue with --resume")
        raise typer.Exit(signals.exit_code)
    if n_failed:
        raise typer.Exit(EXIT_SIM_FAILED)
