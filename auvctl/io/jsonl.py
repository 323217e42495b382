"""JSON lines files (a sweep's manifest, a tune's history): one JSON object per line, each appended
and fsynced on its own, so that a finished run's line survives a crash of the driver.

A driver killed mid-write leaves a torn last line: ``end_torn_line`` closes it before new lines are
appended, and ``read_objects`` skips it when reading. Lines are strict JSON (``auvctl.core.strict_json``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from auvctl.core.errors import AuvctlError, write_error
from auvctl.core.files import regular_input
from auvctl.core.strict_json import JsonRefused, dumps, loads


def append_line(path: Path, row: dict) -> None:
    """Append ``row`` as one JSON line (NaN and infinities refused: a ``ValueError``) and fsync it."""
    append_lines(path, [row])


def append_lines(path: Path, rows: list[dict]) -> None:
    """Append ``rows`` as JSON lines in one write and one fsync (a batch's rows together); a row with NaN
    or an infinity is a ``ValueError`` before anything is written. A file that cannot grow (a full disk,
    a file-size limit) is cut back to its lines before this call and a ``StorageError`` names it: every
    line written before is kept, none is torn."""
    text = "".join(dumps(row, refuse_nonfinite=True) + "\n" for row in rows)  # before opening: touches no file
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    except OSError as exc:
        raise write_error(path, exc, "cannot be appended to") from None
    try:
        size = os.fstat(fd).st_size
        data = memoryview(text.encode("utf-8"))
        while data:  # a write may take part of the data (at a file-size limit): the rest goes on, or fails
            data = data[os.write(fd, data):]
        os.fsync(fd)
    except OSError as exc:
        try:
            os.ftruncate(fd, size)  # the part of the rows that got in: no torn line is left
        except OSError:
            pass
        raise write_error(path, exc, "cannot grow (what was written before is kept)") from None
    finally:
        os.close(fd)


def end_torn_line(path: Path) -> None:
    """End a torn last line (a driver killed mid-write) so that the next appended line does not join it."""
    if path.exists() and path.stat().st_size:
        with open(path, "rb+") as fh:
            fh.seek(-1, os.SEEK_END)
            if fh.read(1) != b"\n":
                fh.write(b"\n")


def read_objects(path: Path) -> list[tuple[int, dict]]:
    """Every JSON object line of ``path``, with its 1-based line number.

    Blank lines and lines that do not parse (torn) are skipped; a line that parses but is not an
    object, or holds what strict JSON refuses (NaN, nesting deeper than ``MAX_DEPTH``, ...), is an
    ``AuvctlError`` at FILE:LINE. ``FileNotFoundError`` propagates, for the caller to say what is
    missing; any other ``OSError``, or a path that is not a regular file (a FIFO would block the
    read), is an ``AuvctlError``.
    """
    problem = regular_input(path, "JSON lines file")
    if problem is not None:
        raise AuvctlError(f"cannot read {path}: {problem}")
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise AuvctlError(f"cannot read {path}: {exc.strerror}") from None
    out = []
    for number, line in enumerate(text.split("\n"), start=1):  # only "\n" ends a line (not U+2028, ...)
        try:
            obj = loads(line)
        except JsonRefused as exc:
            raise line_error(path, number, str(exc)) from None
        except json.JSONDecodeError:
            continue  # torn (or blank)
        if not isinstance(obj, dict):
            raise line_error(path, number, f"a line must be a JSON object, not {type(obj).__name__}")
        out.append((number, obj))
    return out


def line_error(path: Path, line: int, problem: str) -> AuvctlError:
    """An error located at ``FILE:LINE`` of a JSON lines file."""
    return AuvctlError(f"{path}:{line}: {problem}")
