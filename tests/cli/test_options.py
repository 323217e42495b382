"""The smaller footguns of issue 25 item 8: a log given as a scenario, ``--set KEY VALUE`` without '=',
``--random`` with one sample, and ``_after`` metrics undefined because the transient outlasts the run."""

from __future__ import annotations

from typer.testing import CliRunner

from auvctl.cli import app
from auvctl.io.log import write_log
from tests.conftest import run_cached
from tests.paths import SCENARIOS

runner = CliRunner()
CASE1 = str(SCENARIOS / "paper_case1.yaml")


def invoke(*args: str):
    return runner.invoke(app, [str(a) for a in args])


def test_a_log_given_to_run_says_use_report(tmp_path):
    log = write_log(run_cached("paper_case1", "duration=1"), tmp_path / "a.h5")
    for command in ("run", "validate"):
        r = invoke(command, log)
        assert r.exit_code == 2
        assert f"error: {log}: this is an HDF5 file (an auvctl log?), not a scenario (hint: read a log with: " \
               f"auvctl report {log}, or auvctl plot {log})" in r.output


def test_set_without_equals_hints_the_form():
    r = invoke("run", CASE1, "--set", "duration", "5")
    assert r.exit_code == 2
    assert "(hint: --set takes KEY.PATH=VALUE as one word: --set duration=VALUE)" in r.output
    r = invoke("run", CASE1, "extra")  # another extra argument keeps the help hint
    assert r.exit_code == 2 and "(hint: auvctl run --help)" in r.output


def test_random_with_one_sample_warns(tmp_path):
    r = invoke("sweep", CASE1, "--random", "initial_state.x=uniform(-1,1)", "--set", "duration=1", "-c", "smc",
               "--out", tmp_path / "s")
    assert r.exit_code == 0, r.output
    assert "warning: random axes (initial_state.x) with 1 sample" in r.output
    r = invoke("sweep", CASE1, "--random", "initial_state.x=uniform(-1,1)", "--samples", "2", "--set",
               "duration=1", "-c", "smc", "--out", tmp_path / "t")
    assert r.exit_code == 0 and "warning" not in r.output


def test_a_transient_longer_than_the_run_is_said(tmp_path):
    log = write_log(run_cached("paper_case1", "duration=5"), tmp_path / "short.h5")
    r = invoke("report", log, "--transient", "30")
    assert r.exit_code == 0
    assert f"note: {log}: the run (5 s) is not longer than the transient (30 s), so its _after metrics are " \
           "undefined ('-')" in r.output
    assert "not longer than the transient" not in invoke("report", log, "--transient", "2").output
