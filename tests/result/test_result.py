"""The one run record: rows round-trip, malformed rows are refused with a clear message, committed
manifests still load; the study plumbing it travels through (JSON lines, file names, overlays)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvctl.analysis.sweep_stats import read_manifest
from auvctl.config.overlay import Overlay, read_overlay
from auvctl.config.reading import load_scenario
from auvctl.core.errors import AuvctlError
from auvctl.core.outcome import Reason, Status
from auvctl.io.jsonl import append_line, end_torn_line, read_objects
from auvctl.io.names import safe_name
from auvctl.io.study_folder import HISTORY, MANIFEST
from auvctl.result import HISTORY_SCHEMA, ROW_SCHEMA, HistoryRow, ManifestRow, RunRecord
from auvctl.studies.runs import RunRequest, execute
from auvctl.studies.tune import read_history
from tests.paths import ROOT

texts = st.text(max_size=20)
seconds = st.none() | st.floats(min_value=0, max_value=1e6, allow_nan=False)
values = st.none() | st.floats(allow_nan=True, allow_infinity=True) | st.integers(-10**6, 10**6)
records = st.builds(
    RunRecord, run_id=texts, scenario=texts, controller=texts, status=st.sampled_from(Status),
    reason=st.none() | st.sampled_from(Reason), message=texts,
    metrics=st.dictionaries(st.sampled_from(["pos_err_max", "effort_T", "sat_frac_T"]), values),
    log=st.none() | st.sampled_from([Path("runs/a__p000__s0000.h5"), Path("/tmp/x.h5")]),
    failure_time=seconds, wall_time=seconds, integration_time=seconds,
    scenario_hash=st.none() | st.text(alphabet="0123456789abcdef", min_size=12, max_size=12),
    auvctl_version=st.none() | texts,
)


@settings(max_examples=200, deadline=None)
@given(records)
def test_a_record_survives_its_json_line(record):
    row = json.loads(json.dumps(record.to_row(), allow_nan=False))
    back = RunRecord.from_row(row)
    finite = {k: v if v is not None and math.isfinite(v) else None for k, v in record.metrics.items()}
    assert row["metrics"] == finite  # a non-finite metric is null in the row, its status beside it
    assert row["metrics_status"] == {k: "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
                                     for k, v in record.metrics.items() if v is not None and not math.isfinite(v)}
    assert back == RunRecord(**{**record.__dict__, "metrics": back.metrics})
    assert list(back.metrics) == list(record.metrics)
    for name, value in record.metrics.items():  # and comes back from it
        assert back.metrics[name] == value or (math.isnan(value) and math.isnan(back.metrics[name]))
    assert back.ok == (record.status is Status.SUCCESS) and back.to_row() == row


def test_a_row_without_timings_is_the_same_for_the_same_run():
    a = RunRecord("r", "s", "c", Status.SUCCESS, None, "completed", {"pos_err_max": 1.0}, wall_time=1.0)
    b = RunRecord("r", "s", "c", Status.SUCCESS, None, "completed", {"pos_err_max": 1.0}, wall_time=2.0)
    assert a.to_row(timings=False) == b.to_row(timings=False) and a.to_row() != b.to_row()
    assert "wall_time" not in a.to_row(timings=False)


GOOD = {"status": "failed", "reason": "nonfinite", "message": "diverged", "metrics": {"pos_err_max": 1.0}}


@pytest.mark.parametrize("change, fragment", [
    ({"status": "done"}, "status must be one of success, failed, interrupted, not 'done'"),
    ({"reason": "tired"}, "reason must be empty or one of nonfinite, "),
    ({"metrics": [1.0]}, "metrics must map names to finite numbers or null"),
    ({"metrics": {"pos_err_max": "1.0"}}, "metrics must map names to finite numbers or null"),
    ({"metrics": {"pos_err_max": True}}, "metrics must map names to finite numbers or null"),
    ({"message": 3}, "message must be a string, not 3"),
    ({"log": 5}, "log must be a path or null, not 5"),
    ({"wall_time": "1 s"}, "wall_time must be a number of seconds or null, not '1 s'"),
    ({"controller": None}, "controller must be a string, not None"),
])
def test_a_malformed_row_is_refused_by_name(change, fragment):
    with pytest.raises(AuvctlError) as info:
        RunRecord.from_row({**GOOD, **change})
    assert fragment in str(info.value)


@pytest.mark.parametrize("missing", ["status", "reason", "message", "metrics"])
def test_a_row_missing_a_required_field_is_refused(missing):
    with pytest.raises(AuvctlError, match=f"needs '{missing}'"):
        RunRecord.from_row({k: v for k, v in GOOD.items() if k != missing})
    with pytest.raises(AuvctlError, match="must be a JSON object, not list"):
        RunRecord.from_row([GOOD])


def test_an_older_row_reads_with_defaults():
    old = {"scenario": "train.yaml", "status": "success", "reason": "", "message": "completed",
           "value": 1.0, "violations": [], "metrics": {"pos_err_max": 2.0}}  # a tune history run before RunRecord
    r = RunRecord.from_row(old)
    assert r.ok and r.reason is None and r.run_id == "" and r.log is None and r.wall_time is None
    assert r.status == "success" and r.status is Status.SUCCESS


def test_an_older_history_file_reads_as_models(tmp_path):
    """A version-0 history (no schema, runs before RunRecord: no run ids, timings or provenance) reads into
    ``HistoryRow``s, by attribute; written again, each line is today's shape with the same values."""
    old_run = {"scenario": "train.yaml", "status": "success", "reason": "", "message": "completed",
               "value": 1.5, "violations": [], "metrics": {"pos_err_max": 1.5, "effort_T": None}}
    failed_run = {"scenario": "train.yaml", "status": "failed", "reason": "nonfinite", "message": "diverged",
                  "value": None, "violations": [], "metrics": {}}
    lines = [{"index": 0, "params": {"k": 1.0}, "objective": 1.5, "penalised": False, "reasons": [], "runs": [old_run]},
             {"index": 1, "params": {"k": 2.0}, "objective": 2e6, "penalised": True,
              "reasons": ["train.yaml: the run failed (nonfinite: diverged)"], "runs": [failed_run]}]
    (tmp_path / HISTORY).write_text("".join(json.dumps(line) + "\n" for line in lines))
    rows = read_history(tmp_path)
    assert all(isinstance(row, HistoryRow) for row in rows)
    assert [(r.index, r.params, r.objective, r.penalised) for r in rows] == [(0, {"k": 1.0}, 1.5, False),
                                                                           (1, {"k": 2.0}, 2e6, True)]
    first, second = rows[0].runs[0], rows[1].runs[0]
    assert first.record.ok and first.record.scenario == "train.yaml" and first.value == 1.5
    assert first.record.metrics == {"pos_err_max": 1.5, "effort_T": None}
    assert second.record.status is Status.FAILED and second.record.reason is Reason.NONFINITE and second.value is None
    again = [row.to_row() for row in rows]
    assert [line["schema"] for line in again] == [HISTORY_SCHEMA] * 2
    assert [HistoryRow.from_row(line) for line in again] == rows


def test_the_committed_sweep_manifest_still_loads():
    path = ROOT / "results" / "sweeps" / "paper_case2_robustness.manifest.jsonl"
    rows = read_manifest(path)
    assert len(rows) == len(path.read_text().splitlines()) == 160
    records = {row.run_id: row.record for row in rows}  # lines come in the order runs finished
    first = records["neso_backstepping/p000/s0000"]
    assert all(r.ok for r in records.values()) and first.log == Path("runs/neso_backstepping__p000__s0000.h5")


def test_a_malformed_manifest_or_history_line_is_located(tmp_path):
    (tmp_path / MANIFEST).write_text(json.dumps({"run_id": "a", **GOOD}) + "\n"
                                     + json.dumps({"run_id": "b", **GOOD, "status": "done"}) + "\n")
    with pytest.raises(AuvctlError, match=rf"{MANIFEST}:2: run b: a run record.s status must be one of"):
        read_manifest(tmp_path)
    row = {"index": 0, "params": {"k": 1.0}, "objective": 2.0, "penalised": False, "reasons": [],
           "runs": [{**GOOD, "metrics": "none"}]}
    (tmp_path / HISTORY).write_text("not json\n" + json.dumps(row) + "\n")
    with pytest.raises(AuvctlError, match=rf"{HISTORY}:2: a run record's metrics must map"):
        read_history(tmp_path)
    (tmp_path / HISTORY).write_text(json.dumps({**row, "objective": "low", "runs": []}) + "\n")
    with pytest.raises(AuvctlError, match=rf"{HISTORY}:1: a history row's objective must be a valid number, not 'low'"):
        read_history(tmp_path)


def test_json_lines_end_a_torn_line_and_skip_it(tmp_path):
    path = tmp_path / "x.jsonl"
    append_line(path, {"a": 1})
    with path.open("a") as fh:
        fh.write('{"a": 2, "b')  # a writer killed mid-line
    end_torn_line(path)
    append_line(path, {"a": 3.0})
    assert read_objects(path) == [(1, {"a": 1}), (3, {"a": 3.0})]
    with pytest.raises(ValueError):
        append_line(path, {"a": math.nan})  # a row never holds NaN: JSON has none


def test_one_file_name_rule_keeps_the_existing_names():
    assert safe_name("neso_backstepping") == "neso_backstepping"
    assert safe_name("p_course:SPEC") == "p_course_SPEC"  # docs/controllers.md: ':' and '/' become '_'
    assert safe_name("plugins/my.mod:Spec-2") == "plugins_my.mod_Spec-2"
    assert safe_name("a b\u00e9") == "a_b_"


def test_an_overlay_writes_what_it_reads(tmp_path):
    overlay = Overlay(controller="smc", set=["controller.gains.kT=0.1"], objective="pos_err_max",
                      best_objective=0.1 + 0.2, evaluations=3)
    (tmp_path / "best.yaml").write_text(overlay.to_yaml())
    assert read_overlay(tmp_path / "best.yaml") == overlay
    committed = read_overlay(ROOT / "results" / "tuned" / "smc.best.yaml")
    assert committed.controller == "smc" and committed.set


# ---------------------------------------------------------------------------------------------
# One JSON shape, versioned: old rows still read, the run's metrics file is its record's row


def test_an_old_manifest_line_reads_and_comes_back_with_its_schema():
    """tests/data/manifest_schema0.jsonl: the first line of results/sweeps' manifest as committed before the
    schema field (version 0; copied here from commit 5c4963b, since results/ is regenerated in the new shape)."""
    path = ROOT / "tests" / "data" / "manifest_schema0.jsonl"
    old = json.loads(path.read_text().splitlines()[0])  # written before the schema field (version 0)
    assert "schema" not in old
    row = ManifestRow.from_row(old)
    assert row.record.ok and row.at.point == old["point"] and row.at.random == old["random"]
    again = row.to_row()
    assert again["schema"] == ROW_SCHEMA and {k: again[k] for k in old} == old  # every old field as it was


def test_an_old_history_line_reads_and_a_newer_one_is_refused():
    run = {"scenario": "train.yaml", "status": "success", "reason": "", "message": "completed", "value": 1.5,
           "violations": [], "metrics": {"pos_err_max": 2.0}}  # a tune history run before RunRecord and schema
    old = {"index": 3, "params": {"k": 2}, "objective": 1.5, "penalised": False, "reasons": [], "runs": [run]}
    row = HistoryRow.from_row(old)
    assert (row.index, row.params, row.objective, row.runs[0].value) == (3, {"k": 2.0}, 1.5, 1.5)
    again = row.to_row()
    assert again["schema"] == HISTORY_SCHEMA and again["runs"][0]["schema"] == ROW_SCHEMA
    assert again["runs"][0]["metrics"] == {"pos_err_max": 2.0} and again["runs"][0]["value"] == 1.5
    with pytest.raises(AuvctlError, match="a history row's schema must be a version up to 1"):
        HistoryRow.from_row({**old, "schema": HISTORY_SCHEMA + 1})
    with pytest.raises(AuvctlError, match="a run record's schema must be a version up to 1"):
        RunRecord.from_row({**run, "schema": ROW_SCHEMA + 1})


def test_executing_a_run_writes_its_record_row_as_the_metrics_file(tmp_path):
    sc = load_scenario(ROOT / "scenarios" / "paper_case1.yaml", ["duration=1"])
    record = execute(RunRequest(sc, run_id="one", log=tmp_path / "one.h5", metrics_json=True, transient=0.5))
    assert record.ok and record.log == tmp_path / "one.h5" and record.result is None
    stored = json.loads((tmp_path / "one.metrics.json").read_text())
    assert stored == json.loads(json.dumps(record.to_row()))  # the file is the row, nothing else
    assert stored["transient"] == 0.5 and stored["integrator"]["n_steps"] > 0 and stored["run_id"] == "one"
    back = RunRecord.from_row(stored)
    assert back.replace(integrator=None) == record.replace(integrator=None)
    again = execute(RunRequest(sc, log=tmp_path / "one.h5", overwrite=False))  # the log is there: a failed run
    assert (again.status, again.reason, again.log) == (Status.FAILED, Reason.LOG_WRITE, None)
