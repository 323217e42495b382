"""Fault injection per study type (sweep, tune, compare, batch) and for run: a run that fails before
its first sample, mid-run or in its log write ends as a failed run with its reason (and its log,
where the study keeps logs, possibly of no samples); the study goes on; the CLI exits 3. And a
killed sweep driver leaves no worker behind (issue 14, classes 1 and 7).

The faults: the controllers of ``data/faults/faults.py`` (``AT_START`` raises while its initial
state is computed, ``MID_RUN`` at t > 0.5 s, ``SLOW`` is slow), a scenario value that overflows the
initial controller state (``OVERFLOW``), and ``write_log`` monkeypatched to fail for one log. Batch
and tune keep no logs, so they have no log-write fault.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from multiprocessing import Pipe
from pathlib import Path

import numpy as np
import pytest

import auvctl
from auvctl.analysis.metrics import METRICS, compute_metrics
from auvctl.analysis.report import report_logs
from auvctl.analysis.sweep_stats import failure_counts, read_manifest
from auvctl.core.outcome import Reason, Status
from auvctl.core.registry import allow_plugins
from auvctl.io import log as log_module
from auvctl.io.log import read_log, write_log
from auvctl.io.study_folder import HISTORY
from auvctl.result import RunRecord
from auvctl.studies.batch import simulate_many
from auvctl.studies.compare import compare
from auvctl.studies.executors import LocalExecutor, become_worker, watch_driver
from auvctl.studies.runs import failed_result, with_log
from auvctl.studies.sweep import SweepSpec, read_done, run_sweep
from auvctl.studies.tune import read_history, run_tune
from auvctl.studies.tune_spec import TuneSpec
from tests.conftest import spawn_cli as cli
from tests.paths import FAULTS

DATA = FAULTS
BASE = DATA / "base.yaml"
AT_START, MID_RUN, SLOW = "faults:AT_START", "faults:MID_RUN", "faults:SLOW"
OVERFLOW = ["controller.name=neso_backstepping", "guidance.kx=1e300"]  # the initial controller state overflows


@pytest.fixture(autouse=True)
def plugins_allowed() -> Iterator[None]:
    """The fault controllers are module:attribute references (code), so opted in; workers and CLI
    subprocesses inherit the decision through the environment."""
    with allow_plugins():
        yield


def scenario(*overrides: str) -> auvctl.Scenario:
    return auvctl.load_scenario(BASE, list(overrides))


def fail_log_write(monkeypatch, marker: str) -> None:
    """Make a log's write to disk (``write_image``, which ``write_log`` and a staged run's ``finish`` call) fail
    (a full disk) for the logs whose name contains ``marker``."""
    real = log_module.write_image

    def write(path, *args, **kwargs):
        if marker in Path(path).name:
            raise OSError(28, "No space left on device (injected)")
        return real(path, *args, **kwargs)

    monkeypatch.setattr(log_module, "write_image", write)


@pytest.fixture
def fault_files(tmp_path: Path) -> dict[str, Path]:
    """Scenario files beside a copy of faults.py: the clean one and one per fault."""
    shutil.copy(DATA / "faults.py", tmp_path / "faults.py")
    text = BASE.read_text()
    files = {}
    for name, controller in (("ok", "smc"), ("at_start", AT_START), ("mid_run", MID_RUN)):
        files[name] = tmp_path / f"{name}.yaml"
        files[name].write_text(text.replace("  name: smc", f"  name: {controller}"))
    files["overflow"] = tmp_path / "overflow.yaml"
    files["overflow"].write_text(text.replace("  name: smc", "  name: neso_backstepping")
                                 + "guidance:\n  kx: 1.0e+300\n")
    return files


# ---------------------------------------------------------------------------------------------
# A run without samples: its log, its metrics, its report


def test_a_run_failing_before_its_first_sample_has_a_log_and_undefined_metrics(tmp_path):
    r = auvctl.simulate(scenario(*OVERFLOW))
    assert (r.status, r.reason, len(r.time)) == ("failed", "nonfinite", 0)
    assert r.signals["plant"]["x"].shape == (0,)
    metrics = compute_metrics(r)
    assert list(metrics) == list(METRICS) and all(v is None for v in metrics.values())
    back = read_log(write_log(r, tmp_path / "a.h5", metrics))
    assert (back.status, back.reason, back.message, len(back.time)) == ("failed", "nonfinite", r.message, 0)
    assert back.names() == r.names() and all(len(back[k]) == 0 for k in back.names())
    [record] = report_logs([tmp_path / "a.h5"])
    assert record.status is Status.FAILED and all(v is None for v in record.metrics.values())


def test_a_result_of_no_samples_and_no_signals_round_trips(tmp_path):
    r = failed_result("s", "name: s\n", "smc", Reason.EXCEPTION, "RuntimeError: boom")
    back = read_log(write_log(r, tmp_path / "b.h5"))
    assert (back.status, back.reason, back.message, back.controller["name"]) == (
        "failed", "exception", "RuntimeError: boom", "smc")
    assert len(back.time) == 0 and back.signals == {}
    assert all(v is None for v in compute_metrics(back).values())


def test_simulate_returns_a_failed_result_where_the_sampled_loop_cannot_be_linearised():
    r = auvctl.simulate(scenario(*OVERFLOW, "sampling.period=0.01"))  # euler_stability on a non-finite state
    assert (r.status, r.reason, len(r.time)) == ("failed", "nonfinite", 0)
    assert r.stats["sampling"]["stable"] is None


def test_a_failed_log_write_fails_the_run_not_the_caller(tmp_path, monkeypatch):
    r = auvctl.simulate(scenario())
    record = RunRecord.from_result(r, compute_metrics(r), run_id="x", keep_result=True)
    fail_log_write(monkeypatch, "a.h5")
    out = with_log(record, tmp_path / "a.h5", 20.0, overwrite=True)
    assert (out.status, out.reason, out.log) == (Status.FAILED, Reason.LOG_WRITE, None)
    assert "No space left on device" in out.message
    assert not (tmp_path / "a.h5").exists()


# ---------------------------------------------------------------------------------------------
# Sweep


def test_sweep_records_every_fault_with_its_log_and_goes_on(tmp_path, monkeypatch):
    spec = SweepSpec(scenario=str(BASE), controllers=["smc", "neso_backstepping", AT_START, MID_RUN],
                     grid={"guidance.kx": [0.1, 1e300]})
    fail_log_write(monkeypatch, "smc__p000")
    out = run_sweep(spec, DATA, tmp_path, LocalExecutor(2))
    rows = read_done(tmp_path)
    assert len(rows) == 8 and not out.interrupted
    reasons = {run_id: (row.record.status, row.record.reason or "") for run_id, row in rows.items()}
    assert reasons["smc/p000/s0000"] == ("failed", "log_write")
    assert "No space left" in rows["smc/p000/s0000"].record.message and rows["smc/p000/s0000"].record.log is None
    assert reasons["neso_backstepping/p000/s0000"] == ("success", "")
    assert reasons["neso_backstepping/p001/s0000"] == ("failed", "nonfinite")  # at t = 0, no sample
    assert reasons[f"{AT_START}/p000/s0000"] == ("failed", "exception")
    assert "injected fault at the start" in rows[f"{AT_START}/p000/s0000"].record.message
    assert reasons[f"{MID_RUN}/p000/s0000"] == ("failed", "exception")
    assert "injected fault mid-run" in rows[f"{MID_RUN}/p000/s0000"].record.message
    assert all(status == "failed" for run_id, (status, _) in reasons.items() if "/p001/" in run_id)
    assert sorted(out.failed) == sorted(k for k, v in reasons.items() if v[0] == "failed")
    for run_id in ("neso_backstepping/p001/s0000", f"{AT_START}/p000/s0000", f"{MID_RUN}/p001/s0000"):
        back = read_log(tmp_path / rows[run_id].record.log)  # every failed run has its log
        assert back.status == "failed" and back.reason == rows[run_id].record.reason
    assert len(read_log(tmp_path / rows["neso_backstepping/p001/s0000"].record.log).time) == 0
    monkeypatch.undo()
    again = run_sweep(spec, DATA, tmp_path, LocalExecutor(2), resume=True)  # resuming works, and reruns nothing
    assert again.skipped == 8 and not again.executed
    counts = failure_counts(read_manifest(tmp_path))
    assert counts[("neso_backstepping", 1)].reasons == {"nonfinite": 1}


def test_cli_sweep_with_an_overflowing_grid_point_exits_3_and_resumes(tmp_path):
    out = tmp_path / "sweep"
    args = ["sweep", str(BASE), "--grid", "guidance.kx=0.1,1e300,0.2", "-c", "neso_backstepping", "--out", str(out),
            "--workers", "2"]
    r = cli(*args)
    assert r.returncode == 3, r.stderr
    assert "Traceback" not in r.stderr and "1 failed" in r.stderr
    rows = {row.run_id: row.record for row in read_manifest(out)}
    bad = rows["neso_backstepping/p001/s0000"]
    assert (bad.status, bad.reason) == ("failed", "nonfinite")
    assert len(read_log(out / bad.log).time) == 0
    r = cli(*args, "--resume")
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert "3 runs (3 done before)" in r.stderr
    r = cli("report", str(out))
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr


# ---------------------------------------------------------------------------------------------
# Compare and run


def test_compare_records_every_fault_with_its_log_and_goes_on(tmp_path, monkeypatch):
    fail_log_write(monkeypatch, "__no_neso")
    comp = compare(scenario(), ["smc", AT_START, MID_RUN, "no_neso"], out_dir=tmp_path, search_dir=DATA)
    runs = {r.controller: r for r in comp.runs}
    assert len(runs) == 4 and runs["smc"].ok and not comp.all_ok
    assert (runs[AT_START].reason, runs[MID_RUN].reason) == (Reason.EXCEPTION, Reason.EXCEPTION)
    assert (runs["no_neso"].status, runs["no_neso"].reason, runs["no_neso"].log) == (Status.FAILED,
                                                                                      Reason.LOG_WRITE, None)
    for name in (AT_START, MID_RUN):
        back = read_log(runs[name].log)
        assert back.reason == "exception" and "injected fault" in back.message and len(back.time) == 0
    assert comp.ratios[AT_START]["pos_err_max"] is None


def test_compare_of_a_scenario_that_overflows_at_t0_logs_every_run(tmp_path):
    comp = compare(scenario(*OVERFLOW), ["neso_backstepping", "no_neso"], out_dir=tmp_path)
    assert [(r.status, r.reason) for r in comp.runs] == [(Status.FAILED, Reason.NONFINITE)] * 2
    assert all(len(read_log(r.log).time) == 0 for r in comp.runs)


def test_cli_compare_and_run_exit_3_with_the_failed_runs_logs(tmp_path, fault_files):
    r = cli("compare", str(fault_files["ok"]), "-c", f"smc,{AT_START},{MID_RUN}", "--out", str(tmp_path / "cmp"))
    assert r.returncode == 3 and "Traceback" not in r.stderr, r.stderr
    assert "injected fault at the start" in r.stderr and "injected fault mid-run" in r.stderr
    assert len(list((tmp_path / "cmp").glob("*.h5"))) == 3
    for name, reason in (("at_start", "exception"), ("overflow", "nonfinite")):
        log = tmp_path / f"{name}.h5"
        r = cli("run", str(fault_files[name]), "--out", str(log))
        assert r.returncode == 3 and "Traceback" not in r.stderr, r.stderr
        back = read_log(log)
        assert (back.status, back.reason, len(back.time)) == ("failed", reason, 0)
        assert log.with_name(f"{name}.metrics.json").exists()
        r = cli("report", str(log))
        assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr


# ---------------------------------------------------------------------------------------------
# Batch and tune (no logs)


def test_batch_records_every_fault_and_goes_on(fault_files):
    scenarios = [auvctl.load_scenario(fault_files[name]) for name in ("ok", "at_start", "mid_run", "overflow")]
    records = simulate_many(scenarios, workers=2)
    assert [(r.status, r.reason) for r in records] == [
        (Status.SUCCESS, None), (Status.FAILED, Reason.EXCEPTION), (Status.FAILED, Reason.EXCEPTION),
        (Status.FAILED, Reason.NONFINITE)]
    assert "injected fault at the start" in records[1].message and "mid-run" in records[2].message
    assert all(v is None for v in records[3].metrics.values())


def test_cli_batch_exits_3_and_shows_every_run(fault_files):
    r = cli("batch", *(str(fault_files[n]) for n in ("ok", "at_start", "mid_run", "overflow")), "--workers", "2",
            "--json")
    assert r.returncode == 3 and "Traceback" not in r.stderr, r.stderr
    assert r.stdout.count('"status": "failed"') == 3 and r.stdout.count('"status": "success"') == 1


@pytest.mark.parametrize("controller, fixed, reason", [
    (AT_START, [], "exception"),
    (MID_RUN, [], "exception"),
    ("neso_backstepping", ["guidance.kx=1e300"], "nonfinite"),
])
def test_tune_penalises_every_fault_and_goes_on(tmp_path, fault_files, controller, fixed, reason):
    spec = TuneSpec(scenarios=[str(fault_files["ok"])], controller=controller, params={"controller.gains.kr": "0.5:1"},
                    objective="pos_err_rms", budget=2, method="random", set=fixed)
    result = run_tune(spec, tmp_path, tmp_path / "tune", workers=2)
    assert result.evaluations == 2 and result.every_set_failed and result.found_nothing
    assert not (tmp_path / "tune" / "best.yaml").exists()  # a penalty is never written as the best (issue 23)
    rows = read_history(tmp_path / "tune")
    assert all(row.penalised and [run.record.reason for run in row.runs] == [reason] for row in rows)


def test_cli_tune_exits_3_when_every_set_failed(tmp_path, fault_files):
    out = tmp_path / "tune"
    r = cli("tune", str(fault_files["ok"]), "--controller", AT_START, "--param", "controller.gains.kr=0.5:1",
            "--objective", "pos_err_rms", "--budget", "2", "--method", "random", "--workers", "2", "--out", str(out))
    assert r.returncode == 3 and "Traceback" not in r.stderr, r.stderr
    assert "every evaluated set had a failed run" in r.stderr
    assert len(read_history(out)) == 2 and (out / HISTORY).exists()


# ---------------------------------------------------------------------------------------------
# Workers die with their driver


def children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie, dead but not reaped, does not count)."""
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
def test_a_killed_sweep_driver_leaves_no_workers(tmp_path):
    driver = subprocess.Popen(
        [sys.executable, "-m", "auvctl", "sweep", str(BASE), "-c", SLOW, "--random", "initial_state.x=uniform(-1,1)",
         "--samples", "4", "--set", "duration=60", "--workers", "2", "--out", str(tmp_path / "sweep")],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 120  # start-up (imports, warm-up) on a busy machine
        while len(workers) < 2 and time.monotonic() < deadline and driver.poll() is None:
            time.sleep(0.2)
            workers = children(driver.pid)
        assert len(workers) == 2, driver.stderr.read() if driver.poll() is not None else "no workers started"
        driver.send_signal(signal.SIGKILL)
        driver.wait()
        deadline = time.monotonic() + 5
        while any(alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(alive(pid) for pid in workers)
    finally:  # survivors (a failed test) are not left behind
        driver.kill()
        driver.wait()
        for pid in workers:
            if alive(pid):
                os.kill(pid, signal.SIGKILL)


def _worker_state(_: int) -> RunRecord:
    """What a worker sees: its SIGTERM handler (as its message)."""
    handler = signal.getsignal(signal.SIGTERM)
    return RunRecord.failed(Reason.EXCEPTION, "default" if handler == signal.SIG_DFL else repr(handler))


def test_workers_do_not_keep_the_drivers_signal_handlers():
    before = signal.signal(signal.SIGTERM, lambda signum, frame: None)  # the driver's own handler
    try:
        out = dict(LocalExecutor(2).run(_worker_state, [(str(i), (i,)) for i in range(3)], None))
    finally:
        signal.signal(signal.SIGTERM, before)
    assert [out[str(i)].message for i in range(3)] == ["default"] * 3


def test_a_worker_whose_driver_is_gone_ends_itself():
    pid = os.fork()
    if pid == 0:  # the child: its "driver" is not its parent, as after the driver's death
        try:
            watch_driver(os.getppid() + 1_000_000)
        finally:
            os._exit(2)  # not reached: watch_driver ends the process with status 1
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 1


def test_a_forked_worker_closes_the_drivers_pipe_ends_and_drops_its_handlers():
    """``become_worker`` closes the read ends it is given (the driver's: its own result pipe's and the
    other workers'), so that no worker keeps a result pipe open, and restores default signal actions."""
    pipes = [Pipe(duplex=False) for _ in range(2)]
    ends = [recv for recv, _ in pipes]
    fds = [conn.fileno() for conn in ends]
    before = signal.signal(signal.SIGTERM, lambda signum, frame: None)  # the driver's own handler
    try:
        pid = os.fork()
        if pid == 0:
            code = 2
            try:
                become_worker(os.getppid(), ends)
                closed = all(_fd_closed(fd) for fd in fds)
                code = 0 if closed and signal.getsignal(signal.SIGTERM) == signal.SIG_DFL else 1
            finally:
                os._exit(code)
    finally:
        signal.signal(signal.SIGTERM, before)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    assert not any(_fd_closed(fd) for fd in fds)  # the driver's own ends stay open


def _fd_closed(fd: int) -> bool:
    try:
        os.fstat(fd)
    except OSError:
        return True
    return False


def test_numbers_are_unchanged_by_the_guard():
    """The guarded run is the plain run when nothing fails (the same samples, metrics and status)."""
    from auvctl.studies.runs import guarded_run

    sc = scenario()
    result, metrics = guarded_run(sc, 0.2)
    plain = auvctl.simulate(sc)
    np.testing.assert_array_equal(result["plant/x"], plain["plant/x"])
    assert metrics == compute_metrics(plain, 0.2) and result.status == plain.status == "success"
