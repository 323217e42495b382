"""``auvctl report``: metrics of existing logs with CI checks; a sweep's statistics; a tune's evaluations."""

from __future__ import annotations

import json
import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from auvctl.analysis.render import format_value
from auvctl.cli.console import EXIT_CHECK_FAILED, err, fail, print_table
from auvctl.cli.options import MetricsOption, TransientOption, metric_names
from auvctl.core.errors import AuvctlError

EPILOG = (
    "Examples:\n\n"
    "  auvctl report runs/paper_case1.h5\n\n"
    "  auvctl report runs/ --format csv --metrics pos_err_max,pos_err_rms_after\n\n"
    "  auvctl report 'runs/*.h5' --fail-if 'pos_err_max>10' --fail-if 'sat_frac_tau_r>=0.1'\n\n"
    "  auvctl report runs/case1.h5 --baseline baseline/case1.metrics.json --max-regression 5%"
)


class Grouping(StrEnum):
    point = "point"
    controller = "controller"


class ReportFormat(StrEnum):
    table = "table"
    json = "json"
    csv = "csv"
    markdown = "markdown"


def report_table(reports: list[Any], names: list[str], transient: float, what: str = "log") -> Table:
    """Metrics as rows, one column per log (or run) side by side."""
    from auvctl.analysis.metrics import METRICS

    table = Table(title=f"{len(reports)} {what}(s) (transient {transient:g} s)", title_justify="left")
    table.add_column("metric")
    table.add_column("unit")
    for r in reports:
        table.add_column(f"{r.log.name}\n{r.scenario} / {r.controller}", justify="right")
    table.add_row("status", "", *[r.status for r in reports])
    for name in names:
        table.add_row(name, METRICS[name].unit, *[format_value(r.metrics[name]) for r in reports])
    return table


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A GitHub-flavoured Markdown table ('|' in cells escaped)."""
    lines = [header, *rows]
    text = ["| " + " | ".join(c.replace("|", "\\|") for c in line) + " |" for line in lines]
    text.insert(1, "|" + "---|" * len(header))
    return "\n".join(text)


def report_markdown(reports: list[Any], names: list[str]) -> str:
    """The same layout as the table, as a Markdown table."""
    from auvctl.analysis.metrics import METRICS

    header = ["metric", "unit"] + [f"{r.log.name} ({r.scenario} / {r.controller})" for r in reports]
    rows = [["status", ""] + [r.status for r in reports]]
    rows += [[name, METRICS[name].unit] + [format_value(r.metrics[name]) for r in reports] for name in names]
    return markdown_table(header, rows)


def report(
    logs: Annotated[
        list[str], typer.Argument(help="HDF5 logs, folders of logs, or glob patterns.", show_default=False)
    ],
    fmt: Annotated[ReportFormat, typer.Option("--format", "-f", help="Output on stdout.")] = ReportFormat.table,
    metrics_: MetricsOption = None,
    transient: TransientOption = 20.0,
    fail_if: Annotated[
        list[str] | None,
        typer.Option("--fail-if", metavar="METRIC<OP>NUMBER",
                     help="Fail (exit 1) when a log's metric satisfies this, e.g. 'pos_err_max>5'; OP is < <= > >=. "
                     "Repeatable."),
    ] = None,
    baseline: Annotated[
        Path | None,
        typer.Option(help="Metrics JSON to compare against: NAME.metrics.json from run, or report --format json "
                     "output."),
    ] = None,
    max_regression: Annotated[
        str,
        typer.Option(help="With --baseline: how much worse than the baseline a metric may be, e.g. 5% or 0.05."),
    ] = "0%",
    plots: Annotated[Path | None, typer.Option(help="Also write the figures (logs overlaid) into this folder.")] = None,
    by: Annotated[
        Grouping, typer.Option(help="Sweeps: statistics per controller and grid point, or per controller pooled.")
    ] = Grouping.point,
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

    fail_if = fail_if or []
    if len(logs) == 1 and (Path(logs[0]) / "history.jsonl").is_file():
        if fail_if or baseline is not None:
            fail(AuvctlError("--fail-if and --baseline check logs, not a tune's history"))
        report_tune(Path(logs[0]), fmt)
        return
    if len(logs) == 1 and (Path(logs[0]) / "manifest.jsonl").is_file():
        if fail_if or baseline is not None:
            fail(AuvctlError("--fail-if and --baseline check logs, not a sweep's statistics",
                             hint=f"give the logs: auvctl report {Path(logs[0]) / 'runs'}"))
        report_sweep(Path(logs[0]), fmt, metrics_, by, plots, seed)
        return

    try:
        names = metric_names(metrics_)
        thresholds = [parse_threshold(t) for t in fail_if]
        tolerance = parse_regression(max_regression)
        base = load_baseline(baseline) if baseline is not None else None
        reports = report_logs(find_logs(logs), transient=transient)
    except AuvctlError as exc:
        fail(exc)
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
                  "violations": [{"log": str(v.log), "metric": v.metric, "value": v.value, "message": v.message}
                                 for v in violations],
                  "passed": not violations}
        typer.echo(json.dumps({"transient": transient, "logs": rows, "checks": checks}, indent=2))
    elif fmt is ReportFormat.csv:
        writer = csv.writer(sys.stdout, lineterminator="\n")
        writer.writerow(["log", "scenario", "controller", "status", *names])
        for r in reports:
            writer.writerow([str(r.log), r.scenario, r.controller, r.status,
                             *["" if r.metrics[k] is None else repr(r.metrics[k]) for k in names]])
    elif fmt is ReportFormat.markdown:
        typer.echo(report_markdown(reports, names))
    else:
        print_table(report_table(reports, names, transient))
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


def report_tune(folder: Path, fmt: ReportFormat) -> None:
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
        typer.echo(markdown_table(header, lines))
    else:
        table = Table(title=f"tune {folder}: {len(rows)} evaluations, best first", title_justify="left")
        for col in header:
            table.add_column(col, justify="right" if col in ("index", "objective") else "left")
        for cells in lines:
            table.add_row(*cells)
        print_table(table)


SWEEP_METRICS = ("pos_err_max", "pos_err_rms_after", "pos_err_final", "sat_frac_tau_r")


def report_sweep(folder: Path, fmt: ReportFormat, metrics_: str | None, by: Grouping, plots: Path | None,
                 seed: int) -> None:
    """``auvctl report SWEEP_DIR``: the statistics of a sweep, as a table, JSON, CSV or Markdown."""
    from auvctl.analysis import sweep_stats

    try:
        names = metric_names(metrics_) if metrics_ else list(SWEEP_METRICS)
        rows = sweep_stats.read_manifest(folder)
        summaries = sweep_stats.summarize(rows, names, seed=seed, by=by.value)
    except AuvctlError as exc:
        fail(exc)
    failures = sweep_stats.failure_counts(rows)
    if fmt is ReportFormat.json:
        typer.echo(json.dumps({"sweep": str(folder), "by": by.value, "runs": len(rows),
                               **sweep_stats.to_json(summaries)}, indent=2))
    elif fmt is ReportFormat.csv:
        sweep_stats.to_csv(summaries, sys.stdout)
    else:
        table = Table(title=f"sweep {folder}: {len(rows)} runs; mean, std, median, 5-95 % and the bootstrap 95 % "
                      f"CI of the mean", title_justify="left")
        cols = ["controller", "grid point", "metric", "unit", "n", "failed", "mean", "std", "median", "p5", "p95",
                "95 % CI"]
        for c in cols:
            table.add_column(c, justify="left" if c in ("controller", "grid point", "metric", "unit") else "right")
        lines = []
        for m in summaries:
            point = "all" if m.point is None else str(m.point)
            if m.grid:
                point += ": " + ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                                          for k, v in m.grid.items())
            ci = "-" if m.ci_low is None else f"[{format_value(m.ci_low)}, {format_value(m.ci_high)}]"
            cells = [m.controller, point, m.metric, m.unit, str(m.n), str(m.n_failed), format_value(m.mean),
                     format_value(m.std), format_value(m.median), format_value(m.p5), format_value(m.p95), ci]
            table.add_row(*cells)
            lines.append(cells)
        if fmt is ReportFormat.markdown:
            typer.echo(markdown_table(cols, lines))
        else:
            print_table(table)
    for (controller, point), count in failures.items():
        if count.n_failed:
            reasons = ", ".join(f"{r} x{n}" for r, n in count.reasons.most_common())
            err.print(f"{controller} point {point}: {count.n_failed}/{count.n_total} failed ({reasons})",
                      highlight=False, soft_wrap=True)
    if plots is not None:
        paths = sweep_stats.plot_distributions(rows, plots, names)
        err.print(f"figures: {', '.join(str(p) for p in paths)}", highlight=False, soft_wrap=True)
