"""The objective term by term (issue 25 item 5): its top-level terms add up to it, each evaluated on the
same metrics; a tune's table shows each one's share (an effort penalty that drives the tuning shows)."""

from __future__ import annotations

import pytest

from auvctl.analysis.render import objective_terms_table
from auvctl.studies.objective import objective_terms, parse_objective

METRICS = {"pos_err_max": 2.0, "effort_T": 300.0, "pos_err_final": 0.5, "sat_frac_T": 4.0}


@pytest.mark.parametrize(("text", "terms"), [
    ("pos_err_max + 0.001*effort_T", ["pos_err_max", "0.001 * effort_T"]),
    ("pos_err_max - pos_err_final + max(pos_err_max, sat_frac_T) / 2",
     ["pos_err_max", "-pos_err_final", "max(pos_err_max, sat_frac_T) / 2"]),
    ("pos_err_max - (pos_err_final - sat_frac_T)", ["pos_err_max", "-pos_err_final", "sat_frac_T"]),  # signs carried
    ("pos_err_max * effort_T", ["pos_err_max * effort_T"]),
])
def test_terms_add_up_to_the_objective(text, terms):
    objective = parse_objective(text)
    parts = objective_terms(objective)
    assert [p.text for p in parts] == terms
    assert sum(p.evaluate(METRICS) for p in parts) == pytest.approx(objective.evaluate(METRICS))


def test_terms_table_shows_each_share():
    table = objective_terms_table([("pos_err_rms_after", 2.5), ("0.001 * effort_T", 372.5)], 375.0)
    assert [row[2] for row in table.rows] == ["0.7 %", "99.3 %"]


def test_a_tune_output_holds_the_terms_and_the_bound_warnings(tmp_path):
    """The tune result's one ``Output``: the best values, then the terms table (only where the objective
    has several terms), the files line, and a warning per best value on a bound of its range."""
    from auvctl.analysis.render import tuned_output

    ranges = {"controller.gains.kT": "0.1:10:log", "controller.gains.kr": "1:5"}
    out = tuned_output("smc", "pos_err_rms_after + 0.001*effort_T", ranges,
                       {"controller.gains.kT": 10.0, "controller.gains.kr": 3.0}, 375.0, 10, 10, tmp_path,
                       [("pos_err_rms_after", 2.5), ("0.001 * effort_T", 372.5)],
                       [("controller.gains.kT", 10.0, "upper", 10.0)])
    assert [t.title for t in out.tables] == ["objective of the best set, term by term (= 375)"]
    assert [row[2] for row in out.tables[0].rows] == ["0.7 %", "99.3 %"]
    assert out.warnings == ["the best controller.gains.kT = 10 sits on the upper bound 10 of its range 0.1:10:log: "
                            "the optimum may lie beyond it; widen the range"]
    single = tuned_output("smc", "pos_err_rms_after", ranges, {}, 2.5, 10, 10, tmp_path, [("pos_err_rms_after", 2.5)])
    assert single.tables == [] and single.warnings == []


def test_emit_prints_every_table_then_the_warnings_on_stderr(tmp_path, capfd):
    from auvctl.analysis.render import tuned_output
    from auvctl.cli.console import emit

    emit(tuned_output("smc", "pos_err_max + effort_T", {"k": "1:5"}, {"k": 5.0}, 3.0, 10, 10, tmp_path,
                      [("pos_err_max", 1.0), ("effort_T", 2.0)], [("k", 5.0, "upper", 5.0)]))
    shown = capfd.readouterr()
    assert shown.out.index("tuned smc: best of 10") < shown.out.index("term by term") < shown.out.index(str(tmp_path))
    assert "warning: the best k = 5 sits on the upper bound 5" in shown.err and "term by term" not in shown.err
