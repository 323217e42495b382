"""Results as data (issue 25): a short repr, to_xarray/to_dataframe, did-you-mean on signal names, the
effective scenario, writers that keep existing files, and a sweep's and a tune's rows as DataFrames."""

from __future__ import annotations

import dataclasses
import json
import math
import sys

import numpy as np
import pytest

import auvctl
from auvctl.core.errors import AuvctlError, OutputError
from auvctl.io.log import read_log, write_log, write_metrics_json
from auvctl.result import UnknownSignalError
from auvctl.studies.compare import compare
from auvctl.studies.frames import read_sweep, read_tune
from tests.conftest import run_cached
from tests.paths import SCENARIOS


@pytest.fixture(scope="module")
def result():
    return run_cached("paper_case1", "duration=5")


def test_repr_is_one_short_line(result):
    text = repr(result)
    assert "\n" not in text and len(text) < 400  # not the 594,599 characters of the dataclass repr
    assert "scenario='paper_case1'" in text and "status='success'" in text
    assert f"samples={len(result.time)}" in text and "duration=5 s" in text
    assert f"plant: {len(result.signals['plant'])}" in text


def test_html_repr_escapes_and_lists_every_group(result):
    odd = dataclasses.replace(result, scenario_name="<script>alert(1)</script>", message="a & b")
    page = odd._repr_html_()
    assert "<script>" not in page and "&lt;script&gt;" in page and "a &amp; b" in page
    assert all(f"<th style='text-align:left'>{g}</th>" in page for g in result.signals)
    assert "pos_err [m]" in page


def test_to_xarray_is_one_dataset_with_units_and_time(result, tmp_path):
    ds = result.to_xarray()
    assert len(ds.data_vars) == len(result.names())
    np.testing.assert_array_equal(ds["time"].values, result.time)
    np.testing.assert_array_equal(ds["errors_pos_err"].values, result["errors/pos_err"])
    assert ds["errors_pos_err"].attrs["units"] == "m" and ds["time"].attrs["units"] == "s"
    assert ds["plant_x"].attrs["group"] == "plant" and ds["plant_x"].attrs["signal"] == "x"
    assert ds["plant_x"].attrs["description"]
    assert ds.attrs["scenario_name"] == "paper_case1" and ds.attrs["status"] == "success"
    assert math.isnan(ds.attrs["failure_time"])
    ds.to_netcdf(tmp_path / "r.nc", engine="h5netcdf")  # names and attributes netCDF accepts


def test_to_dataframe_columns_match_signals(result):
    df = result.to_dataframe()
    assert df.shape == (len(result.time), len(result.names())) and df.index.name == "time"
    np.testing.assert_array_equal(df["plant_psi"].to_numpy(), result["plant/psi"])
    assert df.attrs["units"]["plant_psi"] == result.units["plant"]["psi"]


def test_missing_optional_package_names_the_extra(result, monkeypatch):
    monkeypatch.setitem(sys.modules, "xarray", None)  # import xarray now raises ImportError
    with pytest.raises(AuvctlError, match=r"to_xarray\(\) needs xarray") as info:
        result.to_xarray()
    assert "auvctl[data]" in str(info.value)


def test_unknown_signal_suggests_the_full_name(result):
    with pytest.raises(UnknownSignalError, match=r"did you mean 'errors/pos_err'\?"):
        result["pos_err"]
    with pytest.raises(KeyError, match=r"did you mean 'plant/psi'\?"):  # still a KeyError for old callers
        result["plant/pis"]


def test_effective_scenario_fills_the_duration(tmp_path):
    text = (SCENARIOS / "paper_case1.yaml").read_text()
    assert "duration: " in text
    source = tmp_path / "no_duration.yaml"
    source.write_text("\n".join(line for line in text.splitlines() if not line.startswith("duration:")))
    sc = auvctl.load_scenario(source)
    assert sc.duration is None
    r = dataclasses.replace(run_cached("paper_case1", "duration=5"), scenario_yaml=sc.to_yaml())
    assert r.scenario.duration == pytest.approx(sc.t_end) and sc.t_end > 5  # the trajectory's length


def test_writers_keep_existing_files_unless_asked(result, tmp_path):
    path = write_log(result, tmp_path / "a.h5")
    before = path.read_bytes()
    with pytest.raises(OutputError, match="not overwritten"):
        write_log(result, path)
    assert path.read_bytes() == before
    write_log(result, path, overwrite=True)
    metrics = write_metrics_json({"a": 1.0}, tmp_path / "a.metrics.json")
    with pytest.raises(OutputError, match="not overwritten"):
        write_metrics_json({"a": 2.0}, metrics)
    assert json.loads(metrics.read_text())["metrics"]["a"] == 1.0


def test_compare_keeps_existing_logs_unless_asked(tmp_path):
    sc = auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", ["duration=1"])
    compare(sc, ["smc"], out_dir=tmp_path)
    with pytest.raises(OutputError, match="not overwritten"):
        compare(sc, ["smc"], out_dir=tmp_path)
    assert compare(sc, ["smc"], out_dir=tmp_path, overwrite=True).runs[0].ok


def test_read_log_gives_the_same_dataset(result, tmp_path):
    back = read_log(write_log(result, tmp_path / "b.h5"))
    assert back.to_xarray().identical(result.to_xarray())


def test_read_sweep_flattens_and_restores_nonfinite(tmp_path):
    rows = [
        {"run_id": "a/p000/s0000", "controller": "a", "point": 0, "sample": 0, "grid": {"amp": 0.5}, "random": {},
         "status": "success", "reason": "", "message": "completed", "metrics": {"pos_err_max": 1.5}, "log": None},
        {"run_id": "a/p000/s0001", "controller": "a", "point": 0, "sample": 1, "grid": {"amp": 0.5}, "random": {},
         "status": "failed", "reason": "nonfinite", "message": "x", "metrics": {"pos_err_max": None},
         "metrics_status": {"pos_err_max": "inf"}, "log": None},
    ]
    (tmp_path / "manifest.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    df = read_sweep(tmp_path)
    assert list(df["run_id"]) == ["a/p000/s0000", "a/p000/s0001"]
    assert list(df["metrics.pos_err_max"]) == [1.5, math.inf] and list(df["grid.amp"]) == [0.5, 0.5]
    assert not any(c.startswith("metrics_status") for c in df.columns)


def test_read_tune_one_row_per_parameter_set(tmp_path):
    rows = [{"index": i, "params": {"k1": k}, "objective": 10.0 - k, "penalised": False, "reasons": [], "runs": []}
            for i, k in enumerate((1.0, 2.0, 1.0))]  # the third repeats the first set: its last line counts
    (tmp_path / "history.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    df = read_tune(tmp_path)
    assert list(df["params.k1"]) == [1.0, 2.0] and list(df["index"]) == [2, 1]
