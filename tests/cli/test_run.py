"""End-to-end CLI tests: the in-process runner (invoke_cli) on the shipped scenarios, and real subprocess calls."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

import auvctl
from auvctl.analysis.metrics import compute_metrics
from auvctl.io.log import metrics_path, read_log, read_stored_metrics
from tests.conftest import invoke_cli as invoke
from tests.conftest import spawn_cli
from tests.paths import BAD, SCENARIOS


def test_run_writes_log_and_metrics_and_prints_table(short_scenario_file, tmp_path):
    log = tmp_path / "short.h5"
    r = invoke("run", str(short_scenario_file), "--out", str(log))
    assert r.returncode == 0, r.stderr
    assert "pos_err_max" in r.stdout and "sat_frac_tau_r" in r.stdout
    assert "success" in r.stdout and str(log) in r.stdout
    assert log.exists() and metrics_path(log).exists()
    with h5py.File(log) as f:
        assert f.attrs["status"] == "success"
        assert {"time", "plant", "inputs", "reference", "guidance", "errors", "disturbance", "controller"} <= set(f)
    stored = json.loads(metrics_path(log).read_text())
    assert stored["metrics"] == read_stored_metrics(log)
    assert compute_metrics(read_log(log), transient=stored["transient"]) == stored["metrics"]


def test_run_json_stdout_is_only_json(short_scenario_file, tmp_path):
    log = tmp_path / "short.h5"
    r = invoke("run", str(short_scenario_file), "--out", str(log), "--json", "--transient", "10")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["status"] == "success" and data["transient"] == 10.0
    assert data["metrics"] == compute_metrics(read_log(log), transient=10.0)
    assert data["integrator"]["method"] == "rosenbrock" and data["integrator"]["n_rhs"] > 0


def test_run_default_out_is_runs_name(short_scenario_file, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = invoke("run", str(short_scenario_file), "--json")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "runs" / "paper_case2.h5").exists()


def test_run_set_override_reaches_the_log(short_scenario_file, tmp_path):
    log = tmp_path / "o.h5"
    r = invoke("run", str(short_scenario_file), "-o", str(log), "--set", "controller.gains.k1=7.5",
               "--set", "duration=5")
    assert r.returncode == 0, r.stderr
    back = read_log(log)
    assert back.controller["gains"]["k1"] == 7.5
    assert auvctl.parse_scenario(back.scenario_yaml).duration == 5.0


@pytest.mark.parametrize("path", sorted(BAD.glob("*.yaml")), ids=lambda p: p.name)
def test_bad_scenarios_exit_2_with_located_message(path):
    for command in ("run", "validate"):
        r = invoke(command, str(path))
        assert r.returncode == 2, r.stderr
        fragment = path.read_text().splitlines()[0][len("# expect: "):]
        assert fragment in r.stderr
        assert r.stdout == ""
        assert "Traceback" not in r.stderr


def test_missing_file_exits_2():
    r = invoke("run", "no/such/scenario.yaml")
    assert r.returncode == 2
    assert r.stderr.strip() == "error: no/such/scenario.yaml: no such file"


def test_failed_simulation_exits_3_and_keeps_the_partial_log(short_scenario_file, tmp_path):
    log = tmp_path / "div.h5"
    r = invoke("run", str(short_scenario_file), "-o", str(log), "--set", "integrator.method=rk4",
               "--set", "integrator.step=2e-3", "--json")
    assert r.returncode == 3
    assert json.loads(r.stdout)["status"] == "failed"
    assert "simulation failed: the state controller/" in r.stderr and "the closed loop diverged" in r.stderr
    with h5py.File(log) as f:
        assert f.attrs["status"] == "failed" and f.attrs["reason"] == "diverged"
        assert 0 < f.attrs["failure_time"] < 60 and f["time"].shape[0] > 0


def test_failed_run_prints_its_failure_once(short_scenario_file, tmp_path):
    r = invoke("run", str(short_scenario_file), "-o", str(tmp_path / "div.h5"), "--set", "integrator.method=rk4",
               "--set", "integrator.step=2e-3")
    assert r.returncode == 3
    assert (r.stdout + r.stderr).count("the closed loop diverged") == 1, r.stderr
    assert "simulation failed: the state controller/" in r.stderr
    assert "\nfailed; rk4: " in r.stdout  # the outcome and the integrator's effort stay in the summary


def test_validate_ok():
    r = invoke("validate", str(SCENARIOS / "paper_case2_printed.yaml"))
    assert r.returncode == 0
    assert "ok" in r.stdout and "3 position jump(s) allowed" in r.stdout


def test_validate_help_says_allow_plugins_imports_nothing_there():
    validate, run = invoke("validate", "--help").stdout, invoke("run", "--help").stdout
    line = next(x for x in validate.splitlines() if x.strip().startswith("--allow-plugins"))
    assert "nothing is imported" in line and "runs their code" not in line
    assert "runs their code" in next(x for x in run.splitlines() if x.strip().startswith("--allow-plugins"))


def test_validate_checks_every_file_and_fails_if_any_is_bad():
    bad = BAD / "typo_key.yaml"
    r = invoke("validate", str(SCENARIOS / "paper_case1.yaml"), str(bad), str(SCENARIOS / "paper_case2.yaml"))
    assert r.returncode == 2
    assert r.stdout.count(": ok: ") == 2 and "plant paper" in r.stdout
    assert "typo_key.yaml:8:3: controller.gainz: unknown key" in r.stderr


def test_vehicles_lists_registry():
    r = invoke("vehicles", "--json")
    assert r.returncode == 0
    specs = {s["name"]: s for s in json.loads(r.stdout)}
    assert specs["paper"]["params"]["Xu"]["default"] == 20.0


def test_controllers_lists_registry():
    r = invoke("controllers", "--json")
    assert r.returncode == 0
    specs = {s["name"]: s for s in json.loads(r.stdout)}
    assert {"neso_backstepping", "no_neso"} <= set(specs)
    assert specs["neso_backstepping"]["gains"]["k1"]["default"] == 10.0
    assert "k11" not in specs["no_neso"]["gains"]
    r = invoke("controllers")
    assert r.returncode == 0 and "gains.k22" in r.stdout


def test_version():
    r = invoke("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"auvctl {auvctl.__version__}"


@pytest.mark.parametrize("command", ["run", "compare", "batch", "report", "metrics", "validate", "controllers"])
def test_every_command_has_help_with_examples(command):
    r = invoke(command, "--help")
    assert r.returncode == 0
    assert "Examples" in r.stdout and "auvctl " + command in r.stdout


def test_help_keeps_bracketed_and_wrapped_text():
    """Help is plain text (click's conventions): square brackets are not eaten as markup, docstring
    lines are re-flowed."""
    text = " ".join(re.sub("[│╭╮╰╯─]", " ", invoke("compare", "--help").stdout).split())
    assert "(default: the first)" in text and "(default: runs/NAME-compare)" in text
    assert "else the values it shares by name" in text


def test_subprocess_run_case1(tmp_path):
    """The README's first command, as a real process: Case 1 simulated, table printed, log written."""
    log = tmp_path / "case1.h5"
    p = spawn_cli("run", str(SCENARIOS / "paper_case1.yaml"), "--out", str(log), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "paper_case1 / neso_backstepping" in p.stdout and "pos_err_rms_after" in p.stdout
    assert p.stderr == ""
    m = compute_metrics(read_log(log))
    assert m == read_stored_metrics(log)
    assert m["pos_err_max"] == pytest.approx(8.017, rel=2e-3)


def test_subprocess_bad_input_no_traceback(tmp_path):
    p = spawn_cli("run", str(BAD / "negative_gain.yaml"), cwd=tmp_path)
    assert p.returncode == 2
    assert p.stderr.startswith("error: ") and "Traceback" not in p.stderr
    assert "negative_gain.yaml:8:9: controller.gains.k1: Input should be greater than 0" in p.stderr


def test_console_script_is_installed():
    exe = Path(sys.executable).with_name("auvctl")
    assert exe.exists(), "pip install -e . should install the auvctl console script"
    p = subprocess.run([str(exe), "--version"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.strip() == f"auvctl {auvctl.__version__}"


def test_report_on_a_study_folder_refuses_log_checks(tmp_path):
    """A folder holding a sweep's manifest or a tune's history is reported as that study; the log
    checks (--fail-if, --baseline) are refused with exit 2, and the sweep's hint names its logs."""
    sweep, tune = tmp_path / "sweep", tmp_path / "tune"
    sweep.mkdir()
    tune.mkdir()
    (sweep / "manifest.jsonl").write_text("")
    (tune / "history.jsonl").write_text("")
    r = invoke("report", str(sweep), "--fail-if", "pos_err_max>1")
    assert r.returncode == 2 and r.stdout == ""
    assert "--fail-if, --baseline and --junit check logs, not a sweep's statistics" in r.stderr
    assert f"auvctl report {sweep / 'runs'}" in r.stderr
    r = invoke("report", str(tune), "--baseline", "x.json")
    assert r.returncode == 2 and "not a tune's history" in r.stderr
    r = invoke("report", str(tune), "--format", "csv")
    assert r.returncode == 0 and r.stdout == "index,objective,penalised,why penalised\n"
