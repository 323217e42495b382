"""HDF5 run logs that plain h5py, HDFView and xarray can read.

Layout (``FORMAT_VERSION``): a root dataset ``time`` [s], made a dimension scale; one group per
signal family (``auvctl.result.GROUPS``) with one 1-D dataset per signal, each with a ``units``
attribute and ``time`` attached as its dimension; gzip-compressed and chunked along time. Root
attributes: auvctl version, format version, scenario name, the resolved scenario as YAML,
controller (JSON), integrator statistics (JSON), status, reason, message, failure time, wall time
and the metrics (JSON). Files are written atomically (``auvctl.io.atomic``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from auvctl import __version__
from auvctl.core.errors import LogError
from auvctl.core.outcome import Reason, Status
from auvctl.io.atomic import atomic_write
from auvctl.result import SimulationResult

FORMAT_VERSION = "1.0"
CHUNK = 4096  # samples per chunk along time


def write_log(
    result: SimulationResult, path: str | Path, metrics: dict | None = None, transient: float | None = None,
    overwrite: bool = True,
) -> Path:
    """Write ``result`` (and its ``metrics``, computed with ``transient`` [s]) to the HDF5 file ``path``,
    atomically (``auvctl.io.atomic.atomic_write``); ``overwrite=False`` keeps an existing file (``OutputError``)."""
    import h5py

    def write(tmp: str) -> None:
        # Built in memory and written with plain file I/O: HDF5 reports a failed disk write late and
        # badly (at close, as RuntimeError, and may crash after it); an OSError here is clean.
        n = len(result.time)
        chunk = (max(1, min(n, CHUNK)),)
        f = h5py.File(tmp, "w", driver="core", backing_store=False, track_order=True)
        try:
            time = f.create_dataset("time", data=result.time, chunks=chunk, compression="gzip", compression_opts=4)
            time.attrs["units"] = "s"
            time.attrs["long_name"] = "simulation time"
            time.make_scale("time")
            for group, signals in result.signals.items():
                g = f.create_group(group, track_order=True)
                for name, data in signals.items():
                    ds = g.create_dataset(name, data=data, chunks=chunk, compression="gzip", compression_opts=4,
                                          shuffle=True)
                    ds.attrs["units"] = result.units[group][name]
                    ds.dims[0].attach_scale(time)
            attrs = f.attrs
            attrs["auvctl_version"] = __version__
            attrs["format_version"] = FORMAT_VERSION
            attrs["scenario_name"] = result.scenario_name
            attrs["scenario"] = result.scenario_yaml
            attrs["controller_name"] = result.controller.get("name", "")
            attrs["controller"] = json.dumps(result.controller)
            attrs["integrator"] = json.dumps(result.stats)
            attrs["status"] = str(result.status)  # a plain str: h5py cannot store a str subclass
            attrs["reason"] = str(result.reason)
            attrs["message"] = result.message
            attrs["failure_time"] = np.nan if result.failure_time is None else result.failure_time
            attrs["wall_time"] = float(result.stats.get("wall_time", np.nan))
            attrs["metrics"] = json.dumps(metrics if metrics is not None else {})
            attrs["metrics_transient"] = np.nan if transient is None else transient
            f.flush()
            image = f.id.get_file_image()
        finally:
            f.close()
        with open(tmp, "wb") as fh:
            fh.write(image)

    return atomic_write(Path(path), write, overwrite)


def write_metrics_json(metrics: dict, path: str | Path, extra: dict | None = None, overwrite: bool = True) -> Path:
    """Write ``metrics`` (and ``extra`` fields) as JSON to ``path``, atomically."""

    def write(tmp: str) -> None:
        with open(tmp, "w") as fh:
            json.dump({**(extra or {}), "metrics": metrics}, fh, indent=2)
            fh.write("\n")

    return atomic_write(Path(path), write, overwrite)


def metrics_path(log_path: str | Path) -> Path:
    """Where the metrics JSON of the log at ``log_path`` goes: beside it, ``NAME.metrics.json``."""
    log_path = Path(log_path)
    return log_path.with_name(log_path.stem + ".metrics.json")


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def read_log(path: str | Path) -> SimulationResult:
    """Read an auvctl HDF5 log back into a ``SimulationResult``."""
    import h5py

    path = Path(path)
    if not path.exists():
        raise LogError(f"{path}: no such file")
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise LogError(f"{path}: not an HDF5 file, or a truncated or damaged one") from None
    try:
        with f:
            return _read_open_log(f, path)
    except LogError:
        raise
    except Exception as exc:  # h5py reports damage as OSError, KeyError, RuntimeError, ...
        raise LogError(f"{path}: damaged or incomplete auvctl log ({type(exc).__name__}: {exc})") from None


def _read_open_log(f, path: Path) -> SimulationResult:
    """``read_log`` on an open file: check the format version, then read every group."""
    import h5py

    attrs = f.attrs
    if "format_version" not in attrs or "time" not in f:
        raise LogError(f"{path}: not an auvctl log (no format_version attribute)")
    version = _text(attrs["format_version"])
    if version.split(".")[0] != FORMAT_VERSION.split(".")[0]:
        raise LogError(
            f"{path}: log format {version} is not readable by this auvctl (reads format {FORMAT_VERSION})"
        )
    signals: dict[str, dict[str, np.ndarray]] = {}
    units: dict[str, dict[str, str]] = {}
    for group in f:
        if isinstance(f[group], h5py.Group):
            signals[group] = {name: f[group][name][()] for name in f[group]}
            units[group] = {name: _text(f[group][name].attrs.get("units", "")) for name in f[group]}
    failure_time = float(attrs["failure_time"])
    reason = _text(attrs["reason"])
    return SimulationResult(
        time=f["time"][()],
        signals=signals,
        units=units,
        scenario_name=_text(attrs["scenario_name"]),
        scenario_yaml=_text(attrs["scenario"]),
        controller=json.loads(_text(attrs["controller"])),
        status=Status(_text(attrs["status"])),
        reason=Reason(reason) if reason else "",
        message=_text(attrs["message"]),
        failure_time=None if np.isnan(failure_time) else failure_time,
        stats=json.loads(_text(attrs["integrator"])),
    )


def read_stored_metrics(path: str | Path) -> dict:
    """The metrics stored in the log's attributes when it was written."""
    import h5py

    with h5py.File(path, "r") as f:
        return json.loads(_text(f.attrs.get("metrics", "{}")))
