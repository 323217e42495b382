"""Shared fixtures: cached simulations of the shipped scenarios, and the
command line run in this process (``auvctl_cli``)."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from typer.testing import CliRunner

import auvctl
from tests.paths import SCENARIOS

_cache: dict = {}


def run_cached(name: str, *overrides: str):
    """Simulate a shipped scenario once per test session (with overrides)."""
    key = (name, overrides)
    if key not in _cache:
        _cache[key] = auvctl.simulate(auvctl.load_scenario(SCENARIOS / f"{name}.yaml", list(overrides)))
    return _cache[key]


@pytest.fixture
def short_scenario_file(tmp_path: Path) -> Path:
    """Case 2 cut to its first 60 s (two joins), as a file."""
    text = (SCENARIOS / "paper_case2.yaml").read_text().replace("duration: 400.0", "duration: 60.0")
    path = tmp_path / "short.yaml"
    path.write_text(text)
    return path


def invoke_cli(*args: str) -> subprocess.CompletedProcess:
    """``auvctl ARGS`` in this process, through the console script's own ``main`` (its exit codes for
    user errors, internal errors and signals), stdout and stderr captured apart: a subprocess's result
    without a new interpreter. Signals, terminals and process-level exits still need a subprocess."""
    from auvctl.cli import main

    runner = CliRunner()
    argv = sys.argv
    code: int | str | None = 0
    with runner.isolation() as (out, err, _):
        sys.argv = ["auvctl", *args]
        try:
            main()
        except SystemExit as exc:
            code = exc.code
        finally:
            sys.argv = argv
        stdout, stderr = out.getvalue().decode(), err.getvalue().decode()
    return subprocess.CompletedProcess(["auvctl", *args], code if isinstance(code, int) else 1, stdout, stderr)


@pytest.fixture
def auvctl_cli() -> Callable[..., subprocess.CompletedProcess]:
    """The in-process command line (``invoke_cli``): ``r = auvctl_cli("run", path); r.returncode, r.stdout``."""
    return invoke_cli
