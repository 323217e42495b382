"""``auvctl run``: simulate one scenario, write its log and metrics, print the metrics."""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from auvctl.analysis import render
from auvctl.analysis.render import Format
from auvctl.cli.console import (
    EXIT_SIM_FAILED,
    STOPPED,
    Signals,
    emit,
    error,
    fail,
    tell,
)
from auvctl.cli.help import examples
from auvctl.cli.notices import lint, run_progress, tell_notes
from auvctl.cli.options import (
    AllowPluginsOption,
    ControllerOption,
    ForceOption,
    PlotsOption,
    ScenarioArgument,
    SetOption,
    SvgOption,
    TimeoutOption,
    TransientOption,
    write_figures,
)
from auvctl.core.errors import AuvctlError
from auvctl.core.outcome import Status

EPILOG = examples(
    "auvctl run scenarios/paper_case1.yaml",
    "auvctl run scenarios/paper_case2.yaml --out runs/case2.h5 --set controller.gains.k1=5",
    "auvctl run scenarios/paper_case1.yaml --json --controller smc --set controller.gains.kT=2",
)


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
        from auvctl.io.log import metrics_path
        from auvctl.studies.runs import RunRequest, execute, plan_run

        notes: list[str] = []
        try:
            sc, log_path = plan_run(scenario, overrides or [], controller, params, out_path, force, notes)
        except AuvctlError as exc:
            fail(exc)
        tell_notes(notes)
        lint(sc, scenario)
        with Signals() as signals:  # a run that raises (a broken plugin, say) is a failed run with its log
            record = execute(RunRequest(sc, log=log_path, metrics_json=True, overwrite=force, transient=transient,
                                        timeout=timeout, stop=signals.stop, monitor=run_progress,
                                        keep_result=plots is not None))
        if record.log is None:  # its log or metrics file could not be written
            error(record.message)
            raise typer.Exit(EXIT_SIM_FAILED)
        title = f"{sc.name} / {sc.controller.name} (transient {transient:g} s)"
        emit(render.run_output(record, title, log_path, metrics_path(log_path)),
             Format.json if as_json else Format.table)
        if plots is not None and record.result is not None:
            write_figures([record.result], plots, svg, transient)
        if record.status is Status.INTERRUPTED:
            tell((record.message, STOPPED), f" (log kept: {log_path})")
            raise typer.Exit(signals.exit_code)
        if not record.ok:
            error(f"simulation failed: {record.message} (partial log kept: {log_path})")
            raise typer.Exit(EXIT_SIM_FAILED)
