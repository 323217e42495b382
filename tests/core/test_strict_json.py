"""Issue 14, class 6: non-finite numbers in gates and JSON.

A NaN or infinite value on either side of a check (the log's metric, the baseline's value) fails the
check with a reason; every JSON output is strict JSON (no NaN/Infinity tokens: a non-finite value is
null, its status in ``metrics_status``), read back here with a parser that refuses those tokens.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvctl.analysis import render
from auvctl.analysis.metrics import METRICS, Metric, compute_metrics, temporary
from auvctl.analysis.report import Threshold, check_regressions, check_thresholds, failures, load_baseline
from auvctl.analysis.sweep_stats import read_manifest, summarize, to_json
from auvctl.core.outcome import Status
from auvctl.core.strict_json import JsonRefused, dumps, loads, nonfinite_status, with_status
from auvctl.io.jsonl import append_line
from auvctl.io.log import read_stored_metrics, write_log, write_metrics_json
from auvctl.io.study_folder import HISTORY, MANIFEST
from auvctl.result import RunRecord
from tests.conftest import invoke_cli, synthetic
from tests.paths import ROOT

NONFINITE = [math.nan, math.inf, -math.inf]


def strict(text: str):
    """Parse ``text`` as standard JSON: a NaN, Infinity or -Infinity token fails the test."""
    def refuse(token: str):
        raise AssertionError(f"non-JSON token {token} in the output")

    return json.loads(text, parse_constant=refuse)


def nan_log(tmp_path: Path, name: str = "nan") -> Path:
    """A successful run's log whose position error is NaN at one sample: pos_err_max and the RMS are NaN."""
    pos_err = np.array([1.0, 2.0, np.nan, 1.0, 0.5])
    result = synthetic(pos_err, name)
    path = tmp_path / f"{name}.h5"
    write_log(result, path, metrics=compute_metrics(result), transient=0.0)
    return path


def record(**metrics: float | None) -> RunRecord:
    return RunRecord("log.h5", "s", "c", Status.SUCCESS, None, "completed", dict(metrics), log=Path("log.h5"))


# --- the one JSON writer and reader -----------------------------------------------------------------------


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=4), children, max_size=4),
    max_leaves=20,
)


@settings(max_examples=300, deadline=None)
@given(json_values)
def test_dumps_writes_strict_json_for_any_value(value):
    text = dumps(value, indent=2)
    back = strict(text)
    assert loads(text) == back  # our reader takes what our writer writes


def test_non_finite_values_are_null_with_a_status():
    metrics = {"pos_err_max": math.nan, "effort_T": math.inf, "sat_frac_T": -math.inf, "pos_err_rms": 1.5,
               "d1_est_rms_after": None, "n": np.float64("nan")}
    assert strict(dumps(metrics)) == {"pos_err_max": None, "effort_T": None, "sat_frac_T": None,
                                      "pos_err_rms": 1.5, "d1_est_rms_after": None, "n": None}
    assert nonfinite_status(metrics) == {"pos_err_max": "nan", "effort_T": "inf", "sat_frac_T": "-inf", "n": "nan"}
    assert strict(dumps(with_status(metrics)))["metrics_status"]["effort_T"] == "inf"
    with pytest.raises(ValueError):
        dumps({"a": [math.nan]}, refuse_nonfinite=True)  # manifest and history rows never hold one
    with pytest.raises(ValueError):
        append_line(Path("/nonexistent/never-written.jsonl"), {"a": math.inf})


@pytest.mark.parametrize("text, problem", [
    ("NaN", "NaN is not a JSON number"),
    ('{"a": Infinity}', "Infinity is not a JSON number"),
    ("[-Infinity]", "-Infinity is not a JSON number"),
    ("[1e999]", "overflows to infinity"),
    ("-1e400", "overflows to infinity"),
    ("1" * 1200, "an integer of 1200 digits"),
    ("[" * 65 + "]" * 65, "nested deeper than 64 levels"),
    ("[" * 200_000 + "]" * 200_000, "nested deeper than 64 levels"),  # json.loads alone: RecursionError
    ('{"a":' * 100_000 + "1" + "}" * 100_000, "nested deeper than 64 levels"),
])
def test_loads_refuses_what_strict_json_refuses(text, problem):
    with pytest.raises(JsonRefused, match=problem):
        loads(text)


def test_loads_can_accept_non_finite_tokens_where_asked():
    assert [str(v) for v in loads("[NaN, Infinity, -Infinity, 1e999]", nonfinite=True)] == ["nan", "inf", "-inf",
                                                                                            "inf"]
    with pytest.raises(JsonRefused, match="nested deeper"):
        loads("[" * 100 + "]" * 100, nonfinite=True)


# --- checks: a non-finite value on either side fails ----------------------------------------------------


@pytest.mark.parametrize("value", NONFINITE)
@pytest.mark.parametrize("op", ["<", "<=", ">", ">="])
def test_a_non_finite_metric_fails_every_threshold(value, op):
    out = check_thresholds([record(pos_err_max=value)], [Threshold("pos_err_max", op, 5.0)])
    assert len(out) == 1 and out[0].metric == "pos_err_max"
    assert "non-finite value fails every check" in out[0].message
    assert ("nan" if math.isnan(value) else ("-inf" if value < 0 else "inf")) in out[0].message


def test_finite_thresholds_still_pass_and_fail():
    assert failures(check_thresholds([record(pos_err_max=1.0)], [Threshold("pos_err_max", ">", 5.0)])) == []
    assert len(failures(check_thresholds([record(pos_err_max=6.0)], [Threshold("pos_err_max", ">", 5.0)]))) == 1


@pytest.mark.parametrize("value, ref, where", [
    (math.nan, 1.0, "nan here"),
    (math.inf, 1.0, "inf here"),
    (-math.inf, 1.0, "-inf here"),  # 'better' than any baseline, but not a number to compare
    (1.0, math.nan, "nan in the baseline"),
    (1.0, math.inf, "inf in the baseline"),  # would have allowed anything
    (1.0, -math.inf, "-inf in the baseline"),
    (None, math.nan, "nan in the baseline"),
    (math.nan, math.nan, "nan here and nan in the baseline"),
])
def test_a_non_finite_value_on_either_side_fails_a_regression_check(value, ref, where):
    violations, _ = check_regressions([record(pos_err_max=value)], {("s", "c"): {"pos_err_max": ref}}, 0.05,
                                      ["pos_err_max"])
    assert [v.metric for v in violations] == ["pos_err_max"]
    assert f"pos_err_max is {where}, so it cannot be compared" in violations[0].message


def test_finite_regressions_are_unchanged():
    base = {("s", "c"): {"pos_err_max": 1.0}}
    assert failures(check_regressions([record(pos_err_max=1.04)], base, 0.05, ["pos_err_max"])[0]) == []
    assert len(failures(check_regressions([record(pos_err_max=1.06)], base, 0.05, ["pos_err_max"])[0])) == 1


def test_a_baseline_reads_non_finite_values_as_they_were_written(tmp_path):
    path = tmp_path / "b.json"
    path.write_text('{"scenario": "s", "controller": "c", "metrics": {"pos_err_max": NaN, "effort_T": Infinity, '
                    '"pos_err_rms": null, "sat_frac_T": null}, "metrics_status": {"sat_frac_T": "-inf"}}')
    metrics = load_baseline(path)[("s", "c")]
    assert math.isnan(metrics["pos_err_max"]) and metrics["effort_T"] == math.inf
    assert metrics["pos_err_rms"] is None and metrics["sat_frac_T"] == -math.inf


# --- every JSON output, through the command line ---------------------------------------------------------


def test_report_fails_a_nan_metric_and_prints_strict_json(tmp_path):
    log = nan_log(tmp_path)
    r = invoke_cli("report", str(log), "--fail-if", "pos_err_max>5")
    assert r.returncode == 1, r.stderr
    assert "pos_err_max is nan for this log" in r.stderr
    r = invoke_cli("report", str(log), "--format", "json", "--fail-if", "pos_err_max>5")
    assert r.returncode == 1
    data = strict(r.stdout)
    row = data["logs"][0]
    assert row["metrics"]["pos_err_max"] is None and row["metrics_status"]["pos_err_max"] == "nan"
    assert data["checks"]["passed"] is False and data["checks"]["violations"][0]["value"] is None
    assert read_stored_metrics(log)["pos_err_max"] is None  # the log's attribute is strict JSON too


def test_report_json_as_a_baseline_keeps_the_non_finite_values(tmp_path):
    log = nan_log(tmp_path)
    r = invoke_cli("report", str(log), "--format", "json")
    assert r.returncode == 0
    baseline = tmp_path / "baseline.json"
    baseline.write_text(r.stdout)
    assert math.isnan(load_baseline(baseline)[("nan", "neso_backstepping")]["pos_err_max"])
    r = invoke_cli("report", str(log), "--baseline", str(baseline), "--metrics", "pos_err_max")
    assert r.returncode == 1 and "nan here and nan in the baseline" in r.stderr


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_a_non_finite_baseline_value_fails_the_check_not_turns_it_off(tmp_path, token):
    result = synthetic(np.array([1.0, 2.0, 1.0]), "fine")
    log = write_log(result, tmp_path / "fine.h5", metrics=compute_metrics(result))
    baseline = tmp_path / "b.json"
    baseline.write_text(f'{{"metrics": {{"pos_err_max": {token}}}}}')
    r = invoke_cli("report", str(log), "--baseline", str(baseline), "--max-regression", "100%")
    assert r.returncode == 1, r.stderr
    assert "in the baseline, so it cannot be compared" in r.stderr


def test_the_metrics_file_is_strict_json_with_statuses(tmp_path):
    metrics = {"pos_err_max": math.nan, "effort_T": math.inf, "pos_err_rms": 2.0}
    path = write_metrics_json(metrics, tmp_path / "x.metrics.json", extra={"status": Status.SUCCESS,
                                                                            "integrator": {"wall_time": math.nan}})
    data = strict(path.read_text())
    assert data["metrics"] == {"pos_err_max": None, "effort_T": None, "pos_err_rms": 2.0}
    assert data["metrics_status"] == {"pos_err_max": "nan", "effort_T": "inf"}
    assert data["integrator"]["wall_time"] is None
    assert load_baseline(path)[(None, None)]["effort_T"] == math.inf  # it serves as a baseline as it is


def test_manifest_and_history_rows_keep_the_status_of_non_finite_metrics(tmp_path):
    rec = RunRecord("a/p000/s0000", "s", "c", Status.SUCCESS, None, "completed",
                    {"pos_err_max": math.nan, "effort_T": math.inf, "pos_err_rms": 1.0})
    append_line(tmp_path / MANIFEST, {**rec.to_row(), "controller": "c", "point": 0, "sample": 0, "grid": {}})
    line = (tmp_path / MANIFEST).read_text()
    assert strict(line)["metrics_status"] == {"pos_err_max": "nan", "effort_T": "inf"}
    (row,) = read_manifest(tmp_path)
    back = row.record
    assert math.isnan(back.metrics["pos_err_max"]) and back.metrics["effort_T"] == math.inf
    summary = {s.metric: s for s in summarize([row], ["pos_err_max", "pos_err_rms"])}
    assert summary["pos_err_max"].n == 0 and summary["pos_err_rms"].n == 1  # a NaN is no value to average
    strict(render.json_text(to_json(list(summary.values()))))


@pytest.fixture
def nan_metrics():
    """Every metric comes out NaN, +inf or -inf (wherever compute_metrics runs, forked workers included)."""
    values = [math.nan, math.inf, -math.inf]
    replaced = [Metric(name, m.unit, m.lower_is_better, lambda r, transient, v=values[i % 3]: v)
                for i, (name, m) in enumerate(list(METRICS.items()))]
    with temporary(*replaced, replace=True):
        yield


@pytest.fixture
def tiny_scenario(tmp_path) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text((ROOT / "scenarios/paper_case2.yaml").read_text().replace("duration: 400.0", "duration: 2.0"))
    return path


def test_run_json_and_its_metrics_file_are_strict(nan_metrics, tiny_scenario, tmp_path):
    r = invoke_cli("run", str(tiny_scenario), "--out", str(tmp_path / "t.h5"), "--json")
    assert r.returncode == 0, r.stderr
    data = strict(r.stdout)
    assert set(data["metrics"].values()) == {None} and set(data["metrics_status"].values()) == {"nan", "inf", "-inf"}
    stored = strict((tmp_path / "t.metrics.json").read_text())
    assert stored["metrics_status"] == data["metrics_status"]


def test_compare_json_is_strict(nan_metrics, tiny_scenario, tmp_path):
    r = invoke_cli("compare", str(tiny_scenario), "-c", "neso_backstepping,no_neso", "--out",
                   str(tmp_path / "cmp"), "--json")
    assert r.returncode == 0, r.stderr
    for run in strict(r.stdout)["runs"]:
        assert set(run["metrics"].values()) == {None} and run["metrics_status"]["pos_err_max"] == "nan"


def test_sweep_and_tune_reports_are_strict_json(tmp_path):
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    rec = RunRecord("a/p000/s0000", "s", "a", Status.SUCCESS, None, "completed", {"pos_err_max": math.inf})
    append_line(sweep / MANIFEST, {**rec.to_row(), "point": 0, "sample": 0, "grid": {"k": 1.0}, "random": {}})
    r = invoke_cli("report", str(sweep), "--format", "json")
    assert r.returncode == 0, r.stderr
    strict(r.stdout)
    tune = tmp_path / "tune"
    tune.mkdir()
    append_line(tune / HISTORY, {"index": 0, "params": {"k": 1.0}, "objective": 2.0, "penalised": False,
                                 "reasons": [], "runs": [rec.to_row(timings=False)]})
    r = invoke_cli("report", str(tune), "--format", "json")
    assert r.returncode == 0, r.stderr
    assert strict(r.stdout)["evaluations"][0]["runs"][0]["metrics_status"] == {"pos_err_max": "inf"}


def test_no_module_dumps_json_but_the_strict_writer():
    """Every JSON write goes through ``auvctl.core.strict_json.dumps`` (allow_nan=False)."""
    offenders = [str(p.relative_to(ROOT)) for p in (ROOT / "auvctl").rglob("*.py")
                 if p.name != "strict_json.py" and ("json.dump" in p.read_text() or "json.load" in p.read_text())]
    assert offenders == []

