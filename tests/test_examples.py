"""Every example in a command's ``--help`` epilog pastes into bash and parses as that command (issue 25
item 5): ``bash -n`` finds no syntax error (``uniform(-5,5)`` must be quoted), and click accepts its
options and arguments. They are not run: several are minutes-long sweeps and tunes, or need a Dask
scheduler (``tcp://10.0.0.5:8786``) or files a user has (``study.yaml``); the README's runnable
ones run in the docs test (tests/test_docs.py)."""

from __future__ import annotations

import shlex
import subprocess

import pytest
import typer.main

from auvctl.cli import COMMANDS, app_for

EXAMPLES = [(function.__name__, line.strip()) for function, epilog in COMMANDS
            for line in epilog.splitlines() if line.strip().startswith("auvctl ")]


def test_every_command_has_examples_here():
    assert {name for name, _ in EXAMPLES} == {function.__name__ for function, _ in COMMANDS}


@pytest.mark.parametrize(("name", "line"), EXAMPLES, ids=[line for _, line in EXAMPLES])
def test_example_is_bash_and_parses(name, line):
    p = subprocess.run(["bash", "-n", "-c", line], capture_output=True, text=True, timeout=30)
    assert p.returncode == 0, p.stderr
    words = shlex.split(line)
    words = words[:next((i for i, w in enumerate(words) if w[:1] in "|>"), len(words))]  # the shell's part off
    assert words[0] == "auvctl"
    group = typer.main.get_command(app_for(words[1:]))
    sub = group.get_command(None, words[1])  # type: ignore[arg-type]
    assert sub is not None, words[1]
    sub.make_context(words[1], words[2:])  # raises a UsageError on an unknown option or a missing argument
