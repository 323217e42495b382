"""User-facing errors: each carries the message the CLI prints, in one line, with a hint where one helps."""

from __future__ import annotations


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
        text = f"{where}: {key_path}: {message}" if key_path else f"{where}: {message}"
        super().__init__(text, hint)


class ScenarioErrors(AuvctlError):
    """Several problems found in one scenario; printed one per line."""

    def __init__(self, errors: list[ScenarioError]) -> None:
        self.errors = errors
        super().__init__("\n".join(str(e) for e in errors))


class LogError(AuvctlError):
    """A log file that cannot be read as an auvctl log."""


class OutputError(AuvctlError):
    """An output file that cannot be written: a missing or read-only folder, an existing file, a full disk."""
