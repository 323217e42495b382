"""compare: controllers side by side on the same scenario; failures reported, the others still run."""

from __future__ import annotations

import csv
import dataclasses
import io
import json

import numpy as np
import pytest

import auvctl
from auvctl.controllers import temporary
from auvctl.controllers.smc import SMC, smc_rhs
from auvctl.core.errors import AuvctlError
from auvctl.io.log import read_log
from auvctl.studies.compare import compare
from tests.conftest import invoke_cli
from tests.paths import SCENARIOS


def _explodes(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    smc_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig)
    if t > 1.0:
        raise RuntimeError("controller bug")


def _diverges(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    smc_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig)
    if t > 1.0:
        cmd[0] = np.nan


def _infinite_command(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    smc_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig)
    if t > 1.0:
        cmd[1] = -np.inf  # the actuator saturates it, so the states stay finite


BROKEN = (dataclasses.replace(SMC, name="test_explodes", rhs=_explodes),
          dataclasses.replace(SMC, name="test_diverges", rhs=_diverges),
          dataclasses.replace(SMC, name="test_infinite_command", rhs=_infinite_command))


@pytest.fixture
def broken_controllers():
    """The three failing controllers above, registered for one test only."""
    with temporary(*BROKEN):
        yield


@pytest.fixture(scope="module")
def short():
    return auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", ["duration=30"])


def test_same_conditions_one_log_each_and_ratios(short, tmp_path):
    comp = compare(short, ["neso_backstepping", "no_neso", "smc"], baseline="no_neso", out_dir=tmp_path)
    assert comp.all_ok and comp.baseline == "no_neso"
    logs = {r.controller: read_log(r.log) for r in comp.runs}
    assert {r.log.name for r in comp.runs} == {f"paper_case2__{c}.h5" for c in logs}
    first = logs["neso_backstepping"]
    for name, log in logs.items():
        assert log.controller["name"] == name
        np.testing.assert_array_equal(log.time, first.time)
        for key in ("plant/x", "plant/y", "plant/psi", "plant/u"):
            assert log[key][0] == first[key][0]
        np.testing.assert_array_equal(log["reference/xt"], first["reference/xt"])
    base = next(r for r in comp.runs if r.controller == "no_neso")
    assert all(v == 1.0 for k, v in comp.ratios["no_neso"].items() if v is not None)
    neso = next(r for r in comp.runs if r.controller == "neso_backstepping")
    assert comp.ratios["neso_backstepping"]["pos_err_max"] == pytest.approx(
        neso.metrics["pos_err_max"] / base.metrics["pos_err_max"])


def test_no_neso_carries_the_backstepping_gains(short):
    tuned = short.model_copy(update={"controller": short.controller.model_copy(
        update={"gains": short.controller.gains.model_copy(update={"k1": 7.0, "xi": 0.8})})})
    other = tuned.with_controller("no_neso").controller
    assert other.gains.k1 == 7.0 and other.gains.xi == 0.8
    shared = other.gains.model_dump()
    assert shared == {k: v for k, v in tuned.controller.gains.model_dump().items() if k in shared}
    assert tuned.with_controller("smc").controller.gains.kr == tuned.controller.gains.kr


def test_controllers_section_overrides(tmp_path):
    # Replace the shipped controllers section: a second 'controllers' key would be a duplicate key.
    text = (SCENARIOS / "paper_case2.yaml").read_text().split("\ncontrollers:")[0]
    text += "\ncontrollers:\n  smc:\n    gains: {eta1: 0.25}\n"
    path = tmp_path / "s.yaml"
    path.write_text(text)
    sc = auvctl.load_scenario(path)
    assert sc.with_controller("smc").controller.gains.eta1 == 0.25
    assert sc.with_controller("smc").controller.gains.phi1 == 0.05


def test_failures_are_reported_and_others_complete(short, tmp_path, broken_controllers):
    comp = compare(short, ["neso_backstepping", "test_explodes", "test_diverges", "smc"], out_dir=tmp_path)
    status = {r.controller: r for r in comp.runs}
    assert status["neso_backstepping"].ok and status["smc"].ok
    assert status["test_explodes"].status == "failed" and status["test_explodes"].reason == "exception"
    assert "controller bug" in status["test_explodes"].message
    assert read_log(status["test_explodes"].log).reason == "exception"  # a run that raised has its log too
    assert status["test_diverges"].status == "failed" and status["test_diverges"].reason == "nonfinite"
    assert read_log(status["test_diverges"].log).status == "failed"
    assert not comp.all_ok


def test_non_finite_signal_with_finite_states_is_a_failure(short, broken_controllers):
    r = auvctl.simulate(short.with_controller("test_infinite_command"))
    assert r.status == "failed" and r.reason == "nonfinite"
    assert "inputs/tau2 is non-finite" in r.message
    assert 1.0 < r.failure_time < 1.1


def test_bad_requests():
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", ["duration=5"])
    with pytest.raises(AuvctlError, match="did you mean 'smc'"):
        compare(sc, ["neso_backstepping", "smcc"])
    with pytest.raises(AuvctlError, match="listed twice"):
        compare(sc, ["smc", "smc"])
    with pytest.raises(AuvctlError, match="baseline 'no_neso' is not among"):
        compare(sc, ["smc"], baseline="no_neso")


def _cli(*args):
    return invoke_cli("compare", str(SCENARIOS / "paper_case2.yaml"), "--set", "duration=20", *args)


def test_cli_table(tmp_path):
    r = _cli("--controllers", "neso_backstepping,no_neso,smc", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    header = next(line for line in r.stdout.splitlines() if "neso_backstepping" in line and "no_neso" in line)
    assert "smc" in header
    assert "(x" in r.stdout  # ratios to the baseline
    assert len(list(tmp_path.glob("*.h5"))) == 3


def test_cli_json_and_csv_parse(tmp_path):
    r = _cli("-c", "neso_backstepping,smc", "--out", str(tmp_path), "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert [run["controller"] for run in data["runs"]] == ["neso_backstepping", "smc"]
    r = _cli("-c", "neso_backstepping,smc", "--out", str(tmp_path), "--csv", "--force")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert {row["controller"] for row in rows} == {"neso_backstepping", "smc"}
    smc_max = next(row for row in rows if row["controller"] == "smc" and row["metric"] == "pos_err_max")
    assert float(smc_max["value"]) == pytest.approx(data["runs"][1]["metrics"]["pos_err_max"])
    assert float(smc_max["ratio_to_baseline"]) == pytest.approx(data["runs"][1]["ratios"]["pos_err_max"])


def test_cli_compares_every_built_in_controller_by_default(tmp_path, broken_controllers):
    from auvctl.controllers import built_in_controllers

    assert built_in_controllers() == ["neso_backstepping", "no_neso", "smc", "los_pid"]  # test_explodes: not built in
    r = _cli("--out", str(tmp_path), "--json")
    assert r.returncode == 0, r.stderr
    assert [run["controller"] for run in json.loads(r.stdout)["runs"]] == built_in_controllers()


def test_cli_failed_run_exit_3_others_shown(tmp_path, broken_controllers):
    r = _cli("-c", "neso_backstepping,test_explodes,smc", "--out", str(tmp_path))
    assert r.returncode == 3
    assert "failed" in r.stdout and "test_explodes failed: RuntimeError: controller bug" in r.stderr
    assert len(list(tmp_path.glob("*.h5"))) == 3  # the failed run's log too, with its status and reason
    back = read_log(tmp_path / "paper_case2__test_explodes.h5")
    assert (back.status, back.reason) == ("failed", "exception") and "controller bug" in back.message


def test_cli_usage_errors_exit_2(tmp_path):
    r = _cli("-c", "neso_backstepping,smcc", "--out", str(tmp_path))
    assert r.returncode == 2 and "did you mean 'smc'" in r.stderr
    r = _cli("--json", "--csv")
    assert r.returncode == 2 and "cannot be used together" in r.stderr


def test_cli_plots(tmp_path):
    r = _cli("-c", "neso_backstepping,smc", "--out", str(tmp_path), "--plots", str(tmp_path / "figs"), "--svg")
    assert r.returncode == 0, r.stderr
    svgs = sorted(p.name for p in (tmp_path / "figs").glob("*.svg"))
    assert svgs == [f"paper_case2_{n}.svg" for n in ("disturbances", "inputs", "tracking", "trajectory")]
