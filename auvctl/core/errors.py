"""User-facing errors: each carries the message the CLI prints, in one line, with a hint where one helps;
and how user text is shown in messages (control characters escaped, quoted content capped)."""

from __future__ import annotations

import difflib
import errno
import re

# What a terminal would act on instead of showing: C0 controls but the newline, DEL, C1 controls,
# the bidirectional marks, embeddings, overrides and isolates, and the Unicode line separators.
CONTROL = re.compile("[\x00-\x09\x0b-\x1f\x7f-\x9f\u061c\u200e\u200f\u2028\u2029\u202a-\u202e\u2066-\u2069]")
SHOWN_LIMIT = 80  # characters of user content (a value, a key, a line) quoted in a message


def visible(char: str) -> str:
    """A character as a visible escape: ``\\x1b``, ``\\u202e``."""
    code = ord(char)
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def printable(text: str) -> str:
    """``text`` with every control character but the newline as a visible escape: safe to print on a
    terminal (no retitling, clearing or reordering), lines kept."""
    return CONTROL.sub(lambda m: visible(m.group()), text)


def shown(text: object, limit: int = SHOWN_LIMIT) -> str:
    """User content quoted in a message: on one line (newlines escaped too), control characters
    escaped, at most ``limit`` characters then '...'."""
    text = str(text)
    cut = printable(text[:limit]).replace("\n", "\\x0a")
    return cut if len(text) <= limit else cut + "..."


class AuvctlError(Exception):
    """Base for errors caused by user input; the CLI prints them without a traceback."""

    def __init__(self, message: str, hint: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.hint = hint

    def __str__(self) -> str:
        return self.message if self.hint is None else f"{self.message} (hint: {self.hint})"


class ScenarioError(AuvctlError):
    """A scenario that cannot be read or is invalid: ``FILE:LINE:COLUMN: key.path: message``."""

    def __init__(
        self, file: str, message: str, *, line: int | None = None, column: int | None = None,
        key_path: str | None = None, hint: str | None = None,
    ) -> None:
        self.file = file
        self.line = line
        self.column = column
        self.key_path = key_path
        where = file
        if line is not None:
            where += f":{line}"
            if column is not None:
                where += f":{column}"
        text = f"{where}: {shown(key_path)}: {message}" if key_path else f"{where}: {message}"  # keys are user text
        super().__init__(text, hint)


class ScenarioErrors(AuvctlError):
    """Several problems found in one scenario; printed one per line."""

    def __init__(self, errors: list[ScenarioError]) -> None:
        self.errors = errors
        super().__init__("\n".join(str(e) for e in errors))


class LocatedError(ValueError):
    """A model-level check that knows which key it is about: raised in a validator, located in the
    file by ``auvctl.config.errors.validation_errors``."""

    def __init__(self, loc: tuple, message: str) -> None:
        super().__init__(message)
        self.loc = loc
        self.message = message


class LogError(AuvctlError):
    """A log file that cannot be read as an auvctl log."""


class OutputError(AuvctlError):
    """An output file that cannot be written: a missing or read-only folder, an existing file, a full disk."""


class StorageError(OutputError):
    """An output that could not grow: a full disk, a file-size limit, a quota, a failing device (the
    ``STORAGE_ERRNOS``). Not the user's input and not a bug: the CLI exits with its own code (74)."""


STORAGE_ERRNOS = frozenset({errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EIO})  # where writing ran out of room


def write_error(path: object, exc: OSError, doing: str = "writing failed") -> OutputError:
    """The one-line error of a failed write to ``path``: a ``StorageError`` when the disk (or a limit)
    ran out of room, else an ``OutputError``."""
    kind = StorageError if exc.errno in STORAGE_ERRNOS else OutputError
    return kind(f"{path}: {doing}: {exc.strerror or exc}")


def did_you_mean(name: str, candidates: list[str]) -> str:
    """``; did you mean 'radius'?`` for the candidate closest to a mistyped ``name``, or '': the one
    suggestion of every unknown key, metric, controller and vehicle."""
    close = difflib.get_close_matches(name, candidates, n=1)
    return f"; did you mean '{close[0]}'?" if close else ""
