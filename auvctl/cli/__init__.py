"""The ``auvctl`` command line: a thin layer over the library that turns errors into one-line messages.

Exit codes, the same on every command: 0 success; 1 a threshold or regression check failed;
2 usage or input error; 3 a simulation failed (or its log could not be written); 130 interrupted
(SIGINT), 143 terminated (SIGTERM).
Data goes to stdout; diagnostics and progress go to stderr. One module per command group; the
library is imported inside the commands, so that ``auvctl --help`` stays fast.
"""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from auvctl import __version__
from auvctl.cli import batch, compare, info, report, run, sweep, tune
from auvctl.cli.console import EXIT_INTERRUPTED, EXIT_OK, err, session

app = typer.Typer(
    name="auvctl",
    help="Simulate underactuated AUVs tracking trajectories; compare controllers under disturbances "
    "and input saturation.\n\nStart with: auvctl run scenarios/paper_case1.yaml",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode="markdown",
)


def show_version(value: bool) -> None:
    """``--version``: print it and exit."""
    if value:
        typer.echo(f"auvctl {__version__}")
        raise typer.Exit(EXIT_OK)


@app.callback()
def options(
    version: Annotated[
        bool, typer.Option("--version", callback=show_version, is_eager=True, help="Show the version and exit.")
    ] = False,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks for errors.")] = False,
) -> None:
    session.debug = debug


# The commands, in the order `auvctl --help` lists them.
app.command(epilog=run.EPILOG)(run.run)
app.command(epilog=compare.EPILOG)(compare.compare)
app.command(epilog=info.VALIDATE_EPILOG)(info.validate)
app.command(epilog=info.CONTROLLERS_EPILOG)(info.controllers)
app.command(epilog=info.VEHICLES_EPILOG)(info.vehicles)
app.command(epilog=report.EPILOG)(report.report)
app.command(epilog=batch.EPILOG)(batch.batch)
app.command(epilog=sweep.EPILOG)(sweep.sweep)
app.command(epilog=tune.EPILOG)(tune.tune)
app.command(epilog=info.METRICS_EPILOG)(info.metrics)


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        err.print("interrupted")
        sys.exit(EXIT_INTERRUPTED)
