"""``tune`` warns when a best value sits on a bound of its range (issue 25 item 5): the optimum may lie
beyond it. On a log range the closeness is measured on the log scale."""

from __future__ import annotations

from auvctl.studies.tune_spec import on_bounds, tune_from_scenarios
from tests.paths import SCENARIOS


def spec():
    tuned, _ = tune_from_scenarios([SCENARIOS / "paper_case2.yaml"], {
        "controller": "smc", "objective": "pos_err_rms_after", "budget": 10,
        "params": {"controller.gains.kT": "0.1:10:log", "controller.gains.kr": "1:5"}})
    return tuned


def test_values_on_a_bound_are_found_on_their_scale():
    s = spec()
    # log range 0.1..10: 1 % of its log width is a factor 10 ** 0.02 = 1.047; linear 1..5: 0.04
    assert on_bounds(s, {"controller.gains.kT": 0.104, "controller.gains.kr": 4.97}) == [
        ("controller.gains.kT", 0.104, "lower", 0.1), ("controller.gains.kr", 4.97, "upper", 5.0)]
    assert on_bounds(s, {"controller.gains.kT": 0.106, "controller.gains.kr": 4.95}) == []
    assert on_bounds(s, {"controller.gains.kT": 10.0}) == [("controller.gains.kT", 10.0, "upper", 10.0)]
    assert on_bounds(s, {"controller.gains.kT": 1.0, "controller.gains.kr": 3.0}) == []
