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
