"""HDF5 logs: documented layout, readable by plain h5py, and a lossless round trip, stored plain (the
default) or gzip-compressed as the scenario's ``logging.compression`` asks, by a run and by a sweep."""

from __future__ import annotations

import dataclasses
import json

import h5py
import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

import auvctl
from auvctl.analysis.metrics import compute_metrics
from auvctl.core.errors import LogError, ScenarioErrors
from auvctl.io.log import FORMAT_VERSION, read_log, read_stored_metrics, write_log
from auvctl.result import GROUPS, SimulationResult


@pytest.fixture(scope="module")
def short_result(tmp_path_factory):
    from tests.paths import SCENARIOS

    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", ["duration=60"])
    return auvctl.simulate(sc)


def test_layout(short_result, tmp_path):
    path = write_log(short_result, tmp_path / "run.h5", metrics=compute_metrics(short_result), transient=20.0)
    with h5py.File(path, "r") as f:
        assert set(GROUPS) <= set(f.keys()) | {"time"}
        time = f["time"]
        assert time.attrs["units"] == "s"
        assert h5py.h5ds.is_scale(time.id)
        for group in GROUPS:
            assert f[group]["time"] == time, f"{group}/time is not the root dataset"  # xarray's coordinate
            for name, ds in f[group].items():
                if name == "time":
                    continue
                assert ds.shape == time.shape, f"{group}/{name}"
                assert ds.attrs["units"] != "" or name.startswith("sat_"), f"{group}/{name} has no units"
                assert ds.dims[0][0] == time, f"{group}/{name} is not attached to time"
                assert ds.compression is None and ds.chunks is None, f"{group}/{name} is not stored plain"
        for key in ["plant/x", "plant/T", "plant/tau_r", "inputs/tau1", "inputs/sat_tau2", "reference/xt",
                    "guidance/u_e", "guidance/gamma_e", "errors/pos_err", "disturbance/d1",
                    "controller/d1_hat", "controller/alpha1c", "controller/xi5"]:
            assert key in f, key
        a = f.attrs
        assert a["format_version"] == FORMAT_VERSION
        assert a["auvctl_version"] == auvctl.__version__
        assert a["scenario_name"] == "paper_case2"
        assert yaml.safe_load(a["scenario"])["duration"] == 60.0
        assert json.loads(a["controller"])["gains"]["k1"] == 10.0
        stats = json.loads(a["integrator"])
        assert stats["method"] == "rosenbrock" and stats["n_steps"] > 0 and stats["n_rhs"] > stats["n_steps"]
        assert a["status"] == "success"
        assert a["wall_time"] > 0
        assert json.loads(a["metrics"])["pos_err_max"] == pytest.approx(compute_metrics(short_result)["pos_err_max"])


def test_round_trip(short_result, tmp_path):
    path = write_log(short_result, tmp_path / "run.h5")
    back = read_log(path)
    assert back.names() == short_result.names() or set(back.names()) == set(short_result.names())
    for key in short_result.names():
        np.testing.assert_array_equal(back[key], short_result[key])
    np.testing.assert_array_equal(back.time, short_result.time)
    assert back.units == short_result.units
    assert back.status == short_result.status and back.stats == short_result.stats
    assert back.controller == short_result.controller
    assert compute_metrics(back) == compute_metrics(short_result)


def test_no_temporary_files_left(short_result, tmp_path):
    write_log(short_result, tmp_path / "run.h5")
    assert [p.name for p in tmp_path.iterdir()] == ["run.h5"]


def test_refuses_other_major_format(short_result, tmp_path):
    path = write_log(short_result, tmp_path / "run.h5")
    with h5py.File(path, "a") as f:
        f.attrs["format_version"] = "9.0"
    with pytest.raises(LogError, match=r"log format 9\.0 is not readable by this auvctl \(reads format 1\.0\)"):
        read_log(path)


def test_not_a_log(tmp_path):
    junk = tmp_path / "junk.h5"
    junk.write_text("hello")
    with pytest.raises(LogError, match="not an HDF5 file"):
        read_log(junk)
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = [1, 2]
    with pytest.raises(LogError, match="not an auvctl log"):
        read_log(tmp_path / "other.h5")
    with pytest.raises(LogError, match="no such file"):
        read_log(tmp_path / "missing.h5")


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(min_value=1, max_value=50),
    values=st.lists(finite, min_size=50, max_size=50),
    status=st.sampled_from(["success", "failed"]),
    name=st.from_regex(r"\A[A-Za-z0-9][A-Za-z0-9_.-]{0,19}\Z"),
)
def test_round_trip_property(tmp_path_factory, n, values, status, name):
    t = np.arange(n) * 0.1
    data = np.array(values[:n])
    result = SimulationResult(
        time=t, signals={"plant": {"x": data}, "errors": {"pos_err": np.abs(data)}},
        units={"plant": {"x": "m"}, "errors": {"pos_err": "m"}}, scenario_name=name, scenario_yaml="name: x\n",
        controller={"name": "c", "gains": {"k": 1.0}}, status=status, reason="nonfinite" if status == "failed" else "",
        message="m", failure_time=1.5 if status == "failed" else None, stats={"method": "rk4"},
    )
    path = write_log(result, tmp_path_factory.mktemp("prop") / "r.h5", metrics={"a": 1.0})
    back = read_log(path)
    np.testing.assert_array_equal(back["plant/x"], data)
    np.testing.assert_array_equal(back.time, t)
    assert (back.scenario_name, back.status, back.failure_time, back.reason) == (
        name, status, result.failure_time, result.reason)
    assert read_stored_metrics(path) == {"a": 1.0}


def stored(path) -> dict:
    """Every dataset's (compression, shuffle, chunked) and the attributes of the file and of each dataset."""
    out: dict = {}
    with h5py.File(path, "r") as f:
        out["/"] = {k: str(v) for k, v in f.attrs.items()}

        def visit(name, item):
            if isinstance(item, h5py.Dataset):
                attrs = {k: str(v) for k, v in item.attrs.items() if k not in ("DIMENSION_LIST", "REFERENCE_LIST")}
                out[name] = ((item.compression, item.shuffle, item.chunks is not None), attrs)

        f.visititems(visit)
    return out


def test_gzip_logs_read_back_as_the_plain_ones(short_result, tmp_path):
    metrics = compute_metrics(short_result)
    plain = write_log(short_result, tmp_path / "plain.h5", metrics=metrics, transient=20.0)
    packed = write_log(short_result, tmp_path / "gzip.h5", metrics=metrics, transient=20.0, compression="gzip")
    a, b = stored(plain), stored(packed)
    assert a.keys() == b.keys() and a["/"] == b["/"]
    for name in a.keys() - {"/"}:
        assert a[name][0] == (None, False, False) and b[name][0] == ("gzip", True, True), name
        assert a[name][1] == b[name][1], name  # units, long names, the dimension scale's name
    assert packed.stat().st_size < plain.stat().st_size
    back_a, back_b = read_log(plain), read_log(packed)
    assert back_a.names() == back_b.names() == short_result.names()
    for key in short_result.names():
        np.testing.assert_array_equal(back_b[key], back_a[key])
    np.testing.assert_array_equal(back_b.time, back_a.time)
    assert (back_b.units, back_b.stats, back_b.controller, back_b.scenario_yaml, back_b.status) == (
        back_a.units, back_a.stats, back_a.controller, back_a.scenario_yaml, back_a.status)
    assert read_stored_metrics(packed) == read_stored_metrics(plain)
    import xarray as xr

    with xr.open_dataset(packed, group="plant", engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["x"].values, short_result["plant/x"])
        assert ds["x"].attrs["units"] == "m" and list(ds.coords) == ["time"]


def test_unknown_compression_is_refused(short_result, tmp_path):
    with pytest.raises(ValueError, match="unknown log compression 'zstd'"):
        write_log(short_result, tmp_path / "run.h5", compression="zstd")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown log compression 'zstd'"):  # a log of no samples too
        write_log(dataclasses.replace(short_result, time=np.empty(0), signals={}, units={}), tmp_path / "e.h5",
                  compression="zstd")  # type: ignore[arg-type]
    from tests.paths import SCENARIOS

    with pytest.raises(ScenarioErrors, match="logging.compression"):
        auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", ["logging.compression=zstd"])


def compressions(folder) -> set:
    """The compression of every signal dataset of every log under ``folder``, by log name."""
    return {(p.name, stored(p)["plant/x"][0][0]) for p in sorted(folder.rglob("*.h5"))}


def test_a_run_and_a_sweep_store_their_logs_as_the_scenario_asks(short_scenario_file, tmp_path):
    from auvctl.studies.executors import LocalExecutor
    from auvctl.studies.sweep import SweepSpec, run_sweep
    from tests.conftest import invoke_cli

    for choice, expected in (([], None), (["--set", "logging.compression=gzip"], "gzip")):
        log = tmp_path / f"run_{expected}.h5"
        r = invoke_cli("run", str(short_scenario_file), "--out", str(log), *choice)
        assert r.returncode == 0, r.stderr
        assert (log.name, expected) in compressions(tmp_path)

    class Remote(LocalExecutor):
        """Local workers whose results travel back for the driver to log, as a remote Dask cluster's do."""

        shares_files = False

    spec = SweepSpec(scenario=str(short_scenario_file), grid={"logging.compression": ["none", "gzip"]},
                     set=["duration=5"])
    for executor, where in ((LocalExecutor(2), "workers"), (Remote(2), "driver")):
        out = run_sweep(spec, tmp_path, tmp_path / where, executor)
        assert len(out.executed) == 2 and not out.failed, where
        assert compressions(tmp_path / where) == {
            ("neso_backstepping__p000__s0000.h5", None), ("neso_backstepping__p001__s0000.h5", "gzip")}, where


def test_a_comparison_stores_its_logs_as_the_scenario_asks(tmp_path):
    from auvctl.studies.compare import compare
    from tests.paths import SCENARIOS

    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", ["duration=5", "logging.compression=gzip"])
    comp = compare(sc, ["neso_backstepping", "smc"], out_dir=tmp_path)
    assert all(run.ok for run in comp.runs)
    assert compressions(tmp_path) == {("paper_case2__neso_backstepping.h5", "gzip"), ("paper_case2__smc.h5", "gzip")}


def described(path) -> dict:
    """Per signal dataset: its HDF5 type, shape, storage (layout, chunks, filters), its attributes' HDF5 types
    and values (units) and the scale attached to its dimension; what ``h5dump -H`` would show of it."""
    out: dict = {}
    with h5py.File(path, "r") as f:

        def visit(name, item):
            if isinstance(item, h5py.Dataset) and not name.endswith("time"):
                dcpl = item.id.get_create_plist()
                filters = [dcpl.get_filter(i)[:3] for i in range(dcpl.get_nfilters())]
                attrs = {k: (item.attrs.get_id(k).get_type().dtype.str, item.attrs.get_id(k).get_type().get_class(),
                             str(item.attrs[k])) for k in item.attrs if k != "DIMENSION_LIST"}
                out[name] = (item.id.get_type().dtype.str, item.shape, dcpl.get_layout(), item.chunks, filters,
                             attrs, item.dims[0][0].name)

        f.visititems(visit)
    return out


@pytest.mark.parametrize("compression", ["none", "gzip"])
def test_signal_datasets_are_as_h5pys_high_level_calls_make_them(short_result, tmp_path, compression):
    """The log's low-level dataset writer against h5py's create_dataset, attrs and attach_scale, as an
    independent writer of the same signals: the same types, storage, attributes and dimension scales."""
    from auvctl.io.log import layout

    written = write_log(short_result, tmp_path / "log.h5", compression=compression)
    packed = layout(compression, len(short_result.time))
    with h5py.File(tmp_path / "ref.h5", "w", track_order=True) as f:
        time = f.create_dataset("time", data=short_result.time, **packed)
        time.make_scale("time")
        for group, signals in short_result.signals.items():
            g = f.create_group(group, track_order=True)
            g["time"] = time
            for name, data in signals.items():
                ds = g.create_dataset(name, data=data, **packed)
                ds.attrs["units"] = short_result.units[group][name]
                ds.dims[0].attach_scale(time)
    ours, ref = described(written), described(tmp_path / "ref.h5")
    assert len(ref) == sum(len(s) for s in short_result.signals.values())
    assert ours == ref
