"""JSON lines files (a sweep's manifest, a tune's history): one JSON object per line, each appended
and fsynced on its own, so that a finished run's line survives a crash of the driver.

A driver killed mid-write leaves a torn last line: ``end_torn_line`` closes it before new lines are
appended, and ``read_objects`` skips it when reading.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from auvctl.core.errors import AuvctlError


def _jsonable(value: Any) -> Any:
    """numpy scalars as Python numbers (``json.dumps``'s ``default``)."""
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON-serialisable")


def append_line(path: Path, row: dict) -> None:
    """Append ``row`` as one JSON line (NaN and infinities refused) and fsync it."""
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(row, allow_nan=False, default=_jsonable) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def end_torn_line(path: Path) -> None:
    """End a torn last line (a driver killed mid-write) so that the next appended line does not join it."""
    if path.exists() and path.stat().st_size:
        with open(path, "rb+") as fh:
            fh.seek(-1, os.SEEK_END)
            if fh.read(1) != b"\n":
                fh.write(b"\n")


def read_objects(path: Path) -> list[tuple[int, dict]]:
    """Every line of ``path`` that parses as a JSON object, with its 1-based line number.

    Other lines (torn, blank, not an object) are skipped. ``FileNotFoundError`` propagates, for the
    caller to say what is missing; any other ``OSError`` is an ``AuvctlError``.
    """
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise AuvctlError(f"cannot read {path}: {exc.strerror}") from None
    out = []
    for number, line in enumerate(text.splitlines(), start=1):
        try:
            obj = json.loads(line)
        except ValueError:
            continue
        if isinstance(obj, dict):
            out.append((number, obj))
    return out


def line_error(path: Path, line: int, problem: str) -> AuvctlError:
    """An error located at ``FILE:LINE`` of a JSON lines file."""
    return AuvctlError(f"{path}:{line}: {problem}")
