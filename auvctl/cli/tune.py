"""``auvctl tune``: tune a controller's parameters on training scenarios, every evaluation kept."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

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
    executor_for,
    figure_format,
    key_values,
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
    from auvctl.io.study_folder import BEST, HISTORY
    from auvctl.studies.tune import run_tune, tune_figures, tune_output
    from auvctl.studies.tune_spec import TuneRequest, plan_tune

    request = TuneRequest(list(sources), controller, key_values(param or [], "--param"), objective,
                          list(constraint or []), budget, None if method is None else method.value, seed,
                          list(overrides or []), out_dir, plots, figure_format(svg))
    try:
        plan = plan_tune(request)
        with (executor_for(executor, scheduler, workers) as runner, Signals() as signals, uncompiled_warnings(),
              progress(f"tuning {plan.spec.controller}", COUNT, "best {task.description}", total=plan.spec.budget,
                       description="-") as update):
            show = None if update is None else lambda done, total, best: update(
                completed=done, total=total, description="-" if best is None else f"{best:.6g}")
            result = run_tune(plan.spec, plan.base_dir, plan.folder, workers, resume, show, signals.stopped, runner)
        figure = tune_figures(plan, result)
    except AuvctlError as exc:
        fail(exc)
    if figure is not None:
        tell(f"figures: {figure}")
    emit(tune_output(plan, result))
    if result.interrupted:
        tell(("interrupted", STOPPED), "; continue with --resume")
        raise typer.Exit(signals.exit_code)
    if result.every_set_failed:  # nothing tuned: every set had a failed run (history.jsonl says why)
        tell(("every evaluated set had a failed run", ERROR), f"; see {plan.folder / HISTORY}")
        raise typer.Exit(EXIT_SIM_FAILED)
    if result.found_nothing:  # nothing tuned: every set penalised, e.g. its objective undefined for every run
        tell(("no evaluated set had a defined objective within the constraints", ERROR),
             f"; nothing tuned, no {BEST} written; see {plan.folder / HISTORY}")
        raise typer.Exit(EXIT_SIM_FAILED)
