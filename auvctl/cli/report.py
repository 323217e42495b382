"""``auvctl report``: metrics of existing logs with CI checks; a sweep's statistics; a tune's evaluations."""

from __future__ import annotations

from collections.abc import Callable
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, assert_never

import typer

from auvctl.analysis import render
from auvctl.analysis.render import Format
from auvctl.cli.console import (
    EXIT_CHECK_FAILED,
    emit,
    fail,
    note,
    tell,
    warning,
)
from auvctl.cli.help import examples
from auvctl.cli.options import (
    MetricsOption,
    PlotsOption,
    SvgOption,
    TransientOption,
    choices,
    figure_format,
    metric_names,
    write_figures,
)
from auvctl.core.errors import AuvctlError

if TYPE_CHECKING:
    from auvctl.analysis.report import Check

EPILOG = examples(
    "auvctl report runs/paper_case1.h5",
    "auvctl report runs/ --format csv --metrics pos_err_max,pos_err_rms_after",
    "auvctl report 'runs/*.h5' --fail-if 'pos_err_max>10' --fail-if 'sat_frac_tau_r>=0.1'",
    "auvctl report runs/case1.h5 --baseline baseline/case1.metrics.json --max-regression 5% --abs-tolerance 0.001",
    "auvctl report 'runs/*.h5' --fail-if 'pos_err_max>10' --junit junit.xml --format markdown >> $GITHUB_STEP_SUMMARY",
)


class Grouping(StrEnum):
    point = "point"
    controller = "controller"


def report(
    logs: Annotated[
        list[str], typer.Argument(metavar="LOG",
                                  help="HDF5 logs, folders of logs, or glob patterns.", show_default=False)
    ],
    fmt: Annotated[
        Format, typer.Option("--format", metavar=choices(Format), help="Output on stdout.")
    ] = Format.table,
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
        typer.Option(metavar="FILE",
                     help="Metrics JSON to compare against: NAME.metrics.json from run, or report --format json "
                     "output."),
    ] = None,
    max_regression: Annotated[
        str | None,
        typer.Option(metavar="AMOUNT",
                     help="With --baseline: how much worse than its baseline value a metric may be, relative to it: "
                     "5% or 0.05 (a plain number above 1 is refused). Default 0%."),
    ] = None,
    abs_tolerance: Annotated[
        list[str] | None,
        typer.Option("--abs-tolerance", metavar="[METRIC=]AMOUNT",
                     help="With --baseline: a metric also passes when it is within AMOUNT of its baseline value, in "
                     "its own unit (for metrics near zero): 0.001 for every metric, pos_err_final=0.001 for one. "
                     "Repeatable."),
    ] = None,
    allow_mismatch: Annotated[
        str | None,
        typer.Option("--allow-mismatch", metavar="WHAT",
                     help="With --baseline: compare even where the log's scenario (name or content), controller or "
                     "transient differs from the baseline's (comma-separated: scenario,controller,transient); "
                     "otherwise such a log is refused (exit 2)."),
    ] = None,
    junit: Annotated[
        Path | None,
        typer.Option(metavar="FILE", help="Also write the checks as JUnit XML (one test case per check and per log's "
                     "run) for CI test reporters; replaces FILE."),
    ] = None,
    plots: PlotsOption = None,
    svg: SvgOption = False,
    html: Annotated[
        Path | None,
        typer.Option("--html", metavar="FILE",
                     help="Also write a self-contained HTML report (tables, checks, figures inline; opens offline); "
                     "replaces FILE."),
    ] = None,
    by: Annotated[
        Grouping, typer.Option(metavar=choices(Grouping),
                               help="Sweeps: statistics per controller and grid point, or per controller pooled.")
    ] = Grouping.point,
    seed: Annotated[
        int, typer.Option(metavar="N", help="Sweeps: seed of the bootstrap confidence intervals.", min=0)
    ] = 0,
) -> None:
    """Metrics from existing logs, without re-simulating; thresholds and baseline checks for CI.

    Exit 1 when a --fail-if threshold holds, a metric regressed beyond both --max-regression and
    --abs-tolerance, or a log records a failed run (only when checks or --junit are given); one line
    per failure on stderr. --format markdown is a summary for a pull request ($GITHUB_STEP_SUMMARY).

    Given a suite run's folder (or its scorecard.json), it shows the scorecard; with --baseline
    another suite run, it is `auvctl suite compare`'s gate (margins: --max-regression, default 5%,
    and --abs-tolerance, default 0.01; one --metrics instead of the cost; --junit).

    Given the output folder of `auvctl tune`, it lists the evaluations, best first. Given the output
    folder of `auvctl sweep`, it gives the sweep's statistics instead: per
    controller and grid point (or pooled, --by controller) the runs, failures, mean, standard
    deviation, median, 5th/95th percentiles and a bootstrap 95 % confidence interval of the mean
    of each metric (default metrics: pos_err_max, pos_err_rms_after, pos_err_final, sat_frac_tau_r).
    """
    from auvctl.analysis.report import check_logs
    from auvctl.io.study_folder import SWEEP_RUNS
    from auvctl.studies.folders import FolderKind, report_kind

    fail_if = fail_if or []
    kind = report_kind(logs)
    match kind:
        case FolderKind.TUNE:
            if fail_if or baseline is not None or junit is not None:
                fail(AuvctlError("--fail-if, --baseline and --junit check logs, not a tune's history"))
            report_tune(Path(logs[0]), fmt, plots, svg, html)
            return
        case FolderKind.SWEEP:
            if fail_if or baseline is not None or junit is not None:
                fail(AuvctlError("--fail-if, --baseline and --junit check logs, not a sweep's statistics",
                                 hint=f"give the logs: auvctl report {Path(logs[0]) / SWEEP_RUNS}"))
            report_sweep(Path(logs[0]), fmt, metrics_, by, plots, seed, svg, html)
            return
        case FolderKind.SUITE:
            if fail_if:
                fail(AuvctlError("--fail-if checks logs; a suite run is gated on a baseline suite run",
                                 hint=f"auvctl report {logs[0]} --baseline BASELINE_DIR"))
            report_suite(logs[0], fmt, baseline, max_regression, abs_tolerance or [], metrics_, junit)
            return
        case FolderKind.LOGS:
            pass  # below: the logs' metrics and checks
        case _:
            assert_never(kind)

    try:
        names = metric_names(metrics_)
        if html is not None:
            check_page(html)
        done = check_logs(logs, names, transient, fail_if, baseline, max_regression, abs_tolerance or [], junit,
                          figures=plots is not None or html is not None, selected=bool(metrics_),
                          allow_mismatch=allow_mismatch)
    except AuvctlError as exc:
        fail(exc)
    output = render.report_output(done.reports, names, transient, done.checks, done.thresholds, baseline,
                                  done.max_regression)
    emit(output, fmt)
    if plots is not None:
        write_figures([r.result for r in done.reports if r.result is not None], plots, svg, transient)
    if html is not None:
        from auvctl.analysis.html import logs_report

        write_page(html, lambda: logs_report(output, done.reports, transient, done.checks, done.notes))
    if junit is not None:
        write_junit(junit, done.checks, transient, baseline, done.max_regression, done.abs_tolerance)
    for text in done.notes:
        note(text)
    if done.violations:
        for v in done.violations:
            tell(f"FAIL {v}")
        tell(f"{len(done.violations)} of {len(done.checks)} check(s) failed")
        raise typer.Exit(EXIT_CHECK_FAILED)
    if done.checks:
        tell(render.checks_passed(done.checks, len(done.thresholds), baseline is not None, len(done.reports)))


def write_junit(path: Path, checks: list[Check], transient: float, baseline: Path | None, max_regression: float,
                abs_tolerance: dict[str, float]) -> None:
    """``--junit FILE``: the checks as JUnit XML, written atomically (its folder created), with the
    settings they were made with as the suite's properties."""
    from auvctl.analysis.junit import junit_xml
    from auvctl.io.atomic import atomic_write_text, make_folder

    properties = {"transient": f"{transient:g}"}
    if baseline is not None:
        properties |= {"baseline": str(baseline), "max_regression": f"{100 * max_regression:g}%",
                       **{f"abs_tolerance.{name}": f"{value:g}" for name, value in abs_tolerance.items()}}
    try:
        make_folder(path.parent)
        atomic_write_text(path, junit_xml(checks, properties), overwrite=True)
    except AuvctlError as exc:
        fail(exc)
    tell(f"junit: {path}")


def report_tune(folder: Path, fmt: Format, plots: Path | None = None, svg: bool = False,
                html: Path | None = None) -> None:
    """``auvctl report TUNE_DIR``: every evaluation of a tune, best first (table, JSON, CSV, Markdown);
    with ``plots``, its convergence figure there; with ``html``, the page of both."""
    from auvctl.analysis.plots import plot_convergence
    from auvctl.studies.tune import read_history

    history = read_history(folder)
    rows = render.best_first(history)
    output = render.tune_history_output(folder, rows)
    emit(output, fmt)
    if plots is not None:
        if not history:
            fail(AuvctlError(f"{folder}: no evaluations yet, so no convergence figure"))
        try:
            path = plot_convergence(history, plots / f"convergence.{figure_format(svg)}")
        except AuvctlError as exc:  # a figure's place holds something that is not a regular file
            fail(exc)
        tell(f"figures: {path}")
    if html is not None:
        from auvctl.analysis.html import svg_figures, tune_report

        write_page(html, lambda: tune_report(output, folder, rows, svg_figures(
            lambda out: [plot_convergence(history, out / "convergence.svg")] if history else [], lambda p: False)))


def report_suite(path: str, fmt: Format, baseline: Path | None, max_regression: str | None, abs_tolerance: list[str],
                 metrics_: str | None, junit: Path | None) -> None:
    """``auvctl report SUITE_RUN``: its scorecard; with ``--baseline`` (a suite run or scorecard) the gate
    of ``auvctl suite compare`` (--max-regression and --abs-tolerance its margins, one --metrics its quantity)."""
    from auvctl.analysis.scorecard import scorecard_output
    from auvctl.cli.notices import end_gate
    from auvctl.studies.suite import read_scorecard, report_gate

    try:
        if baseline is None:
            if max_regression is not None or abs_tolerance or junit is not None:
                raise AuvctlError("--max-regression, --abs-tolerance and --junit gate a suite run on a baseline",
                                  hint="add --baseline BASELINE_DIR (a suite run or its scorecard.json)")
            emit(scorecard_output(read_scorecard(path), path), fmt)
            return
        names = metric_names(metrics_) if metrics_ else []
        if len(names) > 1:
            raise AuvctlError("a suite gate compares one quantity: the cost, or one metric given by --metrics")
        done = report_gate(path, baseline, max_regression, abs_tolerance, names[0] if names else None, junit)
    except AuvctlError as exc:
        fail(exc)
    end_gate(done, fmt)


def report_sweep(folder: Path, fmt: Format, metrics_: str | None, by: Grouping, plots: Path | None,
                 seed: int, svg: bool = False, html: Path | None = None) -> None:
    """``auvctl report SWEEP_DIR``: the statistics of a sweep, as a table, JSON, CSV or Markdown."""
    from auvctl.analysis import sweep_stats
    from auvctl.studies.folders import SWEEP_METRICS

    try:
        names = metric_names(metrics_) if metrics_ else list(SWEEP_METRICS)
        rows = sweep_stats.read_manifest(folder)
        summaries = sweep_stats.summarize(rows, names, seed=seed, by=by.value)
    except AuvctlError as exc:
        fail(exc)
    data = {"sweep": str(folder), "by": by.value, "runs": len(rows)}
    output = render.sweep_output(folder, len(rows), summaries, data)
    emit(output, fmt)
    few = [s for s in summaries if sweep_stats.few_runs(s)]
    if few:
        warning(f"{len(few)} of {len(summaries)} statistics rest on fewer than {sweep_stats.MIN_N} runs (smallest "
                f"n = {min(s.n for s in few)}): their p5, p95 and 95 % CI say little ('few_runs' in the JSON)")
    for (controller, point), count in sweep_stats.failure_counts(rows).items():
        if count.n_failed:
            reasons = ", ".join(f"{r} x{n}" for r, n in count.reasons.most_common())
            tell(f"{controller} point {point}: {count.n_failed}/{count.n_total} failed ({reasons})")
    if plots is not None:
        try:
            paths = sweep_stats.plot_distributions(rows, plots, names, figure_format(svg))
        except AuvctlError as exc:  # a figure's place holds something that is not a regular file
            fail(exc)
        tell(f"figures: {', '.join(str(p) for p in paths)}")
    if html is not None:
        from auvctl.analysis.html import sweep_report

        write_page(html, lambda: sweep_report(output, folder, rows, names))


def check_page(path: Path) -> None:
    """``--html FILE`` names a regular file or nothing yet (``check_target``), checked before any work."""
    from auvctl.io.atomic import check_target

    check_target(path, overwrite=True)


def write_page(path: Path, build: Callable[[], str]) -> None:
    """``--html FILE``: build the page and write it (exit 2 when it cannot be written), then say where."""
    from auvctl.analysis.html import write_html

    try:
        check_page(path)
        write_html(path, build())
    except AuvctlError as exc:
        fail(exc)
    tell(f"html: {path}")
