"""The ``auvctl`` command line: a thin layer over the library that turns errors into one-line messages.

Exit codes, the same on every command: 0 success; 1 a threshold or regression check failed;
2 usage or input error; 3 a simulation failed (or its log could not be written); 70 internal error
(an unexpected exception: a bug, never a check's verdict); 130 interrupted (SIGINT), 143 terminated
(SIGTERM), in every phase.
Data goes to stdout; diagnostics and progress go to stderr. One module per command group; the
library is imported inside the commands, so that ``auvctl --help`` stays fast.
"""

from __future__ import annotations

import atexit
import gc
import sys
import traceback
from collections.abc import Callable
from typing import Annotated, NoReturn

import typer

from auvctl import __version__
from auvctl.cli import batch, compare, info, plot, report, run, schema, suite, sweep, tune
from auvctl.cli.console import (
    EXIT_INTERNAL,
    EXIT_OK,
    EXIT_USAGE,
    SIGNAL_EXITS,
    STOPPED,
    Stopped,
    err,
    error,
    exit_code,
    install_stop_now,
    print_error,
    session,
    stream_exit,
    tell,
    to_stdout,
)
from auvctl.cli.help import Command, Group
from auvctl.core.errors import AuvctlError, shown
from auvctl.core.files import track_inputs

INTERNAL_LIMIT = 300  # characters of an internal error's message shown on its one line


def show_version(value: bool) -> None:
    """``--version``: print it and exit."""
    if value:
        typer.echo(f"auvctl {__version__}")
        raise typer.Exit(EXIT_OK)


def options(
    ctx: typer.Context,
    version: Annotated[
        bool, typer.Option("--version", callback=show_version, is_eager=True, help="Show the version and exit.")
    ] = False,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks for errors.")] = False,
) -> None:
    session.debug = debug
    session.pending = None
    track_inputs()  # no output of this command may replace one of its inputs (auvctl.core.files)
    ctx.call_on_close(lambda: track_inputs(False))
    if ctx.invoked_subcommand is None:  # `auvctl` alone: what it can do, as a usage error
        typer.echo(ctx.get_help())
        raise typer.Exit(EXIT_USAGE)


# The commands, in the order `auvctl --help` lists them: (function, its examples).
COMMANDS: list[tuple[Callable[..., None], str]] = [
    (run.run, run.EPILOG),
    (compare.compare, compare.EPILOG),
    (info.validate, info.VALIDATE_EPILOG),
    (info.controllers, info.CONTROLLERS_EPILOG),
    (info.vehicles, info.VEHICLES_EPILOG),
    (report.report, report.EPILOG),
    (plot.plot, plot.EPILOG),
    (batch.batch, batch.EPILOG),
    (sweep.sweep, sweep.EPILOG),
    (tune.tune, tune.EPILOG),
    (info.metrics, info.METRICS_EPILOG),
    (schema.schema, schema.EPILOG),
]


def make_app(commands: list[tuple[Callable[..., None], str]]) -> typer.Typer:
    """The ``auvctl`` command line with ``commands`` (each named after its function)."""
    cli = typer.Typer(
        name="auvctl",
        help="Simulate underactuated AUVs tracking trajectories; compare controllers under disturbances "
        "and input saturation.\n\nStart with: auvctl run scenarios/paper_case1.yaml",
        cls=Group,
        add_completion=False,
        invoke_without_command=True,  # no command: the help, exit 2 (options below)
        pretty_exceptions_enable=False,
        rich_markup_mode=None,  # plain help in click's conventions (auvctl.cli.help)
    )
    cli.callback()(options)
    for function, epilog in commands:
        cli.command(cls=Command, epilog=epilog)(function)
    return cli


app = make_app(COMMANDS)
app.add_typer(suite.app, name="suite")  # a group: auvctl suite list|show|run|compare


def app_for(args: list[str]) -> typer.Typer:
    """The command line that parses ``args``: with only the command they name, when they name one (its
    parameters are all that click builds, ~20 ms less start-up than all eleven); else with every command."""
    named = next((arg for arg in args if not arg.startswith("-")), None)  # the top-level options take no values
    chosen = [(function, epilog) for function, epilog in COMMANDS if function.__name__ == named]
    return make_app(chosen) if chosen else app


def stopped(name: str) -> int:
    """Say on stderr that a signal stopped the command; its exit code (130 or 143)."""
    tell(("interrupted" if name == "SIGINT" else "terminated", STOPPED), f" ({name})")
    return SIGNAL_EXITS[name]


def print_traceback() -> None:
    """The traceback of the exception being handled, on stderr (control characters escaped)."""
    err.print(traceback.format_exc().rstrip("\n"))


def main() -> None:
    """Console-script entry point; the exit codes of signals and of internal errors are decided here.

    SIGINT and SIGTERM stop the command with 130 or 143 in every phase (``auvctl.cli.console.Signals``
    for the phases that finish what they hold first); any exception that is not a user error is an
    internal error: one line on stderr and exit 70 (with --debug, its traceback too).
    """
    install_stop_now()
    # At exit, Python's cyclic collector would walk and free the whole heap (numba's type registries and
    # compiled code: ~0.25 s of a warm `auvctl run`); frozen, the heap is left to the operating system.
    atexit.register(gc.freeze)
    try:
        with to_stdout():  # stdout's last buffered bytes too: a closed reader keeps the command's code
            app_for(sys.argv[1:])(prog_name="auvctl")  # also under `python -m auvctl`
    except SystemExit as exc:  # every command ends here (typer exits)
        code = exc.code if isinstance(exc.code, int) else EXIT_OK if exc.code is None else EXIT_INTERNAL
        if session.pending is not None and code not in SIGNAL_EXITS.values():  # a stop seen by no poll
            code = stopped(session.pending)
        try:
            with to_stdout():
                pass
        except AuvctlError as full:  # stdout's device is full: the data did not arrive
            print_error(full)
            code = exit_code(full)
        sys.exit(code)
    except Stopped as stop:
        sys.exit(stopped(stop.name))
    except AuvctlError as exc:  # a user error raised on (--debug) or left uncaught by a command
        if session.debug:
            print_traceback()
        print_error(exc)
        sys.exit(exit_code(exc))
    except OSError as exc:  # a write out of room that no command handled: one line naming the file, 74
        io_code = stream_exit(exc)
        if io_code is None:
            raise_internal(exc)
        sys.exit(io_code)
    except Exception as exc:  # a bug: a traceback must not read as a check's verdict (exit 1)
        raise_internal(exc)


def raise_internal(exc: Exception) -> NoReturn:
    """An unexpected exception: one line on stderr (with --debug, its traceback too) and exit 70."""
    if session.debug:
        print_traceback()
    what = shown(f"{type(exc).__name__}: {exc}", INTERNAL_LIMIT)
    error(f"internal error: {what} (run with --debug for the traceback)")
    sys.exit(EXIT_INTERNAL)
