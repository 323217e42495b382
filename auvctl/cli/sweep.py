"""``auvctl sweep``: a parameter sweep or Monte Carlo study, every finished run kept as it arrives."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Any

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
    key_values,
    make_executor,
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
    from auvctl.config.specfile import read_spec
    from auvctl.studies.executors import DaskExecutor
    from auvctl.studies.folders import FileKind, default_sweep_folder, file_kind
    from auvctl.studies.sweep import check_sweep, run_sweep, sweep_from_scenario, sweep_of

    extra: dict[str, Any] = {}
    options: dict[str, str] = {}  # the option that gave each axis, named in its errors
    if grid:
        from auvctl.config.strict_yaml import load_value

        extra["grid"] = {k: [load_value(v.strip(), key_path=k) for v in text.split(",")]
                         for k, text in key_values(grid, "--grid").items()}
        options.update(dict.fromkeys(extra["grid"], "--grid"))
    if random_:
        extra["random"] = key_values(random_, "--random")
        options.update(dict.fromkeys(extra["random"], "--random"))
    for key, value in (("samples", samples), ("seed", seed), ("run_timeout", run_timeout), ("transient", transient),
                       ("logs", logs)):
        if value is not None:
            extra[key] = value
    if controllers_ is not None:
        extra["controllers"] = comma_list(controllers_)
    if overrides:
        extra["set"] = list(overrides)
    try:
        read = read_spec(source, "a sweep must be a YAML mapping (scenario, controllers, grid, ...)")
        sweep_file = file_kind(read.data) is FileKind.SWEEP
        if sweep_file:
            spec, base_dir = sweep_of(read, extra), source.resolve().parent
        else:
            spec, base_dir = sweep_from_scenario(source, extra), Path.cwd()
        check_sweep(spec, base_dir, options, read if sweep_file else None, loaded=lint)
        folder = out_dir if out_dir is not None else default_sweep_folder(source)
        runner = make_executor(executor, scheduler, workers)
    except AuvctlError as exc:
        fail(exc)
    if spec.random and spec.samples == 1:
        warning(f"random axes ({', '.join(spec.random)}) with 1 sample: one draw per grid point and controller; "
                "--samples N draws N")
    started = time.perf_counter()

    def line(done: int, failed: int, total: int, now: int) -> str:
        return render.sweep_progress(done, failed, total, now, time.perf_counter() - started)

    try:
        with Signals() as signals, uncompiled_warnings(), progress("sweep", "{task.description}", total=None,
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
