"""HDF5 run logs that plain h5py, HDFView and xarray can read.

Layout (``FORMAT_VERSION``): a root dataset ``time`` [s], made a dimension scale; one group per
signal family (``auvctl.result.GROUPS``) with one 1-D dataset per signal, each with a ``units``
attribute and ``time`` attached as its dimension, and ``time`` itself (a hard link to the root
dataset, so that ``xarray.open_dataset(path, group=GROUP, engine="h5netcdf")`` finds its coordinate;
never a signal). How the datasets are stored is the scenario's ``logging.compression``
(``layout``): ``none`` (the default) stores them contiguous and uncompressed; ``gzip`` chunks them
along time and deflates them (level 1, byte shuffle). For Case 2 (8001 samples, 69 signals) gzip
makes the log 30 % smaller (3.1 MB, not 4.4) and takes about 4x the CPU to write it (75 ms, not 19:
most of a study run's cost at loose tolerances); readers (``read_log``, h5py, xarray) read both. The
signals are written through h5py's low-level calls (``SignalWriter``: the datasets, attributes and
scales its high-level ones make, in 0.85x the CPU of a whole write, plain or gzip); an uncompressed log of a
signal layout the process has written before is that layout's image (``SignalTemplate``) with the run's samples
copied into place and its root attributes written (Case 2's log and its write: 16.4 -> 8.7 ms of CPU, a study's
runs sharing one layout). A run that failed before its first sample (no samples) is stored plain either way. Root
attributes:
auvctl version, format version, scenario name, the resolved scenario as YAML, controller (JSON),
integrator statistics (JSON), status, reason, message, failure time, wall time and the metrics
(strict JSON: a non-finite metric is null, its status in ``metrics_status``). Files are written
atomically (``auvctl.io.atomic``), the file's image past the page cache where the file system allows
(``write_unbuffered``); ``read_log`` checks every dataset it reads.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from auvctl import __version__
from auvctl.core.bounds import memory_problem
from auvctl.core.errors import LogError
from auvctl.core.files import regular_input
from auvctl.core.outcome import Reason, Status
from auvctl.core.strict_json import dumps, loads, nonfinite_status, with_status
from auvctl.io.atomic import atomic_write, write_unbuffered
from auvctl.result import SimulationResult

if TYPE_CHECKING:  # the scenario's model (pydantic) is not imported to read or write a log
    import h5py

    from auvctl.config.scenario import LogCompression

FORMAT_VERSION = "1.0"
IN_MEMORY = itertools.count()  # each file HDF5 builds in memory is named apart: it refuses two open of one name
CHUNK = 4096  # samples per chunk along time
GZIP_LEVEL = 1  # deflate's fastest: level 4 made Case 2's log 0.6 % smaller in 10 % more time (most of a write)


@contextmanager
def in_memory() -> Iterator[h5py.File]:
    """A new HDF5 file in memory (never on disk), open within the block (``memory_name``)."""
    import h5py

    f = h5py.File(memory_name(), "w", driver="core", backing_store=False, track_order=True)
    try:
        yield f
    finally:
        f.close()


@contextmanager
def in_memory_id(image: bytes) -> Iterator[h5py.h5f.FileID]:
    """A copy of the HDF5 file ``image`` in memory, open within the block to write to, as h5py's low-level file id:
    all a log made from its layout's image needs (``log_image``)."""
    import h5py

    fapl = h5py.h5p.create(h5py.h5p.FILE_ACCESS)
    fapl.set_fapl_core(backing_store=False)
    fapl.set_file_image(image)
    fid = h5py.h5f.open(memory_name().encode(), h5py.h5f.ACC_RDWR, fapl=fapl)
    try:
        yield fid
    finally:
        fid.close()


def memory_name() -> str:
    """A name of its own for a file in memory: HDF5 refuses two open files of one name, and threads may build logs
    at once."""
    return f"auvctl-log-{os.getpid()}-{next(IN_MEMORY)}"


def layout(compression: LogCompression, n: int) -> dict:
    """The ``h5py`` storage keywords of a dataset of ``n`` samples stored as ``compression`` asks (see the
    module's docstring); ``n = 0`` is stored plain either way (HDF5 cannot chunk an empty dataset)."""
    if compression == "none":
        return {}  # contiguous: faster to write than chunks, and smaller (no partly filled last chunk)
    if compression == "gzip":
        return {"chunks": (min(n, CHUNK),), "compression": "gzip", "compression_opts": GZIP_LEVEL,
                "shuffle": True} if n else {}
    raise ValueError(f"unknown log compression '{compression}' (none or gzip)")


class SignalWriter:
    """Writes a log's signal datasets through h5py's low-level calls, each as ``h5py``'s ``create_dataset``,
    ``attrs["units"] = ...`` and ``dims[0].attach_scale(time)`` would, with the creation property list, type
    and dataspace of the first dataset of each dtype and the units' type and space reused: the high-level
    calls rebuild them (and check their arguments) for every one of a log's ~70 signals, 2/3 of its write."""

    def __init__(self, time: h5py.Dataset, packed: dict) -> None:
        self.time = time
        self.packed = packed
        self.made: dict[np.dtype, tuple] = {}  # dtype -> (its type id, dataspace, creation property list)
        self.units: tuple | None = None  # (type id, dataspace, memory type) of a units attribute

    def write(self, group: h5py.Group, name: str, data: np.ndarray, units: str) -> None:
        """The dataset ``group/name`` holding ``data``, with its ``units`` attribute and ``time`` as its dimension."""
        import h5py

        data = np.ascontiguousarray(data)
        made = self.made.get(data.dtype)
        if made is None or data.shape != self.time.shape:
            dsid = group.create_dataset(name, data=data, **self.packed).id
            if data.shape == self.time.shape:
                self.made[data.dtype] = (dsid.get_type(), dsid.get_space(), dsid.get_create_plist())
        else:
            tid, space, dcpl = made
            dsid = h5py.h5d.create(group.id, name.encode(), tid, space, dcpl=dcpl)
            dsid.write(h5py.h5s.ALL, h5py.h5s.ALL, data)
        if self.units is None:  # as h5py's attrs.create makes a str attribute: a scalar variable-length UTF-8 string
            self.units = (h5py.h5t.py_create(h5py.string_dtype(), logical=True), h5py.h5s.create_simple(()),
                          h5py.h5t.py_create(h5py.string_dtype()))
        tid, space, mtype = self.units
        attr = h5py.h5a.create(dsid, b"units", tid, space)
        attr.write(np.array(units, dtype=h5py.string_dtype()), mtype=mtype)
        h5py.h5ds.attach_scale(dsid, self.time.id, 0)


def write_log(
    result: SimulationResult, path: str | Path, metrics: dict | None = None, transient: float | None = None,
    overwrite: bool = False, compression: LogCompression = "none",
) -> Path:
    """Write ``result`` (and its ``metrics``, computed with ``transient`` [s]) to the HDF5 file ``path``, its
    signals stored as ``compression`` asks (the scenario's ``logging.compression``), atomically
    (``auvctl.io.atomic.atomic_write``); an existing file is kept (``OutputError``) unless ``overwrite``, as
    the command line keeps it unless ``--force``."""

    return write_image(path, log_image(result, metrics, transient, compression), overwrite)


def write_image(path: str | Path, image: bytes | bytearray, overwrite: bool = False) -> Path:
    """Write a log's bytes (``log_image``) to ``path`` atomically, past the page cache, as ``write_log`` does: the
    image built in memory, written with our own file I/O (HDF5 reports a failed disk write late and badly, at
    close, as RuntimeError, and may crash after it; an OSError here is clean)."""
    return atomic_write(Path(path), lambda tmp: write_unbuffered(tmp, image), overwrite)


def log_image(result: SimulationResult, metrics: dict | None = None, transient: float | None = None,
              compression: LogCompression = "none") -> bytes | bytearray:
    """The bytes of ``result``'s HDF5 log (``write_log``'s file). Uncompressed logs of a signal layout this
    process has written before are made from that layout's image (``SignalTemplate``): its ~70 datasets,
    units and dimension scales are HDF5 metadata work (~3/4 of a whole log's CPU), the same for every run of
    a study; the samples are copied into their places and only the root attributes are written again."""
    import h5py

    packed = layout(compression, len(result.time))
    template = None if packed or not len(result.time) else SignalTemplate.of(result)  # gzip's storage is the data's
    attributes = root_attributes(result, metrics, transient)
    if template is None:  # built whole
        with in_memory() as f:
            write_signals(f, result, packed)
            write_attrs(f.id, attributes)
            f.flush()
            return f.id.get_file_image()
    with in_memory_id(template.image) as fid:
        write_attrs(fid, attributes)
        h5py.h5f.flush(fid)
        image = bytearray(fid.get_file_image())  # copied before the file closes (after it: ~2x the CPU, measured)
    template.fill(image, result)
    return image


def write_signals(f: h5py.File, result: SimulationResult, packed: dict) -> None:
    """The log's ``time`` scale and its groups of signals (see the module's docstring), into the open ``f``."""
    time = f.create_dataset("time", data=result.time, **packed)
    time.attrs["units"] = "s"
    time.attrs["long_name"] = "simulation time"
    time.make_scale("time")
    signal = SignalWriter(time, packed)
    for group, signals in result.signals.items():
        g = f.create_group(group, track_order=True)
        g["time"] = time  # the same dataset: each group opened alone has its time coordinate
        for name, data in signals.items():
            signal.write(g, name, data, result.units[group][name])


def root_attributes(result: SimulationResult, metrics: dict | None, transient: float | None) -> dict:
    """The log's root attributes (see the module's docstring), by name, in the order they are written."""
    return {
        "auvctl_version": __version__,
        "format_version": FORMAT_VERSION,
        "scenario_name": result.scenario_name,
        "scenario": result.scenario_yaml,
        "controller_name": result.controller.get("name", ""),
        "controller": dumps(result.controller),
        "integrator": dumps(result.stats),
        "status": str(result.status),  # a plain str: h5py cannot store a str subclass
        "reason": str(result.reason),
        "message": result.message,
        "failure_time": np.nan if result.failure_time is None else result.failure_time,
        "wall_time": float(result.stats.get("wall_time", np.nan)),
        "metrics": dumps(metrics if metrics is not None else {}),  # non-finite ones null, and:
        "metrics_status": dumps(nonfinite_status(metrics or {})),
        "metrics_transient": np.nan if transient is None else transient,
    }


def write_attrs(fid: h5py.h5f.FileID, attributes: dict) -> None:
    """``attributes`` (``root_attributes``) on the root of the open file ``fid``, each as h5py's ``attrs[name] =
    value`` makes it in a new file (a scalar: a str as a variable-length UTF-8 string, a number as its numpy
    dtype), byte for byte, through h5py's low-level calls: with them and the file's low-level id, a log made from
    its layout's image takes 17 % less CPU (Case 2: 2.2-2.7 -> 1.8-2.2 ms, interleaved in one process)."""
    import h5py

    text = np.dtype(h5py.string_dtype())
    text_type, text_memory = h5py.h5t.py_create(text, logical=True), h5py.h5t.py_create(text)
    scalar = h5py.h5s.create_simple(())
    for name, value in attributes.items():
        if isinstance(value, str):
            h5py.h5a.create(fid, name.encode(), text_type, scalar).write(np.array(value, dtype=text), mtype=text_memory)
        else:
            data = np.asarray(value)
            h5py.h5a.create(fid, name.encode(), h5py.h5t.py_create(data.dtype, logical=True), scalar).write(data)


class SignalTemplate:
    """An uncompressed log's image without its root attributes, for one signal layout (its groups, names,
    dtypes, units and number of samples), with where each dataset's samples lie in it: contiguous storage
    keeps them at one offset, which adding attributes does not move. This process keeps the last one made, and
    makes one for a layout's second log: a first one is built whole (a single run pays no template: 26 ms for
    Case 2's first log in a new process, 42 ms with one)."""

    last: SignalTemplate | None = None
    seen: tuple | None = None  # the layout of the last log built whole

    def __init__(self, key: tuple, image: bytes, places: list[tuple[int, np.dtype]]) -> None:
        self.key = key
        self.image = image
        self.places = places  # (offset, file dtype) of time, then of each signal in the result's order

    @staticmethod
    def key_of(result: SimulationResult) -> tuple:
        """What a log's metadata depends on: its samples and each signal's group, name, dtype, shape and units."""
        return (len(result.time), result.time.dtype.str, tuple(
            (group, name, np.asarray(data).dtype.str, np.shape(data), result.units[group][name])
            for group, signals in result.signals.items() for name, data in signals.items()))

    @classmethod
    def of(cls, result: SimulationResult) -> SignalTemplate | None:
        """The template of ``result``'s layout: the last one made if it is the same, else made now where the last
        log built whole had this layout; None (the log is built whole) for a layout's first log."""
        key = cls.key_of(result)
        if cls.last is not None and cls.last.key == key:
            return cls.last
        if cls.seen != key:
            cls.seen = key
            return None
        with in_memory() as f:
            write_signals(f, result, {})
            datasets = [f["time"]] + [f[group][name] for group, signals in result.signals.items() for name in signals]
            places = [(ds.id.get_offset(), ds.dtype) for ds in datasets]
            f.flush()
            image = f.id.get_file_image()
        cls.last = cls(key, image, places)
        return cls.last

    def fill(self, image: bytearray, result: SimulationResult) -> None:
        """Copy ``result``'s samples into ``image`` (made from this template) at their datasets' places."""
        arrays = [result.time] + [data for signals in result.signals.values() for data in signals.values()]
        view = np.frombuffer(image, dtype=np.uint8)
        for (offset, dtype), data in zip(self.places, arrays, strict=True):
            raw = np.ascontiguousarray(data, dtype=dtype).view(np.uint8).reshape(-1)
            view[offset:offset + raw.size] = raw


def write_metrics_json(metrics: dict, path: str | Path, extra: dict | None = None, overwrite: bool = False) -> Path:
    """Write ``metrics`` (and ``extra`` fields) as strict JSON to ``path``, atomically: a non-finite
    metric is null, its status in ``metrics_status`` (``auvctl.core.strict_json.with_status``); an
    existing file is kept (``OutputError``) unless ``overwrite``."""

    def write(tmp: str) -> None:
        with open(tmp, "w") as fh:
            fh.write(dumps({**(extra or {}), **with_status(metrics)}, indent=2))
            fh.write("\n")

    return atomic_write(Path(path), write, overwrite)


def metrics_path(log_path: str | Path) -> Path:
    """Where the metrics JSON of the log at ``log_path`` goes: beside it, ``NAME.metrics.json``."""
    log_path = Path(log_path)
    return log_path.with_name(log_path.stem + ".metrics.json")


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


TEXT_ATTRS = ("format_version", "scenario_name", "scenario", "controller", "integrator", "status", "reason", "message")


def _attr_text(f, path: Path, name: str) -> str:
    """The root attribute ``name`` as text (a ``LogError`` naming it when it is missing or not text)."""
    if name not in f.attrs:
        raise LogError(f"{path}: not a complete auvctl log: no attribute '{name}'")
    value = f.attrs[name]
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if not isinstance(value, (str, bytes)):
        raise LogError(f"{path}: attribute '{name}' must be text, not {type(value).__name__}")
    try:
        return _text(value)
    except UnicodeDecodeError:
        raise LogError(f"{path}: attribute '{name}' is not UTF-8 text") from None


def _attr_object(f, path: Path, name: str) -> dict:
    """The root attribute ``name``: a JSON object (non-finite numbers accepted, as older logs wrote them)."""
    try:
        value = loads(_attr_text(f, path, name), nonfinite=True)
    except ValueError as exc:  # JSONDecodeError, JsonRefused
        raise LogError(f"{path}: attribute '{name}' is not JSON ({exc})") from None
    if not isinstance(value, dict):
        raise LogError(f"{path}: attribute '{name}' must be a JSON object, not {type(value).__name__}")
    return value


def _samples(path: Path, where: str, item, n: int | None) -> np.ndarray:
    """The 1-D numeric (or boolean) samples of the dataset ``item``, ``n`` of them when given."""
    import h5py

    if not isinstance(item, h5py.Dataset):
        raise LogError(f"{path}: '{where}' must be a dataset of samples, not a {type(item).__name__}")
    if item.dtype.kind not in "biuf":
        raise LogError(f"{path}: dataset '{where}' must hold numbers, not {item.dtype}")
    if item.ndim != 1:
        raise LogError(f"{path}: dataset '{where}' must be 1-D (one value per sample), not of shape {item.shape}")
    if n is not None and item.shape[0] != n:
        raise LogError(f"{path}: dataset '{where}' has {item.shape[0]} samples, but time has {n}")
    return item[()]


def read_log(path: str | Path) -> SimulationResult:
    """Read an auvctl HDF5 log back into a ``SimulationResult``: only a regular file is opened, and the
    log's own claims (its links, the sizes its datasets declare, its time axis, its status and reason)
    are checked before its samples are read (``check_claims``)."""
    import h5py

    path = Path(path)
    problem = regular_input(path, "log")
    if problem is not None:
        raise LogError(f"{path}: {problem}")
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
    """``read_log`` on an open file: check the format version, then read and check every group:
    each signal a 1-D numeric dataset with one value per sample of ``time`` (``LogError`` naming it)."""
    import h5py

    if "format_version" not in f.attrs or "time" not in f.keys():
        raise LogError(f"{path}: not an auvctl log (no format_version attribute)")
    text = {name: _attr_text(f, path, name) for name in TEXT_ATTRS}
    check_claims(f, path, text)
    version = text["format_version"]
    if version.split(".")[0] != FORMAT_VERSION.split(".")[0]:
        raise LogError(
            f"{path}: log format {version} is not readable by this auvctl (reads format {FORMAT_VERSION})"
        )
    time = _samples(path, "time", f["time"], None)
    if not (np.all(np.isfinite(time)) and np.all(np.diff(time) > 0)):
        raise LogError(f"{path}: dataset 'time' must be finite and strictly increasing; it is not")
    signals: dict[str, dict[str, np.ndarray]] = {}
    units: dict[str, dict[str, str]] = {}
    for group in f:
        if isinstance(f[group], h5py.Group):
            names = [name for name in f[group] if name != "time"]  # the time coordinate, not a signal
            signals[group] = {name: _samples(path, f"{group}/{name}", f[group][name], len(time)) for name in names}
            units[group] = {name: _text(f[group][name].attrs.get("units", "")) for name in names}
    try:
        failure_time = float(f.attrs.get("failure_time", np.nan))
    except (TypeError, ValueError):
        raise LogError(f"{path}: attribute 'failure_time' must be a number") from None
    if text["status"] == Status.SUCCESS and not np.isnan(failure_time):
        raise LogError(f"{path}: status 'success' with a failure_time ({failure_time:g} s) contradict each other")
    try:
        status = Status(text["status"])
        reason: Reason | Literal[""] = Reason(text["reason"]) if text["reason"] else ""
    except ValueError as exc:
        raise LogError(f"{path}: attribute 'status' or 'reason': {exc}") from None
    return SimulationResult(
        time=time,
        signals=signals,
        units=units,
        scenario_name=text["scenario_name"],
        scenario_yaml=text["scenario"],
        controller=_attr_object(f, path, "controller"),
        status=status,
        reason=reason,
        message=text["message"],
        failure_time=None if np.isnan(failure_time) else failure_time,
        stats=_attr_object(f, path, "integrator"),
    )


STATUS_REASONS = {  # the reasons a status may have: a log that claims otherwise contradicts itself
    Status.SUCCESS: {""},
    Status.INTERRUPTED: {str(Reason.INTERRUPTED)},
    Status.FAILED: {str(r) for r in Reason} - {str(Reason.INTERRUPTED)},
}


def check_claims(f, path: Path, text: dict[str, str]) -> None:
    """What a log says about itself, checked before any sample is read (``LogError`` naming the claim):
    no link out of the file (external or soft links, external or virtual storage: a log is one file), every
    dataset's declared samples actually stored (a 157 kB file may declare 1e8 unwritten ones), all of them
    together within this machine's memory, and a status that its reason agrees with."""
    import h5py

    datasets = []
    for name in f.keys():
        link = f.get(name, getlink=True)
        if not isinstance(link, h5py.HardLink):
            raise LogError(f"{path}: '{name}' is a {type(link).__name__}; a log links to no other file or place")
        item = f[name]
        if isinstance(item, h5py.Group):
            for sub in item.keys():
                if not isinstance(item.get(sub, getlink=True), h5py.HardLink):
                    raise LogError(f"{path}: '{name}/{sub}' is a link; a log links to no other file or place")
                if isinstance(item[sub], h5py.Dataset):
                    datasets.append((f"{name}/{sub}", item[sub]))
        elif isinstance(item, h5py.Dataset):
            datasets.append((name, item))
    declared = 0
    for where, ds in datasets:
        if ds.external or ds.is_virtual:
            raise LogError(f"{path}: dataset '{where}' keeps its samples outside the file; a log is one file")
        nbytes = ds.size * ds.dtype.itemsize
        declared += nbytes
        if nbytes and ds.chunks is None and ds.id.get_storage_size() < nbytes:
            raise LogError(f"{path}: dataset '{where}' declares {ds.size} samples but stores "
                           f"{ds.id.get_storage_size() // max(ds.dtype.itemsize, 1)}")
        if nbytes and ds.chunks is not None:
            chunks = math.prod(math.ceil(n / c) for n, c in zip(ds.shape, ds.chunks, strict=True))
            if ds.id.get_num_chunks() < chunks:
                raise LogError(f"{path}: dataset '{where}' declares {ds.size} samples but stores only "
                               f"{ds.id.get_num_chunks()} of their {chunks} chunks")
    problem = memory_problem(declared, "its samples")
    if problem is not None:
        raise LogError(f"{path}: {problem}")
    status, reason = text["status"], text["reason"]
    allowed = STATUS_REASONS.get(Status(status)) if status in set(Status) else None
    if allowed is not None and reason not in allowed:
        raise LogError(f"{path}: status '{status}' with reason '{reason}' contradict each other")


def read_stored_metrics(path: str | Path) -> dict:
    """The metrics stored in the log's attributes when it was written (non-finite ones as null)."""
    import h5py

    path = Path(path)
    problem = regular_input(path, "log")
    if problem is not None:
        raise LogError(f"{path}: {problem}")
    try:
        with h5py.File(path, "r") as f:
            if "metrics" not in f.attrs:
                return {}
            metrics = _attr_object(f, path, "metrics")
    except FileNotFoundError:
        raise LogError(f"{path}: no such file") from None
    except OSError:
        raise LogError(f"{path}: not an HDF5 file, or a truncated or damaged one") from None
    return metrics
