"""auvctl report --junit: JUnit XML with one test case per check and per log's run, read back with a JUnit
library (junitparser) and a strict XML parser; counts and messages match the checks and the FAIL lines."""

from __future__ import annotations

import dataclasses
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from junitparser import Failure, JUnitXml, Skipped

from auvctl.analysis.junit import junit_xml, xml_text
from auvctl.analysis.metrics import compute_metrics
from auvctl.analysis.report import Check, CheckKind, Verdict, gate, parse_threshold
from auvctl.core.outcome import Reason, Status
from auvctl.io.log import write_log
from auvctl.io.study_folder import HISTORY, MANIFEST
from auvctl.result import RunRecord, SimulationResult
from tests.conftest import invoke_cli as cli
from tests.conftest import synthetic
from tests.paths import ROOT


def record(log: str, status: Status, metrics: dict, message: str = "") -> RunRecord:
    return RunRecord(log, "s", "c", status, None, message, metrics, Path(log))


def parsed(text: str):
    """The one test suite of JUnit XML text, through junitparser; and its test cases."""
    suites = list(JUnitXml.fromstring(text))
    assert len(suites) == 1
    return suites[0], list(suites[0])


def test_one_test_case_per_check_with_the_violated_limit():
    good = record("runs/a.h5", Status.SUCCESS, {"pos_err_max": 4.0, "pos_err_final": 0.5})
    bad = record("runs/b.h5", Status.FAILED, {"pos_err_max": 12.0, "pos_err_final": 0.5}, "diverged")
    base = {("s", "c"): {"pos_err_max": 4.0}}  # pos_err_final is not in it: skipped
    checks, _ = gate([good, bad], [parse_threshold("pos_err_max>10")], base, 0.05, ["pos_err_max", "pos_err_final"])
    suite, cases = parsed(junit_xml(checks, {"transient": "20"}))
    assert (suite.name, suite.tests, suite.failures, suite.errors, suite.skipped) == ("auvctl report", 8, 3, 0, 2)
    assert [(c.classname, c.name) for c in cases] == [
        (log, name) for log in ("runs/a.h5", "runs/b.h5")
        for name in ("run", "pos_err_max>10", "pos_err_max vs baseline", "pos_err_final vs baseline")]
    outcome = {(c.classname, c.name): c.result for c in cases}
    assert outcome[("runs/a.h5", "run")] == [] and outcome[("runs/a.h5", "pos_err_max>10")] == []
    [run] = outcome[("runs/b.h5", "run")]
    assert isinstance(run, Failure) and run.type == "failed run" and "the run failed (diverged)" in run.message
    [threshold] = outcome[("runs/b.h5", "pos_err_max>10")]
    assert isinstance(threshold, Failure) and threshold.type == "threshold"
    assert threshold.message == "pos_err_max = 12 m: fails 'pos_err_max>10' (limit 10 m)"
    assert threshold.text == "value: 12 m\nlimit: 10 m"
    [regression] = outcome[("runs/b.h5", "pos_err_max vs baseline")]
    assert regression.type == "regression" and "allowed 5 %" in regression.message
    assert regression.text == "value: 12 m\nlimit: 4.2 m\nbaseline: 4 m"
    [skipped] = outcome[("runs/a.h5", "pos_err_final vs baseline")]
    assert isinstance(skipped, Skipped) and "not in the baseline" in skipped.message
    assert {p.name: p.value for p in suite.properties()} == {"transient": "20"}


def test_no_checks_is_an_empty_suite():
    suite, cases = parsed(junit_xml([]))
    assert (suite.tests, suite.failures, cases) == (0, 0, [])


@pytest.mark.parametrize("name", ["runs/\x1b[31mred\x00.h5", "runs/bad\udcff.h5", "runs/tab\there\x0b.h5",
                                  "runs/<&\"'>.h5", "runs/\ufffe.h5", "runs/\u202elog.h5"])
def test_every_log_name_gives_well_formed_xml(name):
    """XML 1.0 forbids most control characters, lone surrogates (undecodable file names) and U+FFFE:
    they become visible escapes; markup characters are escaped by the XML writer."""
    check = Check(Path(name), CheckKind.RUN, "run", "status", Verdict.FAILED, f"the run failed ({name})")
    text = junit_xml([check])
    root = ET.fromstring(text.encode("utf-8"))  # expat: refuses any character XML 1.0 forbids
    case = root.find("testsuite/testcase")
    assert case is not None and case.get("classname") == xml_text(name)
    assert all(c == "\n" or (ord(c) >= 0x20 and not 0xD800 <= ord(c) <= 0xDFFF and c not in "\ufffe\uffff\x7f")
               for c in text)
    _, [parsed_case] = parsed(text)
    assert parsed_case.classname == xml_text(name) and parsed_case.result[0].message.startswith("the run failed")


def test_xml_text_escapes_visibly():
    assert xml_text("a\x1bb\x00c\udcffd\ufffe\n") == "a\\x1bb\\x00c\\udcffd\\ufffe\n"
    assert xml_text("plain <text> & 'quotes'") == "plain <text> & 'quotes'"  # markup is the writer's job


# --- through the command line -----------------------------------------------------------------------------


def failed_result() -> SimulationResult:
    """A failed run's result (a diverged one stops early) with every signal the metrics read."""
    return dataclasses.replace(synthetic(np.array([1.0, 2.0, 4.0, 8.0, 16.0]), "diverging"), status=Status.FAILED,
                               reason=Reason.NONFINITE, message="the state diverged at t = 0.4 s", failure_time=0.4)


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """A log of Case 1's first 60 s written by `auvctl run`, and a failed run's log."""
    folder = tmp_path_factory.mktemp("junit")
    scenario = folder / "short.yaml"
    scenario.write_text((ROOT / "scenarios/paper_case1.yaml").read_text().replace("duration: 628.0", "duration: 60.0"))
    r = cli("run", str(scenario), "--out", str(folder / "case1.h5"))
    assert r.returncode == 0, r.stderr
    result = failed_result()
    write_log(result, folder / "failed.h5", metrics=compute_metrics(result), transient=0.0)
    return folder


def test_junit_from_the_command_line_matches_the_fail_lines(logs, tmp_path):
    junit = tmp_path / "reports" / "junit.xml"  # its folder is created
    r = cli("report", str(logs / "case1.h5"), str(logs / "failed.h5"), "--fail-if", "pos_err_max>12",
            "--fail-if", "sat_frac_tau_r>=0.5", "--baseline", str(logs / "case1.metrics.json"),
            "--allow-mismatch", "scenario",
            "--max-regression", "5%", "--metrics", "pos_err_max,pos_err_final,pos_err_max_time", "--junit", str(junit))
    assert r.returncode == 1, r.stderr
    fail_lines = [line for line in r.stderr.splitlines() if line.startswith("FAIL ")]
    suite, cases = parsed(junit.read_text())
    # per log: its run, two thresholds, two compared metrics (the time of the maximum has no direction)
    assert suite.tests == len(cases) == 2 * (1 + 2 + 2)
    assert suite.failures == len(fail_lines) and f"{len(fail_lines)} of {suite.tests} check(s) failed" in r.stderr
    failed = {(c.classname, c.name): c.result[0] for c in cases if c.result}
    run = failed[(str(logs / "failed.h5"), "run")]
    assert "the state diverged at t = 0.4 s" in run.message
    assert failed[(str(logs / "failed.h5"), "pos_err_max>12")].message == (
        "pos_err_max = 16 m: fails 'pos_err_max>12' (limit 12 m)")  # the metric's unit, not the log's
    for case in failed.values():
        assert any(case.message in line for line in fail_lines)
    assert not any(c.result for c in cases if c.classname == str(logs / "case1.h5"))  # 8 m; its own baseline
    assert {p.name: p.value for p in suite.properties()} == {
        "transient": "20", "baseline": str(logs / "case1.metrics.json"), "max_regression": "5%"}
    assert f"junit: {junit}" in r.stderr


def test_junit_alone_checks_the_runs_and_replaces_the_file(logs, tmp_path):
    junit = tmp_path / "junit.xml"
    junit.write_text("old")
    ok = cli("report", str(logs / "case1.h5"), "--junit", str(junit))
    assert ok.returncode == 0, ok.stderr
    suite, [case] = parsed(junit.read_text())
    assert (case.name, case.result, suite.failures) == ("run", [], 0)
    bad = cli("report", str(logs / "failed.h5"), "--junit", str(junit))
    assert bad.returncode == 1 and "the run failed" in bad.stderr  # the file and the exit status agree
    assert parsed(junit.read_text())[0].failures == 1
    assert not list(tmp_path.glob(".*auvctl-tmp"))  # written through a temporary file, renamed


def test_junit_refuses_what_is_not_a_regular_file_before_reading_logs(logs, tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for target, what in ((fifo, "FIFO"), (tmp_path, "is a folder")):
        r = cli("report", str(logs / "case1.h5"), "--junit", str(target))
        assert r.returncode == 2 and what in r.stderr and "choose another --junit FILE" in r.stderr
    r = cli("report", str(logs / "case1.h5"), "--junit", "/dev/null")
    assert r.returncode == 2 and "device" in r.stderr


@pytest.mark.parametrize(("marker", "what"), [(HISTORY, "a tune's history"), (MANIFEST, "a sweep's statistics")])
def test_junit_is_for_logs_not_studies(tmp_path, marker, what):
    (tmp_path / marker).write_text("")
    r = cli("report", str(tmp_path), "--junit", str(tmp_path / "junit.xml"))
    assert r.returncode == 2 and f"--fail-if, --baseline and --junit check logs, not {what}" in r.stderr
    assert not (tmp_path / "junit.xml").exists()
