"""Sweeps: expansion and seeded draws, the local and Dask executors, fault injection, resume, and
sweep-file errors in the project's format."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from auvctl.analysis.metrics import compute_metrics
from auvctl.config.reading import load_scenario, scenario_values
from auvctl.core.errors import AuvctlError, OutputError, ScenarioError, ScenarioErrors
from auvctl.core.registry import allow_plugins
from auvctl.io import log as log_module
from auvctl.io.log import read_log
from auvctl.io.study_folder import MANIFEST
from auvctl.studies.executors import DaskExecutor, LocalExecutor
from auvctl.studies.sweep import (
    SweepSpec,
    draw,
    expand,
    load_sweep,
    parse_draw,
    read_done,
    run_one,
    run_sweep,
)
from tests.paths import ROOT, SWEEP_DATA

DATA = SWEEP_DATA
BASE = "base.yaml"


@pytest.fixture(autouse=True)
def plugins_allowed() -> Iterator[None]:
    """base.yaml's controller is faulty:SPEC (fault injection), a module:attribute reference: code, so opted in;
    the workers, the Dask ones included, and the CLI subprocesses inherit the decision."""
    with allow_plugins():
        yield


def spec(**kw) -> SweepSpec:
    return SweepSpec.model_validate({"scenario": BASE, **kw})


def metrics_by_run(folder: Path) -> dict:
    return {k: (row.record.status, row.record.metrics) for k, row in read_done(folder).items()}


# ---------------------------------------------------------------------------------------------
# Expansion and draws


def test_expand_is_controllers_x_grid_x_samples_with_paired_draws():
    s = spec(controllers=["faulty:SPEC", "smc"],
             grid={"initial_state.u": [0.3, 0.6], "controller.gains.kT": [1.0, 2.0, 3.0]},
             random={"initial_state.x": "uniform(-3, 3)", "initial_state.psi": "normal(0, 0.1)"}, samples=4, seed=7)
    runs = expand(s, DATA)
    assert len(runs) == 2 * 6 * 4
    assert runs[0].run_id == "faulty:SPEC/p000/s0000" and runs[-1].run_id == "smc/p005/s0003"
    assert runs[5].grid == {"initial_state.u": 0.3, "controller.gains.kT": 2.0}
    by_sample = {}
    for r in runs:  # the same draws for every grid point and controller
        by_sample.setdefault(r.sample, set()).add(tuple(sorted(r.random.items())))
    assert all(len(v) == 1 for v in by_sample.values()) and len(by_sample) == 4
    assert all(-3 <= r.random["initial_state.x"] <= 3 for r in runs)
    assert f"x: {runs[0].random['initial_state.x']!r}" in runs[0].scenario_yaml
    assert len({r.log for r in runs}) == len(runs)


def test_draws_are_reproducible_and_independent_of_other_axes():
    a = [draw("uniform", [0, 1], 3, s, "k") for s in range(5)]
    assert a == [draw("uniform", [0, 1], 3, s, "k") for s in range(5)]
    assert a != [draw("uniform", [0, 1], 4, s, "k") for s in range(5)]
    one = expand(spec(random={"initial_state.x": "uniform(-1, 1)"}, samples=3, seed=1), DATA)
    two = expand(spec(random={"initial_state.x": "uniform(-1, 1)", "initial_state.y": "normal(48, 1)"}, samples=3,
                      seed=1), DATA)
    assert [r.random["initial_state.x"] for r in one] == [r.random["initial_state.x"] for r in two]
    assert {draw("choice", ["a", "b", "c"], 0, s, "c") for s in range(50)} == {"a", "b", "c"}


@pytest.mark.parametrize("text, fragment", [
    ("uniform(1)", "two finite numbers"), ("uniform(2, 1)", "a < b"), ("normal(0, -1)", "std > 0"),
    ("choice()", "at least one"), ("gauss(0, 1)", "is not uniform"), ("uniform(a, 1)", "two finite numbers"),
])
def test_bad_draws(text, fragment):
    with pytest.raises(ValueError, match=fragment.replace("(", r"\(")):
        parse_draw(text, "k")


def test_a_value_that_makes_an_invalid_scenario_names_the_run():
    with pytest.raises(AuvctlError, match=r"run faulty:SPEC/p001/s0000: .*controller.gains.kT"):
        expand(spec(grid={"controller.gains.kT": [1.0, -1.0]}), DATA)


def test_sweep_file_errors_are_located(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(f"scenario: {DATA / BASE}\nsamples: 0\ngrid:\n  initial_state.u: []\n"
                    "random:\n  initial_state.x: uniform(3, 1)\nsurprise: 1\n")
    with pytest.raises(ScenarioErrors) as exc:
        load_sweep(path)
    text = str(exc.value)
    assert f"{path}:2:10: samples: Input should be greater than or equal to 1" in text
    assert f"{path}:4:3: grid: grid axis 'initial_state.u' has no values" in text  # the grid mapping's position
    assert "a < b" in text and f"{path}:7:1: surprise: unknown key" in text
    path.write_text("scenario: x.yaml\nseed: yes\n")
    with pytest.raises((ScenarioError, ScenarioErrors), match=r"s.yaml:2:7: seed"):
        load_sweep(path)


# ---------------------------------------------------------------------------------------------
# Running


def _grid_sweep(**kw) -> SweepSpec:
    base = dict(controllers=["faulty:SPEC", "smc"], grid={"controller.gains.kT": [1.5, 2.5]},
                random={"initial_state.x": "uniform(-3, -1)"}, samples=2, seed=3)
    return spec(**{**base, **kw})


def test_local_sweep_persists_every_run(tmp_path):
    out = run_sweep(_grid_sweep(), DATA, tmp_path, LocalExecutor(2))
    assert out.total == 8 and len(out.executed) == 8 and not out.failed and not out.interrupted
    rows = read_done(tmp_path)
    assert len(rows) == 8 and all(r.record.ok for r in rows.values())
    row = rows["smc/p001/s0001"]
    log = read_log(tmp_path / row.record.log)
    assert log.ok and log.controller["name"] == "smc" and log.controller["gains"]["kT"] == 2.5
    assert log["plant/x"][0] == row.at.random["initial_state.x"]
    assert row.record.metrics["pos_err_max"] == pytest.approx(compute_metrics(log, 20.0)["pos_err_max"])


def test_dask_local_cluster_gives_the_same_results_as_local_processes(tmp_path):
    run_sweep(_grid_sweep(), DATA, tmp_path / "local", LocalExecutor(2))
    dask = DaskExecutor(workers=2)
    try:
        run_sweep(_grid_sweep(), DATA, tmp_path / "dask", dask)
    finally:
        dask.close()
    assert metrics_by_run(tmp_path / "local") == metrics_by_run(tmp_path / "dask")
    a = read_log(tmp_path / "local" / "runs" / "smc__p001__s0000.h5")
    b = read_log(tmp_path / "dask" / "runs" / "smc__p001__s0000.h5")
    for name in a.names():
        np.testing.assert_array_equal(a[name], b[name])


def test_dask_executor_on_an_existing_scheduler_address(tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        dask = DaskExecutor(scheduler=cluster.scheduler_address)
        try:
            out = run_sweep(spec(controllers=["smc"], grid={"controller.gains.kT": [1.5, 2.5]}), DATA, tmp_path, dask)
        finally:
            dask.close()
    assert len(out.executed) == 2 and not out.failed
    with pytest.raises(AuvctlError, match="cannot reach the Dask scheduler"):
        DaskExecutor(scheduler="tcp://127.0.0.1:9", connect_timeout=1.0)


def test_faults_are_recorded_and_the_other_runs_persisted(tmp_path):
    s = spec(controllers=["faulty:SPEC", "smc"], grid={"controller.gains.mode": [0, 1, 2, 3]}, run_timeout=1.0)
    out = run_sweep(s, DATA, tmp_path, LocalExecutor(2))
    rows = read_done(tmp_path)
    assert len(rows) == 8
    status = {k: (r.record.status, r.record.reason or "") for k, r in rows.items()}
    assert status["faulty:SPEC/p000/s0000"] == ("success", "")
    assert status["faulty:SPEC/p001/s0000"] == ("failed", "exception")
    assert "injected fault" in rows["faulty:SPEC/p001/s0000"].record.message
    assert status["faulty:SPEC/p002/s0000"] == ("failed", "worker_crashed")
    assert "signal 9" in rows["faulty:SPEC/p002/s0000"].record.message
    assert status["faulty:SPEC/p003/s0000"] == ("failed", "timeout")
    assert all(status[f"smc/p{p:03d}/s0000"] == ("success", "") for p in range(4))
    assert sorted(out.failed) == ["faulty:SPEC/p001/s0000", "faulty:SPEC/p002/s0000", "faulty:SPEC/p003/s0000"]
    assert all((tmp_path / r.record.log).exists() for r in rows.values() if r.record.ok)


def test_local_workers_write_their_runs_logs_and_the_driver_those_of_dead_workers(tmp_path, monkeypatch):
    writers = tmp_path / "writers.txt"  # one line per log written: the writing process and the log's name
    real = log_module.write_image  # a log's write to disk, however it was staged

    def write(path, *args, **kwargs):
        with writers.open("a") as fh:
            fh.write(f"{os.getpid()} {Path(path).name}\n")
        return real(path, *args, **kwargs)

    monkeypatch.setattr(log_module, "write_image", write)  # the forked workers inherit it
    s = spec(controllers=["faulty:SPEC"], grid={"controller.gains.mode": [0, 1, 2]})  # ok, raises, kills its worker
    run_sweep(s, DATA, tmp_path / "out", LocalExecutor(2))
    by_log = {name: int(pid) for pid, name in (line.split() for line in writers.read_text().splitlines())}
    assert sorted(by_log) == [f"faulty_SPEC__p{p:03d}__s0000.h5" for p in range(3)]
    assert by_log["faulty_SPEC__p002__s0000.h5"] == os.getpid()  # its worker died: the driver wrote its log
    assert os.getpid() not in (by_log["faulty_SPEC__p000__s0000.h5"], by_log["faulty_SPEC__p001__s0000.h5"])
    rows = read_done(tmp_path / "out")
    for row in rows.values():  # every log, whoever wrote it, is the run's: its status and reason
        back = read_log(tmp_path / "out" / row.record.log)
        assert (back.status, back.reason) == (row.record.status, row.record.reason or "")
    reasons = [rows[f"faulty:SPEC/p{p:03d}/s0000"].record.reason for p in range(3)]
    assert reasons == [None, "exception", "worker_crashed"]


def test_each_log_holds_its_own_runs_scenario_as_its_worker_would_write_it(tmp_path):
    """The driver sends each run's YAML with its values (the worker does not make it again): every log holds its
    own run's text, which is what the worker's scenario would have written."""
    from auvctl.config.reading import scenario_from_values

    s = spec(controllers=["smc"], grid={"controller.gains.kT": [1.5, 2.5]},
             random={"initial_state.x": "uniform(-3, -1)"}, samples=2, logs=True)
    out = run_sweep(s, DATA, tmp_path / "sweep", LocalExecutor(2))
    runs = expand(s, DATA)
    assert len(out.executed) == len(runs) == 4 and not out.failed
    texts = set()
    for run in runs:
        logged = read_log(tmp_path / "sweep" / run.log).scenario_yaml
        assert logged == run.scenario_yaml == scenario_from_values(run.values, DATA).to_yaml(), run.run_id
        texts.add(logged)
    assert len(texts) == 4


def test_a_run_sends_its_signals_back_only_for_the_driver_to_log(tmp_path):
    sc = load_scenario(DATA / BASE)
    args = ("faulty:SPEC/p000/s0000", scenario_values(sc), sc.to_yaml(), str(DATA), None, 20.0)  # as a driver sends it
    logged = run_one(*args, str(tmp_path / "a.h5"), False)  # local workers: the log written there, no signals back
    assert logged.ok and logged.run_id == "faulty:SPEC/p000/s0000" and logged.result is None
    assert logged.log == tmp_path / "a.h5" and read_log(tmp_path / "a.h5").ok
    assert run_one(*args, None, True).result is not None  # a remote worker: the driver writes the log
    assert run_one(*args, None, False).result is None  # no logs: metrics only
    out = run_sweep(spec(controllers=["smc"], grid={"controller.gains.kT": [1.5, 2.5]}, logs=False), DATA,
                    tmp_path / "nologs", LocalExecutor(2))
    assert len(out.executed) == 2 and all(row.record.log is None for row in read_done(tmp_path / "nologs").values())
    assert not list((tmp_path / "nologs").rglob("*.h5"))


def test_resume_after_an_interruption_runs_exactly_the_missing_runs(tmp_path):
    s = _grid_sweep()
    seen = []
    first = run_sweep(s, DATA, tmp_path / "a", LocalExecutor(1),
                      progress=lambda done, failed, total, now: seen.append(now), stop=lambda: len(seen) > 3)
    assert first.interrupted and len(first.executed) == 3
    with (tmp_path / "a" / MANIFEST).open("a") as fh:
        fh.write('{"run_id": "smc/p000/s00')  # a driver killed mid-line
    with pytest.raises(OutputError, match="--resume"):
        run_sweep(s, DATA, tmp_path / "a", LocalExecutor(1))
    second = run_sweep(s, DATA, tmp_path / "a", LocalExecutor(2), resume=True)
    assert second.skipped == 3
    assert sorted(second.executed) == sorted({r.run_id for r in expand(s, DATA)} - set(first.executed))
    whole = run_sweep(s, DATA, tmp_path / "b", LocalExecutor(2))
    assert len(whole.executed) == 8
    assert metrics_by_run(tmp_path / "a") == metrics_by_run(tmp_path / "b")
    with pytest.raises(OutputError, match="different sweep"):
        run_sweep(_grid_sweep(seed=4), DATA, tmp_path / "a", LocalExecutor(1), resume=True)


def test_cli_sweep_end_to_end(tmp_path, auvctl_subprocess):
    sweep_file = tmp_path / "study.yaml"
    sweep_file.write_text(f"scenario: {DATA / BASE}\ncontrollers: [smc]\ngrid:\n  controller.gains.kT: [1.5, 2.5]\n"
                          "seed: 1\n")
    out = tmp_path / "out"
    cmd = ["sweep", str(sweep_file), "--out", str(out), "--random", "initial_state.x=uniform(-3,-1)", "--samples", "2",
           "--workers", "2"]
    r = auvctl_subprocess(*cmd)
    assert r.returncode == 0, r.stderr
    assert "4 runs (0 done before), 4 run now (0 failed)" in r.stderr
    assert len(read_done(out)) == 4
    r = auvctl_subprocess(*cmd)
    assert r.returncode == 2 and "--resume" in r.stderr
    r = auvctl_subprocess(*cmd, "--resume")
    assert r.returncode == 0 and "4 runs (4 done before), 0 run now" in r.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"scenario: {DATA / BASE}\nsamples: many\n")
    r = auvctl_subprocess("sweep", bad, timeout=120)
    assert r.returncode == 2 and f"{bad}:2:10: samples:" in r.stderr and "Traceback" not in r.stderr
    manifest = [json.loads(line) for line in (out / MANIFEST).read_text().splitlines()]
    assert {m["grid"]["controller.gains.kT"] for m in manifest} == {1.5, 2.5}
    r = auvctl_subprocess("report", out, "--format", "json", "--metrics", "pos_err_max", timeout=120)
    assert r.returncode == 0, r.stderr
    summaries = json.loads(r.stdout)["summaries"]
    assert [(x["point"], x["n"], x["metric"]) for x in summaries] == [(0, 2, "pos_err_max"), (1, 2, "pos_err_max")]
    values = [m["metrics"]["pos_err_max"] for m in manifest if m["point"] == 0]
    assert summaries[0]["mean"] == pytest.approx(np.mean(values))
    r = auvctl_subprocess("report", out, "--by", "controller", "--format", "csv", timeout=120)
    assert r.returncode == 0 and r.stdout.startswith("controller,point,grid,metric") and r.stdout.count("\nsmc,") == 4
    r = auvctl_subprocess("report", out, "--fail-if", "pos_err_max>1", timeout=120)
    assert r.returncode == 2 and "not a sweep's statistics" in r.stderr


def test_the_shipped_study_expands_to_160_runs():
    path = ROOT / "scenarios" / "sweeps" / "paper_case2_robustness.yaml"
    sweep, base_dir = load_sweep(path)
    runs = expand(sweep, base_dir)
    assert len(runs) == 4 * 4 * 10
    assert {r.controller for r in runs} == {"neso_backstepping", "no_neso", "smc", "los_pid"}
    assert all(0 <= r.random["disturbances.surge.1.phase"] < 6.3 for r in runs)
