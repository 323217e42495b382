"""``auvctl run``: simulate one scenario, write its log and metrics, print the metrics."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.markup import escape
from rich.table import Table

from auvctl.analysis.render import format_value
from auvctl.cli.console import EXIT_SIM_FAILED, Signals, err, fail, out, print_error, print_table, progress
from auvctl.cli.options import ForceOption, ScenarioArgument, SetOption, TimeoutOption, TransientOption
from auvctl.core.errors import AuvctlError

if TYPE_CHECKING:
    from auvctl.config.scenario import Scenario
    from auvctl.result import SimulationResult

EPILOG = (
    "Examples:\n\n"
    "  auvctl run scenarios/paper_case1.yaml\n\n"
    "  auvctl run scenarios/paper_case2.yaml --out runs/case2.h5 --set controller.gains.k1=5\n\n"
    "  auvctl run scenarios/paper_case1.yaml --json --set controller.name=no_neso "
    "--set controller.gains=null --set controller.options=null"
)


def metrics_table(metrics: dict, title: str) -> Table:
    """A Rich table of metric name, value and unit (definitions: ``auvctl.analysis.metrics.METRICS``)."""
    from auvctl.analysis.metrics import METRICS

    table = Table(title=title, title_justify="left")
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for name, value in metrics.items():
        m = METRICS.get(name)
        table.add_row(name, format_value(value), m.unit if m else "")
    return table


def prepare_output(path: Path, force: bool, default_folder: bool) -> None:
    """Fail (exit 2) before running if the log or its metrics file cannot be written."""
    from auvctl.io.log import check_output, metrics_path

    try:
        if default_folder:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise AuvctlError(f"cannot create the folder {path.parent}: {exc.strerror}") from None
        check_output(path, force)
        check_output(metrics_path(path), force)
    except AuvctlError as exc:
        fail(exc)


def simulate_with_progress(scenario: Scenario, timeout: float | None = None,
                           stop: Callable[[], str | None] | None = None) -> SimulationResult:
    """Simulate with a progress bar of simulated time on stderr (when the console animates)."""
    from auvctl.simulation import simulate

    with progress("[progress.description]{task.description}", "t = {task.completed:.0f} / {task.total:.0f} s",
                  total=scenario.t_end, description=f"simulating {scenario.name}") as update:
        if update is None:
            return simulate(scenario, timeout=timeout, stop=stop)
        return simulate(scenario, progress=lambda t: update(completed=t), timeout=timeout, stop=stop)


def run(
    scenario: ScenarioArgument,
    out_path: Annotated[
        Path | None, typer.Option("--out", "-o", help="HDF5 log to write (default: runs/NAME.h5).")
    ] = None,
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
) -> None:
    """Simulate a scenario, write its HDF5 log and metrics JSON, and print the metrics.

    A failed run (non-finite state, step size collapse, step budget, --timeout) exits 3 and an
    interrupted one (Ctrl-C, SIGTERM) 130 or 143; either way the log up to that moment is kept,
    with its status and reason. Logs are written atomically: the final path only ever holds a
    complete file.
    """
    from auvctl.analysis.metrics import compute_metrics
    from auvctl.config.scenario import load_scenario
    from auvctl.io.log import metrics_path, write_log, write_metrics_json

    try:
        sc = load_scenario(scenario, overrides or [])
        if params is not None:
            from auvctl.studies.tune import read_overlay, with_params

            overlay = read_overlay(params)
            sc = with_params(sc, overlay.controller or sc.controller.name, overlay.set, scenario.resolve().parent)
    except AuvctlError as exc:
        fail(exc)
    log_path = out_path if out_path is not None else Path("runs") / f"{sc.name}.h5"
    prepare_output(log_path, force, default_folder=out_path is None)
    with Signals() as signals:
        result = simulate_with_progress(sc, timeout, signals.stop)
        metrics = compute_metrics(result, transient=transient)
        summary: dict[str, Any] = {
            "scenario": sc.name,
            "controller": sc.controller.name,
            "status": result.status,
            "reason": result.reason,
            "message": result.message,
            "log": str(log_path),
            "transient": transient,
            "integrator": result.stats,
        }
        try:
            write_log(result, log_path, metrics=metrics, transient=transient, overwrite=force)
            mpath = write_metrics_json(metrics, metrics_path(log_path), extra=summary, overwrite=force)
        except AuvctlError as exc:
            print_error(exc)
            raise typer.Exit(EXIT_SIM_FAILED) from None
    if as_json:
        typer.echo(json.dumps({**summary, "metrics": metrics}, indent=2))
    else:
        st = result.stats
        print_table(metrics_table(metrics, f"{sc.name} / {sc.controller.name} (transient {transient:g} s)"))
        out.print(
            f"{result.status}: {result.message}; {st['method']}: {st['n_steps']} steps, {st['n_rhs']} RHS evaluations, "
            f"{st['n_jac']} Jacobians; wall time {st['wall_time']:.2f} s\nlog: {log_path}\nmetrics: {mpath}",
            highlight=False, soft_wrap=True,
        )
    if result.status == "interrupted":
        err.print(f"[bold yellow]{escape(result.message)}[/] (log kept: {escape(str(log_path))})", highlight=False)
        raise typer.Exit(signals.exit_code)
    if not result.ok:
        err.print(f"[bold red]simulation failed:[/] {escape(result.message)} "
                  f"(partial log kept: {escape(str(log_path))})", highlight=False)
        raise typer.Exit(EXIT_SIM_FAILED)
