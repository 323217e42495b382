"""The smaller footguns of issue 25 item 8: a log given as a scenario, ``--set KEY VALUE`` without '=',
``--random`` with one sample, and ``_after`` metrics undefined because the transient outlasts the run."""

from __future__ import annotations

from auvctl.io.log import write_log
from tests.conftest import invoke_cli as invoke
from tests.conftest import run_cached
from tests.paths import SCENARIOS

CASE1 = str(SCENARIOS / "paper_case1.yaml")


def test_a_log_given_to_run_says_use_report(tmp_path):
    log = write_log(run_cached("paper_case1", "duration=1"), tmp_path / "a.h5")
    for command in ("run", "validate"):
        r = invoke(command, log)
        assert r.returncode == 2
        assert f"error: {log}: this is an HDF5 file (an auvctl log?), not a scenario (hint: read a log with: " \
               f"auvctl report {log}, or auvctl plot {log})" in r.stderr


def test_set_without_equals_hints_the_form():
    r = invoke("run", CASE1, "--set", "duration", "5")
    assert r.returncode == 2
    assert "(hint: --set takes KEY.PATH=VALUE as one word: --set duration=VALUE)" in r.stderr
    r = invoke("run", CASE1, "extra")  # another extra argument keeps the help hint
    assert r.returncode == 2 and "(hint: auvctl run --help)" in r.stderr


def test_random_with_one_sample_warns(tmp_path):
    r = invoke("sweep", CASE1, "--random", "initial_state.x=uniform(-1,1)", "--set", "duration=1", "-c", "smc",
               "--out", tmp_path / "s")
    assert r.returncode == 0, r.stderr
    assert "warning: random axes (initial_state.x) with 1 sample" in r.stderr
    r = invoke("sweep", CASE1, "--random", "initial_state.x=uniform(-1,1)", "--samples", "2", "--set",
               "duration=1", "-c", "smc", "--out", tmp_path / "t")
    assert r.returncode == 0 and "warning" not in r.stderr


def test_a_transient_longer_than_the_run_is_said(tmp_path):
    log = write_log(run_cached("paper_case1", "duration=5"), tmp_path / "short.h5")
    r = invoke("report", log, "--transient", "30")
    assert r.returncode == 0
    assert f"note: {log}: the run (5 s) is not longer than the transient (30 s), so its _after metrics are " \
           "undefined ('-')" in r.stderr
    assert "not longer than the transient" not in invoke("report", log, "--transient", "2").stderr
