"""The console policy, through real processes whose stdout and stderr are pipes (as in CI): data is
never read as markup or emoji, nothing is hard-wrapped off a terminal, every error line starts with
``error:``; and the help follows click's conventions, with examples, unwrapped off a terminal."""

from __future__ import annotations

import contextlib
import io
import os
import re
import subprocess
from functools import partial
from pathlib import Path

import pytest
import typer
from rich.console import Console

from auvctl.cli import app, console
from auvctl.cli.help import EXAMPLES
from auvctl.controllers import list_controllers
from auvctl.vehicles import list_vehicles
from tests.conftest import spawn_cli
from tests.paths import BAD, SCENARIOS

# COLUMNS=80 is what a CI runner may export: the policy must not depend on it being absent
ENV = {**{k: v for k, v in os.environ.items() if k != "NO_COLOR"}, "COLUMNS": "80"}
GROUP = typer.main.get_command(app)
assert isinstance(GROUP, typer.core.TyperGroup)
COMMANDS = {f"{name} {sub}" if sub else name: leaf  # every command, by name ('suite run': a group's command)
            for name, command in GROUP.commands.items()
            for sub, leaf in (command.commands.items() if isinstance(command, typer.core.TyperGroup)
                              else [("", command)])}
# the one meaning of each short option, on every command that has it
SHORT = {"-f": {"--force"}, "-o": {"--out"}, "-s": {"--set"}, "-m": {"--metrics"}, "-g": {"--grid"},
         "-c": {"--controllers", "--controller"}, "-r": {"--random"}, "-p": {"--param"}, "-k": {"--kind"}}


auvctl = partial(spawn_cli, env=ENV)  # stdout and stderr as pipes


def assert_error_lines(p: subprocess.CompletedProcess, code: int = 2) -> list[str]:
    """Exit ``code``, nothing on stdout, every stderr line an ``error:`` line, no colour codes; the lines."""
    lines = p.stderr.splitlines()
    assert p.returncode == code and p.stdout == "", (p.returncode, p.stdout, p.stderr)
    assert lines and all(line.startswith("error: ") for line in lines), p.stderr
    assert "\x1b" not in p.stderr and "Traceback" not in p.stderr
    return lines


def line_100_scenario(folder: Path) -> Path:
    """``paper.yaml``: 99 comment lines, then a typo'd key on line 100, then Case 1."""
    path = folder / "paper.yaml"
    comments = "".join(f"# comment {i}\n" for i in range(1, 100))
    path.write_text(comments + "durationn: 60\n" + (SCENARIOS / "paper_case1.yaml").read_text())
    return path


@pytest.mark.parametrize("command", ["validate", "run"])
def test_line_100_is_not_an_emoji(tmp_path, command):
    """``:100:`` is an emoji code for Rich; the error names the line literally."""
    line_100_scenario(tmp_path)
    p = auvctl(command, "paper.yaml", cwd=tmp_path)
    assert assert_error_lines(p) == ["error: paper.yaml:100:1: durationn: unknown key; did you mean 'duration'?"]
    assert "\N{HUNDRED POINTS SYMBOL}" not in p.stderr


def registry_descriptions(specs: list, section: str) -> list[str]:
    """Every parameter description of the registered controllers or vehicles."""
    kinds = (section,) if section == "params" else ("gains", "options")
    return [info["description"] for spec in specs for kind in kinds for info in spec.describe()[kind].values()]


@pytest.mark.parametrize(("command", "specs", "section", "units"), [
    ("controllers", list_controllers, "gains", ["natural frequency [rad/s]", "[1/s]", "damping ratio [-]"]),
    ("vehicles", list_vehicles, "params", ["inverse surge inertia [1/kg]", "surge linear damping [kg/s]", "[kg]"]),
])
def test_registry_tables_print_units_literally(command, specs, section, units):
    """``[kg]`` and ``[rad/s]`` are Rich markup tags; in the tables they are units, each description on its row."""
    p = auvctl(command)
    assert p.returncode == 0 and p.stderr == "", p.stderr
    rows = p.stdout.splitlines()
    for text in units + registry_descriptions(specs(), section):
        assert any(text in row for row in rows), text
    assert "\x1b" not in p.stdout


def test_a_long_message_with_markup_is_one_line(tmp_path):
    """A 300-character path holding ``[/x]`` (a closing tag for Rich) is printed as it is, on one line."""
    folder = tmp_path / "[/x]"
    missing = folder / ("a" * 300 + ".yaml")
    p = auvctl("run", str(missing))
    assert assert_error_lines(p) == [f"error: {missing}: no such file"]


def test_validate_ok_lines_and_notes_are_not_wrapped(tmp_path):
    """Data on stdout (a 300-character file name with ``[kg]``) stays on its line."""
    path = tmp_path / ("[kg]:100:" + "b" * 150) / ("c" * 150 + ".yaml")
    path.parent.mkdir()
    path.write_text((SCENARIOS / "paper_case1.yaml").read_text())
    p = auvctl("validate", str(path))
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith(f"{path}: ok: 'paper_case1', ") and len(p.stdout.splitlines()) == 1


def test_every_scenario_error_line_starts_with_error():
    """All the bad scenarios at once: each problem on its own ``error:`` line."""
    files = sorted(str(path) for path in BAD.glob("*.yaml"))
    lines = assert_error_lines(auvctl("validate", *files))
    assert len(lines) >= len(files)
    for path in files:
        assert any(line.startswith(f"error: {path}:") for line in lines), path


@pytest.mark.parametrize(("args", "message"), [
    (["run", "--bogus"], "No such option: --bogus"),
    (["run"], "Missing argument 'SCENARIO'."),
    (["report", "x.h5", "--format", "xml"], "'xml' is not one of 'table', 'json', 'csv', 'markdown'"),
    (["report", "-f", "csv", "x.h5"], "No such option: -f"),  # -f is --force, never --format
    (["frob"], "No such command 'frob'."),
    (["sweep", "study.yaml", "--grid", "[/x]"], "--grid '[/x]' is not key.path=VALUES"),
])
def test_usage_errors_are_one_error_line(args, message):
    """click's usage errors as ours: one ``error:`` line naming the help, exit 2 (no boxes, no 'Error:')."""
    [line] = assert_error_lines(auvctl(*args))
    assert message in line
    if args[0] != "sweep":  # click's errors (not --grid's) point at the help
        assert line.endswith("--help)")


def test_no_command_prints_the_help_and_exits_2():
    p = auvctl()
    assert p.returncode == 2 and p.stdout.startswith("Usage: auvctl [OPTIONS] COMMAND [ARGS]...")
    assert all(f"  {name} " in p.stdout for name in GROUP.commands)


def option_helps(command: typer.core.TyperCommand) -> list[str]:
    """The help texts of a command's options and arguments, whitespace normalised."""
    return [" ".join(param.help.split()) for param in command.params if getattr(param, "help", None)]


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_help_follows_click_conventions_and_is_not_wrapped(name):
    """``--help`` into a pipe: usage with plain argument names, flags bare, values by metavar, and each
    option's description and the docstring's paragraphs on one line however long (COLUMNS=80)."""
    command = COMMANDS[name]
    p = auvctl(*name.split(), "--help")
    assert p.returncode == 0 and p.stderr == "", p.stderr
    text = p.stdout
    assert re.fullmatch(rf"Usage: auvctl {name} \[OPTIONS\]( \[?[A-Z]+\]?(\.\.\.)?)*", text.splitlines()[0])
    for bad in ("<bool>", "{", "<list[", "range>", "╭", "│", "Error"):
        assert bad not in text, bad
    assert not re.search(r"<[a-z]", text), "a type shown as <type>; give the option a metavar"
    lines = [" ".join(line.split()) for line in text.splitlines()]
    for help_text in option_helps(command):
        assert any(help_text in line for line in lines), help_text
    first = " ".join(command.help.split("\n\n")[0].split())
    assert any(line == first for line in lines), first
    assert all(f"    {example}" in text.splitlines() for example in examples(command))  # each example whole


def examples(command: typer.core.TyperCommand) -> list[str]:
    """The example command lines of a command's epilog."""
    return [line.strip() for line in (command.epilog or "").splitlines() if line.startswith("  auvctl ")]


def test_every_command_has_examples():
    """Every command's help ends with an Examples epilog, with an example of that command."""
    for name, command in COMMANDS.items():
        assert command.epilog and command.epilog.startswith(EXAMPLES), name
        assert any(line.startswith(f"auvctl {name}") for line in examples(command)), name


def test_short_options_have_one_meaning_everywhere():
    """``-f`` is --force wherever it exists (report's --format has no short form), ``-o`` --out, and so on."""
    for name, command in COMMANDS.items():
        for param in command.params:
            for short in (o for o in param.opts if re.fullmatch("-[a-zA-Z]", o)):
                assert short in SHORT and set(param.opts) - {short} <= SHORT[short], (name, param.opts)


def test_flags_take_no_value_in_help():
    """A flag reads ``--json``, never ``--json <bool>``; a value option shows its metavar."""
    text = auvctl("compare", "--help").stdout
    assert re.search(r"^\s+--json\s{2,}Print only JSON", text, re.M)
    assert re.search(r"^\s+--transient SECONDS\s", text, re.M)
    assert re.search(r"^\s+-c, --controllers NAMES\s", text, re.M)
    assert re.search(r"^\s+--format \[table\|json\|csv\|markdown\]\s", auvctl("report", "--help").stdout, re.M)


def test_styles_come_from_text_not_markup(monkeypatch):
    """On a terminal that would read markup and emoji, a message is still printed as it is, its
    prefix in colour: the console builds styled Text, never a markup string."""
    screen = Console(force_terminal=True, color_system="standard", file=io.StringIO(), width=40)
    monkeypatch.setattr(console, "err", screen)
    console.error("paper.yaml:100:1: [/x] [kg] :smile: " + "c" * 60)
    shown = screen.file.getvalue()
    assert "\x1b[1;31merror:\x1b[0m paper.yaml:100:1: [/x] [kg] :smile: " in shown
    assert "\N{SMILING FACE WITH OPEN MOUTH AND SMILING EYES}" not in shown


def test_the_consoles_never_read_markup_or_emoji(capsys):
    """The module's consoles themselves print strings as they are, unwrapped (here into pipes)."""
    text = "[bold]x[/] [kg] :smile: \x1b[2J " + "d" * 300
    console.out.print(text)
    console.err.print(text)
    console.print_lines(text)
    shown = "[bold]x[/] [kg] :smile: \\x1b[2J " + "d" * 300 + "\n"  # the control character escaped
    assert capsys.readouterr() == (shown * 2, shown)


def test_a_second_signal_dropped_where_it_was_raised_stops_at_the_next_poll():
    """Python drops an exception raised in a finaliser or weakref callback, where a signal handler may run: the
    second signal's stop is raised again at the next poll and when the polled phase ends, not lost."""
    import signal

    from auvctl.cli.console import Signals, Stopped

    with pytest.raises(Stopped) as at_exit:
        with Signals() as signals:
            assert signals.stop() is None
            signals.handle(signal.SIGTERM, None)  # the first: asks the work to stop
            assert signals.stop() == "SIGTERM"
            with contextlib.suppress(Stopped):  # the second, raised where Python would drop it
                signals.handle(signal.SIGINT, None)
            with pytest.raises(Stopped) as at_poll:
                signals.stop()
            assert at_poll.value.exit_code == 130
    assert at_exit.value.name == "SIGINT"


def test_a_dropped_stop_is_kept_quietly_and_other_unraisables_are_not():
    """What Python reports as an unraisable exception: a ``Stopped`` becomes the session's pending stop,
    without a traceback; anything else still reaches the previous hook."""
    from types import SimpleNamespace

    from auvctl.cli.console import Stopped, quiet_stops, session

    seen = []
    hook = quiet_stops(seen.append)
    before = session.pending
    try:
        session.pending = None
        hook(SimpleNamespace(exc_value=Stopped("SIGTERM")))
        assert session.pending == "SIGTERM" and seen == []
        other = SimpleNamespace(exc_value=KeyError("x"))
        hook(other)
        assert seen == [other] and session.pending == "SIGTERM"
    finally:
        session.pending = before
