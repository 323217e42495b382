"""Help and usage errors in click's conventions, for every command.

Help is plain text (no Rich boxes): usage as ``auvctl run [OPTIONS] SCENARIO``, values by their
metavar (``--out FILE``), flags bare (``--json``); it is not wrapped when stdout is not a terminal
(CI logs), and each command's examples (``examples``) keep their lines. A usage error is one line on
stderr, ``error: ...`` with a hint naming the help, and exits 2 as click's does.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

import typer
from typer.core import TyperCommand, TyperGroup

from auvctl.cli.console import EXIT_OK, WIDE, error
from auvctl.core.errors import AuvctlError, shown

# ``ctx`` below is click's Context and ``formatter`` its HelpFormatter, typed Any: typer vendors click
# as a private module (typer.Context is a narrower subclass).

EXAMPLES = "Examples:"  # the heading of every command's epilog


def examples(*commands: str) -> str:
    """A command's epilog: its example command lines, each kept on its line (click's ``\\b``)."""
    return f"{EXAMPLES}\n\n\b\n" + "\n".join(f"  {command}" for command in commands)


def unwrap_off_terminal(ctx: Any) -> None:
    """Help printed to a file, a pipe or a CI log is not wrapped: each paragraph on its line."""
    if not sys.stdout.isatty():
        ctx.terminal_width = WIDE


def usage_name(param: Any) -> str:
    """An argument as click's usage shows it: ``SCENARIO``, ``[NAME]`` when optional, ``LOG...``."""
    name = param.metavar or param.name.upper()
    if not param.required:
        name = f"[{name}]"
    return name + ("..." if param.nargs != 1 else "")


class Command(TyperCommand):
    """A command whose help follows click's conventions (see the module's docstring)."""

    def get_help(self, ctx: Any) -> str:
        """The help text, unwrapped off a terminal."""
        unwrap_off_terminal(ctx)
        return super().get_help(ctx)

    def collect_usage_pieces(self, ctx: Any) -> list[str]:
        """``[OPTIONS]`` then the arguments by name: ``[OPTIONS] SCENARIO``."""
        pieces = [self.options_metavar] if self.options_metavar else []
        return pieces + [usage_name(p) for p in self.get_params(ctx) if p.param_type_name == "argument"]

    def format_options(self, ctx: Any, formatter: Any) -> None:
        """The arguments (name and help) and the options (click's records: ``-o, --out FILE``)."""
        arguments = [(usage_name(p), getattr(p, "help", None) or "") for p in self.get_params(ctx)
                     if p.param_type_name == "argument"]
        options = [record for p in self.get_params(ctx)
                   if p.param_type_name == "option" and (record := p.get_help_record(ctx)) is not None]
        for heading, rows in (("Arguments", arguments), ("Options", options)):
            if rows:
                with formatter.section(heading):
                    formatter.write_dl(rows)


class Group(TyperGroup):
    """The ``auvctl`` group: help as its commands' (unwrapped off a terminal); usage errors on one line."""

    def get_help(self, ctx: Any) -> str:
        """The help text, unwrapped off a terminal."""
        unwrap_off_terminal(ctx)
        return super().get_help(ctx)

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None, complete_var: str | None = None,
             standalone_mode: bool = True, windows_expand_args: bool = True, **extra: Any) -> Any:
        """Run the command line; a usage error (click's) is ``error: MESSAGE (hint: ... --help)``, exit 2."""
        try:
            code = super().main(args, prog_name, complete_var, False, windows_expand_args, **extra)
        except typer.TyperException as exc:  # click's usage errors: unknown option, missing argument, bad value
            if not standalone_mode:
                raise
            ctx = getattr(exc, "ctx", None)  # a UsageError's context names the command
            hint = None if ctx is None else f"{ctx.command_path} --help"
            key = set_without_value(list(args) if args is not None else sys.argv[1:])
            if key is not None and "unexpected extra argument" in exc.format_message():
                hint = f"--set takes KEY.PATH=VALUE as one word: --set {key}=VALUE"
            error(str(AuvctlError(exc.format_message(), hint=hint)))
            sys.exit(exc.exit_code)
        if not standalone_mode:
            return code
        sys.exit(code if isinstance(code, int) else EXIT_OK)  # an int is an exit code (typer.Exit, --help)


def set_without_value(args: list[str]) -> str | None:
    """The key of a ``--set KEY VALUE`` (``-s``) written without ``=``: the first ``--set`` word that has none."""
    return next((shown(value) for option, value in zip(args, args[1:], strict=False)
                 if option in ("--set", "-s") and "=" not in value), None)
