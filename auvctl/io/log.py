"""HDF5 run logs that plain h5py, HDFView and xarray can read.

Layout (``FORMAT_VERSION``): a root dataset ``time`` [s], made a dimension scale; one group per
signal family (``auvctl.result.GROUPS``) with one 1-D dataset per signal, each with a ``units``
attribute and ``time`` attached as its dimension; gzip-compressed and chunked along time. Root
attributes: auvctl version, format version, scenario name, the resolved scenario as YAML,
controller (JSON), integrator statistics (JSON), status, reason, message, failure time, wall time
and the metrics (JSON). Files are written to a temporary name beside the final path, fsynced
and renamed into place; temporaries of killed processes are removed by the next write there.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from auvctl import __version__
from auvctl.core.errors import LogError, OutputError
from auvctl.result import SimulationResult

FORMAT_VERSION = "1.0"
CHUNK = 4096  # samples per chunk along time


TMP_SUFFIX = ".auvctl-tmp"  # ".NAME.PID.RANDOM.auvctl-tmp": a file being written, beside its final path


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, someone else's
        return True
    return True


def clean_stale_temporaries(folder: str | Path) -> list[Path]:
    """Remove the temporary files that killed auvctl processes left in ``folder``; returns them.

    A temporary file names its writer's process id; it is stale when that process is gone.
    """
    removed = []
    for tmp in Path(folder).glob(f".*{TMP_SUFFIX}"):
        parts = tmp.name[: -len(TMP_SUFFIX)].rsplit(".", 2)
        if len(parts) == 3 and parts[1].isdigit() and not _pid_alive(int(parts[1])):
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed


def check_output(path: str | Path, overwrite: bool = False) -> Path:
    """Check before a run that ``path`` can be written: its folder exists and takes files, and it is
    not an existing file (unless ``overwrite``). Raises ``OutputError``."""
    path = Path(path)
    folder = path.parent
    if path.is_dir():
        raise OutputError(f"{path}: is a folder; give a file name for the log")
    if not folder.exists():
        raise OutputError(f"{path}: the folder {folder} does not exist")
    if not folder.is_dir():
        raise OutputError(f"{path}: {folder} is not a folder")
    if path.exists() and not overwrite:
        raise OutputError(f"{path}: exists; not overwritten", hint="pass --force to overwrite it, or choose another --out")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=TMP_SUFFIX, dir=folder)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write in {folder}: {exc.strerror}") from None
    os.close(fd)
    os.unlink(probe)
    return path


def prepare_study_folder(folder: Path, spec_file: str, spec_yaml: str, resume: bool, what: str, data_file: str,
                         subfolders: tuple[str, ...] = ()) -> None:
    """Create a sweep's or tune's output folder with its resolved definition ``spec_file``, or check
    that ``resume`` continues the same ``what`` there (``OutputError`` otherwise)."""
    existing = folder / spec_file
    if existing.exists():
        if not resume:
            raise OutputError(f"{folder}: holds a {what} already", hint="pass --resume to continue it, or choose another --out")
        if existing.read_text(encoding="utf-8") != spec_yaml:
            raise OutputError(f"{folder}: holds a different {what} ({spec_file} differs); not resumed",
                              hint=f"resume with the same {what} definition, or choose another --out")
        return
    if (folder / data_file).exists():
        raise OutputError(f"{folder}: holds a {data_file} but no {spec_file}; not overwritten", hint="choose another --out")
    try:
        for sub in ("", *subfolders):
            (folder / sub).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the folder {folder}: {exc.strerror}") from None
    _atomic_write(existing, lambda tmp: Path(tmp).write_text(spec_yaml, encoding="utf-8"), overwrite=False)


def _atomic_write(path: Path, write: Callable[[str], None], overwrite: bool) -> Path:
    """Write ``path`` through ``write(tmp)`` to a temporary file beside it (same file system), fsync
    it and rename it into place, so that the final path only ever holds a complete file.

    Without ``overwrite`` an existing file is kept (the rename becomes a hard link, which fails if
    the path exists). Any OSError becomes an ``OutputError``; nothing is left at the final path.
    """
    try:
        clean_stale_temporaries(path.parent)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=TMP_SUFFIX, dir=path.parent)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write in {path.parent}: {exc.strerror}") from None
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # mkstemp makes 0600; a log should get the usual permissions
        os.close(fd)
        write(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        if overwrite:
            os.replace(tmp, path)
        else:
            os.link(tmp, path)
            os.unlink(tmp)
        dir_fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dir_fd)  # the rename itself survives a crash
        finally:
            os.close(dir_fd)
    except FileExistsError:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"{path}: exists; not overwritten", hint="pass --force to overwrite it") from None
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"{path}: writing failed: {exc.strerror or exc}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_log(
    result: SimulationResult, path: str | Path, metrics: dict | None = None, transient: float | None = None,
    overwrite: bool = True,
) -> Path:
    """Write ``result`` (and its ``metrics``, computed with ``transient`` [s]) to the HDF5 file ``path``,
    atomically (see ``_atomic_write``); ``overwrite=False`` keeps an existing file (``OutputError``)."""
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
                    ds = g.create_dataset(name, data=data, chunks=chunk, compression="gzip", compression_opts=4, shuffle=True)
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
            attrs["status"] = result.status
            attrs["reason"] = result.reason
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

    return _atomic_write(Path(path), write, overwrite)


def write_metrics_json(metrics: dict, path: str | Path, extra: dict | None = None, overwrite: bool = True) -> Path:
    """Write ``metrics`` (and ``extra`` fields) as JSON to ``path``, atomically."""

    def write(tmp: str) -> None:
        with open(tmp, "w") as fh:
            json.dump({**(extra or {}), "metrics": metrics}, fh, indent=2)
            fh.write("\n")

    return _atomic_write(Path(path), write, overwrite)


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
    return SimulationResult(
        time=f["time"][()],
        signals=signals,
        units=units,
        scenario_name=_text(attrs["scenario_name"]),
        scenario_yaml=_text(attrs["scenario"]),
        controller=json.loads(_text(attrs["controller"])),
        status=_text(attrs["status"]),
        reason=_text(attrs["reason"]),
        message=_text(attrs["message"]),
        failure_time=None if np.isnan(failure_time) else failure_time,
        stats=json.loads(_text(attrs["integrator"])),
    )


def read_stored_metrics(path: str | Path) -> dict:
    """The metrics stored in the log's attributes when it was written."""
    import h5py

    with h5py.File(path, "r") as f:
        return json.loads(_text(f.attrs.get("metrics", "{}")))
