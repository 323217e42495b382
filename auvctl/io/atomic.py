"""Atomic file writes: a file appears at its final path complete or not at all, and only ever
replaces a regular file. Every writer of auvctl's outputs (logs, metrics files, figures, study
folders' files) goes through here.

A file is written to a temporary name beside its final path (same file system), fsynced and renamed
into place (a large image, a log's, written past the page cache by ``write_unbuffered``). The
temporary name ``.NAME.PID.RANDOM.auvctl-tmp`` records its writer's process id, so
the temporaries of killed processes are recognised and removed by a process's first write in that folder.

The temporary is fsynced before the rename, so the rename only ever exposes complete contents; the
folder is not fsynced after it (one fsync a file, not two): a crash just after a write may lose the
new name (the file is then absent, or the one it replaced is still there), never leave part of a file,
and a journalling file system (ext4, XFS) commits the rename with the next fsync in it, such as a
study's manifest line written after its log.

An output path names a regular file, or nothing yet: anything else there (a folder, a FIFO, a
device such as ``/dev/null``, a socket, a dangling symbolic link) is refused (``OutputError``),
``--force`` or not, by ``check_output`` before any work and again by the final rename. A symbolic
link to a regular file is followed: the file it points to is the one replaced.
"""

from __future__ import annotations

import errno
import mmap
import os
import stat
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path

from auvctl.core.errors import OutputError, write_error
from auvctl.core.files import check_not_input

TMP_SUFFIX = ".auvctl-tmp"  # ".NAME.PID.RANDOM.auvctl-tmp": a file being written, beside its final path


def pid_alive(pid: int) -> bool:
    """Whether a process with id ``pid`` exists (on this machine)."""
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
    with os.scandir(folder) as entries:  # names only: cheaper than Path.glob's per-entry objects and matching
        names = [e.name for e in entries if e.name.startswith(".") and e.name.endswith(TMP_SUFFIX)]
    for name in sorted(names):
        parts = name[: -len(TMP_SUFFIX)].rsplit(".", 2)
        if len(parts) == 3 and parts[1].isdigit() and not pid_alive(int(parts[1])):
            tmp = Path(folder) / name
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed


_CLEANED: set[tuple[int, str]] = set()  # (process id, folder): folders this process has cleaned already


def clean_once(folder: Path) -> None:
    """``clean_stale_temporaries(folder)`` the first time this process (a forked worker: its own) writes there:
    a sweep's thousands of logs in one folder would otherwise list it once per log (quadratic)."""
    key = (os.getpid(), str(folder))
    if key not in _CLEANED:
        clean_stale_temporaries(folder)
        _CLEANED.add(key)


def what_is_there(path: Path) -> str | None:
    """None when nothing is at ``path`` or it is a regular file (through symbolic links); otherwise
    what it is ("a folder", "a FIFO", "a device", ...), for an ``OutputError``."""
    try:
        mode = os.stat(path).st_mode  # follows symbolic links
    except (FileNotFoundError, NotADirectoryError):  # nothing there (a missing folder is check_folder's)
        return "a dangling symbolic link" if os.path.islink(path) else None
    except OSError as exc:  # a loop of links, a path through a file, no permission
        return f"not reachable ({exc.strerror})"
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_target(path: str | Path, overwrite: bool = False) -> Path:
    """Check that ``path`` names a regular file (replaced only with ``overwrite``) or nothing yet;
    ``OutputError`` otherwise, and when it is one of the command's inputs (``check_not_input``). No file
    is created: see ``check_output`` for the folder's check."""
    path = Path(path)
    check_not_input(path)
    there = what_is_there(path)
    if there == "a folder":
        raise OutputError(f"{path}: is a folder; give a file name", hint="choose another --out")
    if there is not None:
        raise OutputError(f"{path}: is {there}; only a regular file is ever written or replaced",
                          hint="choose another --out")
    if path.exists() and not overwrite:
        raise OutputError(f"{path}: exists; not overwritten",
                          hint="pass --force to overwrite it, or choose another --out")
    return path


def check_folder(folder: str | Path, output: str | Path | None = None) -> Path:
    """Check that ``folder`` exists, is a folder and takes new files (a probe file is created and
    removed); ``OutputError`` otherwise, about ``output`` (a file to be written there) when given."""
    folder = Path(folder)
    about = output if output is not None else folder
    if not folder.exists():
        raise OutputError(f"{about}: the folder {folder} does not exist")
    if not folder.is_dir():
        raise OutputError(f"{about}: {folder} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".probe.{os.getpid()}.", suffix=TMP_SUFFIX, dir=folder)
    except OSError as exc:
        raise OutputError(f"{about}: cannot write in {folder}: {exc.strerror}") from None
    os.close(fd)
    os.unlink(probe)
    return folder


def check_folder_target(folder: str | Path) -> Path:
    """Check that ``folder`` is a folder or nothing yet; ``OutputError`` naming what is there instead."""
    folder = Path(folder)
    there = what_is_there(folder)
    if there is None and folder.exists():
        there = "a file"
    if there not in (None, "a folder"):
        raise OutputError(f"{folder}: is {there}, not a folder", hint="choose another --out")
    return folder


def make_folder(folder: str | Path) -> Path:
    """Create ``folder`` (and its parents) unless it is one already; ``OutputError`` when something
    else is in its place or it cannot be created."""
    folder = check_folder_target(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the folder {folder}: {exc.strerror}") from None
    return folder


def check_output(path: str | Path, overwrite: bool = False) -> Path:
    """Check before a run that ``path`` can be written: it names a regular file (replaced only with
    ``overwrite``) or nothing yet, and the folder of the file it names exists and takes files.
    Raises ``OutputError``."""
    path = check_target(path, overwrite)
    check_folder(final_path(path).parent, path)
    return path


def final_path(path: Path) -> Path:
    """The file ``path`` names: itself, or the file a symbolic link (chain) there points to."""
    return Path(os.path.realpath(path)) if os.path.islink(path) else path


def _place(tmp: str, path: Path, overwrite: bool) -> None:
    """Move the complete temporary ``tmp`` to ``path``, replacing only a regular file, and only with ``overwrite``.

    ``os.link`` creates ``path`` only if nothing is there, atomically (like ``O_EXCL``): the usual case
    neither races nor clobbers. When something is there, ``os.lstat`` must show a regular file (not a
    FIFO, device or link that appeared since ``check_output``) before ``os.replace`` swaps it; the
    microseconds between the two are the one window left, as POSIX has no conditional rename. On a file
    system without hard links, the same ``lstat`` check guards ``os.replace``.
    """
    try:
        os.link(tmp, path)
    except FileExistsError:
        pass
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EMLINK):
            raise
    else:
        os.unlink(tmp)
        return
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        mode = None
    if mode is not None and not stat.S_ISREG(mode):
        raise OutputError(f"{path}: {what_is_there(path) or 'a symbolic link'} appeared there while writing; "
                          "not replaced")
    if mode is not None and not overwrite:
        raise FileExistsError(path)
    os.replace(tmp, path)


def atomic_write(path: Path, write: Callable[[str], None], overwrite: bool) -> Path:
    """Write ``path`` through ``write(tmp)`` to a temporary file beside it (same file system), fsync
    it and rename it into place, so that the final path only ever holds a complete file.

    Without ``overwrite`` an existing file is kept. Only a regular file is ever replaced (a symbolic
    link to one is followed; anything else is refused, see the module's docstring). Any OSError
    becomes an ``OutputError``; nothing is left at the final path.
    """
    check_target(path, overwrite=True)  # what is there, whatever ``overwrite``: FileExistsError below says that
    target = final_path(path)
    try:
        clean_once(target.parent)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.{os.getpid()}.", suffix=TMP_SUFFIX, dir=target.parent)
    except OSError as exc:
        raise write_error(path, exc, f"cannot write in {target.parent}") from None
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # mkstemp makes 0600; a log should get the usual permissions
        os.close(fd)
        write(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        _place(tmp, target, overwrite)  # no fsync of the folder: see the module's docstring
    except FileExistsError:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"{path}: exists; not overwritten", hint="pass --force to overwrite it") from None
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise write_error(path, exc) from None  # a StorageError when the disk or a limit ran out
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


O_DIRECT = getattr(os, "O_DIRECT", 0)  # Linux's unbuffered writes; 0 where the platform has none
DIRECT_ALIGN = 4096  # [bytes] O_DIRECT's alignment of buffer, offset and length (a multiple of 512-byte sectors)
DIRECT_MAX = 256 * 1024 * 1024  # [bytes] larger files are written plainly: the buffer is kept while the process lives
_direct: list[mmap.mmap] = []  # this process's aligned buffer, made at its first unbuffered write
_direct_lock = threading.Lock()


def _forked() -> None:
    """In a forked child: a buffer and a lock of its own (the parent's lock may have been held at the fork)."""
    global _direct_lock
    _direct_lock = threading.Lock()
    _direct.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forked)


def write_unbuffered(tmp: str, data: bytes | bytearray) -> None:
    """Write ``data`` to the new, empty file ``tmp`` past the page cache (``O_DIRECT``, from an aligned buffer
    this process keeps), where the file system takes it, else plainly. A study's logs are megabytes written once:
    copied into fresh cache pages they cost 13-18 ms of CPU per 4.4 MB on the 2-core VM, unbuffered 1-2 ms (and
    a third of the wall time). The caller still fsyncs (``atomic_write``): the data is on the device, its size
    and extents are not yet."""
    size = len(data)
    padded = -(-size // DIRECT_ALIGN) * DIRECT_ALIGN
    try:
        fd = os.open(tmp, os.O_WRONLY | O_DIRECT) if O_DIRECT and 0 < size <= DIRECT_MAX else -1
    except OSError as exc:  # a file system without O_DIRECT (tmpfs, some network ones): EINVAL
        if exc.errno != errno.EINVAL:
            raise
        fd = -1
    if fd < 0:
        with open(tmp, "wb") as fh:
            fh.write(data)
        return
    try:
        with _direct_lock:
            if not _direct or len(_direct[0]) < padded:
                for old in _direct:
                    old.close()
                _direct[:] = [mmap.mmap(-1, padded, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)]
            buffer = _direct[0]
            buffer[:size] = data
            buffer[size:padded] = bytes(padded - size)  # the tail past the data: cut off below
            try:
                written = os.write(fd, memoryview(buffer)[:padded])
            except OSError as exc:
                if exc.errno != errno.EINVAL:  # a full disk and the like: the caller's error
                    raise
                written = 0  # an alignment this device refuses: written plainly below
        if written < size:  # a short or refused unbuffered write: the rest through the page cache
            with open(tmp, "r+b") as fh:
                fh.seek(written)
                fh.write(memoryview(data)[written:])
        os.ftruncate(fd, size)
    finally:
        os.close(fd)


def atomic_write_text(path: Path, text: str, overwrite: bool) -> Path:
    """``atomic_write`` of a UTF-8 text file."""

    def write(tmp: str) -> None:
        Path(tmp).write_text(text, encoding="utf-8")

    return atomic_write(path, write, overwrite)
