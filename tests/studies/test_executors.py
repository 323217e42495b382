"""Executors (issue 17): warm local workers run many tasks each, keep crash isolation (a task that
kills its worker or hangs fails alone and its worker is replaced), honour stop(), and give the same
records as one fresh process per run; tune evaluates its sets on a Dask cluster started with dask's
own command line, with the local results and resume.

The orphan guarantee (a killed driver leaves no workers) is tests/studies/test_runs.py's
``test_a_killed_sweep_driver_leaves_no_workers``.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import numpy as np
import pytest

from auvctl.core.outcome import Reason
from auvctl.core.registry import allow_plugins
from auvctl.io.log import read_log
from auvctl.result import RunRecord
from auvctl.studies.executors import DaskExecutor, LocalExecutor, RunFunction, Task
from auvctl.studies.runs import StagedRun
from auvctl.studies.sweep import SweepSpec, read_done, run_sweep
from auvctl.studies.tune import RUNS_PER_WORKER, read_history, run_tune
from auvctl.studies.tune_spec import TuneSpec
from tests.paths import ROOT, SCENARIOS, SWEEP_DATA


def task(kind: str) -> RunRecord:
    """A task that reports its worker's pid (as its message), or misbehaves as ``kind`` says."""
    if kind == "exit":
        os._exit(3)
    if kind == "sigkill":
        os.kill(os.getpid(), signal.SIGKILL)
    if kind == "hang":
        time.sleep(600)
    if kind == "raise":
        raise ValueError("injected")
    if kind == "faults":
        return RunRecord.failed(Reason.EXCEPTION, str(page_faults()))
    return RunRecord.failed(Reason.EXCEPTION, str(os.getpid()))


def page_faults(logs: int = 5) -> int:
    """The page faults per log of writing ``logs`` logs of a 4 MB result (30 000 samples of 16 signals) after
    as many untimed ones, as a study's runs write theirs: ~1000 a log where freed memory goes back to the kernel."""
    import resource
    import tempfile

    from auvctl.io.log import write_log
    from tests.conftest import synthetic

    result = synthetic(np.linspace(0.0, 1.0, 30_000))
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(logs):
            write_log(result, Path(tmp) / f"warm{k}.h5")
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        for k in range(logs):
            write_log(result, Path(tmp) / f"log{k}.h5")
        return (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) // logs


WRITE_TAKES = 0.5  # [s] how long a SlowStaged's log takes to write ("hang" in its name: forever)


class SlowStaged(StagedRun):
    """A staged run whose log's write takes ``WRITE_TAKES`` (forever for a name with "hang"; a name with "die" ends
    its worker), noting when it ends."""

    def finish(self) -> RunRecord:
        if "die" in self.path.name:
            os._exit(5)
        time.sleep(600 if "hang" in self.path.name else WRITE_TAKES)
        self.path.with_suffix(".written").write_text(repr(time.monotonic()))
        return super().finish()


def staged_task(kind: str, i: int, folder: str) -> RunRecord | StagedRun:
    """A task noting when it starts that leaves its log's write behind (``SlowStaged``), or misbehaves as ``task``."""
    Path(folder).mkdir(exist_ok=True)
    (Path(folder) / f"{i}.started").write_text(repr(time.monotonic()))
    if kind in ("staged", "hang-write", "die-write"):
        path = Path(folder) / (f"{i}.h5" if kind == "staged" else f"{i}-{kind}.h5")
        return SlowStaged(RunRecord.failed(Reason.EXCEPTION, str(os.getpid())), f"log {i}".encode(), path, True)
    return task(kind)


def run_staged(executor: LocalExecutor, kinds: list[str], folder: Path,
               run_timeout: float | None = None) -> dict[int, RunRecord]:
    tasks = [(str(i), (kind, i, str(folder))) for i, kind in enumerate(kinds)]
    return {int(k): r for k, r in executor.run(staged_task, tasks, run_timeout)}


def test_a_worker_runs_its_next_task_while_the_last_ones_log_is_written(tmp_path):
    """``writes_behind``: a task's log is written in its worker's thread while the worker runs the next task (the
    write's wait on the device beside the work); each record comes once its log is in place, the log complete."""
    out = run_staged(LocalExecutor(1), ["staged", "staged", "staged"], tmp_path)
    assert sorted(out) == [0, 1, 2] and len({pid_of(r) for r in out.values()}) == 1
    for i, record in out.items():
        assert record.log == tmp_path / f"{i}.h5" and record.log.read_bytes() == f"log {i}".encode()
    at = {name: float((tmp_path / name).read_text()) for name in ("0.written", "1.started", "1.written", "2.started")}
    assert at["1.started"] < at["0.written"] and at["2.started"] < at["1.written"]  # each began before the write
    assert not list(tmp_path.glob(".*"))  # no temporary left


def test_a_worker_that_dies_with_a_run_in_it_and_a_log_behind_runs_both_again_alone(tmp_path):
    """Which of the two ended the worker is not known: each runs again alone in a fresh worker, so that the one that
    kills its worker fails alone and the other ends as it would have (its log written)."""
    out = run_staged(LocalExecutor(1), ["staged", "exit", "ok"], tmp_path / "exit")
    assert (out[1].reason, out[1].message) == (Reason.WORKER_CRASHED, "the worker process died (exit code 3)")
    assert out[0].log == tmp_path / "exit" / "0.h5" and out[0].log.read_bytes() == b"log 0"
    assert out[2].reason == Reason.EXCEPTION and pid_of(out[2]) != os.getpid()

    out = run_staged(LocalExecutor(1), ["die-write", "ok"], tmp_path / "die")  # the write ends the worker
    assert out[0].reason == Reason.WORKER_CRASHED and "the worker process died" in out[0].message
    assert out[0].log is None and not list((tmp_path / "die").glob("*.h5"))
    assert out[1].reason == Reason.EXCEPTION and pid_of(out[1]) != os.getpid()  # ran (again), unharmed


def test_a_log_write_that_hangs_behind_is_timed_out_and_the_run_after_it_runs_again():
    import tempfile

    start = time.monotonic()
    with tempfile.TemporaryDirectory() as tmp:
        out = run_staged(LocalExecutor(1), ["hang-write", "ok"], Path(tmp), run_timeout=0.1)  # 1.1 * 0.1 + 5 s
    assert out[0].reason == Reason.TIMEOUT and out[0].message.endswith(
        "(run timeout 0.1 s), before this run's log was written")
    assert out[1].reason == Reason.EXCEPTION  # it waited for the write; run again, it ends as it would have
    assert time.monotonic() - start < 60 and not multiprocessing.active_children()


def run(executor: LocalExecutor, kinds: list[str], run_timeout: float | None = None,
        stop: Callable[[], bool] | None = None) -> dict[int, RunRecord]:
    return {int(k): r for k, r in executor.run(task, [(str(i), (kind,)) for i, kind in enumerate(kinds)],
                                               run_timeout, stop)}


def pid_of(record: RunRecord) -> int:
    return int(record.message)


def test_a_warm_worker_runs_many_tasks():
    out = run(LocalExecutor(1), ["ok"] * 5)
    pids = {pid_of(r) for r in out.values()}
    assert len(out) == 5 and len(pids) == 1 and os.getpid() not in pids
    two = run(LocalExecutor(2), ["ok"] * 8)
    assert len(two) == 8 and len({pid_of(r) for r in two.values()}) <= 2


@pytest.mark.parametrize("kind, how", [("exit", "exit code 3"), ("sigkill", "killed by signal 9")])
def test_a_task_that_kills_its_worker_fails_alone_and_the_worker_is_replaced(kind, how):
    out = run(LocalExecutor(1), ["ok", kind, "ok", "ok"])
    assert (out[1].reason, out[1].message) == (Reason.WORKER_CRASHED, f"the worker process died ({how})")
    before, after = pid_of(out[0]), {pid_of(out[2]), pid_of(out[3])}
    assert after == {pid_of(out[3])} and before not in after  # one fresh worker took the others


GLIBC = sys.platform.startswith("linux") and "CS_GNU_LIBC_VERSION" in os.confstr_names \
    and bool(os.confstr("CS_GNU_LIBC_VERSION"))


@pytest.mark.skipif(not GLIBC, reason="glibc's malloc")
def test_a_worker_keeps_the_memory_its_runs_free():
    """A log's megabytes are reused, not faulted in again for every log: in a worker, and in a process only once
    it asks for it (``keep_freed_memory``)."""
    code = ("from tests.studies.test_executors import page_faults\n"
            "from auvctl.studies.executors import keep_freed_memory\n"
            "print(page_faults()); print(keep_freed_memory()); print(page_faults())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    plain, took, kept = out.stdout.split()
    assert int(plain) > 500 and took == "True" and int(kept) < 50, out.stdout
    in_worker = run(LocalExecutor(1), ["faults"])
    assert int(in_worker[0].message) < 50, in_worker[0].message


def test_a_raising_task_fails_alone_and_its_worker_goes_on():
    out = run(LocalExecutor(1), ["ok", "raise", "ok"])
    assert (out[1].reason, out[1].message) == (Reason.EXCEPTION, "ValueError: injected")
    assert pid_of(out[0]) == pid_of(out[2])


def test_a_hanging_task_is_timed_out_while_the_others_finish():
    start = time.monotonic()
    out = run(LocalExecutor(2), ["hang", "ok", "ok", "ok"], run_timeout=0.1)  # killed after 1.1 * 0.1 + 5 s
    assert out[0].reason == Reason.TIMEOUT and "run timeout 0.1 s" in out[0].message
    assert all(out[i].reason == Reason.EXCEPTION for i in (1, 2, 3)) and time.monotonic() - start < 60


def test_stop_ends_the_call_and_its_workers():
    seen: list[RunRecord] = []
    gen = LocalExecutor(2).run(task, [(str(i), ("ok" if i == 0 else "hang",)) for i in range(4)], None,
                               lambda: bool(seen))
    for _, record in gen:
        seen.append(record)
    assert len(seen) == 1
    assert not multiprocessing.active_children()  # the hanging workers were killed and reaped


def test_an_abandoned_call_ends_its_workers():
    gen = LocalExecutor(2).run(task, [(str(i), ("ok",)) for i in range(6)], None)
    key, record = next(gen)
    gen.close()  # the caller stopped iterating: the finally of the generator retires every worker
    assert not multiprocessing.active_children()


def test_kept_warm_workers_run_every_call_until_the_block_ends():
    executor = LocalExecutor(2)
    with executor.kept_warm():
        first = run(executor, ["ok"] * 4)
        second = run(executor, ["ok", "sigkill", "ok", "ok"])  # a crash still costs only its task and worker
        third = run(executor, ["ok"] * 4)
        assert len(multiprocessing.active_children()) == 2  # idle between calls, not ended
    assert not multiprocessing.active_children()  # the block's end retires them
    pids = [{pid_of(r) for r in out.values() if r.reason == Reason.EXCEPTION} for out in (first, second, third)]
    assert second[1].reason == Reason.WORKER_CRASHED
    assert len(pids[0]) == 2 and pids[0] & pids[1] & pids[2]  # the surviving worker ran in every call
    after = run(executor, ["ok"] * 2)  # outside the block: workers of its own, ended with the call
    assert not {pid_of(r) for r in after.values()} & (pids[0] | pids[1] | pids[2])
    assert not multiprocessing.active_children()


def test_a_stopped_call_within_kept_warm_kills_its_busy_workers_and_keeps_the_idle_ones():
    executor = LocalExecutor(2)
    seen: list[RunRecord] = []
    with executor.kept_warm():
        for _, record in executor.run(task, [("0", ("ok",)), ("1", ("hang",))], None, lambda: bool(seen)):
            seen.append(record)
        assert len(seen) == 1 and len(multiprocessing.active_children()) == 1  # the hanging one was killed
        assert set(run(executor, ["ok"] * 2)) == {0, 1}
    assert not multiprocessing.active_children()


def send_record(conn, fn: RunFunction, args: tuple) -> None:
    conn.send(fn(*args))


class ProcessPerRun:
    """The reference: every task in a fresh process forked for it alone, one after the other; the
    results travel back and the driver writes the logs."""

    shares_files = False
    writes_behind = False

    def run(self, fn: RunFunction, tasks: Iterable[Task], run_timeout: float | None,
            stop: Callable[[], bool] | None = None) -> Iterator[tuple[str, RunRecord]]:
        ctx = multiprocessing.get_context("fork")
        for key, args in tasks:
            recv, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=send_record, args=(send, fn, args))
            proc.start()
            send.close()
            out = recv.recv()
            proc.join()
            recv.close()
            yield key, out


def test_warm_workers_give_the_records_and_logs_of_one_process_per_run(tmp_path):
    spec = SweepSpec(scenario="base.yaml", controllers=["faulty:SPEC", "smc"], grid={"controller.gains.kT": [1.5, 2.5]},
                     random={"initial_state.x": "uniform(-3, -1)"}, samples=2, seed=3)
    with allow_plugins():
        warm = run_sweep(spec, SWEEP_DATA, tmp_path / "warm", LocalExecutor(2))  # compiles here: forks inherit it
        fresh = run_sweep(spec, SWEEP_DATA, tmp_path / "fresh", ProcessPerRun())
    assert len(warm.executed) == len(fresh.executed) == 8 and not warm.failed and not fresh.failed

    def rows(folder: Path) -> dict:
        return {k: row.record.replace(wall_time=None, integration_time=None) for k, row in read_done(folder).items()}

    assert rows(tmp_path / "warm") == rows(tmp_path / "fresh")
    for row in read_done(tmp_path / "warm").values():
        a, b = read_log(tmp_path / "warm" / row.record.log), read_log(tmp_path / "fresh" / row.record.log)
        for name in a.names():
            np.testing.assert_array_equal(a[name], b[name])


# ---------------------------------------------------------------------------------------------
# Tune on a Dask cluster started with dask's command line


def wait_for(path: Path, proc: subprocess.Popen, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while not path.exists():
        assert proc.poll() is None and time.monotonic() < deadline, f"{path.name} did not appear"
        time.sleep(0.2)


@pytest.fixture
def dask_cluster(tmp_path: Path) -> Iterator[str]:
    """A scheduler and two one-thread workers on loopback, each a ``dask`` subprocess; the address."""
    dask = Path(sys.executable).parent / "dask"
    if not dask.exists():
        pytest.skip("needs dask's command line (pip install -e '.[dask]')")
    env = {**os.environ, "AUVCTL_ALLOW_PLUGINS": "1", "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"}
    info = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(info)], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)]
    try:
        wait_for(info, procs[0], 60)
        procs.append(subprocess.Popen([str(dask), "worker", "--scheduler-file", str(info), "--nworkers", "2",
                                       "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
        import json

        from distributed import Client

        address = json.loads(info.read_text())["address"]
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:  # workers first (they would reconnect), then the scheduler; each its whole process group
        for proc in reversed(procs):
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


@pytest.mark.slow
def test_tune_on_a_dask_cluster_gives_the_local_history_fails_alike_and_resumes(tmp_path, dask_cluster,
                                                                                 auvctl_subprocess):
    spec = TuneSpec(scenarios=["paper_case2.yaml"], controller="smc", params={"controller.gains.kT": "0.3:20:log"},
                    objective="pos_err_rms", budget=RUNS_PER_WORKER + 2, method="random", seed=2,
                    set=["duration=10"])
    local = run_tune(spec, SCENARIOS, tmp_path / "local", workers=1)
    dask = DaskExecutor(dask_cluster)
    try:
        part = tmp_path / "part"
        first = run_tune(spec, SCENARIOS, part, workers=1, executor=dask, stop=lambda: len(read_history(part)) >= 2)
        # Two windows: the stop is polled within the first (sets written in order, several at once when a later
        # one finished first) and always before the second, so the tune ends early however its runs interleave.
        assert first.interrupted and 2 <= first.evaluations <= RUNS_PER_WORKER
        resumed = run_tune(spec, SCENARIOS, part, workers=1, resume=True, executor=dask)
        assert resumed.simulated == spec.budget - first.evaluations and resumed.history == local.history
        # a module:attribute controller resolved beside its scenario on the workers; a run that kills its worker
        crash = TuneSpec(scenarios=["base.yaml"], controller="faulty:SPEC", params={"controller.gains.kT": "1:3"},
                         objective="pos_err_rms", budget=2, method="random", set=["controller.gains.mode=2"],
                         penalty=10.0)
        with allow_plugins():
            crashed = run_tune(crash, SWEEP_DATA, tmp_path / "crash", executor=dask)
    finally:
        dask.close()
    assert crashed.evaluations == 2 and crashed.every_set_failed
    assert all(row.runs[0].record.reason == "worker_crashed" for row in crashed.history)
    cli = auvctl_subprocess("tune", SCENARIOS / "paper_case2.yaml", "-c", "smc", "-p", "controller.gains.kT=0.3:20:log",
                            "--objective", "pos_err_rms", "--budget", "2", "--method", "random", "--set", "duration=10",
                            "--executor", "dask", "--scheduler", dask_cluster, "--out", tmp_path / "cli")
    assert cli.returncode == 0, cli.stderr
    assert len(read_history(tmp_path / "cli")) == 2


def test_cli_tune_refuses_a_bad_scheduler_address_before_running(tmp_path, auvctl_cli):
    r = auvctl_cli("tune", str(SCENARIOS / "paper_case2.yaml"), "-c", "smc", "-p", "controller.gains.kT=0.3:20:log",
                   "--objective", "pos_err_rms", "--budget", "2", "--method", "random", "--executor", "dask",
                   "--scheduler", "tcp://host:99999", "--out", str(tmp_path / "t"))
    assert r.returncode != 0 and "port 99999 is not in 1-65535" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "t").exists()


def test_dask_missing_hints_the_install_the_readme_gives(monkeypatch):
    from auvctl.core.errors import AuvctlError

    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed: its import raises ImportError
    with pytest.raises(AuvctlError) as caught:
        DaskExecutor()
    assert caught.value.hint is not None and "pip install -e '.[dask]'" in caught.value.hint
    assert "pip install -e '.[dask]'" in (ROOT / "README.md").read_text()


def test_executor_for_shuts_its_dask_executor_down_when_the_block_ends_or_raises(monkeypatch):
    """``cli.options.executor_for``: sweep, tune and suite get their executor from it; a Dask client (and the
    local cluster it started) is closed at the block's end, also when the block raises."""
    import auvctl.studies.executors as executors
    from auvctl.cli.options import Executor, executor_for

    closed = []

    class Recorded(DaskExecutor):
        def __init__(self, scheduler: str | None, workers: int | None) -> None:
            self.args = (scheduler, workers)

        def close(self) -> None:
            closed.append(self.args)

    monkeypatch.setattr(executors, "DaskExecutor", Recorded)
    with executor_for(Executor.dask, "tcp://10.0.0.5:8786", 3) as runner:
        assert isinstance(runner, Recorded) and not closed
    with pytest.raises(RuntimeError), executor_for(Executor.dask, None, 1):
        raise RuntimeError("the study failed")
    assert closed == [("tcp://10.0.0.5:8786", 3), (None, 1)]
    with executor_for(Executor.local, None, 2) as local:
        assert isinstance(local, LocalExecutor) and local.workers == 2
