"""The files a command reads: only regular files are opened, and no output of the command is one of them.

``regular_input`` is the one check every reader makes before it opens a file (scenario, sweep, tune,
overlay, baseline, log, manifest, history): a FIFO without a writer would block the read forever, a
device may never end, a folder is no file (``read_input``, the reader of the text inputs, makes it and
reads them, bounded). It also notes the file as an input of the command being run
(``track_inputs``, started by the command line for each command), and every writer's check
(``auvctl.io.atomic.check_target``) refuses to write over a noted input: the same file by device and
inode, whatever path, symbolic link or hard link names it. Like ``cp a a``: a command never replaces
what it reads. The library alone notes nothing (a notebook may rewrite the log it read).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from auvctl.core.errors import OutputError, ScenarioError

KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
         (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))
MAX_SCENARIO_BYTES = 1_000_000  # the largest input file read_input reads by default (scenario, sweep, tune, overlay)

_inputs: dict[tuple[int, int], str] | None = None  # (device, inode) -> "the scenario file S.yaml"; None: not noted


def track_inputs(on: bool = True) -> None:
    """Start noting the inputs of one command afresh (``on``), or stop noting them."""
    global _inputs
    _inputs = {} if on else None


def not_regular(path: str | Path) -> str | None:
    """What ``path`` is when it is not a regular file (through symbolic links): "a FIFO (named pipe)",
    "a directory", ...; None for a regular file or nothing there (the reader says "no such file")."""
    try:
        mode = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return None
    except (OSError, ValueError):  # a loop of links, no permission, a NUL in the name: the open says why
        return None
    if stat.S_ISREG(mode):
        return None
    return next((word for test, word in KINDS if test(mode)), "a special file")


def regular_input(path: str | Path, what: str) -> str | None:
    """Before a reader opens ``path`` (a ``what``: "log", "baseline file"): the problem when it is not a
    regular file (for the reader's own error), else None, the file noted as an input of the command."""
    kind = not_regular(path)
    if kind == "a directory":
        return f"is a directory, not a {what}"
    if kind is not None:
        return f"is {kind}, not a regular file; a {what} must be a regular file"
    note_input(path, what)
    return None


def note_input(path: str | Path, what: str) -> None:
    """Note ``path`` (a ``what``) as an input of the command being run, if inputs are noted."""
    if _inputs is None:
        return
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return
    _inputs.setdefault((st.st_dev, st.st_ino), f"the {what} {path}")


def check_not_input(path: str | Path) -> None:
    """``OutputError`` when ``path`` (through links, hard links included) is a file the command reads."""
    if not _inputs:
        return
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return
    source = _inputs.get((st.st_dev, st.st_ino))
    if source is not None:
        raise OutputError(f"{path}: is {source} this command reads; an output never replaces an input",
                          hint="choose another output path")


def read_input(path: str | Path, max_bytes: int = MAX_SCENARIO_BYTES, what: str = "scenario file") -> bytes:
    """The bytes of an input file (scenario, sweep, tune, overlay, baseline): the one place they are read.

    Only a regular file (or a link to one) is opened: a FIFO without a writer would block forever and a
    device may never end, so anything else is refused before it is opened, and again after (``fstat``)
    should the file have been replaced in between. At most ``max_bytes``; every problem is a ``ScenarioError``.
    """
    path = Path(path)
    name = str(path)
    try:
        path.stat()  # nothing there: "no such file" below
        if (problem := regular_input(path, what)) is not None:  # the one input check
            raise ScenarioError(name, problem)
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise ScenarioError(name, f"is no longer a regular file; a {what} must be a regular file")
            raw = fh.read(max_bytes + 1)
    except FileNotFoundError:
        raise ScenarioError(name, "no such file") from None
    except OSError as exc:
        raise ScenarioError(name, f"cannot be read: {exc.strerror or exc}") from None
    except ValueError as exc:  # e.g. a NUL character in the name
        raise ScenarioError(name, f"not a usable file name ({exc})") from None
    if len(raw) > max_bytes:
        raise ScenarioError(name, f"larger than {max_bytes} bytes; not a {what}")
    return raw
