"""``auvctl tune``: tune a controller's parameters on training scenarios, every evaluation kept."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer

from auvctl.analysis import render
from auvctl.cli.console import (
    COUNT,
    ERROR,
    EXIT_SIM_FAILED,
    STOPPED,
    Signals,
    emit,
    fail,
    progress,
    tell,
)
from auvctl.cli.help import examples
from auvctl.cli.notices import uncompiled_warnings
from auvctl.cli.options import (
    AllowPluginsOption,
    Executor,
    ExecutorOption,
    PlotsOption,
    SchedulerOption,
    SetOption,
    SvgOption,
    WorkersOption,
    choices,
    figure_format,
    key_values,
    make_executor,
)
from auvctl.core.errors import AuvctlError

EPILOG = examples(
    "auvctl tune results/tuned/smc.tune.yaml",
    "auvctl tune scenarios/paper_case2.yaml -c smc -p controller.gains.kT=0.2:10:log "
    "-p controller.gains.lam1=0.1:10:log --objective pos_err_rms_after --constraint 'sat_frac_tau_r<=0.1' "
    "--budget 40 --seed 1 --out runs/tune/smc",
    "auvctl tune results/tuned/smc.tune.yaml --executor dask --scheduler tcp://10.0.0.5:8786",
    "auvctl run scenarios/paper_case2.yaml --params runs/tune/smc/best.yaml",
    "auvctl compare scenarios/remus_case2.yaml --tuned runs/tuned",
)


class Method(StrEnum):
    de = "de"
    random = "random"


def tune(
    sources: Annotated[
        list[Path], typer.Argument(metavar="FILE",
                                   help="A tune YAML file, or the training scenario files.", show_default=False)
    ],
    controller: Annotated[
        str | None, typer.Option("--controller", "-c", metavar="NAME", help="The controller to tune.")
    ] = None,
    param: Annotated[
        list[str] | None,
        typer.Option("--param", "-p", metavar="KEY.PATH=LOW:HIGH[:log]",
                     help="A tuned parameter and its range (repeatable)."),
    ] = None,
    objective: Annotated[
        str | None,
        typer.Option(metavar="EXPRESSION",
                     help="Expression over metric names to minimise, averaged over the scenarios, e.g. "
                     "'pos_err_rms_after + 0.001*effort_T'."),
    ] = None,
    constraint: Annotated[
        list[str] | None,
        typer.Option("--constraint", metavar="METRIC<OP>NUMBER",
                     help="A requirement every run must meet, e.g. 'sat_frac_tau_r<=0.05' (repeatable); a violation "
                     "is penalised."),
    ] = None,
    budget: Annotated[int | None, typer.Option(metavar="N", help="Parameter sets evaluated, at most.", min=1)] = None,
    method: Annotated[
        Method | None, typer.Option(metavar=choices(Method),
                                    help="de: differential evolution (scipy); random: uniform draws.")
    ] = None,
    seed: Annotated[int | None, typer.Option(metavar="N", help="Seed of the optimiser.", min=0)] = None,
    overrides: SetOption = None,
    workers: WorkersOption = None,
    executor: ExecutorOption = Executor.local,
    scheduler: SchedulerOption = None,
    out_dir: Annotated[
        Path | None, typer.Option("--out", "-o", metavar="DIR", help="Output folder (default: runs/tune/CONTROLLER).")
    ] = None,
    resume: Annotated[
        bool,
        typer.Option("--resume", help="Continue the tune in --out; finished evaluations are not re-simulated."),
    ] = False,
    allow_plugins: AllowPluginsOption = False,
    plots: PlotsOption = None,
    svg: SvgOption = False,
) -> None:
    """Tune a controller's parameters on training scenarios; every evaluation is kept as it finishes.

    Writes OUT/history.jsonl (every parameter set: values, objective, metrics, statuses, why it was
    penalised), OUT/best.yaml (an overlay for `auvctl run --params` and `auvctl compare --params`),
    and OUT/convergence.png (also into --plots DIR, as SVG with --svg). A run that fails or breaks a
    constraint is penalised, never dropped; exit 3 when every evaluated set had a failed run (nothing was tuned).
    Ctrl-C stops (exit 130); --resume continues with the same result as an uninterrupted tune.
    """
    from auvctl.analysis.plots import plot_convergence
    from auvctl.io.atomic import check_folder_target, check_target
    from auvctl.io.study_folder import BEST, CONVERGENCE, HISTORY
    from auvctl.studies.executors import DaskExecutor
    from auvctl.studies.folders import default_tune_folder
    from auvctl.studies.tune import run_tune
    from auvctl.studies.tune_eval import best_row, term_values
    from auvctl.studies.tune_spec import is_tune_file, load_tune, on_bounds, tune_from_scenarios

    extra: dict[str, Any] = {}
    if param:
        extra["params"] = key_values(param, "--param")
    for key, value in (("controller", controller), ("objective", objective), ("budget", budget),
                       ("method", method.value if method else None), ("seed", seed)):
        if value is not None:
            extra[key] = value
    if constraint:
        extra["constraints"] = list(constraint)
    if overrides:
        extra["set"] = list(overrides)
    try:
        if len(sources) == 1 and is_tune_file(sources[0]):
            spec, base_dir = load_tune(sources[0], extra)
        else:
            spec, base_dir = tune_from_scenarios(list(sources), extra)
        runner = make_executor(executor, scheduler, workers)
        figure = None if plots is None else check_target(  # its place checked before the tune
            check_folder_target(plots) / f"convergence.{figure_format(svg)}", overwrite=True)
    except AuvctlError as exc:
        fail(exc)
    folder = out_dir if out_dir is not None else default_tune_folder(spec.controller)
    try:
        with Signals() as signals, uncompiled_warnings(), progress(
                f"tuning {spec.controller}", COUNT, "best {task.description}", total=spec.budget,
                description="-") as update:
            show = None if update is None else lambda done, total, best: update(
                completed=done, total=total, description="-" if best is None else f"{best:.6g}")
            result = run_tune(spec, base_dir, folder, workers, resume, show, signals.stopped, runner)
    except AuvctlError as exc:
        fail(exc)
    finally:
        if isinstance(runner, DaskExecutor):
            runner.close()
    if result.history:
        plot_convergence(result.history, folder / CONVERGENCE, spec.objective)
        if figure is not None:
            try:
                tell(f"figures: {plot_convergence(result.history, figure, spec.objective)}")
            except AuvctlError as exc:  # its place was taken while the tune ran
                fail(exc)
    terms = term_values(spec, best_row(result.history)) if result.history else []
    emit(render.tuned_output(spec.controller, spec.objective, spec.params, result.best_params,
                             result.best_objective, result.evaluations, result.simulated, folder,
                             terms, on_bounds(spec, result.best_params)))
    if result.interrupted:
        tell(("interrupted", STOPPED), "; continue with --resume")
        raise typer.Exit(signals.exit_code)
    if result.every_set_failed:  # nothing tuned: every set had a failed run (history.jsonl says why)
        tell(("every evaluated set had a failed run", ERROR), f"; see {folder / HISTORY}")
        raise typer.Exit(EXIT_SIM_FAILED)
    if result.found_nothing:  # nothing tuned: every set penalised, e.g. its objective undefined for every run
        tell(("no evaluated set had a defined objective within the constraints", ERROR),
             f"; nothing tuned, no {BEST} written; see {folder / HISTORY}")
        raise typer.Exit(EXIT_SIM_FAILED)
