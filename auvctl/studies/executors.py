"""Executors: where the runs of a batch, sweep or tune execute, one process per run.

An executor takes ``(key, args)`` tasks and a function returning a ``RunRecord``, runs
``fn(*args)`` for each and yields ``(key, record)`` as runs finish, in any order. A run that
raises, whose worker dies or that exceeds the run timeout yields a failed record (reason
``exception``, ``worker_crashed`` or ``timeout``) that names no run: the caller, which knows the
run behind each key, stamps its identity on every record.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Iterator
from multiprocessing.connection import Connection
from typing import Any, Protocol

from auvctl.core.errors import AuvctlError
from auvctl.core.outcome import Reason
from auvctl.result import RunRecord

Task = tuple[str, tuple]  # (key, the arguments of the function run)
RunFunction = Callable[..., RunRecord]


class Executor(Protocol):
    """What a study needs of an executor (``LocalExecutor``, ``DaskExecutor``)."""

    def run(self, fn: RunFunction, tasks: Iterable[Task], run_timeout: float | None,
            stop: Callable[[], bool] | None = None) -> Iterator[tuple[str, RunRecord]]:
        """Run ``fn(*args)`` for every task; yield each key with its record as it finishes."""
        ...


def _child(conn: Connection, fn: RunFunction, args: tuple) -> None:
    """Worker process body: run ``fn(*args)`` and send its record (or the exception's) back."""
    try:
        out = fn(*args)
    except BaseException as exc:  # reported to the driver as this run's failure
        out = RunRecord.failed(Reason.EXCEPTION, f"{type(exc).__name__}: {exc}")
    conn.send(out)
    conn.close()


class LocalExecutor:
    """One forked process per run, up to ``workers`` at once: a crash or a hang costs only its run."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)

    def run(self, fn: RunFunction, tasks: Iterable[Task], run_timeout: float | None,
            stop: Callable[[], bool] | None = None) -> Iterator[tuple[str, RunRecord]]:
        """Run ``fn(*args)`` for every task; a run over ``run_timeout`` (+ 10 % and 5 s for start-up) is killed."""
        import multiprocessing
        from multiprocessing.connection import wait

        forks = "fork" in multiprocessing.get_all_start_methods()
        ctx = multiprocessing.get_context("fork") if forks else multiprocessing.get_context("spawn")
        pending = list(tasks)[::-1]
        active: dict[str, tuple[Any, Connection, float]] = {}
        limit = None if run_timeout is None else 1.1 * run_timeout + 5.0
        try:
            while pending or active:
                if stop and stop():  # the runs in progress are dropped (a resumed sweep reruns them)
                    return
                while pending and len(active) < self.workers:
                    key, args = pending.pop()
                    recv, send = ctx.Pipe(duplex=False)
                    proc = ctx.Process(target=_child, args=(send, fn, args), daemon=True)
                    proc.start()
                    send.close()
                    active[key] = (proc, recv, time.monotonic())
                if not active:
                    return
                ready = set(wait([a[1] for a in active.values()] + [a[0].sentinel for a in active.values()],
                                 timeout=0.2))
                now = time.monotonic()
                for key, (proc, recv, started) in list(active.items()):
                    out = None
                    if recv in ready or proc.sentinel in ready:
                        try:
                            out = recv.recv() if recv.poll() else None
                        except (EOFError, OSError):
                            out = None
                        proc.join()
                        if out is None:
                            code = proc.exitcode
                            how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                            out = RunRecord.failed(Reason.WORKER_CRASHED, f"the worker process died ({how})")
                    elif limit is not None and now - started > limit:
                        proc.kill()
                        proc.join()
                        out = RunRecord.failed(Reason.TIMEOUT,
                                               f"killed after {now - started:.1f} s (run timeout {run_timeout:g} s)")
                    if out is not None:
                        recv.close()
                        del active[key]
                        yield key, out
        finally:
            for proc, recv, _ in active.values():
                proc.kill()
                proc.join()
                recv.close()


class DaskExecutor:
    """Runs on a Dask distributed cluster: an existing one (``scheduler`` address) or a local one."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None, connect_timeout: float = 10.0) -> None:
        try:
            import dask
            from distributed import Client, LocalCluster
        except ImportError:
            raise AuvctlError("--executor dask needs dask.distributed", hint="pip install 'auvctl[dask]'") from None
        self.cluster = None
        if scheduler:
            try:
                self.client = Client(scheduler, timeout=f"{connect_timeout}s")
            except (OSError, TimeoutError) as exc:
                raise AuvctlError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        else:
            with dask.config.set({"distributed.scheduler.allowed-failures": 0}):  # a crashing run is not retried
                self.cluster = LocalCluster(n_workers=max(1, workers or os.cpu_count() or 1), threads_per_worker=1,
                                            processes=True, dashboard_address=None, silence_logs=50)
            self.client = Client(self.cluster)

    def run(self, fn: RunFunction, tasks: Iterable[Task], run_timeout: float | None,
            stop: Callable[[], bool] | None = None) -> Iterator[tuple[str, RunRecord]]:
        """Submit every task; yield records as they complete (a lost worker is the run's failure)."""
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        futures = {self.client.submit(fn, *args, pure=False, key=f"auvctl-{key}-{os.urandom(4).hex()}"): key
                   for key, args in tasks}
        try:
            for fut in as_completed(futures):
                key = futures[fut]
                try:
                    out = fut.result()
                except KilledWorker:
                    out = RunRecord.failed(Reason.WORKER_CRASHED, "the Dask worker running it died")
                except Exception as exc:  # raised inside the run
                    out = RunRecord.failed(Reason.EXCEPTION, f"{type(exc).__name__}: {exc}")
                yield key, out
                if stop and stop():
                    return
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        """Shut the client (and the local cluster, if this executor started one) down."""
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
