"""Atomic file writes: a file appears at its final path complete or not at all.

A file is written to a temporary name beside its final path (same file system), fsynced and renamed
into place. The temporary name ``.NAME.PID.RANDOM.auvctl-tmp`` records its writer's process id, so
the temporaries of killed processes are recognised and removed by the next write in that folder.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from auvctl.core.errors import OutputError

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
        raise OutputError(f"{path}: exists; not overwritten",
                          hint="pass --force to overwrite it, or choose another --out")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=TMP_SUFFIX, dir=folder)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write in {folder}: {exc.strerror}") from None
    os.close(fd)
    os.unlink(probe)
    return path


def atomic_write(path: Path, write: Callable[[str], None], overwrite: bool) -> Path:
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


def atomic_write_text(path: Path, text: str, overwrite: bool) -> Path:
    """``atomic_write`` of a UTF-8 text file."""

    def write(tmp: str) -> None:
        Path(tmp).write_text(text, encoding="utf-8")

    return atomic_write(path, write, overwrite)
