"""Shared fixtures: cached simulations of the shipped scenarios, a synthetic result (``synthetic``), and the
command line run in this process (``auvctl_cli``) or, where a test needs a process of its own, in a subprocess
(``auvctl_subprocess``)."""

from __future__ import annotations

import compileall
import os
import subprocess
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

import auvctl
from auvctl.core.outcome import Status
from auvctl.result import SimulationResult
from tests.paths import SCENARIOS

_cache: dict = {}


def pytest_configure(config: pytest.Config) -> None:
    """The package's bytecode made current before any test starts the command line in a process of its own: where
    PYTHONDONTWRITEBYTECODE is set (as on this project's machines) Python writes none, and every such process of
    the suite compiled the package from source (~0.1 s each; tests/cli/test_startup.py and test_help.py, run once
    each way: 47 -> 26 s)."""
    compileall.compile_dir(Path(auvctl.__file__).parent, quiet=1)


def run_cached(name: str, *overrides: str):
    """Simulate a shipped scenario once per test session (with overrides)."""
    key = (name, overrides)
    if key not in _cache:
        _cache[key] = auvctl.simulate(auvctl.load_scenario(SCENARIOS / f"{name}.yaml", list(overrides)))
    return _cache[key]


def synthetic(pos_err: np.ndarray, name: str = "synthetic") -> SimulationResult:
    """A result with every signal the metrics and the figures read (pos_err as given)."""
    n = len(pos_err)
    t = np.linspace(0.0, 0.1 * (n - 1), n)
    z = np.zeros(n)
    signals = {
        "plant": {"x": t.copy(), "y": z.copy(), "v": z.copy(), "r": z.copy(), "T": np.ones(n), "tau_r": z.copy()},
        "inputs": {"sat_tau1": np.zeros(n, dtype=np.int8), "sat_tau2": np.zeros(n, dtype=np.int8)},
        "reference": {"xt": t.copy(), "yt": z.copy()},
        "guidance": {"gamma_e": z.copy(), "u_e": z.copy()},
        "errors": {"pos_err": np.asarray(pos_err, dtype=float)},
        "disturbance": {"d1": z.copy(), "d2": z.copy()},
    }
    units = {g: dict.fromkeys(s, "1") for g, s in signals.items()}
    return SimulationResult(t, signals, units, name, f"name: {name}\n", {"name": "neso_backstepping"},
                            Status.SUCCESS, stats={"method": "rk4", "n_steps": n, "wall_time": 0.1})


@pytest.fixture
def short_scenario_file(tmp_path: Path) -> Path:
    """Case 2 cut to its first 60 s (two joins), as a file."""
    text = (SCENARIOS / "paper_case2.yaml").read_text().replace("duration: 400.0", "duration: 60.0")
    path = tmp_path / "short.yaml"
    path.write_text(text)
    return path


def invoke_cli(*args: str | Path) -> subprocess.CompletedProcess:
    """``auvctl ARGS`` in this process, through the console script's own ``main`` (its exit codes for
    user errors, internal errors and signals), stdout and stderr captured apart: a subprocess's result
    without a new interpreter. Signals, terminals and process-level exits still need a subprocess."""
    from auvctl.cli import main

    runner = CliRunner()
    argv, words = sys.argv, [str(arg) for arg in args]
    code: int | str | None = 0
    with runner.isolation() as (out, err, _):
        sys.argv = ["auvctl", *words]
        try:
            main()
        except SystemExit as exc:
            code = exc.code
        finally:
            sys.argv = argv
        stdout, stderr = out.getvalue().decode(), err.getvalue().decode()
    return subprocess.CompletedProcess(["auvctl", *words], code if isinstance(code, int) else 1, stdout, stderr)


def invoke_app(cli: typer.Typer, *args: str | Path) -> subprocess.CompletedProcess:
    """``ARGS`` parsed by the Typer app ``cli`` itself, not by ``main`` (which builds the app its arguments
    name, ``auvctl.cli.app_for``): only for a test about app objects; an exception propagates to the test."""
    words = [str(arg) for arg in args]
    r = CliRunner().invoke(cli, words, catch_exceptions=False)
    return subprocess.CompletedProcess(["auvctl", *words], r.exit_code, r.stdout, r.stderr)


@pytest.fixture
def auvctl_cli() -> Callable[..., subprocess.CompletedProcess]:
    """The in-process command line (``invoke_cli``): ``r = auvctl_cli("run", path); r.returncode, r.stdout``."""
    return invoke_cli


def spawn_cli(*args: str | Path, cwd: Path | None = None, env: Mapping[str, str] | None = None,
              timeout: float = 300, stdout: int | None = subprocess.PIPE, **popen: Any) -> subprocess.CompletedProcess:
    """``python -m auvctl ARGS`` in a process of its own, stderr (and stdout, unless given) a pipe, not a terminal;
    ``env`` is the whole environment (default: this one with ``NO_COLOR=1``). Only for what ``invoke_cli`` cannot
    give: signals, terminals and streams, exits at process level, a fresh interpreter, a working folder or
    environment of its own."""
    environment = {**os.environ, "NO_COLOR": "1"} if env is None else dict(env)
    return subprocess.run([sys.executable, "-m", "auvctl", *map(str, args)], stdout=stdout, stderr=subprocess.PIPE,
                          text=True, cwd=cwd, env=environment, timeout=timeout, **popen)


@pytest.fixture
def auvctl_subprocess() -> Callable[..., subprocess.CompletedProcess]:
    """The command line in a subprocess (``spawn_cli``): ``r = auvctl_subprocess("run", path, cwd=tmp_path)``."""
    return spawn_cli
