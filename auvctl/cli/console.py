"""The one console of the command line: data on stdout, errors, warnings and progress on stderr.

Everything printed goes through here, under one policy: what is printed is data (paths, keys, units,
messages, values), never Rich markup or emoji (``paper.yaml:100:1:`` and ``[rad/s]`` print as they
are; colours come from styled ``Text`` parts, never from markup strings); control characters are
escaped (``printable``), so that a key, a value or a file name cannot retitle, clear or reorder the
user's terminal; nothing is hard-wrapped when the stream is not a terminal (CI logs stay greppable);
every error line starts with ``error:``.

Exit codes, the same on every command: 0 success; 1 a threshold or regression check failed;
2 usage or input error; 3 a simulation failed (or its log could not be written); 74 an output could
not grow (a full disk, a file-size limit, stdout on a full device: ``StorageError``, one line naming the
file); 70 internal error (a bug: the traceback with --debug); 130 interrupted (SIGINT), 143 terminated
(SIGTERM). A reader of stdout that went away (``| head``, a closed pipe) ends the data, never the
command: its exit code stays the one its work earned (``to_stdout``).
"""

from __future__ import annotations

import errno
import os
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from types import FrameType
from typing import Any, NoReturn

import typer
from rich.cells import cell_len
from rich.console import Console
from rich.table import Table
from rich.text import Text

from auvctl.analysis import render
from auvctl.analysis.render import Cell, Role
from auvctl.core.errors import STORAGE_ERRNOS, AuvctlError, StorageError, printable, write_error

EXIT_OK, EXIT_CHECK_FAILED, EXIT_USAGE, EXIT_SIM_FAILED, EXIT_INTERRUPTED, EXIT_TERMINATED = 0, 1, 2, 3, 130, 143
EXIT_INTERNAL = 70  # EX_SOFTWARE (sysexits.h): an unexpected exception, not the user's input
EXIT_IO = 74  # EX_IOERR (sysexits.h): an output could not grow (full disk, file-size limit, full stdout)
STDOUT = "<stdout>"  # how messages name standard output
SIGNAL_EXITS = {"SIGINT": EXIT_INTERRUPTED, "SIGTERM": EXIT_TERMINATED}


class SafeConsole(Console):
    """A Rich console for data: no markup, emoji or highlighting in what it prints, control characters
    escaped (``printable``), and text soft-wrapped (long lines are the terminal's to fold, never cut)."""

    def __init__(self, stderr: bool = False, width: int | None = None) -> None:
        super().__init__(stderr=stderr, width=width, markup=False, emoji=False, highlight=False, soft_wrap=True)

    def print(self, *objects: Any, **options: Any) -> None:
        """``Console.print`` with every text object made printable first."""
        super().print(*(printable(o) if isinstance(o, str) else o for o in objects), **options)

    def on_broken_pipe(self) -> None:
        """The reader went away: this console prints nothing more, and the command goes on to its own exit
        code (Rich would exit 1, the code of a failed check)."""
        self.quiet = True
        if not self.stderr:
            stdout_gone()


out = SafeConsole()  # stdout; rich finds the current sys.stdout at each print
err = SafeConsole(stderr=True)
WIDE = 1_000_000  # the width of tables and help off a terminal (files, pipes, CI logs): wider than any line
COUNT = "m/n"  # a progress column showing completed/total (rich's MofNCompleteColumn)
STYLES = {Role.GOOD: "green", Role.BAD: "red", Role.NOTE: "dim"}  # the colour of each role in a table cell
ERROR, WARNING, NOTE, STOPPED = "bold red", "yellow", "dim", "bold yellow"  # the styles of message prefixes


@dataclass
class Session:
    """What the top-level options set for the command that follows (``--debug``), and a stop
    request that a polled phase received but did not act on (``Signals``), for ``main`` to exit with."""

    debug: bool = False
    pending: str | None = None


session = Session()


def tell(*parts: str | tuple[str, str]) -> None:
    """One diagnostic line on stderr, literally: text parts, and (text, style) parts in colour."""
    err.print(Text.assemble(*(printable(p) if isinstance(p, str) else (printable(p[0]), p[1]) for p in parts)),
              soft_wrap=True)


def error(message: str) -> None:
    """``error: MESSAGE`` on stderr, one line per line of the message."""
    for line in message.split("\n"):
        tell(("error:", ERROR), " ", line)


def warning(message: str) -> None:
    """``warning: MESSAGE`` on stderr."""
    tell(("warning:", WARNING), " ", message)


def note(message: str) -> None:
    """``note: MESSAGE`` on stderr."""
    tell(("note:", NOTE), " ", message)


def print_error(exc: AuvctlError) -> None:
    """Print a user error on stderr, one message per line."""
    error(str(exc))


def exit_code(exc: AuvctlError) -> int:
    """The exit code of an error the library raised: 74 for an output that could not grow, else 2."""
    return EXIT_IO if isinstance(exc, StorageError) else EXIT_USAGE


def fail(exc: AuvctlError) -> NoReturn:
    """Print a user error (one message per line) and exit 2, or 74 for a ``StorageError`` (with --debug: raise it)."""
    if session.debug:
        raise exc
    print_error(exc)
    raise typer.Exit(exit_code(exc))


def stdout_gone() -> None:
    """Point standard output at the null device, so that no later write (nor Python's flush at exit)
    fails again once its reader went away or its device is full."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, sys.stdout.fileno())
        finally:
            os.close(devnull)
    except (OSError, ValueError, AttributeError):  # stdout closed or replaced (no file descriptor)
        pass


@contextmanager
def to_stdout() -> Iterator[None]:
    """Data written to stdout inside the block, flushed at its end: a reader that went away (EPIPE:
    ``| head``, a closed pipe) ends the data, not the command, whose exit code stays the one its work
    earned (a passing gate 0, a failed one 1); stdout out of room (``/dev/full``, a file-size limit) is
    a ``StorageError`` naming it (exit 74). Click would make both exit 1 or 70."""
    try:
        yield
        if sys.stdout is not None:
            sys.stdout.flush()
    except OSError as exc:
        if exc.errno == errno.EPIPE:
            stdout_gone()
            return
        if exc.errno in STORAGE_ERRNOS:
            stdout_gone()
            raise write_error(STDOUT, exc) from None
        raise


def stream_exit(exc: OSError) -> int | None:
    """``main``'s last word on an ``OSError`` no command handled: a write out of room is one line naming
    the file and 74, a reader of stdout gone is the command's own end (None: exit as the command did);
    anything else is not an I/O exit (None too, for ``main`` to treat as a bug)."""
    if exc.errno in STORAGE_ERRNOS:
        stdout_gone()  # it may be stdout; nothing more is written there either way
        error(str(write_error(exc.filename or STDOUT, exc)))
        return EXIT_IO
    return None


def rich_cell(cell: Cell) -> Text:
    """A rendered cell for Rich: text as it is (never markup), styled parts in their role's colour."""
    if isinstance(cell, str):
        return Text(printable(cell))
    return Text.assemble(*(printable(part) if isinstance(part, str) else (printable(part.text), STYLES[part.role])
                           for part in cell))


def print_table(table: render.Table) -> None:
    """Print a table on stdout (its title as a line of its own, not wrapped to the table's width),
    at full width when stdout is not a terminal. On a terminal too narrow for it, the table is split
    into parts that fit, each repeating the leading text columns (``table_parts``), with a note on
    stderr; a cell is folded, never cut to '…'."""
    console = out if out.is_terminal else SafeConsole(width=WIDE)
    if table.title:
        with to_stdout():
            console.print(Text(printable(table.title)))
    parts = table_parts(table, console.width)
    for columns in parts:
        shown = Table()
        for i in columns:
            column = table.columns[i]
            shown.add_column(Text(printable(column.name)), justify="right" if column.right else "left", overflow="fold")
        for row in table.rows:
            shown.add_row(*[rich_cell(row[i]) for i in columns])
        with to_stdout():
            console.print(shown, soft_wrap=False)  # on a terminal, cells wrap to fit its width
    if len(parts) > 1:
        note(f"the table is split into {len(parts)} parts to fit {console.width} columns "
             "(a wider terminal, or --format csv, shows it whole)")


TABLE_FRAME = 3  # characters a column of a Rich table takes beyond its text: a border and a blank each side


def table_parts(table: render.Table, width: int) -> list[list[int]]:
    """The columns of each part of ``table`` when it is printed ``width`` characters wide: all in one
    part when it fits; else its leading text columns (its keys: the first column at least) in every
    part, and as many of the others as fit in each. One part, for Rich to fold, when the keys and
    one more column do not fit."""
    def text_width(i: int) -> int:
        texts = [table.columns[i].name, *(render.plain(row[i]) for row in table.rows)]
        return max(cell_len(line) for text in texts for line in (text.split("\n") or [""]))

    every = list(range(len(table.columns)))
    widths = [text_width(i) + TABLE_FRAME for i in every]
    if 1 + sum(widths) <= width:
        return [every]
    keys = next((i for i, c in enumerate(table.columns) if c.right), len(every)) or 1
    base = 1 + sum(widths[:keys])  # a part's width with its keys only (1: the last border)
    if keys == len(every) or base + max(widths[keys:]) > width:
        return [every]  # no split helps
    parts: list[list[int]] = []
    used = width + 1  # the first column starts a part
    for i in every[keys:]:
        if used + widths[i] > width:
            parts.append(every[:keys])
            used = base
        parts[-1].append(i)
        used += widths[i]
    return parts


def print_lines(text: str) -> None:
    """Print lines of a command's outcome on stdout, as they are (not wrapped)."""
    with to_stdout():
        out.print(text)


def print_text(text: str) -> None:
    """Print data (JSON, Markdown, lines) on stdout as it is (control characters escaped), with a final newline."""
    with to_stdout():
        typer.echo(printable(text))


def print_json(data: Any) -> None:
    """Print JSON on stdout, indented as every command prints it (``json`` escapes control characters)."""
    with to_stdout():
        typer.echo(render.json_text(data))


def write_text(text: str) -> None:
    """Write text (CSV) on stdout exactly (control characters escaped), adding nothing."""
    with to_stdout():
        typer.echo(printable(text), nl=False)


def emit(output: render.Output, fmt: render.Format = render.Format.table) -> None:
    """Print a command's result on stdout as ``fmt``: the tables and the lines under them, or the text of
    that format (CSV exactly as it is, JSON and Markdown with a final newline); then its warnings on stderr."""
    if fmt is render.Format.table:
        for table in (output.table, *output.tables):
            print_table(table)
        for line in output.lines:
            print_lines(line)
    elif fmt is render.Format.csv:
        write_text(output.text(fmt))
    else:
        print_text(output.text(fmt))
    for message in output.warnings:
        warning(message)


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

    columns: list[ProgressColumn] = [TextColumn(printable(label), markup=False), BarColumn()]  # templates, not markup
    columns += [MofNCompleteColumn() if text == COUNT else TextColumn(text, markup=False) for text in after]
    with Progress(*columns, TimeElapsedColumn(), console=err, transient=True) as bar:
        task = bar.add_task(printable(description), total=total)

        def update(**fields: Any) -> None:
            if "description" in fields:
                fields["description"] = printable(fields["description"])
            bar.update(task, **fields)

        yield update


class Stopped(BaseException):
    """A SIGINT or SIGTERM that ends the command now, with that signal's exit code (130, 143). A
    BaseException like KeyboardInterrupt: no ``except Exception`` of the library swallows it."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.name = name

    @property
    def exit_code(self) -> int:
        """130 for SIGINT, 143 for SIGTERM."""
        return SIGNAL_EXITS[self.name]


def stop_now(signum: int, frame: FrameType | None) -> NoReturn:
    """The handler of SIGINT and SIGTERM outside polled phases (``main`` installs it first): stop now."""
    raise Stopped(signal.Signals(signum).name)


def install_stop_now() -> None:
    """Make SIGINT and SIGTERM stop the command at once (loading, compiling, expanding, reporting)."""
    for s in SIGNAL_EXITS:
        signal.signal(signal.Signals[s], stop_now)
    sys.unraisablehook = quiet_stops(sys.unraisablehook)


def quiet_stops(previous: Callable[[Any], object]) -> Callable[[Any], None]:
    """An unraisable-exception hook that keeps a dropped ``Stopped`` (a handler that ran inside a finaliser
    or weakref callback, where Python cannot raise) as the session's pending stop instead of printing it as
    a traceback; ``Signals`` raises it again at its next poll, ``main`` exits with its code. Anything else
    goes to ``previous``."""
    def hook(unraisable: Any) -> None:
        if isinstance(unraisable.exc_value, Stopped):
            session.pending = session.pending or unraisable.exc_value.name
            return
        previous(unraisable)
    return hook


class Signals:
    """A polled phase (a simulation and the writing of its log, a study's runs): once the work has
    polled (``stop``, ``stopped``), the first SIGINT or SIGTERM asks it to stop and is seen at the next
    poll, so that what is done is kept; a second signal, or one before the first poll, stops the
    command at once (``Stopped``) with its own code. A request seen by no poll is left to ``main``
    (``session.pending``), which exits with its code after the command."""

    def __init__(self) -> None:
        self.received: str | None = None
        self.forced: str | None = None  # a signal that stopped the command at once (raised again at each poll)
        self.polled = False
        self.previous: dict[signal.Signals, Any] = {}

    def __enter__(self) -> Signals:
        self.previous = {signal.Signals[s]: signal.signal(signal.Signals[s], self.handle) for s in SIGNAL_EXITS}
        return self

    def __exit__(self, *exc: object) -> None:
        for s, handler in self.previous.items():
            signal.signal(s, handler)
        if self.forced is not None:  # dropped where it was raised (see ``stop``): the command stops now
            raise Stopped(self.forced)
        if self.received is not None:
            session.pending = self.received

    def handle(self, signum: int, frame: FrameType | None) -> None:
        """Record the first signal once the work polls; otherwise stop now."""
        if self.received is not None or not self.polled:
            self.forced = signal.Signals(signum).name
            stop_now(signum, frame)
        self.received = signal.Signals(signum).name

    def stop(self) -> str | None:
        """The signal received, if any (polled by the simulation). A signal that should have stopped the
        command at once is raised again: Python drops an exception raised inside a finaliser or a weakref
        callback, where a handler may happen to run."""
        self.polled = True
        if self.forced is not None:
            raise Stopped(self.forced)
        return self.received

    def stopped(self) -> bool:
        """Whether a signal was received (polled by sweeps and tunes)."""
        return self.stop() is not None

    @property
    def exit_code(self) -> int:
        """130 after SIGINT, 143 after SIGTERM."""
        return SIGNAL_EXITS.get(self.received or "", EXIT_INTERRUPTED)
