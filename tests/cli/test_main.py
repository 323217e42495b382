"""The command line at its edges, in real processes: signals in every phase (130/143), terminal
injection (control characters escaped, echoed content capped) and internal errors (exit 70).

Faults are injected by a ``python -c`` wrapper that patches a library function and then calls
``auvctl.cli.main()``, so that the product carries no test switch.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from functools import partial
from pathlib import Path

import h5py
import pytest

from auvctl.analysis.render import csv_text, markdown_table
from auvctl.core.errors import ScenarioError, printable, shown
from tests.conftest import spawn_cli
from tests.paths import SCENARIOS

CASE2 = SCENARIOS / "paper_case2.yaml"
RAW = re.compile("[\x00-\x09\x0b-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")  # what no output may carry
ENV = {**os.environ, "NO_COLOR": "1"}


auvctl = partial(spawn_cli, env=ENV, timeout=120)


def patched(patch: str, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """``auvctl ARGS`` in a process where ``patch`` (Python) ran first."""
    main = f"import sys, auvctl.cli\nsys.argv = ['auvctl', *{list(args)!r}]\nauvctl.cli.main()\n"
    code = textwrap.dedent(patch) + "\n" + main
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, timeout=timeout)


def assert_clean(p: subprocess.CompletedProcess) -> None:
    """Neither stream carries a raw control character (but newlines)."""
    assert not RAW.search(p.stdout), repr(p.stdout[:500])
    assert not RAW.search(p.stderr), repr(p.stderr[:500])


# ---------------------------------------------------------------------------------------------
# Class 10: terminal injection and echo


def scenario_with(tmp_path: Path, name: str, old: str, new: str) -> Path:
    path = tmp_path / name
    text = CASE2.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    return path


def test_printable_and_shown_escape_every_control_character():
    assert printable("a\x1b]0;t\x07b\nc\u202ed\x9b\x7f\t\u2066") == "a\\x1b]0;t\\x07b\nc\\u202ed\\x9b\\x7f\\x09\\u2066"
    assert shown("x\ny") == "x\\x0ay"
    assert shown("k" * 300) == "k" * 80 + "..."
    assert shown("\x1b" * 100).startswith("\\x1b") and shown("\x1b" * 100).endswith("...")
    error = ScenarioError("f.yaml", "unknown key", line=3, column=1, key_path="p" * 500)
    assert str(error) == "f.yaml:3:1: " + "p" * 80 + "...: unknown key"


@pytest.mark.parametrize("old, new, echoed", [
    ("duration: 400.0", 'duration: 400.0\n"evil\\e]0;title\\a": 1', "evil\\x1b]0;title\\x07: unknown key"),
    ("  name: neso_backstepping", '  name: "neso\\e[2J"', "unknown controller 'neso\\x1b[2J'"),
    ("duration: 400.0", 'duration: 400.0\n"a\u202eb": 1', "a\\u202eb: unknown key"),
    ("duration: 400.0", 'duration: 400.0\n"' + "k" * 300 + '": 1', "k" * 80 + "...: unknown key"),
])
def test_scenario_keys_and_values_are_escaped_and_capped(tmp_path, old, new, echoed):
    path = scenario_with(tmp_path, "evil.yaml", old, new)
    for command in ("validate", "run"):
        p = auvctl(command, str(path))
        assert p.returncode == 2, p.stderr
        assert echoed in p.stderr
        assert_clean(p)


@pytest.mark.parametrize("option", [
    "duration=\x1b[2J", "contro\x1b[2Jller.x=1", "controller.name=\u202eabc", "name=\x1b]0;t\x07", "x" * 500,
])
def test_set_values_are_escaped(option):
    p = auvctl("validate", str(CASE2), "--set", option)
    assert p.returncode == 2 and p.stderr.startswith("error: ")
    assert_clean(p)
    assert max(len(line) for line in p.stderr.splitlines()) < 300  # quoted content capped


def test_grid_option_is_escaped_and_capped():
    p = auvctl("sweep", str(CASE2), "--grid", "x\x1b[2J" + "y" * 500)
    assert p.returncode == 2 and "--grid 'x\\x1b[2J" in p.stderr and "..." in p.stderr
    assert_clean(p)


def test_file_names_are_escaped(tmp_path):
    bad = scenario_with(tmp_path, "e\x1b[2Jvil\u202e.yaml", "duration: 400.0", "duratio: 4")
    p = auvctl("validate", str(bad))
    assert p.returncode == 2 and "e\\x1b[2Jvil\\u202e.yaml:8:1: duratio: unknown key" in p.stderr
    assert_clean(p)
    p = auvctl("run", str(tmp_path / "no\x1b]0;t\x07such.yaml"))
    assert p.returncode == 2 and "no\\x1b]0;t\\x07such.yaml" in p.stderr
    assert_clean(p)


def test_a_valid_scenario_file_name_is_escaped_on_stdout(tmp_path):
    path = tmp_path / "ok\x1b[2J.yaml"
    path.write_text(CASE2.read_text())
    p = auvctl("validate", str(path))
    assert p.returncode == 0, p.stderr
    assert "ok\\x1b[2J.yaml: ok: 'paper_case2'" in p.stdout
    assert_clean(p)


@pytest.mark.parametrize("content", [
    b"password: hunter2\nsecret line: x\napi_key: 12345\n",
    b"\x00\x01\x02\x1b[2Jhello\n",
    b"PK\x03\x04\x14\x00\x00\x00\x08\x00\xff\xfe",
    "\u202eline one: 1\nline two: 2\n".encode(),
])
def test_validate_on_a_foreign_file_echoes_none_of_its_lines(tmp_path, content):
    path = tmp_path / "foreign.yaml"
    path.write_bytes(content)
    p = auvctl("validate", str(path))
    assert p.returncode == 2 and p.stdout == ""
    assert_clean(p)
    for secret in ("hunter2", "secret line", "api_key", "hello", "line one"):
        assert secret not in p.stderr


def test_data_outputs_carry_no_raw_control_characters():
    assert csv_text([["a\x1b[2J", 1.5, None]]) == "a\\x1b[2J,1.5,\n"
    assert markdown_table(["m|x"], [["a\nb\x07"]]).splitlines()[2] == "| a\\x0ab\\x07 |"


# ---------------------------------------------------------------------------------------------
# Class 12: internal errors


BOOM = """
import auvctl.config.reading as target
def boom(*args, **kwargs):
    raise RuntimeError("kaput \\x1b[2J")
target.load_scenario = target.parse_scenario = boom  # validate parses the text it read
"""


@pytest.mark.parametrize("command", ["run", "validate", "compare", "batch"])
def test_an_internal_error_exits_70_with_one_line(command):
    p = patched(BOOM, command, str(CASE2))
    assert p.returncode == 70, p.stderr
    assert p.stderr == ("error: internal error: RuntimeError: kaput \\x1b[2J (run with --debug for the traceback)\n")
    assert p.stdout == ""


def test_debug_shows_the_traceback_and_still_exits_70():
    p = patched(BOOM, "--debug", "run", str(CASE2))
    assert p.returncode == 70
    assert "Traceback (most recent call last)" in p.stderr and "in boom" in p.stderr
    assert p.stderr.rstrip().endswith("(run with --debug for the traceback)")
    assert_clean(p)


def test_an_internal_error_in_report_is_not_a_failed_check(tmp_path):
    patch = """
import auvctl.analysis.report as target
def boom(*args, **kwargs):
    raise KeyError("lost")
target.find_logs = boom
"""
    p = patched(patch, "report", str(tmp_path), "--fail-if", "pos_err_max>1")
    assert p.returncode == 70 and "internal error: KeyError: 'lost'" in p.stderr


def test_user_errors_keep_exit_2_with_debug(tmp_path):
    p = auvctl("--debug", "validate", str(tmp_path / "missing.yaml"))
    assert p.returncode == 2 and "no such file" in p.stderr


# ---------------------------------------------------------------------------------------------
# Class 9: signals in every phase


def kill_self(name: str, target: str, function: str) -> str:
    """A patch: ``target.function`` sends this process ``name`` and then does its work."""
    return f"""
import os, signal, {target} as target
original = target.{function}
def hit(*args, **kwargs):
    os.kill(os.getpid(), signal.{name})
    return original(*args, **kwargs)
target.{function} = hit
"""


@pytest.mark.parametrize("name, code", [("SIGTERM", 143), ("SIGINT", 130)])
@pytest.mark.parametrize("target, function, args", [
    ("auvctl.config.reading", "load_scenario", ("run", str(CASE2), "--out", "{tmp}/a.h5")),  # load
    ("auvctl.simulation", "ClosedLoop", ("run", str(CASE2), "--out", "{tmp}/a.h5")),  # packing, before the first poll
    ("auvctl.config.reading", "parse_scenario", ("validate", str(CASE2))),
    ("auvctl.analysis.report", "find_logs", ("report", "{tmp}")),  # report
    ("auvctl.studies.sweep", "expand", ("sweep", str(CASE2), "--grid", "guidance.kx=0.1,0.2", "-o", "{tmp}/s")),
    ("auvctl.studies.tune_spec", "training_scenarios",
     ("tune", str(CASE2), "-c", "smc", "-p", "controller.gains.kT=0.2:10", "--objective", "pos_err_max",
      "--budget", "2", "--method", "random", "-o", "{tmp}/t")),
])
def test_a_signal_in_any_phase_exits_with_its_code(tmp_path, name, code, target, function, args):
    p = patched(kill_self(name, target, function), *[a.format(tmp=tmp_path) for a in args])
    assert p.returncode == code, p.stderr
    assert ("interrupted" if name == "SIGINT" else "terminated") in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "s").exists() and not (tmp_path / "t").exists()  # no study started
    assert not (tmp_path / "a.h5").exists()


@pytest.mark.parametrize("name, code", [("SIGTERM", 143), ("SIGINT", 130)])
def test_a_signal_during_the_final_log_write_is_not_swallowed(tmp_path, name, code):
    log = tmp_path / "w.h5"
    p = patched(kill_self(name, "auvctl.io.log", "write_image"), "run", str(CASE2), "--out", str(log),
                "--set", "duration=2", "--json")
    assert p.returncode == code, p.stderr
    assert json.loads(p.stdout)["status"] == "success"  # the run had finished: its log is complete
    with h5py.File(log) as f:
        assert f.attrs["status"] == "success" and f["time"][-1] == 2.0


def test_a_signal_after_a_sweeps_last_run_is_not_swallowed(tmp_path):
    p = patched(kill_self("SIGTERM", "auvctl.studies.sweep", "append_line"), "sweep", str(CASE2),
                "--grid", "guidance.kx=0.1", "--set", "duration=1", "-o", str(tmp_path / "s"), "--workers", "1")
    assert p.returncode == 143, p.stderr
    assert len((tmp_path / "s" / "manifest.jsonl").read_text().splitlines()) == 1  # the finished run is kept


def slow_run(tmp_path: Path) -> subprocess.Popen:
    """``auvctl run`` on Case 2 at a fine RK4 step with a dense, compressed log (long to simulate and to write:
    the log's write, past the page cache since issue 27, took less than the 0.3 s between the signals below
    uncompressed, and the second signal then met an interpreter already shutting down)."""
    return subprocess.Popen([sys.executable, "-m", "auvctl", "run", str(CASE2), "--out", str(tmp_path / "l.h5"),
                             "--set", "integrator.method=rk4", "--set", "integrator.step=5e-5",
                             "--set", "logging.interval=0.002", "--set", "logging.compression=gzip"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)


@pytest.mark.parametrize("first, second, code", [
    (signal.SIGTERM, signal.SIGTERM, 143), (signal.SIGINT, signal.SIGTERM, 143), (signal.SIGTERM, signal.SIGINT, 130),
])
def test_a_second_signal_exits_at_once_with_its_own_code(tmp_path, first, second, code):
    p = slow_run(tmp_path)
    time.sleep(6.0)  # past start-up and compiling, into the integration
    p.send_signal(first)
    time.sleep(0.3)  # the first is taken up; the run is recording and writing its samples
    p.send_signal(second)
    _, stderr = p.communicate(timeout=60)
    assert p.returncode == code, stderr
    assert f"{'interrupted' if second == signal.SIGINT else 'terminated'} ({second.name})" in stderr  # the second's
    assert "Traceback" not in stderr


def test_sigterm_while_a_large_sweep_expands_exits_143_at_once(tmp_path):
    values = ",".join(f"{0.1 + 0.001 * i:.3f}" for i in range(60))
    folder = tmp_path / "big"
    # 10800 runs: their expansion took 6 s here, in a quiet moment (3600 runs, this test's before the driver's
    # scenario YAML by sections, now take 1.9 s: over before the signal came, the sweep already running)
    p = subprocess.Popen([sys.executable, "-m", "auvctl", "sweep", str(CASE2), "--grid", f"guidance.kx={values}",
                          "--grid", f"controller.gains.k1={values}", "--grid", "guidance.ky=0.1,0.101,0.102",
                          "-o", str(folder)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    time.sleep(3.0)  # past start-up: expanding the runs
    p.send_signal(signal.SIGTERM)
    sent = time.monotonic()
    _, stderr = p.communicate(timeout=60)
    assert p.returncode == 143, stderr
    assert time.monotonic() - sent < 10.0  # not after the expansion
    assert not (folder / "manifest.jsonl").exists()


def test_a_stop_during_a_tune_batch_ends_it_without_a_partial_row(tmp_path):
    """The tune's batch polls too: a stop asked while its runs execute ends the tune (nothing half-kept)."""
    from auvctl.studies.tune import read_history, run_tune
    from auvctl.studies.tune_spec import tune_from_scenarios

    spec, base = tune_from_scenarios([CASE2], {"controller": "smc", "params": {"controller.gains.kT": "0.2:10"},
                                               "objective": "pos_err_max", "budget": 4, "method": "random",
                                               "set": ["duration=5"]})
    calls: list[int] = []

    def stop() -> bool:  # False before the first batch, True once its runs execute
        calls.append(1)
        return len(calls) > 1

    result = run_tune(spec, base, tmp_path / "t", workers=1, stop=stop)
    assert result.interrupted and result.evaluations == 0 and len(calls) >= 2
    assert read_history(tmp_path / "t") == []
