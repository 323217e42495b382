"""Sweep statistics: the manifest read back, hand-checked summaries, the bootstrap, CSV/JSON and figures."""

from __future__ import annotations

import csv
import io
import json
import math
from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvctl.analysis.metrics import METRICS
from auvctl.analysis.sweep_stats import (
    COLUMNS,
    MIN_N,
    MetricSummary,
    failure_counts,
    plot_distributions,
    read_manifest,
    summarize,
    summary_by_controller,
    summary_table_rows,
    to_csv,
    to_json,
)
from auvctl.core.errors import AuvctlError
from auvctl.result import ManifestRow


def run(controller: str, point: int, sample: int, metrics: dict, status: str = "success", reason: str = "",
        grid: dict | None = None, **fields) -> ManifestRow:
    """A manifest row as auvctl sweep writes it."""
    return ManifestRow.from_row({
        "run_id": f"{controller}/p{point:03d}/s{sample:04d}", "controller": controller, "point": point,
        "sample": sample, "grid": {"amp": 0.5 * point} if grid is None else grid, "random": {"initial_state.x": 0.1},
        "status": status, "reason": reason, "message": "completed" if status == "success" else reason,
        "metrics": metrics, "log": f"runs/{controller}__p{point:03d}__s{sample:04d}.h5", "wall_time": 0.5, **fields,
    })


def write_manifest(folder, rows: list[ManifestRow], tail: str = "") -> None:
    (folder / "manifest.jsonl").write_text("".join(json.dumps(r.to_row()) + "\n" for r in rows) + tail)


@pytest.fixture
def hand_rows() -> list[ManifestRow]:
    """Controller a at point 0: pos_err_max 1..5 on five successes, plus runs that must not count."""
    rows = [
        run("a", 0, s, {"pos_err_max": float(s + 1), "pos_err_rms": 2.0, "d1_est_rms_after": None}) for s in range(5)
    ]
    rows += [
        run("a", 0, 5, {"pos_err_max": None, "pos_err_rms": 2.0}),  # missing value
        run("a", 0, 6, {"pos_err_max": None, "pos_err_rms": 2.0}, metrics_status={"pos_err_max": "nan"}),  # NaN
        run("a", 0, 7, {"pos_err_max": 1e9, "pos_err_rms": None}, status="failed", reason="nonfinite"),
        run("a", 0, 8, {}, status="failed", reason="timeout"),
        run("b", 0, 0, {"pos_err_max": 7.0, "pos_err_rms": 1.0}),
    ]
    return rows


def by_key(summaries: list[MetricSummary]) -> dict[tuple, MetricSummary]:
    return {(s.controller, s.point, s.metric): s for s in summaries}


# --- read_manifest -------------------------------------------------------------------------------------------


def test_manifest_skips_truncated_lines_and_the_last_line_of_a_run_wins(tmp_path):
    first = run("a", 0, 0, {}, status="failed", reason="worker_crashed")
    again = run("a", 0, 0, {"pos_err_max": 1.0})
    rows = [first, run("a", 0, 1, {"pos_err_max": 2.0}), again]
    write_manifest(tmp_path, rows, tail='not json\n\n{"run_id": "a/p000/s0002", "contr')
    got = read_manifest(tmp_path)
    assert [r.run_id for r in got] == ["a/p000/s0000", "a/p000/s0001"]  # first-appearance order
    assert got[0].record.ok and got[0].record.metrics == {"pos_err_max": 1.0}


@pytest.mark.parametrize("line, problem", [
    ("[1, 2]", "a line must be a JSON object, not list"),
    ('{"no_run_id": 1}', "a manifest row needs a run_id string, not None"),
    ('{"run_id": "a/p000/s0000"}', "run a/p000/s0000: a run record needs 'status'"),  # would hide the real row
    ('{"run_id": "a/p000/s0000", "point": [0], "status": "success"}', "point must be a valid integer, not [0]"),
    ('{"run_id": "x", "status": "success", "reason": "", "message": "", "metrics": {"pos_err_max": NaN}}',
     "NaN is not a JSON number"),
    ('{"run_id": "x", "status": "success", "reason": "", "message": "", "metrics": {"pos_err_max": 1e999}}',
     "overflows to infinity"),
    ('{"run_id": "x", "grid": ' + "[" * 200 + "]" * 200 + "}", "nested deeper than 64 levels"),
    ('{"run_id": "x", "status": "success", "reason": "", "message": "", "metrics": {}, "metrics_status": '
     '{"pos_err_max": "nan"}}', "metrics_status must map its null metrics to one of nan, inf, -inf"),
])
def test_a_line_that_parses_but_is_no_row_is_located_not_skipped(tmp_path, line, problem):
    write_manifest(tmp_path, [run("a", 0, 0, {"pos_err_max": 1.0})], tail=line + "\n")
    with pytest.raises(AuvctlError, match=r"manifest.jsonl:2: ") as info:
        read_manifest(tmp_path)
    assert problem in str(info.value)


def test_manifest_missing_is_a_one_line_user_error(tmp_path):
    with pytest.raises(AuvctlError, match="manifest.jsonl") as info:
        read_manifest(tmp_path / "nowhere")
    assert "\n" not in str(info.value)
    write_manifest(tmp_path, [])
    assert read_manifest(tmp_path) == []


# --- summarize -----------------------------------------------------------------------------------------------


def test_hand_checked_statistics(tmp_path, hand_rows):
    write_manifest(tmp_path, hand_rows)
    s = by_key(summarize(read_manifest(tmp_path)))[("a", 0, "pos_err_max")]
    assert (s.n, s.n_failed, s.unit, s.grid) == (5, 2, "m", {"amp": 0.0})
    assert s.mean == pytest.approx(3.0)
    assert s.median == 3.0
    assert s.std == pytest.approx(math.sqrt(2.5))
    assert s.p5 == pytest.approx(1.2) and s.p95 == pytest.approx(4.8)  # numpy's linear interpolation
    assert 1.0 <= s.ci_low < 3.0 < s.ci_high <= 5.0


def test_failed_runs_and_missing_values_are_excluded(hand_rows):
    got = by_key(summarize(hand_rows))
    rms = got[("a", 0, "pos_err_rms")]
    assert (rms.n, rms.n_failed, rms.mean, rms.std, rms.ci_low, rms.ci_high) == (7, 2, 2.0, 0.0, 2.0, 2.0)
    absent = got[("a", 0, "d1_est_rms_after")]  # None in every run
    assert (absent.n, absent.n_failed) == (0, 2)
    assert all(getattr(absent, k) is None for k in ("mean", "std", "median", "p5", "p95", "ci_low", "ci_high"))
    single = got[("b", 0, "pos_err_max")]
    assert (single.n, single.mean, single.std, single.median) == (1, 7.0, None, 7.0)
    assert (single.p5, single.p95, single.ci_low, single.ci_high) == (7.0, 7.0, 7.0, 7.0)


def test_default_metrics_are_those_present_in_metrics_order(hand_rows):
    names = list(dict.fromkeys(s.metric for s in summarize(hand_rows)))
    assert names == [m for m in METRICS if m in {"pos_err_max", "pos_err_rms", "d1_est_rms_after"}]
    assert [s.metric for s in summarize(hand_rows, ["pos_err_rms"])] == ["pos_err_rms", "pos_err_rms"]
    with pytest.raises(AuvctlError, match="pos_err_max"):
        summarize(hand_rows, ["pos_err_mx"])


def test_groups_by_point_in_order_and_pooled_by_controller():
    rows = [run(c, p, s, {"pos_err_max": 10.0 * p + s}) for c in ("smc", "neso") for p in (1, 0) for s in range(3)]
    rows.append(run("smc", 0, 3, {}, status="failed", reason="exception"))
    per_point = summarize(rows, ["pos_err_max"])
    assert [(s.controller, s.point, s.grid) for s in per_point] == [
        ("smc", 1, {"amp": 0.5}), ("smc", 0, {"amp": 0.0}), ("neso", 1, {"amp": 0.5}), ("neso", 0, {"amp": 0.0}),
    ]
    assert [s.mean for s in per_point] == pytest.approx([11.0, 1.0, 11.0, 1.0])
    pooled = summary_by_controller(rows, ["pos_err_max"])
    assert [(s.controller, s.point, s.grid, s.n, s.n_failed) for s in pooled] == [
        ("smc", None, {}, 6, 1), ("neso", None, {}, 6, 0),
    ]
    assert pooled[0].median == pytest.approx(6.0)
    assert pooled == summarize(rows, ["pos_err_max"], by="controller")


def test_no_grid_axes_is_one_point():
    rows = [run("smc", 0, s, {"pos_err_max": float(s)}, grid={}) for s in range(4)]
    [s] = summarize(rows, ["pos_err_max"])
    assert (s.point, s.grid, s.n, s.mean) == (0, {}, 4, 1.5)


# --- bootstrap -----------------------------------------------------------------------------------------------


def normal_rows(n: int, seed: int = 1) -> list[ManifestRow]:
    values = np.random.default_rng(seed).normal(5.0, 2.0, n)
    return [run("smc", 0, s, {"pos_err_max": float(v), "pos_err_rms": float(v) ** 2}) for s, v in enumerate(values)]


def test_bootstrap_is_reproducible_and_independent_of_the_other_metrics():
    rows = normal_rows(30)
    [alone] = summarize(rows, ["pos_err_max"], seed=3)
    together = by_key(summarize(rows, ["pos_err_rms", "pos_err_max"], seed=3))[("smc", 0, "pos_err_max")]
    assert (alone.ci_low, alone.ci_high) == (together.ci_low, together.ci_high)
    [other_seed] = summarize(rows, ["pos_err_max"], seed=4)
    assert (other_seed.ci_low, other_seed.ci_high) != (alone.ci_low, alone.ci_high)


def test_bootstrap_interval_shrinks_as_n_grows_and_follows_the_confidence():
    width = {}
    for n in (10, 100, 1000):
        [s] = summarize(normal_rows(n), ["pos_err_max"])
        assert s.ci_low < s.mean < s.ci_high
        width[n] = s.ci_high - s.ci_low
    assert width[10] > width[100] > width[1000]
    # about 2 * 1.96 * sigma / sqrt(n) for normal data
    assert width[1000] == pytest.approx(2 * 1.96 * 2.0 / math.sqrt(1000), rel=0.2)
    [narrow] = summarize(normal_rows(100), ["pos_err_max"], confidence=0.5)
    assert narrow.ci_high - narrow.ci_low < width[100]


@settings(max_examples=200, deadline=None)
@given(
    values=st.lists(st.floats(min_value=-1e12, max_value=1e12, allow_nan=False), min_size=2, max_size=40),
    seed=st.integers(0, 2**32 - 1),
)
def test_interval_and_percentiles_are_ordered_and_reproducible(values, seed):
    rows = [run("smc", 0, s, {"pos_err_max": v}) for s, v in enumerate(values)]
    [s] = summarize(rows, ["pos_err_max"], n_boot=300, seed=seed)
    assert s.n == len(values)
    assert s.ci_low <= s.mean <= s.ci_high
    assert s.p5 <= s.median <= s.p95
    assert min(values) <= s.p5 and s.p95 <= max(values)
    [again] = summarize(rows, ["pos_err_max"], n_boot=300, seed=seed)
    assert (again.ci_low, again.ci_high) == (s.ci_low, s.ci_high)


def test_hundred_groups_of_fifteen_metrics_give_a_summary_each():
    names = list(METRICS)[:15]
    rng = np.random.default_rng(0)
    rows = [
        run(f"c{g % 4}", g, s, {m: float(rng.normal()) for m in names}) for g in range(100) for s in range(20)
    ]
    summaries = summarize(rows, names)  # its speed is not a test's business (no wall-clock bound)
    assert len(summaries) == 1500
    assert {(s.controller, s.point, s.metric) for s in summaries} == {
        (f"c{g % 4}", g, m) for g in range(100) for m in names}
    assert all(s.n == 20 and s.n_failed == 0 for s in summaries)


# --- tables, CSV, JSON, failures -----------------------------------------------------------------------------


def test_csv_round_trip(tmp_path, hand_rows):
    summaries = summarize(hand_rows)
    to_csv(summaries, tmp_path / "summary.csv")
    with open(tmp_path / "summary.csv", newline="") as fh:
        back = list(csv.DictReader(fh))
    assert tuple(back[0]) == COLUMNS and len(back) == len(summaries)
    for row, s in zip(back, summary_table_rows(summaries), strict=True):
        assert json.loads(row["grid"]) == s["grid"] and " " not in row["grid"]
        assert [row[k] for k in ("controller", "metric", "unit")] == [s[k] for k in ("controller", "metric", "unit")]
        assert int(row["point"]) == s["point"]
        assert (int(row["n"]), int(row["n_failed"])) == (s["n"], s["n_failed"])
        for key in ("mean", "std", "median", "p5", "p95", "ci_low", "ci_high"):
            assert (None if row[key] == "" else float(row[key])) == s[key]  # repr: exact
    buf = io.StringIO()
    to_csv(summaries, buf)
    assert buf.getvalue() == (tmp_path / "summary.csv").read_text()


def test_pooled_csv_leaves_the_point_empty(tmp_path, hand_rows):
    buf = io.StringIO()
    to_csv(summary_by_controller(hand_rows, ["pos_err_max"]), buf)
    first = next(csv.DictReader(io.StringIO(buf.getvalue())))
    assert (first["point"], first["grid"]) == ("", "{}")


def test_json_round_trip(hand_rows):
    summaries = summarize(hand_rows)
    data = to_json(summaries)
    back = json.loads(json.dumps(data, allow_nan=False))
    assert back == data
    assert back["metrics"]["pos_err_max"] == {"unit": "m", "lower_is_better": True}
    assert back["min_n"] == MIN_N and [s.pop("few_runs") for s in back["summaries"]] == [
        0 < s.n < MIN_N for s in summaries]
    assert back["summaries"] == summary_table_rows(summaries)
    assert MetricSummary(**back["summaries"][0]) == summaries[0]


def test_failure_counts(hand_rows):
    counts = failure_counts(hand_rows)
    assert list(counts) == [("a", 0), ("b", 0)]
    assert counts[("a", 0)] == (2, 9, Counter({"nonfinite": 1, "timeout": 1}))
    assert counts[("b", 0)].n_failed == 0 and counts[("b", 0)].n_total == 1


# --- figures -------------------------------------------------------------------------------------------------


def test_plot_distributions_writes_one_figure_per_metric(tmp_path, hand_rows):
    paths = plot_distributions(hand_rows, tmp_path, ["pos_err_max", "d1_est_rms_after"])
    assert [p.name for p in paths] == ["sweep_pos_err_max.png", "sweep_d1_est_rms_after.png"]
    for p in paths:
        data = p.read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) > 5_000
    [svg] = plot_distributions(hand_rows, tmp_path / "svg", ["pos_err_max"], fmt="svg")
    text = svg.read_text()
    assert "2 failed" in text and "pos_err_max [m]" in text
    with pytest.raises(ValueError, match="format"):
        plot_distributions(hand_rows, tmp_path, ["pos_err_max"], fmt="jpg")


def test_the_order_runs_finished_in_does_not_move_the_statistics():
    """A manifest lists runs as they finish; the bootstrap resamples each group in a fixed order."""
    rows = [run("a", 0, s, {"pos_err_max": float(v)}) for s, v in enumerate([3.0, 1.0, 4.0, 1.5, 9.0, 2.6])]
    shuffled = [rows[i] for i in (4, 1, 5, 0, 3, 2)]
    assert to_json(summarize(rows)) == to_json(summarize(shuffled))
