"""Issue 14, class 8: malformed rows and logs do not crash readers.

A malformed manifest or history line, an auvctl-shaped HDF5 log with a missing group, mismatched
lengths, 2-D or text signals or bad attributes, a baseline holding text, booleans or deep nesting,
and a bad ``--scheduler`` address: each is exit 2 with a message naming the file and the line or
dataset (never a traceback, nothing on disk changed); a repeated history or manifest line counts once.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvctl.analysis import render
from auvctl.analysis.metrics import compute_metrics
from auvctl.analysis.report import load_baseline, report_logs
from auvctl.analysis.sweep_stats import failure_counts, read_manifest, summarize
from auvctl.core.errors import AuvctlError, LogError
from auvctl.io.log import read_log, read_stored_metrics, write_log
from auvctl.io.study_folder import HISTORY, MANIFEST
from auvctl.result import RunRecord
from auvctl.studies.tune import read_history
from tests.conftest import invoke_cli as cli
from tests.conftest import synthetic
from tests.paths import ROOT


def run_row(run_id: str = "a/p000/s0000", **change) -> dict:
    """A manifest line as auvctl sweep writes it."""
    row = {"run_id": run_id, "controller": "a", "point": 0, "sample": 0, "grid": {"k": 1.0}, "random": {},
           "scenario": "s", "status": "success", "reason": "", "message": "completed",
           "metrics": {"pos_err_max": 1.0, "pos_err_rms_after": 0.5}, "metrics_status": {}, "log": None,
           "failure_time": None, "wall_time": 0.5, "integration_time": 0.4}
    return {**row, **change}


def history_row(index: int = 0, k: float = 1.0, **change) -> dict:
    """A history line as auvctl tune writes it."""
    run = {key: v for key, v in run_row().items() if key not in ("point", "sample", "grid", "random")}
    row = {"index": index, "params": {"k": k}, "objective": 2.0, "penalised": False, "reasons": [],
           "runs": [{**run, "value": 2.0, "violations": []}]}
    return {**row, **change}


def lines(*rows: dict | str) -> str:
    return "".join((r if isinstance(r, str) else json.dumps(r)) + "\n" for r in rows)


# --- manifest and history lines: a valid row or a located error, nothing else (property tests) ------------


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**30, 10**30) | st.floats() | st.text(max_size=6),
    lambda children: st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=6), children, max_size=3),
    max_leaves=10,
)


@st.composite
def mangled(draw, row: dict) -> str:
    """``row`` with some keys dropped, some values replaced by any JSON value, some keys added; or a raw line."""
    if draw(st.integers(0, 9)) == 0:
        return draw(st.text(max_size=40)).replace("\n", " ")
    out = dict(row)
    for key in list(row):
        what = draw(st.sampled_from(["keep", "keep", "keep", "drop", "replace"]))
        if what == "drop":
            del out[key]
        elif what == "replace":
            out[key] = draw(json_values)
    out.update(draw(st.dictionaries(st.text(max_size=6), json_values, max_size=2)))
    return json.dumps(out)  # NaN and Infinity tokens included, as a hand edit may write them


def located(exc: AuvctlError, path: Path) -> bool:
    return str(exc).startswith(f"{path}:") and "\n" not in str(exc)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(mangled(run_row()), min_size=1, max_size=4))
def test_any_manifest_line_is_a_valid_row_or_a_located_error(tmp_path, texts):
    path = tmp_path / MANIFEST
    path.write_text(lines(run_row(), *texts))
    try:
        rows = read_manifest(tmp_path)
    except AuvctlError as exc:
        assert located(exc, path), str(exc)
        return
    for row in rows:  # what it returns, studies and reports read without failing
        RunRecord.from_row(row.to_row())
    failure_counts(rows)
    render.sweep_lines(summarize(rows, ["pos_err_max"], n_boot=20))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(mangled(history_row(1, 2.0)), min_size=1, max_size=4))
def test_any_history_line_is_a_valid_row_or_a_located_error(tmp_path, texts):
    path = tmp_path / HISTORY
    path.write_text(lines(history_row(), *texts))
    try:
        rows = read_history(tmp_path)
    except AuvctlError as exc:
        assert located(exc, path), str(exc)
        return
    best = render.best_first(rows)
    render.tune_history(best)
    render.json_text({"evaluations": [r.to_row() for r in best]})


@pytest.mark.parametrize("line, problem", [
    (history_row(1, 2.0, objective=None), "objective must be a valid number, not None"),
    (history_row(1, 2.0, objective=True), "objective must be a valid number, not True"),
    (history_row(1, 2.0, objective=10**400), "objective must be a valid number"),
    ('{"index": 1, "params": {"k": 2.0}, "objective": NaN, "penalised": false, "reasons": [], "runs": []}',
     "NaN is not a JSON number"),
    (history_row(1, 2.0, params={}), "params must not be empty"),
    (history_row(1, 2.0, params={"k": "2"}), "params.k must be a valid number, not '2'"),
    (history_row(1, 2.0, params={"other": 2.0}), "params must be k, as on the first row, not other"),
    (history_row(1, 2.0, params={"\n": 2.0}), "params must be k, as on the first row, not \\x0a"),  # one line
    (history_row(1, 2.0, params={"\n": None}), "params.\\x0a must be a valid number, not None"),
    ({k: v for k, v in history_row(1, 2.0).items() if k != "runs"}, "runs must be a list, not None"),
    (history_row(1, 2.0, runs=[{"status": "success"}]), "a run record needs 'reason'"),
    ('{"index": 1, "params": ' + "[" * 5000 + "]" * 5000 + "}", "nested deeper than 64 levels"),
    ("[1, 2]", "a line must be a JSON object, not list"),
    ('{"params_missing": true}', "params must be a valid dictionary, not None"),
])
def test_a_malformed_history_line_is_located(tmp_path, line, problem):
    (tmp_path / HISTORY).write_text(lines(history_row(), line))
    with pytest.raises(AuvctlError, match=rf"{HISTORY}:2: ") as info:
        read_history(tmp_path)
    assert problem in str(info.value)


def test_a_repeated_history_line_counts_once_the_later_row_winning(tmp_path):
    (tmp_path / HISTORY).write_text(lines(history_row(0, 1.0), history_row(1, 2.0, objective=5.0),
                                          history_row(2, 1.0, objective=0.5)))
    rows = read_history(tmp_path)
    assert [(r.params["k"], r.objective) for r in rows] == [(1.0, 0.5), (2.0, 5.0)]  # first place, last row


def test_a_repeated_manifest_line_counts_once_the_later_row_winning(tmp_path):
    (tmp_path / MANIFEST).write_text(lines(run_row(status="failed", reason="timeout"), run_row("a/p000/s0001"),
                                           run_row(metrics={"pos_err_max": 3.0})))
    rows = read_manifest(tmp_path)
    assert [r.run_id for r in rows] == ["a/p000/s0000", "a/p000/s0001"]
    assert rows[0].record.ok and rows[0].record.metrics == {"pos_err_max": 3.0}
    (tmp_path / MANIFEST).write_text(lines(run_row(), '{"run_id": "a/p000/s0000"}'))
    with pytest.raises(AuvctlError, match=rf"{MANIFEST}:2: run a/p000/s0000: a run record needs 'status'"):
        read_manifest(tmp_path)  # a bare run id does not hide the real row


def test_report_and_resume_on_a_malformed_line_exit_2_and_change_nothing(tmp_path):
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / MANIFEST).write_text(lines(run_row(), run_row("a/p000/s0001", point=[0])))
    before = (sweep / MANIFEST).read_bytes()
    r = cli("report", str(sweep))
    assert r.returncode == 2, r.stderr
    assert f"{sweep / MANIFEST}:2: run a/p000/s0001: a manifest row's point must be a valid integer" in r.stderr
    assert "Traceback" not in r.stderr and (sweep / MANIFEST).read_bytes() == before
    tune = tmp_path / "tune"
    tune.mkdir()
    (tune / HISTORY).write_text(lines(history_row(), history_row(1, 2.0, objective=None)))
    r = cli("report", str(tune), "--format", "json")
    assert r.returncode == 2 and f"{tune / HISTORY}:2: a history row's objective" in r.stderr
    assert r.stdout == "" and "Traceback" not in r.stderr


def test_sweep_resume_on_a_malformed_manifest_exits_2_and_keeps_it(tmp_path):
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text((ROOT / "scenarios/paper_case2.yaml").read_text().replace("duration: 400.0", "duration: 1.0"))
    out = tmp_path / "sweep"
    r = cli("sweep", str(scenario), "--grid", "guidance.kx=0.1", "--no-logs", "--workers", "1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    with (out / MANIFEST).open("a") as fh:
        fh.write('{"run_id": "x", "status": "success", "reason": "", "message": "", "metrics": {"a": "1"}}\n')
    before = (out / MANIFEST).read_bytes()
    r = cli("sweep", str(scenario), "--grid", "guidance.kx=0.1", "--no-logs", "--workers", "1", "--out", str(out),
            "--resume")
    assert r.returncode == 2, r.stderr
    assert f"{out / MANIFEST}:2: run x: a run record's metrics must map names to finite numbers" in r.stderr
    assert "Traceback" not in r.stderr and (out / MANIFEST).read_bytes() == before


# --- HDF5 logs of auvctl's shape, damaged -------------------------------------------------------------------


@pytest.fixture
def good_log(tmp_path) -> Path:
    result = synthetic(np.array([1.0, 2.0, 3.0, 2.0, 1.0]), "good")
    return write_log(result, tmp_path / "good.h5", metrics=compute_metrics(result))


def _replace(f: h5py.File, name: str, data) -> None:
    del f[name]
    f[name] = data


DAMAGE = {
    "missing group": (lambda f: f.__delitem__("errors"), "unknown signal 'errors/pos_err'"),
    "missing signal": (lambda f: f.__delitem__("plant/T"), "unknown signal 'plant/T'"),
    "short signal": (lambda f: _replace(f, "errors/pos_err", np.ones(3)),
                     "dataset 'errors/pos_err' has 3 samples, but time has 5"),
    "long signal": (lambda f: _replace(f, "plant/x", np.ones(9)), "dataset 'plant/x' has 9 samples, but time has 5"),
    "2-D signal": (lambda f: _replace(f, "plant/x", np.ones((5, 2))),
                   "dataset 'plant/x' must be 1-D (one value per sample), not of shape (5, 2)"),
    "scalar signal": (lambda f: _replace(f, "plant/y", 1.0), "dataset 'plant/y' must be 1-D"),
    "text signal": (lambda f: _replace(f, "errors/pos_err", np.array([b"a"] * 5)),
                    "dataset 'errors/pos_err' must hold numbers, not |S1"),
    "compound signal": (lambda f: _replace(f, "plant/x", np.zeros(5, dtype=[("a", "f8"), ("b", "i4")])),
                        "dataset 'plant/x' must hold numbers"),
    "group for a signal": (lambda f: (f.__delitem__("plant/x"), f.create_group("plant/x")),
                           "'plant/x' must be a dataset of samples, not a Group"),
    "2-D time": (lambda f: _replace(f, "time", np.zeros((5, 1))), "dataset 'time' must be 1-D"),
    "text time": (lambda f: _replace(f, "time", np.array(["t"] * 5, dtype="S1")), "dataset 'time' must hold numbers"),
    "no status": (lambda f: f.attrs.__delitem__("status"), "no attribute 'status'"),
    "unknown status": (lambda f: f.attrs.__setitem__("status", "great"), "attribute 'status' or 'reason'"),
    "numeric message": (lambda f: f.attrs.__setitem__("message", 3.0), "attribute 'message' must be text"),
    "controller not JSON": (lambda f: f.attrs.__setitem__("controller", "{nope"), "attribute 'controller' is not JSON"),
    "controller a list": (lambda f: f.attrs.__setitem__("controller", "[1]"),
                          "attribute 'controller' must be a JSON object, not list"),
    "controller nested deep": (lambda f: f.attrs.__setitem__("controller", "[" * 3000 + "]" * 3000),
                               "attribute 'controller' is not JSON (nested deeper than 64 levels)"),
    "text failure time": (lambda f: f.attrs.__setitem__("failure_time", "soon"),
                          "attribute 'failure_time' must be a number"),
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_a_damaged_log_is_a_located_log_error(good_log, damage):
    change, problem = DAMAGE[damage]
    with h5py.File(good_log, "r+") as f:
        change(f)
    with pytest.raises(LogError) as info:
        report_logs([good_log])
    assert str(info.value).startswith(f"{good_log}: ") and problem in str(info.value)
    r = cli("report", str(good_log))
    assert r.returncode == 2 and problem in r.stderr, r.stderr


@pytest.mark.parametrize("damage", ["missing group", "short signal", "2-D signal", "text signal", "no status"])
def test_a_damaged_log_through_the_command_line(good_log, damage):
    change, problem = DAMAGE[damage]
    with h5py.File(good_log, "r+") as f:
        change(f)
    r = cli("report", str(good_log), "--fail-if", "pos_err_max>5")
    assert r.returncode == 2, r.stderr
    assert problem in r.stderr and str(good_log) in r.stderr and "Traceback" not in r.stderr
    assert r.stdout == ""


def test_figures_need_their_signals(good_log, tmp_path):
    with h5py.File(good_log, "r+") as f:
        del f["reference"]
    assert report_logs([good_log])  # the metrics do not read the reference
    with pytest.raises(LogError, match="unknown signal 'reference/xt'"):
        report_logs([good_log], figures=True)
    r = cli("report", str(good_log), "--plots", str(tmp_path / "fig"))
    assert r.returncode == 2 and "unknown signal 'reference/xt'" in r.stderr


def test_a_log_of_no_samples_still_reads(tmp_path):
    result = synthetic(np.array([]), "empty")
    path = write_log(result, tmp_path / "empty.h5", metrics=compute_metrics(result))
    back = read_log(path)
    assert back.time.size == 0 and back["errors/pos_err"].size == 0
    assert all(v is None for v in compute_metrics(back).values())


def test_stored_metrics_of_a_file_that_is_no_log(tmp_path):
    path = tmp_path / "x.h5"
    path.write_text("not hdf5")
    with pytest.raises(LogError, match="not an HDF5 file"):
        read_stored_metrics(path)
    with pytest.raises(LogError, match="no such file"):
        read_stored_metrics(tmp_path / "missing.h5")


# --- baselines -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("text, problem", [
    ('{"metrics": {"pos_err_max": "1.0"}}', "metrics.pos_err_max must be a number or null, not '1.0'"),
    ('{"metrics": {"pos_err_max": true}}', "metrics.pos_err_max must be a number or null, not True"),
    ('{"metrics": {"pos_err_max": [1.0]}}', "metrics.pos_err_max must be a number or null, not [1.0]"),
    ('{"metrics": {"pos_err_max": {"value": 1.0}}}', "metrics.pos_err_max must be a number or null"),
    ('{"metrics": {"pos_err_max": ' + "1" * 2000 + "}}", "an integer of 2000 digits"),
    ('{"logs": [{"metrics": {}}, {"scenario": ["s"], "metrics": {}}]}', "logs[1] scenario must be a string"),
    ('{"logs": [{"metrics": {"pos_err_max": false}}]}', "logs[0] metrics.pos_err_max must be a number or null"),
    ('{"logs": [{"metrics": 1}]}', "logs[0] has no metrics object"),
    ('{"logs": []}', "expected the metrics JSON"),
    ('{"metrics": {"pos_err_max": null}, "metrics_status": {"pos_err_max": "big"}}',
     "metrics_status must map null metrics to one of nan, inf, -inf"),
    ('{"metrics": {"pos_err_max": 1.0}, "metrics_status": {"pos_err_max": "nan"}}', "metrics_status must map null"),
    ('{"metrics": ' + "[" * 100_000 + "]" * 100_000 + "}", "nested deeper than 64 levels"),
    ('{"metrics": ' + '{"a":' * 50_000 + "1" + "}" * 50_001, "nested deeper than 64 levels"),
])
def test_a_baseline_of_the_wrong_shape_is_an_input_error(good_log, tmp_path, text, problem):
    path = tmp_path / "baseline.json"
    path.write_text(text)
    with pytest.raises(AuvctlError) as info:
        load_baseline(path)
    assert str(info.value).startswith(f"{path}") and problem in str(info.value)
    r = cli("report", str(good_log), "--baseline", str(path))
    assert r.returncode == 2 and problem in r.stderr, r.stderr


def test_a_deep_baseline_through_the_command_line(good_log, tmp_path):
    path = tmp_path / "baseline.json"
    path.write_text('{"metrics": ' + "[" * 500_000 + "]" * 500_000 + "}")
    r = cli("report", str(good_log), "--baseline", str(path))
    assert r.returncode == 2 and "nested deeper than 64 levels" in r.stderr and "Traceback" not in r.stderr


# --- the Dask scheduler's address -------------------------------------------------------------------------------


@pytest.mark.parametrize("address, problem", [
    ("nonsense", "expected [SCHEME://]HOST:PORT"),
    ("tcp://256.1.1.1:99999", "port 99999 is not in 1-65535"),
    ("tcp://256.1.1.1:8786", "256.1.1.1 is not an IP address"),
    ("udp://10.0.0.5:8786", "expected [SCHEME://]HOST:PORT"),
    ("tcp://10.0.0.5:0", "port 0 is not in 1-65535"),
    ("tcp://[::1:8786", "expected [SCHEME://]HOST:PORT"),
])
def test_a_bad_scheduler_address_is_exit_2_before_anything_runs(tmp_path, address, problem):
    pytest.importorskip("distributed")
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text((ROOT / "scenarios/paper_case2.yaml").read_text().replace("duration: 400.0", "duration: 1.0"))
    out = tmp_path / "sweep"
    r = cli("sweep", str(scenario), "--grid", "guidance.kx=0.1", "--executor", "dask", "--scheduler", address,
            "--out", str(out))
    assert r.returncode == 2, r.stderr
    assert f"--scheduler '{address}': {problem}" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()
