"""auvctl report and auvctl metrics: formats, thresholds, baselines, damaged logs, streams and the CI gate."""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

from auvctl.analysis import render
from auvctl.analysis.metrics import METRICS
from auvctl.analysis.report import (
    Threshold,
    Verdict,
    check_regressions,
    check_thresholds,
    failures,
    gate,
    parse_abs_tolerance,
    parse_regression,
    parse_threshold,
    run_checks,
)
from auvctl.core.errors import AuvctlError
from auvctl.core.outcome import Status
from auvctl.result import RunRecord
from tests.conftest import invoke_cli as invoke
from tests.conftest import spawn_cli
from tests.paths import ROOT

BIN = Path(sys.executable).parent  # the environment's console scripts (auvctl)


@pytest.fixture(scope="module")
def logs(tmp_path_factory, request):
    """Two logs of Case 2's first 60 s written by `auvctl run`: neso_backstepping and smc, with run's JSON."""
    folder = tmp_path_factory.mktemp("logs")
    scenario = folder / "short.yaml"
    scenario.write_text((ROOT / "scenarios/paper_case2.yaml").read_text().replace("duration: 400.0", "duration: 60.0"))
    printed = {}
    for name, extra in (("neso", []), ("smc", ["--set", "controller.name=smc", "--set", "controller.gains=null",
                                                  "--set", "controller.options=null"])):
        r = invoke("run", str(scenario), "--out", str(folder / f"{name}.h5"), "--json", *extra)
        assert r.returncode == 0, r.stderr
        printed[name] = json.loads(r.stdout)
    return folder, printed


def test_report_gives_the_metrics_run_printed(logs):
    folder, printed = logs
    r = invoke("report", str(folder / "neso.h5"), str(folder / "smc.h5"), "--format", "json")
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)["logs"]
    assert [row["controller"] for row in rows] == ["neso_backstepping", "smc"]
    assert rows[0]["metrics"] == printed["neso"]["metrics"]
    assert rows[1]["metrics"] == printed["smc"]["metrics"]


def test_every_format_parses(logs):
    folder, printed = logs
    args = ("report", str(folder), "--metrics", "pos_err_max,sat_frac_tau_r")
    as_json = json.loads(invoke(*args, "--format", "json").stdout)
    assert len(as_json["logs"]) == 2 and as_json["checks"]["passed"] is True
    rows = list(csv.DictReader(io.StringIO(invoke(*args, "--format", "csv").stdout)))
    assert [r["controller"] for r in rows] == ["neso_backstepping", "smc"]
    assert float(rows[0]["pos_err_max"]) == printed["neso"]["metrics"]["pos_err_max"]
    assert set(rows[0]) == {"log", "scenario", "controller", "status", "pos_err_max", "sat_frac_tau_r"}
    title, verdict, metrics_table = invoke(*args, "--format", "markdown").stdout.strip().split("\n\n")
    assert title == "## auvctl report: 2 log(s), transient 20 s"
    assert verdict == "No checks were made (`--fail-if`, `--baseline`, `--junit`)."
    md = metrics_table.splitlines()
    assert len(md) == 2 + 1 + 2  # header, rule, status, two metrics
    assert all(line.startswith("|") and line.endswith("|") for line in md)
    assert md[1] == "|---|---|---|---|"
    assert {line.count(" | ") for line in md if not line.startswith("|---")} == {3}
    table = invoke(*args).stdout
    assert "neso.h5" in table and "smc.h5" in table and f"{printed['neso']['metrics']['pos_err_max']:.5g}" in table


def test_globs_and_folders(logs):
    folder, _ = logs
    assert len(json.loads(invoke("report", str(folder / "*.h5"), "--format", "json").stdout)["logs"]) == 2
    r = invoke("report", str(folder / "nothing-*.h5"))
    assert r.returncode == 2 and "no file matches" in r.stderr
    empty = folder / "empty"
    empty.mkdir(exist_ok=True)
    r = invoke("report", str(empty))
    assert r.returncode == 2 and "no .h5 logs" in r.stderr


def test_thresholds_pass_and_fail(logs):
    folder, printed = logs
    value = printed["neso"]["metrics"]["pos_err_max"]
    ok = invoke("report", str(folder / "neso.h5"), "--fail-if", f"pos_err_max>{value + 1}",
                "--fail-if", "sat_frac_tau_r>=0.5")
    assert ok.returncode == 0, ok.stderr
    bad = spawn_cli("report", str(folder / "neso.h5"), "--fail-if", f"pos_err_max>{value - 1}", "--format", "json")
    assert bad.returncode == 1
    assert json.loads(bad.stdout)["checks"]["passed"] is False  # stdout is still only JSON
    line = next(x for x in bad.stderr.splitlines() if x.startswith("FAIL"))
    assert str(folder / "neso.h5") in line and "pos_err_max" in line and f"{value:.6g} m" in line
    assert f"limit {value - 1:g} m" in line


@pytest.mark.parametrize(
    ("expr", "fragment"),
    [("pos_err_max=>5", "expected METRIC OP NUMBER"), ("pos_err_max>", "expected METRIC OP NUMBER"),
     ("pos_err_max>five", "expected METRIC OP NUMBER"), ("pos_err_mx>5", "did you mean 'pos_err_max'")],
)
def test_bad_thresholds_are_usage_errors(logs, expr, fragment):
    folder, _ = logs
    r = spawn_cli("report", str(folder / "neso.h5"), "--fail-if", expr)
    assert r.returncode == 2
    assert fragment in r.stderr and "Traceback" not in r.stderr


def record(log: str, scenario: str, status: Status, metrics: dict, message: str = "") -> RunRecord:
    """A report's record of the log ``log`` of ``scenario`` run with controller "c"."""
    return RunRecord(log, scenario, "c", status, None, message, metrics, Path(log))


def test_threshold_semantics_by_hand():
    t = parse_threshold(" pos_err_max >= 5e0 ")
    assert t == Threshold("pos_err_max", ">=", 5.0)
    report = record("a.h5", "s", Status.SUCCESS, {"pos_err_max": 5.0, "d1_est_rms_after": None})
    [check] = check_thresholds([report], [t])
    assert check.failed and (check.value, check.limit) == (5.0, 5.0)  # 5 >= 5 holds: fails
    assert check.details() == {"value": "5 m", "limit": "5 m"}
    [check] = check_thresholds([report], [parse_threshold("pos_err_max>5")])
    assert check.verdict is Verdict.PASSED and check.name == "pos_err_max>5"
    undefined = check_thresholds([report], [parse_threshold("d1_est_rms_after>1")])
    assert undefined[0].failed and "undefined" in undefined[0].message  # unverifiable: fails, never passes
    failed = record("b.h5", "s", Status.FAILED, {"pos_err_max": 1.0}, "diverged")
    [run] = run_checks([failed])
    assert run.failed and run.name == "run" and "the run failed (diverged)" in run.message
    assert not run_checks([report])[0].failed


def test_regression_rules_by_hand():
    assert parse_regression("5%") == pytest.approx(0.05) and parse_regression("0.05") == 0.05
    assert parse_regression("1") == 1.0 and parse_regression("150%") == 1.5  # 100 %; above it only with '%'
    for bad in ("-1%", "five", "nan", "-0.1"):
        with pytest.raises(AuvctlError):
            parse_regression(bad)
    base = {("s", "c"): {"pos_err_max": 10.0, "pos_err_max_time": 1.0}}
    def run(value, time=99.0):
        return record("a.h5", "s", Status.SUCCESS, {**dict.fromkeys(METRICS), "pos_err_max": value,
                                                    "pos_err_max_time": time})
    checks, notes = check_regressions([run(10.4)], base, 0.05)
    assert failures(checks) == []  # +4 % of 5 % allowed
    compared = [c for c in checks if c.verdict is not Verdict.SKIPPED]
    assert [(c.name, c.limit, c.baseline) for c in compared] == [("pos_err_max vs baseline", 10.5, 10.0)]
    assert len(checks) == sum(m.lower_is_better is not None for m in METRICS.values())  # the rest: skipped
    assert notes == [f"a.h5: not in the baseline, not compared: {', '.join(c.metric for c in checks[1:])}"]
    worse = failures(check_regressions([run(10.6)], base, 0.05)[0])
    assert [v.metric for v in worse] == ["pos_err_max"] and "+6.0 %" in worse[0].message
    assert worse[0].details() == {"value": "10.6 m", "limit": "10.5 m", "baseline": "10 m"}
    assert failures(check_regressions([run(5.0)], base, 0.0)[0]) == []  # better is never a regression
    # the time of the maximum has no direction: a change is not a regression, nor a check
    assert "pos_err_max_time" not in {c.metric for c in check_regressions([run(10.0, time=50.0)], base, 0.0)[0]}
    two = {("s", "c"): {"pos_err_max": 10.0}, ("other", "c"): {"pos_err_max": 1.0}}
    unmatched = record("x.h5", "nope", Status.SUCCESS, {**dict.fromkeys(METRICS), "pos_err_max": 1.0})
    [missing] = check_regressions([unmatched], two, 0.05)[0]
    assert missing.failed and "no entry for scenario 'nope'" in missing.message


@pytest.mark.parametrize("text", ["5", "1.5", "100", "1e1"])
def test_a_bare_regression_above_one_is_refused_not_read_as_hundreds_of_percent(text):
    with pytest.raises(AuvctlError, match=f"did you mean {text}%"):
        parse_regression(text)


def test_absolute_tolerance_by_hand():
    """|new - base| <= the absolute tolerance passes, whatever the relative change; either bound suffices."""
    base = {("s", "c"): {"pos_err_final": 0.0005, "pos_err_max": 10.0}}

    def verdicts(final, peak, tolerance):
        r = record("a.h5", "s", Status.SUCCESS, {"pos_err_final": final, "pos_err_max": peak})
        checks, _ = check_regressions([r], base, 0.05, ["pos_err_final", "pos_err_max"], tolerance)
        return [c.verdict for c in checks]

    passed, failed = Verdict.PASSED, Verdict.FAILED
    assert verdicts(0.0006, 10.0, {}) == [failed, passed]  # +20 %, and no absolute tolerance
    assert verdicts(0.0006, 10.0, {"pos_err_final": 0.001}) == [passed, passed]  # 0.1 mm is within 1 mm
    assert verdicts(0.0016, 10.0, {"pos_err_final": 0.001}) == [failed, passed]  # 1.1 mm is not
    assert verdicts(0.0006, 10.4, {"pos_err_final": 0.001}) == [passed, passed]  # within 5 %, not within 1 mm
    assert verdicts(0.0006, 10.6, {"pos_err_final": 0.001, "pos_err_max": 0.5}) == [passed, failed]
    [check] = failures(check_regressions([record("a.h5", "s", Status.SUCCESS, {"pos_err_max": 11.0})], base, 0.05,
                                         ["pos_err_max"], {"pos_err_max": 0.5})[0])
    assert check.limit == 10.5 and "allowed 5 % or 0.5 m" in check.message
    every = parse_abs_tolerance(["0.001", "pos_err_final=0.002"])
    assert every["pos_err_final"] == 0.002 and every["pos_err_max"] == 0.001 and "pos_err_max_time" not in every
    assert parse_abs_tolerance(["pos_err_final=0.002"]) == {"pos_err_final": 0.002}
    assert parse_abs_tolerance([]) == {}


@pytest.mark.parametrize(("texts", "fragment"), [
    (["5%"], "expected AMOUNT or METRIC=AMOUNT"), (["pos_err_final=x"], "expected AMOUNT"),
    (["-1"], "finite amount >= 0"), (["inf"], "finite amount >= 0"),
    (["pos_err_fnal=1"], "did you mean 'pos_err_final'"), (["pos_err_max_time=1"], "never compared"),
    (["1", "2"], "given twice"), (["pos_err_max=1", "pos_err_max=2"], "pos_err_max is given twice"),
])
def test_bad_absolute_tolerances(texts, fragment):
    with pytest.raises(AuvctlError, match=fragment) as caught:
        parse_abs_tolerance(texts)
    assert str(caught.value).startswith("--abs-tolerance '")


def test_regression_options_on_the_command_line(logs):
    folder, printed = logs
    neso = folder / "neso.h5"
    bare = spawn_cli("report", str(neso), "--baseline", str(folder / "neso.metrics.json"), "--max-regression", "5")
    assert bare.returncode == 2 and "did you mean 5%?" in bare.stderr and "500 %" in bare.stderr
    alone = spawn_cli("report", str(neso), "--abs-tolerance", "0.001")
    assert alone.returncode == 2 and "add --baseline FILE" in alone.stderr
    # the controller with the larger final error fails against the other's baseline; a tolerance as
    # wide as the difference passes it
    final = {name: printed[name]["metrics"]["pos_err_final"] for name in ("neso", "smc")}
    better, worse = sorted(final, key=final.__getitem__)
    assert final[worse] > final[better] * 1.05, final
    args = ("report", str(folder / f"{worse}.h5"), "--baseline", str(folder / f"{better}.metrics.json"),
            "--metrics", "pos_err_final")
    assert invoke(*args).returncode == 2  # another controller's baseline is refused (issue 25) ...
    args = (*args, "--allow-mismatch", "controller")  # ... unless allowed
    assert invoke(*args).returncode == 1
    within = (final[worse] - final[better]) * 1.01
    assert invoke(*args, "--abs-tolerance", f"pos_err_final={within}").returncode == 0
    assert invoke(*args, "--abs-tolerance", f"{within}").returncode == 0


def summary_fixture():
    """Two logs, a threshold and a baseline: one log passes everything (a 0.1 mm change within 1 mm),
    the other failed its run, its threshold and its comparisons."""
    a = record("runs/a.h5", "s", Status.SUCCESS, {"pos_err_max": 4.0, "pos_err_final": 0.0006})
    b = record("runs/b.h5", "s", Status.FAILED, {"pos_err_max": 12.0, "pos_err_final": None}, "diverged at t = 3 s")
    base = {("s", "c"): {"pos_err_max": 4.0, "pos_err_final": 0.0005}}
    names = ["pos_err_max", "pos_err_final"]
    checks, _ = gate([a, b], [parse_threshold("pos_err_max>10")], base, 0.05, names, {"pos_err_final": 0.001})
    return [a, b], names, checks


def test_gate_checks_each_log_in_turn():
    _, _, checks = summary_fixture()
    assert [(str(c.log), c.name, c.verdict) for c in checks] == [
        ("runs/a.h5", "run", Verdict.PASSED), ("runs/a.h5", "pos_err_max>10", Verdict.PASSED),
        ("runs/a.h5", "pos_err_max vs baseline", Verdict.PASSED),
        ("runs/a.h5", "pos_err_final vs baseline", Verdict.PASSED),
        ("runs/b.h5", "run", Verdict.FAILED), ("runs/b.h5", "pos_err_max>10", Verdict.FAILED),
        ("runs/b.h5", "pos_err_max vs baseline", Verdict.FAILED),
        ("runs/b.h5", "pos_err_final vs baseline", Verdict.FAILED)]


def test_markdown_summary_exactly():
    runs, names, checks = summary_fixture()
    assert render.report_summary(runs, names, 20.0, checks) == (
        "## auvctl report: 2 log(s), transient 20 s\n"
        "\n"
        "**FAIL**: 4 of 8 checks failed.\n"
        "\n"
        "| metric | unit | a.h5 (s / c) | b.h5 (s / c) |\n"
        "|---|---|---|---|\n"
        "| status |  | success | failed |\n"
        "| pos_err_max | m | 4 | 12 |\n"
        "| pos_err_final | m | 6.000e-04 | - |\n"
        "\n"
        "### Failed checks\n"
        "\n"
        "| log | check | value | limit | baseline | why |\n"
        "|---|---|---|---|---|---|\n"
        "| runs/b.h5 | run | - | - | - | the run failed (diverged at t = 3 s); its metrics cover a partial run |\n"
        "| runs/b.h5 | pos_err_max>10 | 12 m | 10 m | - | pos_err_max = 12 m: fails 'pos_err_max>10' (limit 10 m) |\n"
        "| runs/b.h5 | pos_err_max vs baseline | 12 m | 4.2 m | 4 m | pos_err_max = 12 m, baseline 4 m: +200.0 % "
        "(higher is worse; allowed 5 %) |\n"
        "| runs/b.h5 | pos_err_final vs baseline | - | - | 0.0005 m | pos_err_final is undefined here but 0.0005 in "
        "the baseline |"
    )
    passing = render.report_summary(runs[:1], names, 20.0, checks[:4]).split("\n\n")
    assert passing[1] == "**PASS**: all 4 checks passed." and len(passing) == 3  # no table of failures


def test_baseline_from_run_and_from_report(logs, tmp_path):
    folder, _ = logs
    neso_json = folder / "neso.metrics.json"  # written by run beside the log
    assert invoke("report", str(folder / "neso.h5"), "--baseline", str(neso_json)).returncode == 0
    # smc against neso's metrics: worse on some metric, so the check fails and names it
    bad = spawn_cli("report", str(folder / "smc.h5"), "--baseline", str(neso_json), "--max-regression", "5%",
                    "--allow-mismatch", "controller")
    assert bad.returncode == 1 and "baseline" in bad.stderr and "allowed 5 %" in bad.stderr
    # a report --format json file as the baseline, entries matched by scenario and controller
    both = tmp_path / "both.json"
    both.write_text(invoke("report", str(folder), "--format", "json").stdout)
    assert invoke("report", str(folder), "--baseline", str(both)).returncode == 0
    garbage = tmp_path / "garbage.json"
    garbage.write_text("[1, 2]")
    r = invoke("report", str(folder / "neso.h5"), "--baseline", str(garbage))
    assert r.returncode == 2 and "expected the metrics JSON" in r.stderr


def test_damaged_and_foreign_files_are_input_errors(logs, tmp_path):
    folder, _ = logs
    source = folder / "neso.h5"
    truncated = tmp_path / "truncated.h5"
    truncated.write_bytes(source.read_bytes()[: source.stat().st_size // 3])
    text = tmp_path / "notes.h5"
    text.write_text("not a log\n")
    corrupt = tmp_path / "corrupt.h5"
    data = bytearray(source.read_bytes())
    for offset in range(4096, len(data) - 64, 9973):
        data[offset:offset + 64] = b"\xff" * 64
    corrupt.write_bytes(bytes(data))
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = [1.0, 2.0]
    for path, fragment in ((truncated, "truncated or damaged"), (text, "not an HDF5 file"),
                           (corrupt, "damaged"), (foreign, "not an auvctl log"),
                           (tmp_path / "missing.h5", "no such file")):
        r = spawn_cli("report", str(path))
        assert r.returncode == 2, (path, r.stderr)
        assert fragment in r.stderr and str(path) in r.stderr
        assert "Traceback" not in r.stderr + r.stdout


def test_format_versions(logs, tmp_path):
    folder, _ = logs
    for version, code in (("1.7", 0), ("2.0", 2)):
        path = tmp_path / f"v{version}.h5"
        shutil.copy(folder / "neso.h5", path)
        with h5py.File(path, "r+") as f:
            f.attrs["format_version"] = version
        r = invoke("report", str(path), "--format", "json")
        assert r.returncode == code, r.stderr
        if code:
            assert "log format 2.0" in r.stderr and "reads format 1.0" in r.stderr


def test_metrics_lists_every_metric():
    rows = json.loads(invoke("metrics", "--json").stdout)
    assert [r["name"] for r in rows] == list(METRICS)
    assert all(r["unit"] and r["definition"] for r in rows)
    assert {r["lower_is_better"] for r in rows} == {True, None}
    table = invoke("metrics").stdout
    assert "pos_err_rms_after" in table and "lower" in table


def test_no_colour_or_animation_off_a_terminal(logs):
    folder, _ = logs
    for env in ({}, {"NO_COLOR": "1"}):
        r = spawn_cli("report", str(folder / "neso.h5"), "--fail-if", "pos_err_max>1", env={**os.environ, **env})
        assert r.returncode == 1
        assert "\x1b[" not in r.stdout and "\x1b[" not in r.stderr


def test_plots_from_logs(logs, tmp_path):
    folder, _ = logs
    r = invoke("report", str(folder), "--plots", str(tmp_path / "figs"))
    assert r.returncode == 0, r.stderr
    pngs = sorted((tmp_path / "figs").glob("*.png"))
    assert len(pngs) == 4 and all(p.stat().st_size > 10_000 for p in pngs)


def clean_env(**extra: str) -> dict[str, str]:
    """A shell's environment with nothing of this session: no virtual environment on the PATH."""
    return {"HOME": os.environ.get("HOME", "/tmp"), "PATH": "/usr/bin:/bin", "LANG": "C.UTF-8", **extra}


def test_ci_gate_script(tmp_path):
    """examples/ci-gate.sh, from a clean environment with the README's set-up (the checkout's .venv):
    passes against its own baseline, fails on a regression and on a threshold, writes JUnit and Markdown."""
    from junitparser import JUnitXml

    scenario = tmp_path / "gate.yaml"
    scenario.write_text((ROOT / "scenarios/paper_case1.yaml").read_text().replace("duration: 628.0", "duration: 60.0"))
    assert "duration: 60.0" in scenario.read_text()
    out = tmp_path / "out"
    readme = ROOT / ".venv/bin/auvctl"  # the README's set-up, which the script finds by itself
    auvctl = readme if readme.exists() else BIN / "auvctl"  # another installation is named by AUVCTL
    installed = {} if auvctl == readme else {"AUVCTL": str(auvctl)}
    env = clean_env(OUT_DIR=str(out), MAX_RMS="10", **installed)  # the first 60 s are mostly the initial approach

    def gate(*args, **extra):
        return subprocess.run(["bash", str(ROOT / "examples/ci-gate.sh"), *args], capture_output=True, text=True,
                              env={**env, **extra}, cwd=tmp_path, timeout=300)

    first = subprocess.run([str(auvctl), "run", str(scenario), "--out", str(tmp_path / "base.h5")], env=env,
                           capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    baseline = tmp_path / "base.metrics.json"
    summary = tmp_path / "step-summary.md"
    passing = gate(str(scenario), str(baseline), GITHUB_STEP_SUMMARY=str(summary))
    assert passing.returncode == 0, passing.stderr
    assert "all checks passed" in passing.stderr
    suite = next(iter(JUnitXml.fromfile(str(out / "junit.xml"))))
    assert (suite.tests, suite.failures) == (1 + 2 + 6, 0)  # the run, two thresholds, six compared metrics
    assert "**PASS**: all 9 checks passed." in summary.read_text()
    regressed = gate(str(scenario), str(baseline), "--set", "controller.gains.k1=3", GITHUB_STEP_SUMMARY=str(summary))
    assert regressed.returncode == 1
    assert "pos_err_rms_after" in regressed.stderr and "baseline" in regressed.stderr
    failed = [line for line in regressed.stderr.splitlines() if line.startswith("FAIL ")]
    suite = next(iter(JUnitXml.fromfile(str(out / "junit.xml"))))
    assert suite.failures == len(failed) > 0
    assert summary.read_text().count("## auvctl report") == 2  # appended, pass or fail
    assert f"**FAIL**: {len(failed)} of 9 checks failed." in (out / "summary.md").read_text()
    strict = gate(str(scenario), str(baseline), MAX_RMS="0.01")
    assert strict.returncode == 1 and "fails 'pos_err_rms_after>0.01'" in strict.stderr
    assert gate(str(tmp_path / "missing.yaml"), str(baseline)).returncode == 2
    assert gate(str(scenario)).returncode == 2
    lost = gate(str(scenario), str(baseline), AUVCTL=str(tmp_path / "nowhere/auvctl"))
    assert lost.returncode == 2 and "not found; install auvctl as the README says, or set AUVCTL" in lost.stderr
