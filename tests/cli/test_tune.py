"""auvctl tune through the command line, and tuned values applied by run and compare."""

from __future__ import annotations

import json
from functools import partial
from pathlib import Path

import pytest

import auvctl
from auvctl.config.overlay import read_overlay
from auvctl.core.errors import AuvctlError
from auvctl.studies.compare import compare
from auvctl.studies.tune import read_history
from tests.conftest import spawn_cli
from tests.paths import SCENARIOS

CASE2 = SCENARIOS / "paper_case2.yaml"


cli = partial(spawn_cli, timeout=600)


@pytest.fixture(scope="module")
def tuned(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tune") / "smc"
    r = cli("tune", str(CASE2), "-c", "smc", "-p", "controller.gains.kT=0.2:10:log", "--objective",
            "pos_err_rms_after", "--constraint", "sat_frac_tau_r<=0.2", "--budget", "6", "--method", "random",
            "--seed", "3", "--set", "duration=30", "--out", str(out), "--workers", "2")
    assert r.returncode == 0, r.stderr
    assert "tuned smc: best of 6 evaluations" in r.stdout
    return out


def test_tune_writes_history_overlay_and_figure(tuned):
    rows = read_history(tuned)
    assert len(rows) == 6 and (tuned / "convergence.png").stat().st_size > 0
    overlay = read_overlay(tuned / "best.yaml")
    best = min(rows, key=lambda r: r.objective)
    assert overlay.controller == "smc"
    assert overlay.set == [f"controller.gains.kT={best.params['controller.gains.kT']!r}"]
    r = cli("report", str(tuned), "--format", "json")
    assert r.returncode == 0 and json.loads(r.stdout)["evaluations"][0]["objective"] == best.objective
    r = cli("report", str(tuned), "--format", "csv")
    assert r.stdout.splitlines()[0] == "index,objective,penalised,controller.gains.kT,why penalised"


def test_run_params_applies_exactly_the_tuned_values(tuned, tmp_path):
    best = min(read_history(tuned), key=lambda r: r.objective)
    r = cli("run", str(CASE2), "--params", str(tuned / "best.yaml"), "--set", "duration=30",
            "--out", str(tmp_path / "t.h5"), "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["controller"] == "smc" and data["metrics"]["pos_err_rms_after"] == best.objective
    log = auvctl.read_log(tmp_path / "t.h5")
    assert log.controller["gains"]["kT"] == best.params["controller.gains.kT"]


def test_compare_tuned_folder_and_params(tuned, tmp_path):
    best = min(read_history(tuned), key=lambda r: r.objective)
    r = cli("compare", str(CASE2), "-c", "neso_backstepping,smc", "--tuned", str(tuned.parent), "--set", "duration=30",
            "--out", str(tmp_path / "c"), "--json")
    assert r.returncode == 0, r.stderr
    runs = {x["controller"]: x for x in json.loads(r.stdout)["runs"]}
    assert runs["smc"]["metrics"]["pos_err_rms_after"] == best.objective
    sc = auvctl.load_scenario(CASE2, ["duration=30"])
    with pytest.raises(AuvctlError, match="not among the compared controllers"):
        compare(sc, ["neso_backstepping"], tuned={"smc": ["controller.gains.kT=1.0"]})
    r = cli("compare", str(CASE2), "--tuned", str(tmp_path))
    assert r.returncode == 2 and "no */best.yaml" in r.stderr


def test_tune_takes_the_shared_figure_options(tmp_path):
    from tests.conftest import invoke_cli

    args = ["tune", str(CASE2), "-c", "smc", "-p", "controller.gains.kT=0.2:10:log", "--objective", "pos_err_rms",
            "--budget", "2", "--method", "random", "--set", "duration=5", "--workers", "1"]
    taken = tmp_path / "taken"
    taken.write_text("not a folder")
    r = invoke_cli(*args, "--out", str(tmp_path / "refused"), "--plots", str(taken), "--svg")
    assert r.returncode == 2 and "not a folder" in r.stderr and not (tmp_path / "refused").exists()  # before a run
    r = invoke_cli(*args, "--out", str(tmp_path / "t"), "--plots", str(tmp_path / "figs"), "--svg")
    assert r.returncode == 0, r.stderr
    figure = tmp_path / "figs" / "convergence.svg"
    assert f"figures: {figure}" in r.stderr and figure.read_text().lstrip().startswith("<?xml")
    assert (tmp_path / "t" / "convergence.png").stat().st_size > 0  # the folder's own figure stays
