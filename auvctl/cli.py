"""The ``auvctl`` command line: a thin layer over the library that turns errors into one-line messages.

Exit codes, the same on every command: 0 success; 1 a threshold or regression check failed;
2 usage or input error; 3 a simulation failed (or its log could not be written); 130 interrupted
(SIGINT), 143 terminated (SIGTERM).
Data goes to stdout; diagnostics and progress go to stderr.
"""

from __future__ import annotations

import json
import math
import os
import signal
import sys
import time
from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from auvctl import __version__
from auvctl.core.errors import AuvctlError

EXIT_OK, EXIT_CHECK_FAILED, EXIT_USAGE, EXIT_SIM_FAILED, EXIT_INTERRUPTED, EXIT_TERMINATED = 0, 1, 2, 3, 130, 143

app = typer.Typer(
    name="auvctl",
    help="Simulate underactuated AUVs tracking trajectories; compare controllers under disturbances "
    "and input saturation.\n\nStart with: auvctl run scenarios/paper_case1.yaml",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode="markdown",
)
out = Console()  # stdout; rich finds the current sys.stdout at each print
err = Console(stderr=True)
WIDE = 200  # table width when stdout is not a terminal (files, pipes, CI logs): no wrapping at 80
_state = {"debug": False}

SetOption = Annotated[
    list[str],
    typer.Option("--set", "-s", metavar="KEY.PATH=VALUE", help="Override a scenario value (repeatable), e.g. controller.gains.k1=5."),
]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"auvctl {__version__}")
        raise typer.Exit(EXIT_OK)


@app.callback()
def _main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True, help="Show the version and exit.")] = False,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks for errors.")] = False,
) -> None:
    _state["debug"] = debug


def _print_error(exc: AuvctlError) -> None:
    """Print a user error on stderr, one message per line."""
    for line in str(exc).splitlines():  # escaped: a message may quote '[...]' from the user's file
        err.print(f"[bold red]error:[/] {escape(line)}", highlight=False, markup=True, soft_wrap=True)


def _fail(exc: AuvctlError) -> None:
    """Print a user error (one message per line) and exit 2 (with --debug: raise it)."""
    if _state["debug"]:
        raise exc
    _print_error(exc)
    raise typer.Exit(EXIT_USAGE)


def _print_table(table: Table) -> None:
    """Print a table on stdout (its title as a line of its own, not wrapped to the table's width),
    at full width when stdout is not a terminal."""
    console = out if out.is_terminal else Console(width=WIDE)
    if table.title:
        console.print(table.title, highlight=False, soft_wrap=True)
        table.title = None
    console.print(table)


def _fmt(value: float | None) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if value == 0 or 1e-3 <= abs(value) < 1e5:
        return f"{value:.4g}" if abs(value) < 1 else f"{value:.5g}"
    return f"{value:.3e}"


def metrics_table(metrics: dict, title: str) -> Table:
    """A Rich table of metric name, value and unit (definitions: ``auvctl.analysis.metrics.METRICS``)."""
    from auvctl.analysis.metrics import METRICS

    table = Table(title=title, title_justify="left")
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for name, value in metrics.items():
        m = METRICS.get(name)
        table.add_row(name, _fmt(value), m.unit if m else "")
    return table


def _animate() -> bool:
    """Progress bars only on a terminal stderr, and not with NO_COLOR set."""
    return err.is_terminal and not os.environ.get("NO_COLOR")


def _metric_names(text: str | None) -> list[str]:
    """The --metrics list, each name checked (all metrics when not given)."""
    from auvctl.analysis.report import select_metrics

    return select_metrics([m.strip() for m in text.split(",") if m.strip()] if text else None)


ForceOption = Annotated[bool, typer.Option("--force", "-f", help="Overwrite existing logs and metrics files.")]
TimeoutOption = Annotated[
    Optional[float],
    typer.Option("--timeout", metavar="SECONDS", min=0.0,
                 help="Wall-clock budget per run (compiling included); a run over it fails (exit 3), its log kept."),
]


class _Signals:
    """SIGINT and SIGTERM while simulating: the first asks the run to stop (it ends as interrupted,
    with its log written); a second one exits at once."""

    def __init__(self) -> None:
        self.received: str | None = None

    def __enter__(self) -> _Signals:
        self._old = {s: signal.signal(s, self._handle) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc) -> None:
        for s, handler in self._old.items():
            signal.signal(s, handler)

    def _handle(self, signum: int, frame) -> None:
        if self.received is not None:
            raise KeyboardInterrupt
        self.received = signal.Signals(signum).name

    def stop(self) -> str | None:
        """The signal received, if any (polled by the simulation)."""
        return self.received

    @property
    def exit_code(self) -> int:
        return EXIT_TERMINATED if self.received == "SIGTERM" else EXIT_INTERRUPTED


def _prepare_output(path: Path, force: bool, default_folder: bool) -> None:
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
        _fail(exc)


def _progress_simulate(scenario, timeout: float | None = None, stop=None):
    """Simulate with a progress bar on stderr when ``_animate()`` allows it."""
    from auvctl.simulation import simulate

    if not _animate():
        return simulate(scenario, timeout=timeout, stop=stop)
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn("[progress.description]{task.description}"), BarColumn(),
        TextColumn("t = {task.completed:.0f} / {task.total:.0f} s"), TimeElapsedColumn(),
        console=err, transient=True,
    ) as bar:
        task = bar.add_task(f"simulating {scenario.name}", total=scenario.t_end)
        return simulate(scenario, progress=lambda t: bar.update(task, completed=t), timeout=timeout, stop=stop)


@app.command(
    epilog="Examples:\n\n"
    "  auvctl run scenarios/paper_case1.yaml\n\n"
    "  auvctl run scenarios/paper_case2.yaml --out runs/case2.h5 --set controller.gains.k1=5\n\n"
    "  auvctl run scenarios/paper_case1.yaml --json --set controller.name=no_neso "
    "--set controller.gains=null --set controller.options=null",
)
def run(
    scenario: Annotated[Path, typer.Argument(help="Scenario YAML file.", show_default=False)],
    out_path: Annotated[Optional[Path], typer.Option("--out", "-o", help="HDF5 log to write (default: runs/NAME.h5).")] = None,
    overrides: SetOption = [],
    transient: Annotated[float, typer.Option(help="Seconds excluded from the '_after' metrics.", min=0.0)] = 20.0,
    as_json: Annotated[bool, typer.Option("--json", help="Print only the metrics JSON on stdout.")] = False,
    force: ForceOption = False,
    timeout: TimeoutOption = None,
    params: Annotated[Optional[Path], typer.Option("--params", metavar="TUNED.yaml", help="Apply tuned values (best.yaml of auvctl tune): runs the tuned controller with them.")] = None,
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
        sc = load_scenario(scenario, overrides)
        if params is not None:
            from auvctl.studies.tune import read_overlay, with_params

            overlay = read_overlay(params)
            sc = with_params(sc, overlay.controller or sc.controller.name, overlay.set, scenario.resolve().parent)
    except AuvctlError as exc:
        _fail(exc)
    log_path = out_path if out_path is not None else Path("runs") / f"{sc.name}.h5"
    _prepare_output(log_path, force, default_folder=out_path is None)
    with _Signals() as signals:
        result = _progress_simulate(sc, timeout, signals.stop)
        metrics = compute_metrics(result, transient=transient)
        summary = {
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
            _print_error(exc)
            raise typer.Exit(EXIT_SIM_FAILED) from None
    if as_json:
        typer.echo(json.dumps({**summary, "metrics": metrics}, indent=2))
    else:
        st = result.stats
        _print_table(metrics_table(metrics, f"{sc.name} / {sc.controller.name} (transient {transient:g} s)"))
        out.print(
            f"{result.status}: {result.message}; {st['method']}: {st['n_steps']} steps, {st['n_rhs']} RHS evaluations, "
            f"{st['n_jac']} Jacobians; wall time {st['wall_time']:.2f} s\nlog: {log_path}\nmetrics: {mpath}",
            highlight=False, soft_wrap=True,
        )
    if result.status == "interrupted":
        err.print(f"[bold yellow]{escape(result.message)}[/] (log kept: {escape(str(log_path))})", highlight=False)
        raise typer.Exit(signals.exit_code)
    if not result.ok:
        err.print(f"[bold red]simulation failed:[/] {escape(result.message)} (partial log kept: {escape(str(log_path))})",
                  highlight=False)
        raise typer.Exit(EXIT_SIM_FAILED)


def _overlays(params: list[Path], tuned: Path | None) -> dict[str, list[str]]:
    """Tuned overrides by controller, from --params files and DIR/*/best.yaml of --tuned."""
    from auvctl.studies.tune import read_overlay

    files = list(params)
    if tuned is not None:
        found = sorted(tuned.glob("*/best.yaml"))
        if not found:
            raise AuvctlError(f"{tuned}: no */best.yaml in it", hint="give the folder holding one auvctl tune --out per controller")
        files += found
    out: dict[str, list[str]] = {}
    for path in files:
        overlay = read_overlay(path)
        if overlay.controller is None:
            raise AuvctlError(f"{path}: names no controller; compare needs to know which one it tunes")
        if overlay.controller in out:
            raise AuvctlError(f"{path}: a second set of tuned values for {overlay.controller}")
        out[overlay.controller] = overlay.set
    return out


def comparison_table(comp) -> Table:
    """Metrics side by side, one column per controller, with the ratio to the baseline."""
    from auvctl.analysis.metrics import METRICS

    table = Table(title=f"{comp.scenario}: controllers compared (baseline {comp.baseline}, transient {comp.transient:g} s)",
                  title_justify="left")
    table.add_column("metric")
    table.add_column("unit")
    for run in comp.runs:
        table.add_column(run.controller, justify="right")
    table.add_row("status", "", *[
        "[green]success[/]" if r.ok else f"[red]failed[/] ({r.reason})" for r in comp.runs
    ])
    names = next((list(r.metrics) for r in comp.runs if r.metrics), list(METRICS))
    for name in names:
        cells = []
        for r in comp.runs:
            value = r.metrics.get(name)
            rt = r.ratios.get(name)
            cell = _fmt(value)
            if r.controller != comp.baseline and rt is not None:
                cell += f" [dim](x{rt:.3g})[/]"
            cells.append(cell)
        table.add_row(name, METRICS[name].unit if name in METRICS else "", *cells)
    return table


@app.command(
    epilog="Examples:\n\n"
    "  auvctl compare scenarios/paper_case2.yaml --controllers neso_backstepping,no_neso,smc\n\n"
    "  auvctl compare scenarios/paper_case1.yaml -c neso_backstepping,no_neso --baseline no_neso --json\n\n"
    "  auvctl compare scenarios/paper_case2.yaml -c neso_backstepping,smc --out runs/cmp --plots runs/cmp/figs --svg",
)
def compare(
    scenario: Annotated[Path, typer.Argument(help="Scenario YAML file.", show_default=False)],
    controllers_: Annotated[str, typer.Option("--controllers", "-c", help="Comma-separated controller names (auvctl controllers).")] = "neso_backstepping,no_neso,smc",
    baseline: Annotated[Optional[str], typer.Option(help="Controller the ratios divide by (default: the first).")] = None,
    out_dir: Annotated[Optional[Path], typer.Option("--out", "-o", help="Folder for one log per controller (default: runs/NAME-compare).")] = None,
    overrides: SetOption = [],
    transient: Annotated[float, typer.Option(help="Seconds excluded from the '_after' metrics.", min=0.0)] = 20.0,
    as_json: Annotated[bool, typer.Option("--json", help="Print only JSON on stdout.")] = False,
    as_csv: Annotated[bool, typer.Option("--csv", help="Print only CSV on stdout (controller, status, metric, value, unit, ratio).")] = False,
    plots: Annotated[Optional[Path], typer.Option(help="Also write the figures (controllers overlaid) into this folder.")] = None,
    svg: Annotated[bool, typer.Option("--svg", help="Figures as SVG instead of PNG.")] = False,
    force: ForceOption = False,
    timeout: TimeoutOption = None,
    params: Annotated[list[Path], typer.Option("--params", metavar="TUNED.yaml", help="Tuned values for the controller it names (repeatable).")] = [],
    tuned: Annotated[Optional[Path], typer.Option("--tuned", metavar="DIR", help="Tuned values from every DIR/*/best.yaml (one auvctl tune --out per controller).")] = None,
) -> None:
    """Run several controllers on the same scenario and show their metrics side by side.

    Each controller takes its gains from the scenario's controllers.NAME section, else the values it
    shares by name with the scenario's controller, else its defaults. One log per controller is
    written (existing ones only with --force). A failed run is shown as failed and the others still
    run; the exit code is then 3. Ctrl-C or SIGTERM stops the comparison after writing the current
    run's log (exit 130 or 143).
    """
    import csv

    from auvctl.analysis.metrics import METRICS
    from auvctl.config.scenario import load_scenario
    from auvctl.studies.compare import compare as compare_runs

    if as_json and as_csv:
        _fail(AuvctlError("--json and --csv cannot be used together"))
    names = [c.strip() for c in controllers_.split(",") if c.strip()]
    with _Signals() as signals:
        try:
            sc = load_scenario(scenario, overrides)
            folder = out_dir if out_dir is not None else Path("runs") / f"{sc.name}-compare"
            overlays = _overlays(params, tuned)
            comp = compare_runs(sc, names, baseline=baseline, out_dir=folder, transient=transient,
                                simulate_fn=lambda s: _progress_simulate(s, timeout, signals.stop),
                                search_dir=scenario.resolve().parent, overwrite=force, tuned=overlays)
        except AuvctlError as exc:
            _fail(exc)
    if as_json:
        typer.echo(json.dumps(comp.to_dict(), indent=2))
    elif as_csv:
        writer = csv.writer(sys.stdout, lineterminator="\n")
        writer.writerow(["controller", "status", "metric", "value", "unit", "ratio_to_baseline"])
        for r in comp.runs:
            for name, value in r.metrics.items():
                writer.writerow([r.controller, r.status, name, "" if value is None else repr(value),
                                 METRICS[name].unit, "" if r.ratios.get(name) is None else repr(r.ratios[name])])
            if not r.metrics:
                writer.writerow([r.controller, r.status, "", "", "", ""])
    else:
        _print_table(comparison_table(comp))
        for r in comp.runs:
            where = f"log: {r.log}" if r.log else "no log"
            out.print(f"{r.controller}: {r.status}: {r.message}; {where}", highlight=False, soft_wrap=True)
    if plots is not None:
        from auvctl.analysis.plots import plot_all

        paths = plot_all([r.result for r in comp.runs if r.result is not None], plots, fmt="svg" if svg else "png")
        err.print(f"figures: {', '.join(str(p) for p in paths)}", highlight=False, soft_wrap=True)
    if any(r.status == "interrupted" for r in comp.runs):
        err.print(f"[bold yellow]{escape(comp.runs[-1].message)}[/]; {len(comp.runs)} of {len(names)} controller(s) run",
                  highlight=False, soft_wrap=True)
        raise typer.Exit(signals.exit_code)
    failed = [r for r in comp.runs if not r.ok]
    if failed:
        for r in failed:
            err.print(f"[bold red]{escape(r.controller)} failed:[/] {escape(r.message)}", highlight=False, soft_wrap=True)
        raise typer.Exit(EXIT_SIM_FAILED)


@app.command(epilog="Examples:\n\n  auvctl validate scenarios/paper_case2.yaml\n\n"
             "  auvctl validate scenarios/*.yaml\n\n  auvctl validate my.yaml --set duration=60")
def validate(
    scenarios: Annotated[list[Path], typer.Argument(help="Scenario YAML files.", show_default=False)],
    overrides: SetOption = [],
) -> None:
    """Check scenarios without running them; one summary line per valid file, the errors of the others.

    Exit 2 if any file is invalid (all files are checked).
    """
    from auvctl.config.scenario import load_scenario
    from auvctl.physics.trajectory import Trajectory

    failed = False
    for scenario in scenarios:
        try:
            sc = load_scenario(scenario, overrides)
        except AuvctlError as exc:
            if _state["debug"]:
                raise
            _print_error(exc)
            failed = True
            continue
        traj = Trajectory(sc.trajectory)
        jumps = traj.position_jumps()
        note = f", {len(jumps)} position jump(s) allowed" if jumps else ""
        typer.echo(
            f"{scenario}: ok: '{sc.name}', {sc.t_end:g} s, {len(traj.table)} trajectory piece(s){note}, "
            f"controller {sc.controller.name}, plant {sc.plant.vehicle}, integrator {sc.integrator.method}"
        )
    if failed:
        raise typer.Exit(EXIT_USAGE)


def _print_registry(specs: list, problems: dict[str, str], as_json: bool, rows) -> None:
    """A registry (controllers or vehicles): its plugins' load problems on stderr, then each spec as
    JSON or as a table of ``rows(spec)``: (parameter, default, description)."""
    for name, problem in problems.items():
        err.print(f"[yellow]warning:[/] plugin '{escape(name)}' not loaded: {escape(problem)}", highlight=False, soft_wrap=True)
    if as_json:
        typer.echo(json.dumps([s.describe() for s in specs], indent=2))
        return
    for spec in specs:
        table = Table(title=f"{spec.name} (v{spec.version}): {spec.description}", title_justify="left")
        for col, justify in (("parameter", "left"), ("default", "right"), ("description", "left")):
            table.add_column(col, justify=justify)
        for name, default, description in rows(spec):
            table.add_row(name, str(default), description)
        _print_table(table)


@app.command(epilog="Examples:\n\n  auvctl controllers\n\n  auvctl controllers --json")
def controllers(
    as_json: Annotated[bool, typer.Option("--json", help="Print the registry as JSON.")] = False,
) -> None:
    """List the registered controllers with their parameters and defaults."""
    from auvctl.controllers import list_controllers, plugin_errors

    def rows(spec):
        d = spec.describe()
        return [(f"{kind}.{name}", info["default"], info["description"]) for kind in ("gains", "options")
                for name, info in d[kind].items()]

    _print_registry(list_controllers(), plugin_errors(), as_json, rows)


@app.command(epilog="Examples:\n\n  auvctl vehicles\n\n  auvctl vehicles --json")
def vehicles(
    as_json: Annotated[bool, typer.Option("--json", help="Print the registry as JSON.")] = False,
) -> None:
    """List the registered plant vehicles with their parameters and defaults (scenario key plant.vehicle)."""
    from auvctl.vehicles import list_vehicles, plugin_errors

    def rows(spec):
        return [(name, info["default"], info["description"]) for name, info in spec.describe()["params"].items()]

    _print_registry(list_vehicles(), plugin_errors(), as_json, rows)


class Grouping(str, Enum):
    point = "point"
    controller = "controller"


class ReportFormat(str, Enum):
    table = "table"
    json = "json"
    csv = "csv"
    markdown = "markdown"


def _report_table(reports, names: list[str], transient: float, what: str = "log") -> Table:
    """Metrics as rows, one column per log (or run) side by side."""
    from auvctl.analysis.metrics import METRICS

    table = Table(title=f"{len(reports)} {what}(s) (transient {transient:g} s)", title_justify="left")
    table.add_column("metric")
    table.add_column("unit")
    for r in reports:
        table.add_column(f"{r.log.name}\n{r.scenario} / {r.controller}", justify="right")
    table.add_row("status", "", *[r.status for r in reports])
    for name in names:
        table.add_row(name, METRICS[name].unit, *[_fmt(r.metrics[name]) for r in reports])
    return table


def _markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A GitHub-flavoured Markdown table ('|' in cells escaped)."""
    lines = [header, *rows]
    text = ["| " + " | ".join(c.replace("|", "\\|") for c in line) + " |" for line in lines]
    text.insert(1, "|" + "---|" * len(header))
    return "\n".join(text)


def _report_markdown(reports, names: list[str]) -> str:
    """The same layout as the table, as a Markdown table."""
    from auvctl.analysis.metrics import METRICS

    header = ["metric", "unit"] + [f"{r.log.name} ({r.scenario} / {r.controller})" for r in reports]
    rows = [["status", ""] + [r.status for r in reports]]
    rows += [[name, METRICS[name].unit] + [_fmt(r.metrics[name]) for r in reports] for name in names]
    return _markdown_table(header, rows)


@app.command(
    epilog="Examples:\n\n"
    "  auvctl report runs/paper_case1.h5\n\n"
    "  auvctl report runs/ --format csv --metrics pos_err_max,pos_err_rms_after\n\n"
    "  auvctl report 'runs/*.h5' --fail-if 'pos_err_max>10' --fail-if 'sat_frac_tau_r>=0.1'\n\n"
    "  auvctl report runs/case1.h5 --baseline baseline/case1.metrics.json --max-regression 5%",
)
def report(
    logs: Annotated[list[str], typer.Argument(help="HDF5 logs, folders of logs, or glob patterns.", show_default=False)],
    fmt: Annotated[ReportFormat, typer.Option("--format", "-f", help="Output on stdout.")] = ReportFormat.table,
    metrics_: Annotated[Optional[str], typer.Option("--metrics", "-m", help="Comma-separated metric names (auvctl metrics); default: all.")] = None,
    transient: Annotated[float, typer.Option(help="Seconds excluded from the '_after' metrics.", min=0.0)] = 20.0,
    fail_if: Annotated[list[str], typer.Option("--fail-if", metavar="METRIC<OP>NUMBER", help="Fail (exit 1) when a log's metric satisfies this, e.g. 'pos_err_max>5'; OP is < <= > >=. Repeatable.")] = [],
    baseline: Annotated[Optional[Path], typer.Option(help="Metrics JSON to compare against: NAME.metrics.json from run, or report --format json output.")] = None,
    max_regression: Annotated[str, typer.Option(help="With --baseline: how much worse than the baseline a metric may be, e.g. 5% or 0.05.")] = "0%",
    plots: Annotated[Optional[Path], typer.Option(help="Also write the figures (logs overlaid) into this folder.")] = None,
    by: Annotated[Grouping, typer.Option(help="Sweeps: statistics per controller and grid point, or per controller pooled.")] = Grouping.point,
    seed: Annotated[int, typer.Option(help="Sweeps: seed of the bootstrap confidence intervals.", min=0)] = 0,
) -> None:
    """Metrics from existing logs, without re-simulating; thresholds and baseline checks for CI.

    Exit 1 when a --fail-if threshold holds, a metric regressed beyond --max-regression, or a log
    records a failed run (only when checks are given); one line per failure on stderr.

    Given the output folder of `auvctl tune`, it lists the evaluations, best first. Given the output
    folder of `auvctl sweep`, it gives the sweep's statistics instead: per
    controller and grid point (or pooled, --by controller) the runs, failures, mean, standard
    deviation, median, 5th/95th percentiles and a bootstrap 95 % confidence interval of the mean
    of each metric (default metrics: pos_err_max, pos_err_rms_after, pos_err_final, sat_frac_tau_r).
    """
    import csv

    from auvctl.analysis.report import (
        check_regressions,
        check_thresholds,
        find_logs,
        load_baseline,
        parse_regression,
        parse_threshold,
        report_logs,
    )

    if len(logs) == 1 and (Path(logs[0]) / "history.jsonl").is_file():
        if fail_if or baseline is not None:
            _fail(AuvctlError("--fail-if and --baseline check logs, not a tune's history"))
        _report_tune(Path(logs[0]), fmt)
        return
    if len(logs) == 1 and (Path(logs[0]) / "manifest.jsonl").is_file():
        if fail_if or baseline is not None:
            _fail(AuvctlError("--fail-if and --baseline check logs, not a sweep's statistics",
                              hint=f"give the logs: auvctl report {Path(logs[0]) / 'runs'}"))
        _report_sweep(Path(logs[0]), fmt, metrics_, by, plots, seed)
        return

    try:
        names = _metric_names(metrics_)
        thresholds = [parse_threshold(t) for t in fail_if]
        tolerance = parse_regression(max_regression)
        base = load_baseline(baseline) if baseline is not None else None
        reports = report_logs(find_logs(logs), transient=transient)
    except AuvctlError as exc:
        _fail(exc)
    violations = check_thresholds(reports, thresholds)
    notes: list[str] = []
    if base is not None:
        regressions, notes = check_regressions(reports, base, tolerance, names if metrics_ else None)
        violations = list(dict.fromkeys(violations + regressions))  # a failed run is reported by both checks
    if fmt is ReportFormat.json:
        rows = []
        for r in reports:
            row = r.to_dict()
            row["metrics"] = {k: r.metrics[k] for k in names}
            rows.append(row)
        checks = {"thresholds": [str(t) for t in thresholds], "baseline": None if baseline is None else str(baseline),
                  "max_regression": tolerance if baseline is not None else None,
                  "violations": [{"log": str(v.log), "metric": v.metric, "value": v.value, "message": v.message} for v in violations],
                  "passed": not violations}
        typer.echo(json.dumps({"transient": transient, "logs": rows, "checks": checks}, indent=2))
    elif fmt is ReportFormat.csv:
        writer = csv.writer(sys.stdout, lineterminator="\n")
        writer.writerow(["log", "scenario", "controller", "status", *names])
        for r in reports:
            writer.writerow([str(r.log), r.scenario, r.controller, r.status,
                             *["" if r.metrics[k] is None else repr(r.metrics[k]) for k in names]])
    elif fmt is ReportFormat.markdown:
        typer.echo(_report_markdown(reports, names))
    else:
        _print_table(_report_table(reports, names, transient))
    if plots is not None:
        from auvctl.analysis.plots import plot_all

        paths = plot_all([r.result for r in reports], plots)
        err.print(f"figures: {', '.join(str(p) for p in paths)}", highlight=False, soft_wrap=True)
    for note in notes:
        err.print(f"note: {note}", highlight=False, soft_wrap=True)
    if violations:
        for v in violations:
            err.print(f"FAIL {v}", highlight=False, soft_wrap=True, markup=False)
        err.print(f"{len(violations)} check(s) failed", highlight=False)
        raise typer.Exit(EXIT_CHECK_FAILED)
    if thresholds or base is not None:
        err.print(f"all checks passed ({len(thresholds)} threshold(s){', baseline' if base is not None else ''}; "
                  f"{len(reports)} log(s))", highlight=False)


def _report_tune(folder: Path, fmt: ReportFormat) -> None:
    """``auvctl report TUNE_DIR``: every evaluation of a tune, best first (table, JSON, CSV, Markdown)."""
    import csv

    from auvctl.studies.tune import read_history

    rows = sorted(read_history(folder), key=lambda r: (r["objective"], r["index"]))
    if fmt is ReportFormat.json:
        typer.echo(json.dumps({"tune": str(folder), "evaluations": rows}, indent=2))
        return
    keys = list(rows[0]["params"]) if rows else []
    header = ["index", "objective", "penalised", *keys, "why penalised"]
    lines = [[str(r["index"]), repr(r["objective"]), "yes" if r["penalised"] else "no",
              *[repr(r["params"][k]) for k in keys], "; ".join(r["reasons"])] for r in rows]
    if fmt is ReportFormat.csv:
        writer = csv.writer(sys.stdout, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(lines)
    elif fmt is ReportFormat.markdown:
        typer.echo(_markdown_table(header, lines))
    else:
        table = Table(title=f"tune {folder}: {len(rows)} evaluations, best first", title_justify="left")
        for col in header:
            table.add_column(col, justify="right" if col in ("index", "objective") else "left")
        for cells in lines:
            table.add_row(*cells)
        _print_table(table)


SWEEP_METRICS = ("pos_err_max", "pos_err_rms_after", "pos_err_final", "sat_frac_tau_r")


def _report_sweep(folder: Path, fmt: ReportFormat, metrics_: str | None, by: Grouping, plots: Path | None,
                  seed: int) -> None:
    """``auvctl report SWEEP_DIR``: the statistics of a sweep, as a table, JSON, CSV or Markdown."""
    from auvctl.analysis import sweep_stats

    try:
        names = _metric_names(metrics_) if metrics_ else list(SWEEP_METRICS)
        rows = sweep_stats.read_manifest(folder)
        summaries = sweep_stats.summarize(rows, names, seed=seed, by=by.value)
    except AuvctlError as exc:
        _fail(exc)
    failures = sweep_stats.failure_counts(rows)
    if fmt is ReportFormat.json:
        typer.echo(json.dumps({"sweep": str(folder), "by": by.value, "runs": len(rows), **sweep_stats.to_json(summaries)},
                              indent=2))
    elif fmt is ReportFormat.csv:
        sweep_stats.to_csv(summaries, sys.stdout)
    else:
        table = Table(title=f"sweep {folder}: {len(rows)} runs; mean, std, median, 5-95 % and the bootstrap 95 % "
                      f"CI of the mean", title_justify="left")
        cols = ["controller", "grid point", "metric", "unit", "n", "failed", "mean", "std", "median", "p5", "p95", "95 % CI"]
        for c in cols:
            table.add_column(c, justify="left" if c in ("controller", "grid point", "metric", "unit") else "right")
        lines = []
        for m in summaries:
            point = "all" if m.point is None else str(m.point)
            if m.grid:
                point += ": " + ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in m.grid.items())
            ci = "-" if m.ci_low is None else f"[{_fmt(m.ci_low)}, {_fmt(m.ci_high)}]"
            cells = [m.controller, point, m.metric, m.unit, str(m.n), str(m.n_failed), _fmt(m.mean), _fmt(m.std),
                     _fmt(m.median), _fmt(m.p5), _fmt(m.p95), ci]
            table.add_row(*cells)
            lines.append(cells)
        if fmt is ReportFormat.markdown:
            typer.echo(_markdown_table(cols, lines))
        else:
            _print_table(table)
    for (controller, point), count in failures.items():
        if count.n_failed:
            reasons = ", ".join(f"{r} x{n}" for r, n in count.reasons.most_common())
            err.print(f"{controller} point {point}: {count.n_failed}/{count.n_total} failed ({reasons})",
                      highlight=False, soft_wrap=True)
    if plots is not None:
        paths = sweep_stats.plot_distributions(rows, plots, names)
        err.print(f"figures: {', '.join(str(p) for p in paths)}", highlight=False, soft_wrap=True)


@app.command(
    epilog="Examples:\n\n"
    "  auvctl batch scenarios/paper_case1.yaml scenarios/paper_case2.yaml\n\n"
    "  auvctl batch scenarios/*.yaml --workers 2 --json\n\n"
    "  auvctl batch scenarios/paper_case2.yaml --set controller.name=smc --set controller.gains=null",
)
def batch(
    scenarios: Annotated[list[Path], typer.Argument(help="Scenario YAML files.", show_default=False)],
    overrides: SetOption = [],
    workers: Annotated[Optional[int], typer.Option(help="Worker processes (default: all cores).", min=1)] = None,
    metrics_: Annotated[Optional[str], typer.Option("--metrics", "-m", help="Comma-separated metric names (auvctl metrics); default: all.")] = None,
    transient: Annotated[float, typer.Option(help="Seconds excluded from the '_after' metrics.", min=0.0)] = 20.0,
    as_json: Annotated[bool, typer.Option("--json", help="Print only JSON on stdout.")] = False,
) -> None:
    """Simulate many scenarios at once across the cores; print their metrics side by side (no logs).

    The --set overrides apply to every scenario. Exit 3 if any run failed (the others still run).
    """
    from auvctl.analysis.report import LogReport
    from auvctl.config.scenario import load_scenario
    from auvctl.studies.batch import simulate_many

    try:
        names = _metric_names(metrics_)
        loaded = [load_scenario(path, overrides) for path in scenarios]
    except AuvctlError as exc:
        _fail(exc)
    try:
        if _animate():
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            with Progress(TextColumn("simulating"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                          console=err, transient=True) as bar:
                task = bar.add_task("runs", total=len(loaded))
                runs = simulate_many(loaded, workers, transient, lambda done, total: bar.update(task, completed=done))
        else:
            runs = simulate_many(loaded, workers, transient)
    except KeyboardInterrupt:
        err.print("interrupted")
        raise typer.Exit(EXIT_INTERRUPTED) from None
    rows = [LogReport(path, r.scenario, r.controller, r.status, r.message, r.metrics) for path, r in zip(scenarios, runs)]
    if as_json:
        typer.echo(json.dumps({"transient": transient, "runs": [
            {"scenario_file": str(row.log), "scenario": row.scenario, "controller": row.controller,
             "status": row.status, "message": row.message, "metrics": {k: row.metrics.get(k) for k in names}}
            for row in rows]}, indent=2))
    else:
        _print_table(_report_table(rows, names, transient, what="run"))
    failed = [r for r in runs if not r.ok]
    for r in failed:
        err.print(f"[bold red]{escape(r.scenario)} failed:[/] {escape(r.message)}", highlight=False, soft_wrap=True)
    if failed:
        raise typer.Exit(EXIT_SIM_FAILED)


class Executor(str, Enum):
    local = "local"
    dask = "dask"


def _axes(items: list[str], option: str) -> dict[str, str]:
    """``key.path=TEXT`` options as a dict; exit 2 on a malformed one."""
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip() or not text.strip():
            _fail(AuvctlError(f"{option} '{item}' is not key.path=VALUES"))
        out[key.strip()] = text.strip()
    return out


@app.command(
    epilog="Examples:\n\n"
    "  auvctl sweep scenarios/sweeps/paper_case2_robustness.yaml\n\n"
    "  auvctl sweep scenarios/paper_case2.yaml --grid disturbances.items.0.amplitude=0.5,1,2 "
    "--random initial_state.x=uniform(-5,5) --samples 10 --seed 1 -c neso_backstepping,smc\n\n"
    "  auvctl sweep study.yaml --resume --executor dask --scheduler tcp://10.0.0.5:8786\n\n"
    "  auvctl report runs/sweeps/paper_case2_robustness",
)
def sweep(
    source: Annotated[Path, typer.Argument(help="Sweep YAML file, or a scenario YAML file swept by the options.", show_default=False)],
    grid: Annotated[list[str], typer.Option("--grid", "-g", metavar="KEY.PATH=V1,V2,...", help="A grid axis (repeatable); axes form a Cartesian product.")] = [],
    random_: Annotated[list[str], typer.Option("--random", "-r", metavar="KEY.PATH=DIST", help="A random axis (repeatable): uniform(a,b), normal(mean,std) or choice(v1,v2,...).")] = [],
    samples: Annotated[Optional[int], typer.Option(help="Random draws per grid point and controller.", min=1)] = None,
    seed: Annotated[Optional[int], typer.Option(help="Seed of the random draws.", min=0)] = None,
    controllers_: Annotated[Optional[str], typer.Option("--controllers", "-c", help="Comma-separated controllers (default: the scenario's).")] = None,
    overrides: SetOption = [],
    out_dir: Annotated[Optional[Path], typer.Option("--out", "-o", help="Output folder (default: runs/sweeps/NAME).")] = None,
    workers: Annotated[Optional[int], typer.Option(help="Local worker processes, or local Dask workers (default: all cores).", min=1)] = None,
    executor: Annotated[Executor, typer.Option(help="Where runs execute: local processes, or Dask.")] = Executor.local,
    scheduler: Annotated[Optional[str], typer.Option(help="With --executor dask: address of an existing scheduler, e.g. tcp://host:8786 (default: start a local cluster).")] = None,
    run_timeout: Annotated[Optional[float], typer.Option("--run-timeout", metavar="SECONDS", min=0.0, help="Wall-clock budget per run; a run over it is recorded as failed.")] = None,
    transient: Annotated[Optional[float], typer.Option(help="Seconds excluded from the '_after' metrics (default 20).", min=0.0)] = None,
    logs: Annotated[Optional[bool], typer.Option("--logs/--no-logs", help="Keep one HDF5 log per run (default: yes).")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="Continue the sweep in --out: run only what has no manifest line.")] = False,
) -> None:
    """Run a parameter sweep or Monte Carlo study; every finished run is kept as it arrives.

    Runs are controller x grid point x sample. Each finished run's log goes to OUT/runs/ and a line
    to OUT/manifest.jsonl; a run that raises, crashes its worker or exceeds --run-timeout is
    recorded as failed and the sweep goes on (exit 3 at the end). Ctrl-C stops it (exit 130);
    --resume continues. `auvctl report OUT` gives the statistics.
    """
    from auvctl.studies.batch import LocalExecutor
    from auvctl.studies.sweep import DaskExecutor, is_sweep_file, load_sweep, run_sweep, sweep_from_scenario

    extra: dict = {}
    if grid:
        from auvctl.config.strict_yaml import load_value

        extra["grid"] = {k: [load_value(v.strip(), key_path=k) for v in text.split(",")] for k, text in _axes(grid, "--grid").items()}
    if random_:
        extra["random"] = _axes(random_, "--random")
    for key, value in (("samples", samples), ("seed", seed), ("run_timeout", run_timeout), ("transient", transient),
                       ("logs", logs)):
        if value is not None:
            extra[key] = value
    if controllers_ is not None:
        extra["controllers"] = [c.strip() for c in controllers_.split(",") if c.strip()]
    if overrides:
        extra["set"] = list(overrides)
    try:
        if is_sweep_file(source):
            spec, base_dir = load_sweep(source, extra)
        else:
            spec, base_dir = sweep_from_scenario(source, extra), Path.cwd()
        folder = out_dir if out_dir is not None else Path("runs") / "sweeps" / source.stem
        runner = LocalExecutor(workers) if executor is Executor.local else DaskExecutor(scheduler, workers)
    except AuvctlError as exc:
        _fail(exc)
    started = time.perf_counter()

    def line(done: int, failed: int, total: int, now: int) -> str:
        elapsed = time.perf_counter() - started
        rate = f", {now / elapsed:.2f} runs/s" if now and elapsed > 0 else ""
        return f"{done}/{total} done, {failed} failed, {total - done} remaining{rate}"

    try:
        with _Signals() as signals:
            stop = lambda: signals.received is not None  # noqa: E731
            if _animate():
                from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

                with Progress(TextColumn("sweep"), BarColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                              console=err, transient=True) as bar:
                    task = bar.add_task("starting", total=None)

                    def show(done, failed, total, now):
                        bar.update(task, completed=done, total=total, description=line(done, failed, total, now))

                    outcome = run_sweep(spec, base_dir, folder, runner, resume, show, stop)
            else:
                outcome = run_sweep(spec, base_dir, folder, runner, resume, None, stop)
    except AuvctlError as exc:
        _fail(exc)
    finally:
        if executor is Executor.dask and "runner" in locals():
            runner.close()
    n_failed = len(outcome.failed)
    rate = len(outcome.executed) / outcome.wall_time if outcome.wall_time > 0 else 0.0
    err.print(
        f"sweep {folder}: {outcome.total} runs ({outcome.skipped} done before), {len(outcome.executed)} run now "
        f"({n_failed} failed) in {outcome.wall_time:.1f} s, {rate:.2f} runs/s; statistics: auvctl report {folder}",
        highlight=False, soft_wrap=True,
    )
    if outcome.interrupted:
        err.print("[bold yellow]interrupted[/]; continue with --resume", highlight=False)
        raise typer.Exit(signals.exit_code if signals.received else EXIT_INTERRUPTED)
    if n_failed:
        raise typer.Exit(EXIT_SIM_FAILED)


class Method(str, Enum):
    de = "de"
    random = "random"


@app.command(
    epilog="Examples:\n\n"
    "  auvctl tune results/tuned/smc.tune.yaml\n\n"
    "  auvctl tune scenarios/paper_case2.yaml -c smc -p controller.gains.kT=0.2:10:log "
    "-p controller.gains.lam1=0.1:10:log --objective pos_err_rms_after --constraint 'sat_frac_tau_r<=0.1' "
    "--budget 40 --seed 1 --out runs/tune/smc\n\n"
    "  auvctl run scenarios/paper_case2.yaml --params runs/tune/smc/best.yaml\n\n"
    "  auvctl compare scenarios/remus_case2.yaml --tuned runs/tuned",
)
def tune(
    sources: Annotated[list[Path], typer.Argument(help="A tune YAML file, or the training scenario files.", show_default=False)],
    controller: Annotated[Optional[str], typer.Option("--controller", "-c", help="The controller to tune.")] = None,
    param: Annotated[list[str], typer.Option("--param", "-p", metavar="KEY.PATH=LOW:HIGH[:log]", help="A tuned parameter and its range (repeatable).")] = [],
    objective: Annotated[Optional[str], typer.Option(help="Expression over metric names to minimise, averaged over the scenarios, e.g. 'pos_err_rms_after + 0.001*effort_T'.")] = None,
    constraint: Annotated[list[str], typer.Option("--constraint", metavar="METRIC<OP>NUMBER", help="A requirement every run must meet, e.g. 'sat_frac_tau_r<=0.05' (repeatable); a violation is penalised.")] = [],
    budget: Annotated[Optional[int], typer.Option(help="Parameter sets evaluated, at most.", min=1)] = None,
    method: Annotated[Optional[Method], typer.Option(help="de: differential evolution (scipy); random: uniform draws.")] = None,
    seed: Annotated[Optional[int], typer.Option(help="Seed of the optimiser.", min=0)] = None,
    overrides: SetOption = [],
    workers: Annotated[Optional[int], typer.Option(help="Worker processes (default: all cores).", min=1)] = None,
    out_dir: Annotated[Optional[Path], typer.Option("--out", "-o", help="Output folder (default: runs/tune/CONTROLLER).")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="Continue the tune in --out; finished evaluations are not re-simulated.")] = False,
) -> None:
    """Tune a controller's parameters on training scenarios; every evaluation is kept as it finishes.

    Writes OUT/history.jsonl (every parameter set: values, objective, metrics, statuses, why it was
    penalised), OUT/best.yaml (an overlay for `auvctl run --params` and `auvctl compare --params`),
    and OUT/convergence.png. A run that fails or breaks a constraint is penalised, never dropped.
    Ctrl-C stops (exit 130); --resume continues with the same result as an uninterrupted tune.
    """
    from auvctl.studies.tune import is_tune_file, load_tune, plot_convergence, run_tune, tune_from_scenarios

    extra: dict = {}
    if param:
        extra["params"] = {k: v for k, v in _axes(param, "--param").items()}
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
            spec, base_dir = tune_from_scenarios(sources, extra)
    except AuvctlError as exc:
        _fail(exc)
    folder = out_dir if out_dir is not None else Path("runs") / "tune" / "".join(
        c if c.isalnum() or c in "_.-" else "_" for c in spec.controller)
    try:
        with _Signals() as signals:
            stop = lambda: signals.received is not None  # noqa: E731
            if _animate():
                from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

                with Progress(TextColumn(f"tuning {spec.controller}"), BarColumn(), MofNCompleteColumn(),
                              TextColumn("best {task.description}"), TimeElapsedColumn(), console=err,
                              transient=True) as bar:
                    task = bar.add_task("-", total=spec.budget)

                    def show(done: int, total: int, best: float | None) -> None:
                        bar.update(task, completed=done, total=total, description="-" if best is None else f"{best:.6g}")

                    result = run_tune(spec, base_dir, folder, workers, resume, show, stop)
            else:
                result = run_tune(spec, base_dir, folder, workers, resume, None, stop)
    except AuvctlError as exc:
        _fail(exc)
    if result.history:
        plot_convergence(result.history, folder / "convergence.png")
    table = Table(title=f"tuned {spec.controller}: best of {result.evaluations} evaluations "
                  f"({result.simulated} simulated now); objective {spec.objective} = {_fmt(result.best_objective)}",
                  title_justify="left")
    table.add_column("parameter")
    table.add_column("range")
    table.add_column("best", justify="right")
    for key, text in spec.params.items():
        table.add_row(key, text, repr(result.best_params.get(key)) if key in result.best_params else "-")
    _print_table(table)
    out.print(f"best: {folder / 'best.yaml'}\nhistory: {folder / 'history.jsonl'}\nconvergence: {folder / 'convergence.png'}",
              highlight=False, soft_wrap=True)
    if result.interrupted:
        err.print("[bold yellow]interrupted[/]; continue with --resume", highlight=False)
        raise typer.Exit(signals.exit_code if signals.received else EXIT_INTERRUPTED)


@app.command(epilog="Examples:\n\n  auvctl metrics\n\n  auvctl metrics --json")
def metrics(
    as_json: Annotated[bool, typer.Option("--json", help="Print the metric definitions as JSON.")] = False,
) -> None:
    """List every metric with its unit, definition and whether lower is better."""
    from auvctl.analysis.metrics import METRICS

    rows = [{"name": m.name, "unit": m.unit, "lower_is_better": m.lower_is_better, "definition": m.definition}
            for m in METRICS.values()]
    if as_json:
        typer.echo(json.dumps(rows, indent=2))
        return
    table = Table(title="metrics (transient: --transient, default 20 s)", title_justify="left")
    for col in ("metric", "unit", "better", "definition"):
        table.add_column(col)
    for row in rows:
        better = {True: "lower", False: "higher", None: "-"}[row["lower_is_better"]]
        table.add_row(row["name"], row["unit"], better, row["definition"])
    _print_table(table)


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        err.print("interrupted")
        sys.exit(EXIT_INTERRUPTED)
