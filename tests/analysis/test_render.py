"""auvctl.analysis.render: tables, CSV, Markdown and JSON as exact strings; the console shows a rendered
table exactly as the command line did when it built Rich tables itself."""

from __future__ import annotations

import ast
import io
import json
import math
from pathlib import Path

import pytest
from rich.console import Console
from rich.table import Table as RichTable
from rich.text import Text

from auvctl.analysis import render
from auvctl.analysis.render import Column, Role, Styled
from auvctl.analysis.sweep_stats import MetricSummary
from auvctl.cli import console
from auvctl.core.outcome import Reason, Status
from auvctl.result import Comparison, HistoryRow, RunRecord


@pytest.mark.parametrize(("value", "text"), [
    (None, "-"), (math.nan, "nan"), (math.inf, "inf"), (-math.inf, "-inf"),
    (0, "0"), (0.0, "0"), (0.5, "0.5"), (0.0012345, "0.001234"), (1.23456, "1.2346"),
    (12345.678, "12346"), (99999.0, "99999"), (1e5, "1.000e+05"), (1e-4, "1.000e-04"), (-0.0005, "-5.000e-04"),
    (-3.14159, "-3.1416"), (7, "7"),
])
def test_format_value(value, text):
    assert render.format_value(value) == text


def test_markdown_table_escapes_pipes():
    assert render.markdown_table(["a", "b|c"], [["1", "x|y"], ["2", ""]]) == (
        "| a | b\\|c |\n|---|---|\n| 1 | x\\|y |\n| 2 |  |"
    )


def test_csv_text_quotes_and_ends_lines_with_newline():
    assert render.csv_text([["a,b", 'say "hi"', 1.5], ["", None, "x"]]) == '"a,b","say ""hi""",1.5\n,,x\n'


def test_metrics_table_has_units_and_formatted_values():
    t = render.metrics_table({"pos_err_max": 8.01734, "pos_err_max_time": None, "not_a_metric": 1e6}, "title")
    assert t.title == "title"
    assert [(c.name, c.right) for c in t.columns] == [("metric", False), ("value", True), ("unit", False)]
    assert t.rows == [["pos_err_max", "8.0173", "m"], ["pos_err_max_time", "-", "s"], ["not_a_metric", "1.000e+06", ""]]


def comparison() -> Comparison:
    runs = [
        RunRecord("a", "case", "neso", Status.SUCCESS, metrics={"pos_err_max": 2.0, "pos_err_rms": None},
                log=Path("runs/c/neso.h5")),
        RunRecord("b", "case", "smc", Status.FAILED, Reason.NONFINITE, "the state became non-finite",
                metrics={"pos_err_max": 3.0, "pos_err_rms": 1.0}),
    ]
    ratios = {"neso": {"pos_err_max": 1.0, "pos_err_rms": None}, "smc": {"pos_err_max": 1.5, "pos_err_rms": None}}
    return Comparison("case", "neso", 20.0, runs, ratios)


def test_comparison_table_styles_status_and_ratios_but_not_the_baseline():
    t = render.comparison_table(comparison())
    assert t.title == "case: controllers compared (baseline neso, transient 20 s)"
    assert [c.name for c in t.columns] == ["metric", "unit", "neso", "smc"]
    status, pos_max, pos_rms = t.rows
    assert status == ["status", "", (Styled("success", Role.GOOD),), (Styled("failed", Role.BAD), " (nonfinite)")]
    assert pos_max == ["pos_err_max", "m", "2", ("3 ", Styled("(x1.5)", Role.NOTE))]
    assert pos_rms == ["pos_err_rms", "m", "-", "1"]
    assert [render.plain(c) for c in status] == ["status", "", "success", "failed (nonfinite)"]


def test_comparison_csv_and_lines():
    comp = comparison()
    comp.runs.append(RunRecord("c", "case", "x", Status.FAILED, Reason.EXCEPTION, "boom"))
    comp.ratios["x"] = {}
    assert render.comparison_csv(comp) == (
        "controller,status,metric,value,unit,ratio_to_baseline\n"
        "neso,success,pos_err_max,2.0,m,1.0\nneso,success,pos_err_rms,,m,\n"
        "smc,failed,pos_err_max,3.0,m,1.5\nsmc,failed,pos_err_rms,1.0,m,\nx,failed,,,,\n"
    )
    assert render.comparison_lines(comp) == [
        "neso: success: ; log: runs/c/neso.h5", "smc: failed: the state became non-finite; no log",
        "x: failed: boom; no log",
    ]


def reports() -> list[RunRecord]:
    return [RunRecord("logs/a.h5", "s1", "neso", Status.SUCCESS, metrics={"pos_err_max": 0.25}, log=Path("logs/a.h5")),
            RunRecord("logs/b.h5", "s2", "smc", Status.FAILED, metrics={"pos_err_max": None}, log=Path("logs/b.h5"))]


def test_report_table_markdown_and_csv():
    t = render.report_table(reports(), ["pos_err_max"], 10.0)
    assert t.title == "2 log(s) (transient 10 s)"
    assert [c.name for c in t.columns] == ["metric", "unit", "a.h5\ns1 / neso", "b.h5\ns2 / smc"]
    assert t.rows == [["status", "", "success", "failed"], ["pos_err_max", "m", "0.25", "-"]]
    assert render.report_table(reports(), [], 20.0, what="run").title == "2 run(s) (transient 20 s)"
    assert render.report_markdown(reports(), ["pos_err_max"]) == (
        "| metric | unit | a.h5 (s1 / neso) | b.h5 (s2 / smc) |\n|---|---|---|---|\n"
        "| status |  | success | failed |\n| pos_err_max | m | 0.25 | - |"
    )
    assert render.report_csv(reports(), ["pos_err_max"]) == (
        "log,scenario,controller,status,pos_err_max\nlogs/a.h5,s1,neso,success,0.25\nlogs/b.h5,s2,smc,failed,\n"
    )


def test_batch_json_names_the_scenario_files():
    data = render.batch_json(20.0, reports(), ["pos_err_max"])
    none = {"failure_time": None, "transient": None, "scenario_hash": None, "auvctl_version": None, "wall_time": None,
            "integration_time": None, "integrator": None}
    assert json.loads(render.json_text(data)) == {"transient": 20.0, "runs": [  # each run's RunRecord row
        {"scenario_file": "logs/a.h5", "schema": 1, "run_id": "logs/a.h5", "scenario": "s1", "controller": "neso",
         "status": "success", "reason": "", "message": "", "metrics": {"pos_err_max": 0.25}, "metrics_status": {},
         "log": "logs/a.h5", **none},
        {"scenario_file": "logs/b.h5", "schema": 1, "run_id": "logs/b.h5", "scenario": "s2", "controller": "smc",
         "status": "failed", "reason": "", "message": "", "metrics": {"pos_err_max": None}, "metrics_status": {},
         "log": "logs/b.h5", **none}]}


def test_tune_history_best_first_with_ties_by_index():
    history = [HistoryRow(index=0, objective=2.0, penalised=False, params={"k": 1.0}, reasons=[], runs=[]),
               HistoryRow(index=1, objective=1.0, penalised=True, params={"k": 0.5}, reasons=["a", "b"], runs=[]),
               HistoryRow(index=2, objective=1.0, penalised=False, params={"k": 0.25}, reasons=[], runs=[])]
    rows = render.best_first(history)
    assert [r.index for r in rows] == [1, 2, 0]
    header, lines = render.tune_history(rows)
    assert header == ["index", "objective", "penalised", "k", "why penalised"]
    assert lines[0] == ["1", "1.0", "yes", "0.5", "a; b"]
    t = render.tune_history_table(Path("t"), rows)
    assert t.title == "tune t: 3 evaluations, best first"
    assert [c.right for c in t.columns] == [True, True, False, False, False]
    assert render.tune_history([]) == (["index", "objective", "penalised", "why penalised"], [])


def test_sweep_lines_and_table():
    m = MetricSummary("smc", 1, {"amp": 0.5, "kind": "a"}, "pos_err_max", "m", 10, 2, 1.5, 0.25, 1.4, 1.0, 2.0,
                      1.25, 1.75)
    pooled = MetricSummary("smc", None, {}, "pos_err_max", "m", 1, 0, 1.5, None, 1.5, 1.5, 1.5, None, None)
    assert render.sweep_lines([m, pooled]) == [
        ["smc", "1: amp=0.5, kind=a", "pos_err_max", "m", "10", "2", "1.5", "0.25", "1.4", "1", "2", "[1.25, 1.75]"],
        ["smc", "all", "pos_err_max", "m", "1", "0", "1.5", "-", "1.5", "1.5", "1.5", "-"],
    ]
    t = render.sweep_table(Path("sw"), 12, [m])
    assert t.title == "sweep sw: 12 runs; mean, std, median, 5-95 % and the bootstrap 95 % CI of the mean"
    assert [c.right for c in t.columns] == [False] * 4 + [True] * 8
    assert render.sweep_markdown([m]).splitlines()[2] == (
        "| smc | 1: amp=0.5, kind=a | pos_err_max | m | 10 | 2 | 1.5 | 0.25 | 1.4 | 1 | 2 | [1.25, 1.75] |")


def test_run_sweep_and_tune_lines():
    stats = {"method": "rk4", "n_steps": 10, "n_rhs": 40, "n_jac": 0, "wall_time": 0.123}
    assert render.run_summary(Status.SUCCESS, "ok", stats, Path("runs/a.h5"), Path("runs/a.metrics.json")) == (
        "success: ok; rk4: 10 steps, 40 RHS evaluations, 0 Jacobians; wall time 0.12 s\nlog: runs/a.h5\n"
        "metrics: runs/a.metrics.json")
    assert render.sweep_outcome(Path("s"), 10, 4, 6, 1, 3.0) == (
        "sweep s: 10 runs (4 done before), 6 run now (1 failed) in 3.0 s, 2.00 runs/s; statistics: auvctl report s")
    assert render.sweep_outcome(Path("s"), 4, 4, 0, 0, 0.0).endswith("0.0 s, 0.00 runs/s; statistics: auvctl report s")
    assert render.sweep_progress(3, 1, 10, 2, 4.0) == "3/10 done, 1 failed, 7 remaining, 0.50 runs/s"
    assert render.sweep_progress(3, 1, 10, 0, 4.0) == "3/10 done, 1 failed, 7 remaining"
    assert render.tune_files(Path("t")) == "best: t/best.yaml\nhistory: t/history.jsonl\nconvergence: t/convergence.png"
    t = render.tuned_table("smc", "pos_err_rms_after", {"k": "0.1:10:log", "l": "1:2"}, {"k": 0.5}, 0.0123456, 6, 2)
    assert t.title == "tuned smc: best of 6 evaluations (2 simulated now); objective pos_err_rms_after = 0.01235"
    assert t.rows == [["k", "0.1:10:log", "0.5"], ["l", "1:2", "-"]]


def test_metric_definitions_table_names_the_direction():
    t = render.metric_definitions_table()
    by_name = {row[0]: row for row in t.rows}
    assert by_name["pos_err_max"][1:3] == ["m", "lower"] and by_name["pos_err_max_time"][2] == "-"
    assert len(t.rows) == len(render.metric_definitions())


def old_style_comparison() -> RichTable:
    """The comparison table as the command line built it with Rich markup before the rendering module."""
    old = RichTable(title="case: controllers compared (baseline neso, transient 20 s)", title_justify="left")
    for name, justify in (("metric", "left"), ("unit", "left"), ("neso", "right"), ("smc", "right")):
        old.add_column(name, justify=justify)
    old.add_row("status", "", "[green]success[/]", "[red]failed[/] (nonfinite)")
    old.add_row("pos_err_max", "m", "2", "3 [dim](x1.5)[/]")
    old.add_row("pos_err_rms", "m", "-", "1")
    return old


def print_old(table: RichTable, screen: Console) -> None:
    screen.print(table.title, highlight=False, soft_wrap=True)
    table.title = None
    screen.print(table)


def test_console_shows_a_rendered_table_as_the_markup_table_did(capsys):
    """Not on a terminal (files, pipes, CI): the same text at full width."""
    console.print_table(render.comparison_table(comparison()))
    new = capsys.readouterr().out
    print_old(old_style_comparison(), Console(width=console.WIDE))
    assert new == capsys.readouterr().out and "3 (x1.5)" in new


def test_console_colours_styled_parts_as_the_markup_did(monkeypatch):
    """On a terminal, the roles' colours are the markup's ('[green]success[/]', '[dim](x1.5)[/]')."""
    def screen() -> Console:
        return Console(width=120, force_terminal=True, color_system="standard", file=io.StringIO())

    monkeypatch.setattr(console, "out", screen())
    console.print_table(render.comparison_table(comparison()))
    old = screen()
    print_old(old_style_comparison(), old)
    assert console.out.file.getvalue() == old.file.getvalue() and "\x1b[32m" in old.file.getvalue()


def test_rich_cell_maps_roles_to_colours():
    cell = console.rich_cell(("1 ", Styled("(x2)", Role.NOTE)))
    assert isinstance(cell, Text) and cell.plain == "1 (x2)" and cell.spans[0].style == "dim"
    literal = console.rich_cell("[b]data, not markup[/b] [kg]")  # the console policy: cells are never markup
    assert literal.plain == "[b]data, not markup[/b] [kg]" and not literal.spans
    assert set(console.STYLES) == set(Role)


def test_render_imports_no_rich():
    """The rendering module returns plain data; only the console knows Rich."""
    tree = ast.parse(Path(render.__file__).read_text())
    imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
    imported |= {node.module or "" for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert not any(name.split(".")[0] in ("rich", "typer") for name in imported)
    assert Column("x").right is False
