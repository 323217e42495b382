"""Executors: where the runs of a batch, sweep or tune execute: warm local worker processes, or Dask.

An executor takes ``(key, args)`` tasks and a function returning a ``RunRecord``, runs
``fn(*args)`` for each and yields ``(key, record)`` as runs finish, in any order. A run that
raises, whose worker dies or that exceeds the run timeout yields a failed record (reason
``exception``, ``worker_crashed`` or ``timeout``) that names no run: the caller, which knows the
run behind each key, stamps its identity on every record.

Local workers are forked from the driver and each runs many tasks, one at a time: the driver sends
``(fn, args, alone)`` over the worker's pipe and reads the record back, so imports, numba's cache loads and
compilations happen once per worker, not once per run (and, within ``LocalExecutor.kept_warm``, once
per block of calls: a tune's batches). A run that leaves its log's write behind (``writes_behind``: a
``StagedRun``) frees its worker at once: the write goes on in the worker's thread, its record follows it, and
the worker runs its next task meanwhile (a sweep's log waits ~4 ms on the device, ~1/8 of a run). A
worker that dies (a segfault, ``os._exit``, a signal) or runs a task past the run timeout costs only that
task (and the one whose log it was writing): it is killed if need be, its task is recorded as failed and a
fresh worker takes its place. A worker must not outlive its driver: it
drops the driver's signal handlers (default actions), closes the driver's pipe ends it inherited,
and dies with the driver (``PR_SET_PDEATHSIG`` on Linux, a watchdog thread that notices the
parent's id changing, and the end of its task pipe). It keeps the memory its runs free for the next run
(``keep_freed_memory``).
"""

from __future__ import annotations

import ctypes
import ipaddress
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from typing import TYPE_CHECKING, Any, Protocol

from auvctl.core.bounds import workers_problem
from auvctl.core.errors import AuvctlError, shown
from auvctl.core.outcome import Reason
from auvctl.result import RunRecord

if TYPE_CHECKING:
    from auvctl.studies.runs import StagedRun

Task = tuple[str, tuple]  # (key, the arguments of the function run)
Runs = Iterator[tuple[str, RunRecord]]  # an executor's records as they finish
RunFunction = Callable[..., "RunRecord | StagedRun"]  # a StagedRun where the executor writes_behind


class Executor(Protocol):
    """What a study needs of an executor (``LocalExecutor``, ``DaskExecutor``): ``shares_files`` is True when
    its workers write to the driver's file system (a sweep's workers then write their own logs, in parallel),
    ``writes_behind`` when a run may leave its log's write to finish beside the worker's next run (a run function
    then returns ``auvctl.studies.runs.StagedRun``, whose ``finish`` does it)."""

    shares_files: bool
    writes_behind: bool  # a run function may return a ``StagedRun``, finished beside the worker's next task

    def run(self, fn: RunFunction, tasks: Iterable[Task], run_timeout: float | None,
            stop: Callable[[], bool] | None = None) -> Runs:
        """Run ``fn(*args)`` for every task; yield each key with its record as it finishes. A generator's ``close``
        (``reading``: a caller that stops reading) ends the runs still in progress."""
        ...

    def kept_warm(self) -> AbstractContextManager[None]:
        """Within the block, the workers outlive each call of ``run`` and run the next call's tasks (a
        tune's batches)."""
        ...


@contextmanager
def reading(runs: Runs) -> Iterator[Runs]:
    """``runs`` (an executor's ``run``) within the block, closed after it where it can be (a generator's ``close``):
    a caller that stops reading (a failed write) ends the runs still in progress then, before it reports why,
    not whenever the generator is collected."""
    try:
        yield runs
    finally:
        close = getattr(runs, "close", None)
        if close is not None:
            close()


DASK_POLL = 0.2  # [s] how long the Dask driver waits for a result before it polls the stop and the run budget
RETIRE_WAIT = 2.0  # [s] how long an idle worker may take to end once its pipe is closed
PARENT_POLL = 0.5  # [s] how often a worker's watchdog checks that its driver is alive
PR_SET_PDEATHSIG = 1  # prctl(2) option (linux/prctl.h): the signal a process gets when its parent dies


M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # mallopt's parameters (glibc's malloc.h)
MMAP_THRESHOLD = 32 * 1024 * 1024  # [bytes] glibc's largest: a run's arrays and its log's image (Case 2: 4.4 MB)
TRIM_THRESHOLD = 2 * MMAP_THRESHOLD  # [bytes] freed memory kept at the heap's top for the next run


def keep_freed_memory() -> bool:
    """Have glibc's malloc keep the memory a run frees for the next run; whether it took effect (not glibc: no).
    Above 128 KiB it maps each block from the kernel and unmaps it when freed, and every new block's pages
    fault in again: a Case-2 sweep run's log image passes through four such buffers, 4300 page faults, and its
    log took 21-26 ms of CPU against 10-11 ms with them kept (runs in one process, interleaved). Worker
    processes only: the driver may be the user's own Python."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except AttributeError:
        return False
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))


def become_worker(driver: int, driver_ends: list[Connection]) -> None:
    """What a forked worker does first: default actions for the signals the driver handles (a
    SIGTERM ends the worker), close the pipe ends that belong to the driver (so that no worker keeps
    another's result pipe open), die with the driver process ``driver``, keep freed memory for reuse."""
    for name in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)
    for conn in driver_ends:
        conn.close()
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)  # the kernel kills us when the driver dies
    if os.getppid() != driver:  # the driver died before prctl took effect
        os._exit(1)
    keep_freed_memory()
    threading.Thread(target=watch_driver, args=(driver,), daemon=True, name="auvctl-watch-driver").start()


def watch_driver(driver: int) -> None:
    """A worker's watchdog (where ``PR_SET_PDEATHSIG`` is missing): end the process once its parent
    is no longer ``driver`` (the driver died and the worker was re-parented)."""
    while os.getppid() == driver:
        time.sleep(PARENT_POLL)
    os._exit(1)


RECORD, FREE, DONE = "record", "free", "done"  # a worker's messages: a task's record; its task's last I/O goes on
# behind it (the worker takes the next task); that task's record once its I/O is done


def serve(conn: Connection, driver: int, driver_ends: list[Connection]) -> None:
    """Worker process body: become a worker of ``driver``, then run each ``(fn, args, alone)`` task read from
    ``conn`` and send ``(RECORD, its record)`` (or the exception's) back, until the driver closes its end.
    A task that returns a ``StagedRun`` (its log still to write) is announced ``(FREE, None)`` and finished in
    a thread, which sends ``(DONE, record)``, while the next task runs (``alone``: finished first, its record
    sent); at most one is behind, and its record is sent before anything of the task after it, so that the
    driver knows each message's task."""
    from concurrent.futures import Future, ThreadPoolExecutor

    from auvctl.studies.runs import StagedRun

    become_worker(driver, driver_ends)
    sending = threading.Lock()
    finisher: ThreadPoolExecutor | None = None  # one thread, kept: a new one per run faults its stack in again
    behind: Future | None = None

    def send(tag: str, record: RunRecord | None) -> None:
        with sending:
            conn.send((tag, record))

    def finish(staged: StagedRun) -> RunRecord:
        try:
            return staged.finish()
        except BaseException as exc:  # as a task that raised
            return RunRecord.failed(Reason.EXCEPTION, f"{type(exc).__name__}: {exc}")

    while True:
        try:
            fn, args, alone = conn.recv()
        except EOFError:  # the driver closed the pipe: no more tasks
            break
        try:
            out = fn(*args)
        except BaseException as exc:  # reported to the driver as this run's failure
            out = RunRecord.failed(Reason.EXCEPTION, f"{type(exc).__name__}: {exc}")
        if behind is not None:
            behind.result()
            behind = None
        if isinstance(out, StagedRun) and alone:
            send(RECORD, finish(out))
        elif isinstance(out, StagedRun):
            send(FREE, None)
            finisher = finisher or ThreadPoolExecutor(1, thread_name_prefix="auvctl-finish")
            behind = finisher.submit(lambda staged: send(DONE, finish(staged)), out)
        else:
            send(RECORD, out)
    if finisher is not None:
        finisher.shutdown(wait=True)
    conn.close()


@dataclass
class Worker:
    """A local worker process as the driver sees it: its process, the driver's end of its pipe, the
    task it runs (``key``, started at ``started`` on the monotonic clock), ``None`` when idle, and the task
    whose last I/O it finishes beside it (``behind``, since ``behind_since``), ``None`` when none."""

    proc: BaseProcess
    conn: Connection
    key: str | None = None
    started: float = 0.0
    behind: str | None = None
    behind_since: float = 0.0

    @property
    def busy(self) -> bool:
        """Has it a task running or one finishing?"""
        return self.key is not None or self.behind is not None


class LocalExecutor:
    """Up to ``workers`` warm forked processes, each running many tasks: a crash or a hang costs only its
    run. ``fn`` and each task's arguments travel to the worker by pickle (as to Dask)."""

    shares_files = True  # forked on this machine, in the driver's folder
    writes_behind = True  # a worker finishes a run's log write in a thread while it computes the next run

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)
        check_workers(self.workers)
        self.idle: list[Worker] | None = None  # within ``kept_warm``: the workers kept between calls of ``run``

    @contextmanager
    def kept_warm(self) -> Iterator[None]:
        """Within the block, the idle workers at the end of a call of ``run`` are kept for the next call (no
        fork, no first-run costs per call); they end with the block (an inner block changes nothing)."""
        if self.idle is not None:
            yield
            return
        self.idle = []
        try:
            yield
        finally:
            pool, self.idle = self.idle, None
            for worker in list(pool):
                retire(worker, pool, kill=False)

    def run(self, fn: RunFunction, tasks: Iterable[Task], run_timeout: float | None,
            stop: Callable[[], bool] | None = None) -> Runs:
        """Run ``fn(*args)`` for every task; a run over ``run_timeout`` (+ 10 % and 5 s for start-up) is
        killed with its worker. The workers end with the call (``stop()`` returning True included), but
        within ``kept_warm`` the idle ones are kept for the next call."""
        import multiprocessing

        forks = "fork" in multiprocessing.get_all_start_methods()
        ctx = multiprocessing.get_context("fork") if forks else multiprocessing.get_context("spawn")
        pending = list(tasks)[::-1]
        size = min(self.workers, len(pending))
        pool: list[Worker] = self.idle if self.idle is not None else []
        limit = None if run_timeout is None else 1.1 * run_timeout + 5.0

        sent: dict[str, tuple] = {}  # the arguments of each task handed out and not yet ended: a run again needs them
        suspects: set[str] = set()  # tasks to run again alone: their worker died with two in it
        ended: list[tuple[str, RunRecord]] = []  # records for the caller

        def settle(outcomes: list[tuple[str, RunRecord | None]]) -> None:
            """Each task's record for the caller, or (None) the task back in line to run again, alone."""
            for key, record in outcomes:
                if record is None:
                    suspects.add(key)
                    pending.append((key, sent[key]))
                else:
                    sent.pop(key, None)
                    ended.append((key, record))

        def free_for(key: str) -> Worker | None:
            """An idle worker that may take ``key`` (a suspect only one with no log behind it)."""
            return next((w for w in pool if w.key is None and (w.behind is None or key not in suspects)), None)

        def hand_out() -> None:
            """Give the next tasks to idle workers, starting workers up to ``size``."""
            while pending and (free_for(pending[-1][0]) is not None or len(pool) < size):
                key, args = pending[-1]
                worker = free_for(key) or start_worker(ctx, pool, forks)
                try:
                    worker.conn.send((fn, args, key in suspects))
                except OSError:  # an idle worker that died (killed from outside): replaced, the task kept
                    retire(worker, pool, kill=True)
                    settle(lost(worker, Reason.WORKER_CRASHED, "the worker process died"))
                    continue
                pending.pop()
                sent[key] = args
                worker.key, worker.started = key, time.monotonic()

        try:
            while pending or any(w.busy for w in pool):
                if stop and stop():  # the runs in progress are dropped (a resumed sweep reruns them)
                    return
                hand_out()
                while ended:  # a worker found dead there
                    yield ended.pop(0)
                busy = [w for w in pool if w.busy]
                ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout=0.2))
                if stop and stop():  # a signal that stopped the driver may also have ended workers: not a crash
                    return
                for worker in busy:
                    outcomes = self.heard(worker, pool, ready, limit, run_timeout)
                    if outcomes:
                        settle(outcomes)
                        hand_out()  # the freed (or replacing) worker starts its next task before the caller
                    while ended:  # handles these records
                        yield ended.pop(0)
        finally:
            for worker in list(pool):  # idle ones end at the end of their pipe (or are kept); busy ones are killed
                if worker.busy or self.idle is None:
                    retire(worker, pool, kill=worker.busy)

    @staticmethod
    def heard(worker: Worker, pool: list[Worker], ready: set, limit: float | None,
              run_timeout: float | None) -> list[tuple[str, RunRecord | None]]:
        """What ``worker`` (busy) has to say, ``ready`` its pipe or its process's end: the records of its tasks that
        ended (a ``FREE`` moves its task behind, none yet); where it died or its task ran past ``limit`` (it is
        killed), ``lost``'s outcomes for its task and the one behind it."""
        if worker.conn in ready or worker.proc.sentinel in ready:
            try:
                message = worker.conn.recv() if worker.conn.poll() else None
            except (EOFError, OSError):
                message = None
            if message is None:
                retire(worker, pool, kill=False)
                code = worker.proc.exitcode
                how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                return lost(worker, Reason.WORKER_CRASHED, f"the worker process died ({how})")
            tag, record = message
            if tag == FREE:
                assert worker.key is not None and worker.behind is None
                worker.behind, worker.behind_since, worker.key = worker.key, time.monotonic(), None
                return []
            task = worker.behind if tag == DONE else worker.key
            assert task is not None and record is not None
            if tag == DONE:
                worker.behind = None
            else:
                worker.key = None
            return [(task, record)]
        now = time.monotonic()
        since = worker.behind_since if worker.behind is not None else worker.started  # a write behind: its time
        if limit is not None and now - since > limit:
            retire(worker, pool, kill=True)
            took = f"killed after {now - since:.1f} s (run timeout {run_timeout:g} s)"
            return lost(worker, Reason.TIMEOUT, took)
        return []


def lost(worker: Worker, reason: Reason, message: str) -> list[tuple[str, RunRecord | None]]:
    """The outcomes of the tasks of ``worker`` (retired) for ``reason`` (``message`` saying how): a task alone in it
    failed (one behind: "before this run's log was written"). Where it died with a task running and another's log
    behind it, which of them ended it is not known: both run again (None), each alone in its worker (its log
    written before its record; a suspect is never beside another task), so that the one that ends its worker
    again fails alone. Where it was killed with both in it, the write behind ran past the time (the task after
    it waits for it): that one failed, the other runs again alone."""
    both = worker.key is not None and worker.behind is not None
    out: list[tuple[str, RunRecord | None]] = []
    if worker.behind is not None:
        out.append((worker.behind, None if both and reason != Reason.TIMEOUT else RunRecord.failed(
            reason, f"{message}, before this run's log was written")))
    if worker.key is not None:
        out.append((worker.key, None if both else RunRecord.failed(reason, message)))
    worker.key = worker.behind = None
    return out


def check_workers(workers: int) -> None:
    """``--workers N``: at most what this machine can hold (``auvctl.core.bounds.max_workers``), before any fork."""
    problem = workers_problem(workers)
    if problem is not None:
        raise AuvctlError(f"--workers {workers}: {problem}", hint="give fewer --workers")


def start_worker(ctx: Any, pool: list[Worker], forks: bool) -> Worker:
    """Start a worker process and add it to ``pool``."""
    conn, child = ctx.Pipe(duplex=True)
    # a forked worker closes the driver's ends it inherits (its own, the other workers'); a spawned one inherits none
    driver_ends = [conn, *(w.conn for w in pool)] if forks else []
    proc = ctx.Process(target=serve, args=(child, os.getpid(), driver_ends), daemon=True, name="auvctl-worker")
    proc.start()
    child.close()
    worker = Worker(proc, conn)
    pool.append(worker)
    return worker


def retire(worker: Worker, pool: list[Worker], kill: bool) -> None:
    """End ``worker`` and drop it from ``pool``: ``kill`` at once, else by closing its pipe (killed if it lingers)."""
    if kill:
        worker.proc.kill()
    worker.conn.close()
    worker.proc.join(None if kill else RETIRE_WAIT)
    if worker.proc.exitcode is None:
        worker.proc.kill()
        worker.proc.join()
    pool.remove(worker)


SCHEDULER = re.compile(r"(?:(?:tcp|tls|ws|wss)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):([0-9]{1,5})")


def check_scheduler(address: str) -> None:
    """``--scheduler``: ``[SCHEME://]HOST:PORT`` (tcp, tls, ws or wss; a valid IP address or host
    name; a port of 1-65535), else an ``AuvctlError`` saying so, before anything connects."""
    m = SCHEDULER.fullmatch(address)
    problem = None if m else "expected [SCHEME://]HOST:PORT with SCHEME tcp, tls, ws or wss"
    if m:
        host, port = m.group(1), int(m.group(2))
        try:
            if host.startswith("["):
                ipaddress.IPv6Address(host[1:-1])
            elif re.fullmatch(r"[0-9.]+", host):
                ipaddress.IPv4Address(host)
        except ValueError:
            problem = f"{host} is not an IP address"
        if not 0 < port < 65536:
            problem = f"port {port} is not in 1-65535"
    if problem:
        raise AuvctlError(f"--scheduler '{shown(address)}': {problem}", hint="e.g. tcp://10.0.0.5:8786")


class DaskExecutor:
    """Runs on a Dask distributed cluster: an existing one (``scheduler`` address) or a local one (whose
    workers, on this machine, share the driver's files)."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None, connect_timeout: float = 10.0) -> None:
        if scheduler is not None:
            check_scheduler(scheduler)
        try:
            import dask
            from distributed import Client, LocalCluster
        except ImportError:
            raise AuvctlError("--executor dask needs dask.distributed",
                              hint="pip install -e '.[dask]' in the auvctl checkout (README)") from None
        self.cluster = None
        self.shares_files = not scheduler  # a local cluster's workers run here; a scheduler's may run anywhere
        self.writes_behind = False  # a task's result is its record
        if scheduler:
            try:
                self.client = Client(scheduler, timeout=f"{connect_timeout}s")
            except (OSError, TimeoutError, ValueError) as exc:  # ValueError: an address Dask refuses
                raise AuvctlError(f"cannot reach the Dask scheduler at {shown(scheduler)}: {shown(exc)}") from None
        else:
            check_workers(max(1, workers or os.cpu_count() or 1))
            with dask.config.set({"distributed.scheduler.allowed-failures": 0}):  # a crashing run is not retried
                self.cluster = LocalCluster(n_workers=max(1, workers or os.cpu_count() or 1), threads_per_worker=1,
                                            processes=True, dashboard_address=None, silence_logs=50)
            self.client = Client(self.cluster)

    @contextmanager
    def kept_warm(self) -> Iterator[None]:
        """Dask's workers outlive every call anyway: nothing to do."""
        yield

    def run(self, fn: RunFunction, tasks: Iterable[Task], run_timeout: float | None,
            stop: Callable[[], bool] | None = None) -> Runs:
        """Submit every task; yield records as they complete (a lost worker is the run's failure). The
        driver waits at most ``DASK_POLL`` at a time, so ``stop()`` is polled whether or not results arrive;
        when no result has arrived for a run's budget (``run_timeout`` + 10 % and 5 s, as local workers)
        the cluster is running none of the runs left (its workers died, or hang): each fails (reason
        ``timeout``) rather than the study waiting forever."""
        from distributed import wait as dask_wait
        from distributed.scheduler import KilledWorker

        futures = {self.client.submit(fn, *args, pure=False, key=f"auvctl-{key}-{os.urandom(4).hex()}"): key
                   for key, args in tasks}
        pending = set(futures)
        limit = None if run_timeout is None else 1.1 * run_timeout + 5.0
        progressed = time.monotonic()  # when the last result arrived (or the runs were submitted)
        try:
            while pending:
                if stop and stop():
                    return
                try:
                    done = dask_wait(list(pending), timeout=DASK_POLL, return_when="FIRST_COMPLETED").done
                except TimeoutError:  # nothing finished within the poll: look at the stop and the budget again
                    done = set()
                now = time.monotonic()
                for fut in done:
                    pending.discard(fut)
                    progressed = now
                    try:
                        out = fut.result()
                    except KilledWorker:
                        out = RunRecord.failed(Reason.WORKER_CRASHED, "the Dask worker running it died")
                    except Exception as exc:  # raised inside the run
                        out = RunRecord.failed(Reason.EXCEPTION, f"{type(exc).__name__}: {exc}")
                    yield futures[fut], out
                    if stop and stop():
                        return
                if pending and limit is not None and now - progressed > limit:
                    assert run_timeout is not None
                    for fut in sorted(pending, key=lambda f: futures[f]):
                        yield futures[fut], RunRecord.failed(Reason.TIMEOUT, (
                            f"no result from the Dask cluster for {now - progressed:.1f} s (run timeout "
                            f"{run_timeout:g} s): no worker is running it (they died or hang)"))
                    return
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        """Shut the client (and the local cluster, if this executor started one) down."""
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
