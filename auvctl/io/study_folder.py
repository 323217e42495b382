"""The output folders of sweeps and tunes: their file names, defined here once, and their creation.

A sweep folder holds ``SWEEP_SPEC`` (the resolved sweep), ``MANIFEST`` (one JSON line per finished
run) and the logs under ``SWEEP_RUNS``; a tune folder holds ``TUNE_SPEC``, ``HISTORY`` (one JSON
line per evaluated parameter set), ``BEST`` (the best set as an overlay) and ``CONVERGENCE``. The
studies write them; the readers (statistics, reports, folder detection) import these names.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import os
import socket
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from auvctl.core.errors import OutputError
from auvctl.core.strict_json import dumps, loads
from auvctl.io.atomic import atomic_write_text, check_folder_target, check_target, make_folder, pid_alive

SWEEP_SPEC = "sweep.yaml"
MANIFEST = "manifest.jsonl"
SWEEP_RUNS = "runs"
TUNE_SPEC = "tune.yaml"
HISTORY = "history.jsonl"
BEST = "best.yaml"
CONVERGENCE = "convergence.png"
LOCK = "study.lock"  # held by the process running the study (``study_lock``), like git's index.lock
SOURCES = "sources.json"  # the content hash of every input the study was started from (``check_sources``)
SUITE_SPEC = "suite-run.yaml"  # a suite run's folder: what was asked, its manifest, logs and scorecard
SCORECARD = "scorecard.json"


def prepare_study_folder(folder: Path, spec_file: str, spec_yaml: str, resume: bool, what: str, data_file: str,
                         subfolders: tuple[str, ...] = (), files: tuple[str, ...] = (),
                         sources: Mapping[str, str] | None = None) -> None:
    """Create a sweep's or tune's output folder with its resolved definition ``spec_file``, or check
    that ``resume`` continues the same ``what`` there (``OutputError`` otherwise). The folder, its
    ``subfolders`` and the files the study writes there (``spec_file``, ``data_file``, ``files``)
    must be folders and regular files, or not exist yet: nothing else is read, written or replaced.
    ``sources``: the content hash of each input (``content_hash``), recorded at the start and checked by
    every resume (``check_sources``): same path, other content is another study."""
    check_folder_target(folder)
    for sub in subfolders:
        check_folder_target(folder / sub)
    for name in (spec_file, data_file, *files):
        check_target(folder / name, overwrite=True)
    existing = folder / spec_file
    if existing.exists():
        if not resume:
            raise OutputError(f"{folder}: holds a {what} already",
                              hint="pass --resume to continue it, or choose another --out")
        if existing.read_text(encoding="utf-8") != spec_yaml:
            raise OutputError(f"{folder}: holds a different {what} ({spec_file} differs); not resumed",
                              hint=f"resume with the same {what} definition, or choose another --out")
        check_sources(folder, sources or {}, what)
        return
    if (folder / data_file).exists():
        raise OutputError(f"{folder}: holds a {data_file} but no {spec_file}; not overwritten",
                          hint="choose another --out")
    for sub in ("", *subfolders):
        make_folder(folder / sub)
    if sources:
        atomic_write_text(folder / SOURCES, dumps(dict(sources), indent=2) + "\n", overwrite=True)
    atomic_write_text(existing, spec_yaml, overwrite=False)


def content_hash(data: str | bytes | Path) -> str:
    """``sha256:HEX`` of a text, bytes, or a file's bytes: what a study records of each input."""
    raw = data.read_bytes() if isinstance(data, Path) else data.encode("utf-8") if isinstance(data, str) else data
    return "sha256:" + hashlib.sha256(raw).hexdigest()


def check_sources(folder: Path, sources: Mapping[str, str], what: str) -> None:
    """Before a resume: every input's content hash (``sources``: label -> ``content_hash``) must be the one
    ``folder`` recorded when its ``what`` began; an ``OutputError`` naming the input that changed. A
    folder that recorded none (an older auvctl's) records them now. The library function of every resume."""
    path = folder / SOURCES
    if not path.exists():
        if sources:
            atomic_write_text(path, dumps(dict(sources), indent=2) + "\n", overwrite=True)
        return
    try:
        recorded = loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise OutputError(f"{path}: not the record of this {what}'s inputs ({exc}); not resumed") from None
    if not isinstance(recorded, dict):
        raise OutputError(f"{path}: not the record of this {what}'s inputs; not resumed")
    for label in [*recorded, *(label for label in sources if label not in recorded)]:
        then, now = recorded.get(label), sources.get(label)
        if then != now:
            change = ("is new" if then is None else "is gone" if now is None
                      else f"changed since the {what} began ({str(then)[7:19]}... then, {str(now)[7:19]}... now)")
            raise OutputError(f"{folder}: its input {label} {change}; not resumed",
                              hint=f"restore it, or run the changed {what} into another --out")


def process_start(pid: int) -> str | None:
    """When process ``pid`` started (Linux: clock ticks since boot, from /proc), to tell it from a later
    process given the same id; None where unknown."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[19].decode()
    except (OSError, IndexError):
        return None


def lock_holder(path: Path) -> dict | None:
    """The holder a lock file names (pid, host, start, since, command), or None when it names none (torn)."""
    try:
        holder = loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return holder if isinstance(holder, dict) and isinstance(holder.get("pid"), int) else None


def stale(holder: dict | None, path: Path) -> bool:
    """Whether a lock's holder is gone: on this host, its process no longer exists (or is another one by
    now, started later under the same id); a lock naming no holder is stale after a few seconds."""
    if holder is None:
        try:
            return time.time() - path.stat().st_mtime > 5.0
        except OSError:
            return True
    if holder.get("host") != socket.gethostname():
        return False  # another machine's process: cannot be checked from here
    pid = holder["pid"]
    return not pid_alive(pid) or (holder.get("start") is not None and process_start(pid) != holder["start"])


def acquire_lock(folder: Path) -> bool:
    """Take ``folder``'s study lock for this process (``O_EXCL``: one taker wins); True when taken now,
    False when this process holds it already. A stale lock is replaced; a live holder is an
    ``OutputError`` naming it."""
    path = folder / LOCK
    me = {"pid": os.getpid(), "host": socket.gethostname(), "start": process_start(os.getpid()),
          "since": time.strftime("%Y-%m-%d %H:%M:%S %z"), "command": " ".join(sys.argv)[:300]}
    for _ in range(3):
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            holder = lock_holder(path)
            if holder is not None and holder["pid"] == me["pid"] and holder.get("host") == me["host"]:
                return False
            if stale(holder, path):
                path.unlink(missing_ok=True)  # its holder is gone: the lock is taken over
                continue
            who = "an unknown process" if holder is None else (
                f"auvctl process {holder['pid']} on {holder.get('host')} since {holder.get('since')}")
            raise OutputError(f"{folder}: in use by {who} ({path}); not run twice at once",
                              hint=f"wait for it to end; if that process is gone, remove {path}") from None
        except OSError as exc:
            raise OutputError(f"{path}: cannot take the study's lock: {exc.strerror}") from None
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(dumps(me) + "\n")
        return True
    raise OutputError(f"{path}: the study's lock keeps changing hands; not run")


def release_lock(folder: Path) -> None:
    """Give ``folder``'s study lock back, if this process holds it."""
    path = folder / LOCK
    holder = lock_holder(path)
    if holder is not None and holder["pid"] == os.getpid() and holder.get("host") == socket.gethostname():
        path.unlink(missing_ok=True)


F = TypeVar("F", bound=Callable[..., Any])


def study_locked(fn: F) -> F:
    """Run ``fn`` (a study driver with a ``folder`` or ``out_dir`` argument) holding that folder's lock:
    a second process on the same folder is refused with a message naming the holder; a lock whose
    holder died is taken over. The folder (and its missing parents) is created for the lock, and removed
    again if the study left it empty."""
    signature = inspect.signature(fn)

    @functools.wraps(fn)
    def locked(*args: Any, **kwargs: Any) -> Any:
        bound = signature.bind(*args, **kwargs).arguments
        folder = Path(bound["folder"] if "folder" in bound else bound["out_dir"])
        new = [p for p in (folder, *folder.parents) if not os.path.lexists(p)]  # innermost first
        make_folder(folder)
        taken = acquire_lock(folder)
        try:
            return fn(*args, **kwargs)
        finally:
            if taken:
                release_lock(folder)
            for path in new:  # the folders made for the lock that the study left empty go again
                try:
                    path.rmdir()
                except OSError:
                    break
    return locked  # type: ignore[return-value]
