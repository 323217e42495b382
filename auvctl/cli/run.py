"""``auvctl run``: simulate one scenario, write its log and metrics, print the metrics."""

from __future__ import annotations

import gc
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from auvctl.analysis import render
from auvctl.cli.console import (
    EXIT_SIM_FAILED,
    STOPPED,
    Signals,
    error,
    fail,
    note,
    print_error,
    print_json,
    print_lines,
    print_table,
    progress,
    tell,
    warning,
)
from auvctl.cli.help import examples
from auvctl.cli.options import (
    AllowPluginsOption,
    ForceOption,
    PlotsOption,
    ScenarioArgument,
    SetOption,
    SvgOption,
    TimeoutOption,
    TransientOption,
)
from auvctl.cli.plot import write_figures
from auvctl.core.errors import AuvctlError

if TYPE_CHECKING:
    from auvctl.config.scenario import Scenario
    from auvctl.engine.bind import CompileEvent
    from auvctl.result import SimulationResult

EPILOG = examples(
    "auvctl run scenarios/paper_case1.yaml",
    "auvctl run scenarios/paper_case2.yaml --out runs/case2.h5 --set controller.gains.k1=5",
    "auvctl run scenarios/paper_case1.yaml --json --controller smc --set controller.gains.kT=2",
)


ControllerOption = Annotated[
    str | None,
    typer.Option("--controller", "-c", metavar="NAME",
                 help="Run with this controller (auvctl controllers), from its own defaults or the scenario's "
                 "controllers.NAME section: the scenario's gains and options for another controller are not kept."),
]


def tell_compile(event: CompileEvent) -> None:
    """The line on stderr when numba starts compiling a controller on a plant, and the one when it is done."""
    part = "" if event.part == "integrator" else f" ({event.part})"
    if event.seconds is None:
        tell(f"compiling {event.controller} on {event.plant}{part} (once; cached) ...")
    else:
        tell(f"... {'failed after' if event.failed else 'done in'} {event.seconds:.1f} s")


def tell_notes(notes: list[str]) -> None:
    """What loading the scenario changed beyond what was asked (a switched controller's gains left out)."""
    for text in notes:
        note(text)


def lint(scenario: Scenario, source: Path) -> None:
    """The scenario lint's warnings on stderr (``auvctl.config.lint``): settings that cannot work as meant."""
    from auvctl.config.lint import lint_scenario

    for finding in lint_scenario(scenario):
        warning(f"{source}: {finding}")


@contextmanager
def cycle_collection_paused() -> Iterator[None]:
    """Python's cyclic garbage collector off within the block, and the heap it built frozen after it (the
    collector as it was). A run's start-up makes ~1e5 long-lived objects (numba's type registries, pydantic's
    validators) that the collector would walk again and again, and once more when it is back on (~0.12 s
    of a warm ``auvctl run``); the few cycles the run leaves are frozen with them (freed with the process)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if enabled:
            gc.enable()


def simulate_with_progress(scenario: Scenario, timeout: float | None = None,
                           stop: Callable[[], str | None] | None = None) -> SimulationResult:
    """Simulate with a progress bar of simulated time on stderr (when the console animates), and a line
    when numba compiles (whether or not stderr is a terminal)."""
    from auvctl.engine.bind import compile_notices
    from auvctl.simulation import simulate

    with compile_notices(tell_compile), progress(
            "{task.description}", "t = {task.completed:.0f} / {task.total:.0f} s",
            total=scenario.t_end, description=f"simulating {scenario.name} / {scenario.controller.name}") as update:
        if update is None:
            return simulate(scenario, timeout=timeout, stop=stop)
        return simulate(scenario, progress=lambda t: update(completed=t), timeout=timeout, stop=stop)


def run(
    scenario: ScenarioArgument,
    out_path: Annotated[
        Path | None,
        typer.Option("--out", "-o", metavar="FILE",
                     help="HDF5 log to write, its folders created (default: runs/NAME.h5; runs/NAME-tuned.h5 "
                     "with --params; runs/NAME-HASH.h5 with --set, HASH of the overrides)."),
    ] = None,
    controller: ControllerOption = None,
    overrides: SetOption = None,
    transient: TransientOption = 20.0,
    as_json: Annotated[bool, typer.Option("--json", help="Print only the metrics JSON on stdout.")] = False,
    force: ForceOption = False,
    timeout: TimeoutOption = None,
    params: Annotated[
        Path | None,
        typer.Option("--params", metavar="TUNED.yaml",
                     help="Apply tuned values (best.yaml of auvctl tune): runs the tuned controller with them."),
    ] = None,
    allow_plugins: AllowPluginsOption = False,
    plots: PlotsOption = None,
    svg: SvgOption = False,
) -> None:
    """Simulate a scenario, write its HDF5 log and metrics JSON, and print the metrics.

    A failed run (non-finite state, step size collapse, step budget, --timeout) exits 3 and an
    interrupted one (Ctrl-C, SIGTERM) 130 or 143; either way the log up to that moment is kept,
    with its status and reason. Logs are written atomically: the final path only ever holds a
    complete file.
    """
    with cycle_collection_paused():
        from auvctl.analysis.report import baseline_provenance
        from auvctl.config.scenario import load_scenario
        from auvctl.core.strict_json import with_status
        from auvctl.io.log import metrics_path, write_log, write_metrics_json
        from auvctl.studies.folders import default_log, prepare_log
        from auvctl.studies.runs import guarded_run

        notes: list[str] = []
        try:
            sc = load_scenario(scenario, overrides or [], controller=controller, notes=notes)
            if params is not None:
                from auvctl.config.overlay import read_overlay, with_params

                overlay = read_overlay(params)
                sc = with_params(sc, overlay.controller or sc.controller.name, overlay.set, scenario.resolve().parent)
            log_path = out_path if out_path is not None else default_log(sc.name, params is not None, overrides or [])
            prepare_log(log_path, force)
        except AuvctlError as exc:
            fail(exc)
        tell_notes(notes)
        lint(sc, scenario)
        with Signals() as signals:
            # a run that raises (a broken plugin, say) is a failed run with its log, like any other
            result, metrics = guarded_run(sc, transient, lambda s: simulate_with_progress(s, timeout, signals.stop))
            summary: dict[str, Any] = {
                "scenario": sc.name,
                "controller": sc.controller.name,
                "status": result.status,
                "reason": result.reason,
                "message": result.message,
                "log": str(log_path),
                "transient": transient,
                **baseline_provenance(result),
                "integrator": result.stats,
            }
            try:
                write_log(result, log_path, metrics=metrics, transient=transient, overwrite=force,
                          compression=sc.logging.compression)
                mpath = write_metrics_json(metrics, metrics_path(log_path), extra=summary, overwrite=force)
            except AuvctlError as exc:
                print_error(exc)
                raise typer.Exit(EXIT_SIM_FAILED) from None
        if as_json:
            print_json({**summary, **with_status(metrics)})
        else:
            print_table(render.metrics_table(metrics, f"{sc.name} / {sc.controller.name} (transient {transient:g} s)"))
            print_lines(render.run_summary(result.status, result.message, result.stats, log_path, mpath))
        if plots is not None:
            write_figures([result], plots, svg, transient)
        if result.status == "interrupted":
            tell((result.message, STOPPED), f" (log kept: {log_path})")
            raise typer.Exit(signals.exit_code)
        if not result.ok:
            error(f"simulation failed: {result.message} (partial log kept: {log_path})")
            raise typer.Exit(EXIT_SIM_FAILED)
