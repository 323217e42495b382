"""The one console of the command line: data on stdout, errors, warnings and progress on stderr.

Exit codes, the same on every command: 0 success; 1 a threshold or regression check failed;
2 usage or input error; 3 a simulation failed (or its log could not be written); 130 interrupted
(SIGINT), 143 terminated (SIGTERM).
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from types import FrameType
from typing import Any, NoReturn

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table
from rich.text import Text

from auvctl.analysis import render
from auvctl.analysis.render import Cell, Role
from auvctl.core.errors import AuvctlError

EXIT_OK, EXIT_CHECK_FAILED, EXIT_USAGE, EXIT_SIM_FAILED, EXIT_INTERRUPTED, EXIT_TERMINATED = 0, 1, 2, 3, 130, 143

out = Console()  # stdout; rich finds the current sys.stdout at each print
err = Console(stderr=True)
WIDE = 200  # table width when stdout is not a terminal (files, pipes, CI logs): no wrapping at 80
COUNT = "m/n"  # a progress column showing completed/total (rich's MofNCompleteColumn)
STYLES = {Role.GOOD: "green", Role.BAD: "red", Role.NOTE: "dim"}  # the colour of each role in a table cell


@dataclass
class Session:
    """What the top-level options set for the command that follows (``--debug``)."""

    debug: bool = False


session = Session()


def print_error(exc: AuvctlError) -> None:
    """Print a user error on stderr, one message per line."""
    for line in str(exc).splitlines():  # escaped: a message may quote '[...]' from the user's file
        err.print(f"[bold red]error:[/] {escape(line)}", highlight=False, markup=True, soft_wrap=True)


def fail(exc: AuvctlError) -> NoReturn:
    """Print a user error (one message per line) and exit 2 (with --debug: raise it)."""
    if session.debug:
        raise exc
    print_error(exc)
    raise typer.Exit(EXIT_USAGE)


def rich_cell(cell: Cell) -> str | Text:
    """A rendered cell for Rich: text as it is (Rich markup), styled parts in their role's colour."""
    if isinstance(cell, str):
        return cell
    return Text.assemble(*(part if isinstance(part, str) else (part.text, STYLES[part.role]) for part in cell))


def print_table(table: render.Table) -> None:
    """Print a table on stdout (its title as a line of its own, not wrapped to the table's width),
    at full width when stdout is not a terminal."""
    console = out if out.is_terminal else Console(width=WIDE)
    if table.title:
        console.print(table.title, highlight=False, soft_wrap=True)
    shown = Table()
    for column in table.columns:
        shown.add_column(column.name, justify="right" if column.right else "left")
    for row in table.rows:
        shown.add_row(*[rich_cell(cell) for cell in row])
    console.print(shown)


def print_lines(text: str) -> None:
    """Print lines of a command's outcome on stdout (Rich markup, not wrapped)."""
    out.print(text, highlight=False, soft_wrap=True)


def print_text(text: str) -> None:
    """Print data (JSON, Markdown, lines) on stdout as it is, with a final newline."""
    typer.echo(text)


def print_json(data: Any) -> None:
    """Print JSON on stdout, indented as every command prints it."""
    typer.echo(render.json_text(data))


def write_text(text: str) -> None:
    """Write text (CSV) on stdout exactly, adding nothing."""
    typer.echo(text, nl=False)


def animate() -> bool:
    """Progress bars only on a terminal stderr, and not with NO_COLOR set."""
    return err.is_terminal and not os.environ.get("NO_COLOR")


@contextmanager
def progress(label: str, *after: str, total: float | None,
             description: str = "") -> Iterator[Callable[..., None] | None]:
    """A transient progress bar on stderr: ``label``, the bar, the ``after`` columns (text templates,
    or ``COUNT``) and the elapsed time. Yields the bar's update (``completed=``, ``total=``,
    ``description=``), or None when ``animate()`` says no bar."""
    if not animate():
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn, TimeElapsedColumn

    columns: list[ProgressColumn] = [TextColumn(label), BarColumn()]
    columns += [MofNCompleteColumn() if text == COUNT else TextColumn(text) for text in after]
    with Progress(*columns, TimeElapsedColumn(), console=err, transient=True) as bar:
        task = bar.add_task(description, total=total)

        def update(**fields: Any) -> None:
            bar.update(task, **fields)

        yield update


class Signals:
    """SIGINT and SIGTERM while simulating: the first asks the run to stop (it ends as interrupted,
    with its log written); a second one exits at once."""

    def __init__(self) -> None:
        self.received: str | None = None
        self.previous: dict[signal.Signals, Any] = {}

    def __enter__(self) -> Signals:
        self.previous = {s: signal.signal(s, self.handle) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc: object) -> None:
        for s, handler in self.previous.items():
            signal.signal(s, handler)

    def handle(self, signum: int, frame: FrameType | None) -> None:
        """Record the first signal; raise KeyboardInterrupt on the second."""
        if self.received is not None:
            raise KeyboardInterrupt
        self.received = signal.Signals(signum).name

    def stop(self) -> str | None:
        """The signal received, if any (polled by the simulation)."""
        return self.received

    def stopped(self) -> bool:
        """Whether a signal was received (polled by sweeps and tunes)."""
        return self.received is not None

    @property
    def exit_code(self) -> int:
        """130 after SIGINT, 143 after SIGTERM."""
        return EXIT_TERMINATED if self.received == "SIGTERM" else EXIT_INTERRUPTED
