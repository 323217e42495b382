"""The HDF5 log as xarray opens it (h5netcdf engine): every group a dataset with its time coordinate.

Each group holds ``time``, a hard link to the root dataset, so that
``xarray.open_dataset(path, group=GROUP, engine="h5netcdf")`` has a usable coordinate; ``read_log``
does not take it for a signal.
"""

from __future__ import annotations

import dataclasses

import h5py
import numpy as np
import pytest
import xarray as xr

from auvctl.analysis.metrics import compute_metrics
from auvctl.controllers.check import ControllerCheckError
from auvctl.controllers.neso_backstepping import NESO_BACKSTEPPING
from auvctl.engine.loop import controller_logged
from auvctl.io.log import read_log, write_log
from auvctl.result import SimulationResult
from tests.conftest import run_cached, synthetic


@pytest.fixture(scope="module")
def short_result() -> SimulationResult:
    return run_cached("paper_case2", "duration=30")


@pytest.fixture(scope="module")
def log_path(short_result, tmp_path_factory):
    return write_log(short_result, tmp_path_factory.mktemp("xr") / "run.h5", metrics=compute_metrics(short_result))


def test_every_group_opens_with_its_time_coordinate(short_result, log_path):
    assert "controller" in short_result.signals  # the controller's own group is among them
    for group, signals in short_result.signals.items():
        with xr.open_dataset(log_path, group=group, engine="h5netcdf") as ds:
            assert list(ds.coords) == ["time"], group
            assert "time" in ds.indexes, group
            np.testing.assert_array_equal(ds["time"].values, short_result.time)
            assert ds["time"].attrs["units"] == "s"
            assert set(ds.data_vars) == set(signals), group
            for name, values in signals.items():
                assert ds[name].dims == ("time",), f"{group}/{name}"
                assert ds[name].attrs["units"] == short_result.units[group][name], f"{group}/{name}"
                np.testing.assert_array_equal(ds[name].values, values)


def test_the_coordinate_selects_by_time(short_result, log_path):
    with xr.open_dataset(log_path, group="plant", engine="h5netcdf") as ds:
        k = int(np.argmin(np.abs(short_result.time - 12.3)))
        assert float(ds["x"].sel(time=12.3, method="nearest")) == short_result["plant/x"][k]
    with xr.open_dataset(log_path, group="errors", engine="h5netcdf") as ds:
        part = ds["pos_err"].sel(time=slice(10.0, 20.0))
        inside = (short_result.time >= 10.0) & (short_result.time <= 20.0)
        np.testing.assert_array_equal(part.values, short_result["errors/pos_err"][inside])


def test_the_root_keeps_time_and_each_group_links_it(log_path):
    with xr.open_dataset(log_path, engine="h5netcdf") as root:
        assert list(root.coords) == ["time"] and root.attrs["format_version"] == "1.0"
    with h5py.File(log_path, "r") as f:
        for group in f:
            if isinstance(f[group], h5py.Group):
                assert f[group]["time"] == f["time"], f"{group}/time is not the root dataset"


def test_read_log_takes_no_time_signal(short_result, log_path):
    back = read_log(log_path)
    assert all("time" not in signals for signals in back.signals.values())
    assert back.names() == short_result.names()
    np.testing.assert_array_equal(back.time, short_result.time)


def test_a_log_of_no_samples_opens(tmp_path):
    path = write_log(synthetic(np.array([]), "empty"), tmp_path / "empty.h5")
    with xr.open_dataset(path, group="errors", engine="h5netcdf") as ds:
        assert ds.sizes["time"] == 0 and ds["pos_err"].attrs["units"] == "1"
        assert ds["time"].attrs["units"] == "s"


@pytest.mark.parametrize("part", ["signals", "states"])
def test_a_controller_may_not_name_a_signal_or_state_time(part):
    spec = dataclasses.replace(NESO_BACKSTEPPING, name="timed", **{part: (*getattr(NESO_BACKSTEPPING, part), "time")})
    assert controller_logged(NESO_BACKSTEPPING)  # as shipped it logs its signals
    with pytest.raises(ControllerCheckError, match="'time' would collide with the log's time coordinate"):
        controller_logged(spec)
