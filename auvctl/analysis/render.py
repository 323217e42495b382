"""Rendering of metrics, comparisons, reports, sweeps and tunes as plain tables and strings (table, CSV,
Markdown, JSON).

The command line prints what these return; nothing here prints. A table is plain data (``Table``);
where a cell's part has a meaning a console may show (a success, a failure, a side note), it is a
``Styled`` part with a ``Role``, and the console picks the colour.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Any

from auvctl.core.errors import printable
from auvctl.core.strict_json import dumps

if TYPE_CHECKING:
    from auvctl.analysis.report import Check, Threshold
    from auvctl.analysis.sweep_stats import MetricSummary
    from auvctl.result import Comparison, HistoryRow, RunRecord


class Role(StrEnum):
    """What a styled part of a cell says, for the console to colour."""

    GOOD = "good"  # a success
    BAD = "bad"  # a failure
    NOTE = "note"  # a side note (a ratio to the baseline)


@dataclass(frozen=True)
class Styled:
    """A part of a cell with a role."""

    text: str
    role: Role


Cell = str | tuple[str | Styled, ...]


@dataclass(frozen=True)
class Column:
    """A table column: its header, and whether its cells align right (numbers)."""

    name: str
    right: bool = False


@dataclass
class Table:
    """A titled table: columns and rows of cells, one cell per column."""

    title: str
    columns: list[Column]
    rows: list[Sequence[Cell]] = field(default_factory=list)


class Format(StrEnum):
    """The formats a result is printed in (``--format``; ``--json``, ``--csv``)."""

    table = "table"
    json = "json"
    csv = "csv"
    markdown = "markdown"


@dataclass
class Output:
    """One result (a run, a comparison, a report, a sweep's statistics, a tune) in every format it has:
    the table the console draws with any further ``tables`` and the ``lines`` under it, and the text of
    each other format (``text``), made when asked; ``warnings`` about the result go to stderr whatever
    the format. Every command prints its result through ``auvctl.cli.console.emit``."""

    table: Table
    formats: Mapping[Format, Callable[[], str]] = field(default_factory=dict)
    lines: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    def text(self, fmt: Format) -> str:
        """The result as ``fmt`` text (JSON, CSV, Markdown), where it has that format."""
        if fmt not in self.formats:
            raise ValueError(f"'{self.table.title}' has no {fmt} form")
        return self.formats[fmt]()


def plain(cell: Cell) -> str:
    """A cell's text without its roles."""
    if isinstance(cell, str):
        return cell
    return "".join(part if isinstance(part, str) else part.text for part in cell)


def format_value(value: float | None) -> str:
    """A metric value for a table: 4-5 significant digits, scientific outside [1e-3, 1e5), '-' when missing,
    'nan', 'inf' or '-inf' when not finite (shown, not hidden as missing: such a value fails every check)."""
    if value is None:
        return "-"
    if not math.isfinite(value):
        return str(float(value))
    if value == 0 or 1e-3 <= abs(value) < 1e5:
        return f"{value:.4g}" if abs(value) < 1 else f"{value:.5g}"
    return f"{value:.3e}"


def unit(name: str) -> str:
    """The unit of a metric, '' for a name that is not a metric."""
    from auvctl.analysis.metrics import METRICS

    return METRICS[name].unit if name in METRICS else ""


def json_text(data: Any) -> str:
    """JSON as the command line prints it: strict (a non-finite number is null; see
    ``auvctl.core.strict_json``), indented by 2."""
    return dumps(data, indent=2)


def csv_text(rows: Iterable[Sequence[Any]]) -> str:
    """CSV lines ending in '\\n' (the csv module's quoting; control characters in cells as visible escapes)."""
    buffer = io.StringIO()
    cells = ([printable(c) if isinstance(c, str) else c for c in row] for row in rows)
    csv.writer(buffer, lineterminator="\n").writerows(cells)
    return buffer.getvalue()


def markdown_cell(text: str) -> str:
    """A Markdown table cell on one line: '|' escaped, control characters and newlines as visible escapes."""
    return printable(text).replace("\n", "\\x0a").replace("|", "\\|")


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub-flavoured Markdown table (cells by ``markdown_cell``)."""
    lines = [header, *rows]
    text = ["| " + " | ".join(markdown_cell(c) for c in line) + " |" for line in lines]
    text.insert(1, "|" + "---|" * len(header))
    return "\n".join(text)


def metrics_table(metrics: Mapping[str, float | None], title: str) -> Table:
    """A run's metrics: name, value and unit."""
    return Table(title, [Column("metric"), Column("value", right=True), Column("unit")],
                 [[name, format_value(value), unit(name)] for name, value in metrics.items()])


def run_summary(status: str, message: str | None, stats: Mapping[str, Any], log: Path, metrics_file: Path) -> str:
    """The lines under ``auvctl run``'s table: outcome (its message unless None: a failure's is the error line
    under it, printed once), integrator effort, where the log and metrics went."""
    outcome = status if message is None else f"{status}: {message}"
    return (f"{outcome}; {stats['method']}: {stats['n_steps']} steps, {stats['n_rhs']} RHS evaluations, "
            f"{stats['n_jac']} Jacobians{implicit_summary(stats)}; wall time {stats['wall_time']:.2f} s\nlog: {log}\n"
            f"metrics: {metrics_file}")


def implicit_summary(stats: Mapping[str, Any]) -> str:
    """Backward Euler's solves in the run summary (Newton iterations per step, line searches); else empty."""
    s = stats.get("sampling") or {}
    if not s.get("implicit_steps"):
        return ""
    return (f", Newton {s['newton_iterations_mean']:.3g} iterations per step ({s['newton_iterations_max']} at most), "
            f"{s['line_search_steps']} steps with a line search, largest residual accepted {s['max_residual']:.2g}")


def comparison_table(comp: Comparison) -> Table:
    """Metrics side by side, one column per controller, with the ratio to the baseline."""
    from auvctl.analysis.metrics import METRICS

    table = Table(f"{comp.scenario}: controllers compared (baseline {comp.baseline}, transient {comp.transient:g} s)",
                  [Column("metric"), Column("unit"), *[Column(r.controller, right=True) for r in comp.runs]])
    table.rows.append(["status", "", *[
        (Styled("success", Role.GOOD),) if r.ok else (Styled("failed", Role.BAD), f" ({r.reason})") for r in comp.runs
    ]])
    if comp.tuned:
        table.rows.append(["tuned values", "", *[f"{len(comp.tuned[r.controller])} applied"
                                                 if r.controller in comp.tuned else "-" for r in comp.runs]])
    names = next((list(r.metrics) for r in comp.runs if r.metrics), list(METRICS))
    for name in names:
        cells: list[Cell] = []
        for r in comp.runs:
            value = format_value(r.metrics.get(name))
            rt = comp.ratios[r.controller].get(name)
            cells.append((f"{value} ", Styled(f"(x{rt:.3g})", Role.NOTE)) if r.controller != comp.baseline
                         and rt is not None else value)
        table.rows.append([name, unit(name), *cells])
    return table


def comparison_lines(comp: Comparison) -> list[str]:
    """One line per compared controller under the table: its outcome and its log."""
    return [f"{r.controller}: {r.status}: {r.message}; {f'log: {r.log}' if r.log else 'no log'}"
            + (f"; tuned: {', '.join(comp.tuned[r.controller])}" if r.controller in comp.tuned else "")
            for r in comp.runs]


def comparison_csv(comp: Comparison) -> str:
    """A comparison as CSV: one line per controller and metric (a run without metrics: one empty line)."""
    from auvctl.analysis.metrics import METRICS

    rows: list[list[str]] = [["controller", "status", "metric", "value", "unit", "ratio_to_baseline"]]
    for r in comp.runs:
        ratios = comp.ratios[r.controller]
        for name, value in r.metrics.items():
            rt = ratios.get(name)
            rows.append([r.controller, r.status, name, "" if value is None else repr(value), METRICS[name].unit,
                         "" if rt is None else repr(rt)])
        if not r.metrics:
            rows.append([r.controller, r.status, "", "", "", ""])
    return csv_text(rows)


def report_table(runs: Sequence[RunRecord], names: Sequence[str], transient: float, what: str = "log") -> Table:
    """Metrics as rows, one column per log (or run, headed by its scenario file) side by side."""
    table = Table(f"{len(runs)} {what}(s) (transient {transient:g} s)",
                  [Column("metric"), Column("unit"),
                   *[Column(f"{Path(r.run_id).name}\n{r.scenario} / {r.controller}", right=True) for r in runs]])
    table.rows.append(["status", "", *[str(r.status) for r in runs]])
    table.rows += [[name, unit(name), *[format_value(r.metrics[name]) for r in runs]] for name in names]
    return table


def report_markdown(runs: Sequence[RunRecord], names: Sequence[str]) -> str:
    """The same layout as ``report_table``, as a Markdown table."""
    header = ["metric", "unit"] + [f"{Path(r.run_id).name} ({r.scenario} / {r.controller})" for r in runs]
    rows = [["status", ""] + [str(r.status) for r in runs]]
    rows += [[name, unit(name)] + [format_value(r.metrics[name]) for r in runs] for name in names]
    return markdown_table(header, rows)


def report_summary(runs: Sequence[RunRecord], names: Sequence[str], transient: float, checks: Sequence[Check]) -> str:
    """``auvctl report --format markdown``, a summary for a pull request or ``$GITHUB_STEP_SUMMARY``: a
    title, the verdict with counts, the metrics table (``report_markdown``) and a table of the failed checks
    with their value, limit and baseline value."""
    from auvctl.analysis.report import Verdict

    failed = [c for c in checks if c.failed]
    skipped = sum(c.verdict is Verdict.SKIPPED for c in checks)
    counted = f" ({skipped} skipped)" if skipped else ""
    if not checks:
        verdict = "No checks were made (`--fail-if`, `--baseline`, `--junit`)."
    elif failed:
        verdict = f"**FAIL**: {len(failed)} of {len(checks)} checks failed{counted}."
    else:
        verdict = f"**PASS**: all {len(checks) - skipped} checks passed{counted}."
    parts = [f"## auvctl report: {len(runs)} log(s), transient {transient:g} s", verdict,
             report_markdown(runs, names)]
    if failed:
        rows = [[str(c.log), c.name, *[c.details().get(k, "-") for k in ("value", "limit", "baseline")], c.message]
                for c in failed]
        parts += ["### Failed checks", markdown_table(["log", "check", "value", "limit", "baseline", "why"], rows)]
    return "\n\n".join(parts)


def checks_passed(checks: Sequence[Check], thresholds: int, baseline: bool, logs: int) -> str:
    """The line ``auvctl report`` ends with when every check passed: the counts and what was checked."""
    from auvctl.analysis.report import Verdict

    skipped = sum(c.verdict is Verdict.SKIPPED for c in checks)
    return (f"all checks passed ({len(checks) - skipped} passed, {skipped} skipped; {thresholds} threshold(s)"
            f"{', baseline' if baseline else ''}; {logs} log(s))")


def report_csv(runs: Sequence[RunRecord], names: Sequence[str]) -> str:
    """One CSV line per log: its path, provenance, status and the metrics ``names`` (floats by repr)."""
    header = ["log", "scenario", "controller", "status", *names]
    return csv_text([header] + [[str(r.log), r.scenario, r.controller, r.status,
                                 *["" if r.metrics[k] is None else repr(r.metrics[k]) for k in names]] for r in runs])


def report_json(transient: float, runs: Sequence[RunRecord], names: Sequence[str], thresholds: Sequence[Threshold],
                baseline: Path | None, max_regression: float, violations: Sequence[Check]) -> dict[str, Any]:
    """``auvctl report --format json``: each log's row with the metrics ``names`` (non-finite ones
    null, named in ``metrics_status``), and the checks made."""
    from auvctl.analysis.report import report_row

    rows = [report_row(r, list(names)) for r in runs]
    checks = {"thresholds": [str(t) for t in thresholds], "baseline": None if baseline is None else str(baseline),
              "max_regression": max_regression if baseline is not None else None,
              "violations": [{"log": str(v.log), "metric": v.metric, "value": v.value, "message": v.message}
                             for v in violations],
              "passed": not violations}
    return {"transient": transient, "logs": rows, "checks": checks}


def batch_json(transient: float, runs: Sequence[RunRecord], names: Sequence[str]) -> dict[str, Any]:
    """``auvctl batch --json``: each run's row (``RunRecord.to_row``; ``scenario_file``: its run id, the
    scenario file) with the metrics ``names`` (non-finite ones null, named in ``metrics_status``)."""
    return {"transient": transient, "runs": [{"scenario_file": r.run_id, **r.select(list(names)).to_row()}
                                             for r in runs]}


def best_first(history: Iterable[HistoryRow]) -> list[HistoryRow]:
    """A tune's evaluations by objective, best first (ties by index)."""
    return sorted(history, key=lambda r: (r.objective, r.index))


def significant(value: float) -> str:
    """A tuned value or objective for a table: 6 significant digits (JSON and CSV keep every digit, by repr)."""
    return f"{value:.6g}"


def tune_history(rows: Sequence[HistoryRow],
                 number: Callable[[float], str] = repr) -> tuple[list[str], list[list[str]]]:
    """A tune's evaluations, in the given order, as a header and lines of text: index, objective,
    whether penalised, each parameter (``number``: by repr for CSV, ``significant`` for tables) and why
    it was penalised."""
    keys = list(rows[0].params) if rows else []
    header = ["index", "objective", "penalised", *keys, "why penalised"]
    lines = [[str(r.index), number(r.objective), "yes" if r.penalised else "no",
              *[number(r.params[k]) for k in keys], "; ".join(r.reasons)] for r in rows]
    return header, lines


def tune_history_table(folder: Path, rows: Sequence[HistoryRow]) -> Table:
    """``tune_history`` as a table (index and objective aligned right, 6 significant digits)."""
    header, lines = tune_history(rows, significant)
    return Table(f"tune {folder}: {len(rows)} evaluations, best first",
                 [Column(c, right=c in ("index", "objective")) for c in header], list(lines))


SWEEP_COLUMNS = ("controller", "grid point", "metric", "unit", "n", "failed", "mean", "std", "median", "p5", "p95",
                 "95 % CI")


def grid_point(summary: MetricSummary) -> str:
    """A summary's grid point: its number ('all' when pooled) and its values."""
    point = "all" if summary.point is None else str(summary.point)
    if summary.grid:
        point += ": " + ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in summary.grid.items())
    return point


def sweep_lines(summaries: Sequence[MetricSummary]) -> list[list[str]]:
    """One line of text per summary, in ``SWEEP_COLUMNS`` order."""
    lines = []
    for m in summaries:
        ci = "-" if m.ci_low is None else f"[{format_value(m.ci_low)}, {format_value(m.ci_high)}]"
        lines.append([m.controller, grid_point(m), m.metric, m.unit, str(m.n), str(m.n_failed), format_value(m.mean),
                      format_value(m.std), format_value(m.median), format_value(m.p5), format_value(m.p95), ci])
    return lines


def sweep_table(folder: Path, n_runs: int, summaries: Sequence[MetricSummary]) -> Table:
    """A sweep's statistics as a table (the text columns aligned left, the numbers right)."""
    text = ("controller", "grid point", "metric", "unit")
    return Table(f"sweep {folder}: {n_runs} runs; mean, std, median, 5-95 % and the bootstrap 95 % CI of the mean",
                 [Column(c, right=c not in text) for c in SWEEP_COLUMNS], list(sweep_lines(summaries)))


def sweep_markdown(summaries: Sequence[MetricSummary]) -> str:
    """A sweep's statistics as a Markdown table."""
    return markdown_table(SWEEP_COLUMNS, sweep_lines(summaries))


def sweep_csv(summaries: list[MetricSummary]) -> str:
    """A sweep's statistics as CSV (``auvctl.analysis.sweep_stats.to_csv``)."""
    from auvctl.analysis.sweep_stats import to_csv

    buffer = io.StringIO()
    to_csv(summaries, buffer)
    return buffer.getvalue()


def sweep_outcome(folder: Path, total: int, skipped: int, executed: int, failed: int, wall_time: float) -> str:
    """The line ending ``auvctl sweep``: runs done before and now, failures, time and rate."""
    rate = executed / wall_time if wall_time > 0 else 0.0
    return (f"sweep {folder}: {total} runs ({skipped} done before), {executed} run now ({failed} failed) in "
            f"{wall_time:.1f} s, {rate:.2f} runs/s; statistics: auvctl report {folder}")


def sweep_progress(done: int, failed: int, total: int, now: int, elapsed: float) -> str:
    """A sweep's progress: runs done, failed and remaining, and the rate of the runs done ``now``."""
    rate = f", {now / elapsed:.2f} runs/s" if now and elapsed > 0 else ""
    return f"{done}/{total} done, {failed} failed, {total - done} remaining{rate}"


def registry_table(title: str, rows: Iterable[tuple[str, Any, str]]) -> Table:
    """A registered controller or vehicle: (parameter, default, description) rows."""
    return Table(title, [Column("parameter"), Column("default", right=True), Column("description")],
                 [[name, str(default), description] for name, default, description in rows])


def metric_definitions() -> list[dict[str, Any]]:
    """Every metric: name, unit, direction and definition (``auvctl metrics --json``)."""
    from auvctl.analysis.metrics import METRICS

    return [{"name": m.name, "unit": m.unit, "lower_is_better": m.lower_is_better, "definition": m.definition}
            for m in METRICS.values()]


BETTER = {True: "lower", False: "higher", None: "-"}


def metric_definitions_table() -> Table:
    """Every metric with its unit, which way is better, and its definition."""
    return Table("metrics (transient: --transient, default 20 s)",
                 [Column("metric"), Column("unit"), Column("better"), Column("definition")],
                 [[d["name"], d["unit"], BETTER[d["lower_is_better"]], d["definition"]] for d in metric_definitions()])


def tune_files(folder: Path) -> str:
    """The lines under ``auvctl tune``'s table: where the best values, the history and the figure are."""
    from auvctl.io.study_folder import BEST, CONVERGENCE, HISTORY

    return f"best: {folder / BEST}\nhistory: {folder / HISTORY}\nconvergence: {folder / CONVERGENCE}"


def tuned_table(controller: str, objective: str, ranges: Mapping[str, str], best_params: Mapping[str, float],
                best_objective: float | None, evaluations: int, simulated: int) -> Table:
    """A tune's outcome: each tuned parameter with its range and best value (6 significant digits; best.yaml
    has every digit)."""
    return Table(f"tuned {controller}: best of {evaluations} evaluations ({simulated} simulated now); objective "
                 f"{objective} = {format_value(best_objective)}",
                 [Column("parameter"), Column("range"), Column("best", right=True)],
                 [[key, text, significant(best_params[key]) if key in best_params else "-"]
                  for key, text in ranges.items()])


def objective_terms_table(terms: Sequence[tuple[str, float | None]], objective: float | None) -> Table:
    """The best set's objective term by term (a term's mean over the training runs) with its share of
    the objective: which term drives the tuning (an effort penalty, or the tracking)."""
    def share(value: float | None) -> str:
        return f"{100 * value / objective:.1f} %" if value is not None and objective else "-"

    return Table(f"objective of the best set, term by term (= {format_value(objective)})",
                 [Column("term"), Column("value", right=True), Column("share", right=True)],
                 [[text, format_value(value), share(value)] for text, value in terms])


# ---------------------------------------------------------------------------------------------
# Each result in every format (``Output``)


def run_output(record: RunRecord, title: str, log: Path, metrics_file: Path) -> Output:
    """``auvctl run``: the metrics table with the outcome under it; JSON: the record's row."""
    message = record.message if record.ok else None  # a failure's message is the command's error line
    summary = run_summary(record.status, message, record.integrator or {}, log, metrics_file)
    return Output(metrics_table(record.metrics, title), {Format.json: lambda: json_text(record.to_row())}, [summary])


def comparison_output(comp: Comparison) -> Output:
    """``auvctl compare``: metrics side by side (a line per controller under them), JSON, CSV."""
    return Output(comparison_table(comp), {Format.json: lambda: json_text(comp.to_dict()),
                                           Format.csv: lambda: comparison_csv(comp)}, comparison_lines(comp))


def batch_output(runs: Sequence[RunRecord], names: Sequence[str], transient: float) -> Output:
    """``auvctl batch``: the runs' metrics side by side; JSON: their rows."""
    return Output(report_table(runs, names, transient, what="run"),
                  {Format.json: lambda: json_text(batch_json(transient, runs, names))})


def report_output(runs: Sequence[RunRecord], names: Sequence[str], transient: float, checks: Sequence[Check],
                  thresholds: Sequence[Threshold], baseline: Path | None, max_regression: float) -> Output:
    """``auvctl report LOG...``: the logs' metrics side by side, JSON (with the checks), CSV, and a Markdown
    summary with the verdict."""
    violations = [c for c in checks if c.failed]
    return Output(report_table(runs, names, transient), {
        Format.json: lambda: json_text(report_json(transient, runs, names, thresholds, baseline, max_regression,
                                                   violations)),
        Format.csv: lambda: report_csv(runs, names),
        Format.markdown: lambda: report_summary(runs, names, transient, checks),
    })


def tune_history_output(folder: Path, rows: Sequence[HistoryRow]) -> Output:
    """``auvctl report TUNE_DIR``: the evaluations in the order given (best first), every format."""
    return Output(tune_history_table(folder, rows), {
        Format.json: lambda: json_text({"tune": str(folder), "evaluations": [r.to_row() for r in rows]}),
        Format.csv: lambda: tune_history_csv(rows),
        Format.markdown: lambda: markdown_table(*tune_history(rows, significant)),
    })


def tune_history_csv(rows: Sequence[HistoryRow]) -> str:
    """A tune's evaluations as CSV (every digit: floats by repr)."""
    header, lines = tune_history(rows)
    return csv_text([header, *lines])


def sweep_output(folder: Path, n_runs: int, summaries: list[MetricSummary], data: Mapping[str, Any]) -> Output:
    """``auvctl report SWEEP_DIR``: the statistics as a table, JSON (``data``, then the summaries), CSV, Markdown."""
    from auvctl.analysis.sweep_stats import to_json

    return Output(sweep_table(folder, n_runs, summaries), {
        Format.json: lambda: json_text({**data, **to_json(summaries)}),
        Format.csv: lambda: sweep_csv(summaries),
        Format.markdown: lambda: sweep_markdown(summaries),
    })


def tuned_output(controller: str, objective: str, ranges: Mapping[str, str], best_params: Mapping[str, float],
                 best_objective: float | None, evaluations: int, simulated: int, folder: Path,
                 terms: Sequence[tuple[str, float | None]] = (),
                 on_bounds: Sequence[tuple[str, float, str, float]] = ()) -> Output:
    """``auvctl tune``: the best values found, the best set's objective term by term (``terms``, where the
    objective has more than one), where the files are, and a warning for each best value on a bound of
    its range (``on_bounds``: key, value, side, bound; the optimum may lie beyond it)."""
    return Output(tuned_table(controller, objective, ranges, best_params, best_objective, evaluations, simulated),
                  tables=[objective_terms_table(terms, best_objective)] if len(terms) > 1 else [],
                  lines=[tune_files(folder)],
                  warnings=[f"the best {key} = {best:.6g} sits on the {side} bound {bound:g} of its range "
                            f"{ranges[key]}: the optimum may lie beyond it; widen the range"
                            for key, best, side, bound in on_bounds])
