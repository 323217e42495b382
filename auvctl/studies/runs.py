"""One run of a study, however it ends: a result, its metrics and its log, never an exception.

A run can fail before its first sample (a plugin controller raising while the loop is packed, an
error while the signals are recorded or the metrics computed, a worker that died): it is then a
failed run with a result of no samples (``failed_result``), whose log is written like any other.
A log that cannot be written makes its run failed (reason ``log_write``), not the study.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from auvctl.analysis.metrics import DEFAULT_TRANSIENT, METRICS, compute_metrics
from auvctl.config.scenario import LogCompression, Scenario
from auvctl.core.outcome import Reason, Status
from auvctl.result import RunRecord, SimulationResult, model_hash

if TYPE_CHECKING:
    from auvctl.engine.integrators import Integrator


def failed_result(scenario_name: str, scenario_yaml: str, controller: str, reason: Reason, message: str,
                  integrator: Integrator | None = None, wall_time: float = 0.0) -> SimulationResult:
    """The result of a run that failed before its first sample: no samples, its scenario and why,
    and integrator statistics of no work (``integrator`` as the scenario asked, when known)."""
    from auvctl.engine.integrators import statistics

    stats = statistics(integrator, wall_time=wall_time)
    return SimulationResult(
        time=np.empty(0), signals={}, units={}, scenario_name=scenario_name, scenario_yaml=scenario_yaml,
        controller={"name": controller}, status=Status.FAILED, reason=reason, message=message, failure_time=0.0,
        stats=stats,
    )


def exception_text(exc: BaseException) -> str:
    """How a run's exception is reported: its type and message, on one line."""
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def guarded_run(scenario: Scenario, transient: float,
                simulate_fn: Callable[[Scenario], SimulationResult] | None = None,
                ) -> tuple[SimulationResult, dict[str, float | None]]:
    """``simulate_fn(scenario)`` (default ``auvctl.simulation.simulate``) and its metrics; an exception
    in either is this run's failure (reason ``exception``), with undefined metrics."""
    from auvctl.engine.integrators import integrator_for
    from auvctl.simulation import simulate

    start = time.perf_counter()
    try:
        result = (simulate_fn or simulate)(scenario)
    except Exception as exc:  # a broken (plugin) controller or vehicle fails its run, not the study
        result = failed_result(scenario.name, scenario.to_yaml(), scenario.controller.name, Reason.EXCEPTION,
                               exception_text(exc), integrator_for(scenario), time.perf_counter() - start)
    try:
        return result, compute_metrics(result, transient=transient)
    except Exception as exc:
        return failed(result, Reason.EXCEPTION, f"computing its metrics raised {exception_text(exc)}"), \
            dict.fromkeys(METRICS)


def failed(result: SimulationResult, reason: Reason, note: str) -> SimulationResult:
    """``result`` failed for ``reason`` (``note`` saying how), or, if it had failed already, with ``note`` added."""
    if not result.ok:
        return dataclasses.replace(result, message=f"{result.message}; {note}")
    return dataclasses.replace(result, status=Status.FAILED, reason=reason, message=note)


def with_log(record: RunRecord, path: Path, transient: float, overwrite: bool,
             compression: LogCompression = "none") -> RunRecord:
    """``record`` with the log of its result written to ``path`` (``record.log`` set; its datasets stored as
    ``compression``, the scenario's ``logging.compression``, asks); when the write fails, the record of a
    failed run (reason ``log_write`` unless it had failed already) without a log."""
    return finished(staged_log(record, path, transient, overwrite, compression))


def staged_log(record: RunRecord, path: Path, transient: float, overwrite: bool, compression: LogCompression,
               metrics_json: bool = False, keep_result: bool = True) -> RunRecord | StagedRun:
    """``record`` with its log's bytes made (``StagedRun``, written by its ``finish``; the record's result dropped
    unless ``keep_result``), or, where making them fails, the record of a failed run (reason ``log_write``) without
    a log."""
    from auvctl.io.log import log_image

    assert record.result is not None, "a record without its result has no log to write"
    try:
        image = log_image(record.result, record.metrics, transient, compression)
    except Exception as exc:  # an HDF5 error, memory: this run's failure
        return log_failed(record, path, exc)
    kept = record if keep_result else record.replace(result=None)  # its arrays freed now, for the next run to reuse
    return StagedRun(kept, image, path, overwrite, metrics_json)


def log_failed(record: RunRecord, path: Path, exc: Exception) -> RunRecord:
    """``record`` failed (reason ``log_write``) because its log could not be written to ``path``, without a log."""
    return failed_record(record, f"its log could not be written to {path}: {exception_text(exc)}").replace(log=None)


@dataclass(frozen=True)
class StagedRun:
    """A run computed and its log's bytes made, their write still to do (``RunRequest.log_behind``): ``finish()``
    writes them (atomically; the metrics JSON beside them with ``metrics_json``) and gives the run's record,
    as ``execute`` gives it (failed, reason ``log_write``, where a write fails; ``record`` holds its result only
    where the request keeps it). A local worker finishes it in a thread while it computes its next run, so that
    the write's wait on the device (~4 ms for Case 2's 4.4 MB on the 2-core VM) is not the next run's."""

    record: RunRecord
    image: bytes | bytearray = field(repr=False)
    path: Path
    overwrite: bool
    metrics_json: bool = False

    def finish(self) -> RunRecord:
        """Write the log (and its metrics JSON); the run's record."""
        from auvctl.io.log import write_image

        try:
            write_image(self.path, self.image, self.overwrite)
        except Exception as exc:  # a full disk, a vanished folder: this run's failure
            record = log_failed(self.record, self.path, exc)
        else:
            record = self.record.replace(log=self.path)
            if self.metrics_json:
                record = with_metrics_json(record, self.overwrite)
        return record


def finished(out: RunRecord | StagedRun) -> RunRecord:
    """``out``'s record: a staged run finished now."""
    return out.finish() if isinstance(out, StagedRun) else out


def kept_record(record: RunRecord, run_id: str, scenario: str, scenario_yaml: str, controller: str,
                folder: Path, log: str | None, transient: float, compression: LogCompression, logged: bool,
                label: str | None = None) -> RunRecord:
    """A study driver's ``record`` of a run as its manifest keeps it (a sweep's, a suite's): its identity
    stamped (``label``: what the study calls its controller, default ``controller``), its log (``log``,
    relative to ``folder``) written here when its worker did not (``logged`` False; a run that raised
    or whose worker died gets a log of no samples), the log path relative, the result dropped."""
    record = record.replace(run_id=run_id, scenario=scenario, controller=label or controller)
    if log is not None:
        if not logged:
            if record.result is None:  # it raised in its worker, the worker died or it was killed
                record = record.replace(result=failed_result(scenario, scenario_yaml, controller,
                                                             record.reason or Reason.EXCEPTION, record.message))
            record = with_log(record, folder / log, transient, overwrite=True, compression=compression)
        if record.log is not None:
            record = record.replace(log=Path(log))  # the manifest's: relative to the folder
    return record.replace(result=None)


ProgressFn = Callable[[float], None]
Monitor = Callable[[Scenario], AbstractContextManager[ProgressFn | None]]


@dataclass(frozen=True)
class RunRequest:
    """One run to execute (``execute``): the scenario and what to keep of it.

    Usage (what ``auvctl run``, ``compare``, ``batch``, the sweep workers and tune's batches do)::

        from auvctl.studies.runs import RunRequest, execute
        record = execute(RunRequest(scenario, log=Path("runs/case1.h5"), metrics_json=True))
        record.ok, record.reason, record.metrics, record.log  # never an exception for the run's failure
        record.to_row()                                       # the one JSON shape of a run

    ``run_id`` (default: the scenario's name) and ``controller`` (default: the scenario's) label the
    record; ``log``: the HDF5 log to write (None: none), replaced only with ``overwrite``;
    ``metrics_json``: also the metrics JSON beside it (``auvctl.io.log.metrics_path``); ``transient``
    [s]: excluded from the '_after' metrics; ``timeout`` [s] and ``stop`` (polled; a signal name ends
    the run ``interrupted``) as ``auvctl.simulation.simulate`` takes them; ``monitor(scenario)``: a
    context opened around the simulation whose value (if not None) receives the simulated time
    [s] now and then (a progress bar); ``keep_result``: the record keeps the ``SimulationResult``
    (figures); ``simulate``: what runs the scenario instead of ``simulate`` (tests, fault injection);
    ``scenario_yaml``: the scenario's ``to_yaml`` where the caller made it already (a study's driver; the same
    text, as ``tests/config/test_scenario.py`` holds), which the result keeps instead of making it again;
    ``log_behind``: ``stage`` leaves the log's write to the caller (``StagedRun``: a local worker's thread).
    """

    scenario: Scenario
    run_id: str | None = None
    controller: str | None = None
    log: Path | None = None
    metrics_json: bool = False
    overwrite: bool = True
    transient: float = DEFAULT_TRANSIENT
    timeout: float | None = None
    stop: Callable[[], str | None] | None = None
    monitor: Monitor | None = None
    keep_result: bool = False
    simulate: Callable[[Scenario], SimulationResult] | None = None
    scenario_yaml: str | None = None
    log_behind: bool = False

    def simulation(self, scenario: Scenario) -> SimulationResult:
        """The run's simulation: ``simulate`` with the timeout, the stop poll and the monitor's progress."""
        from auvctl.simulation import simulate

        if self.simulate is not None:
            return self.simulate(scenario)
        with self.monitor(scenario) if self.monitor is not None else nullcontext() as progress:
            return simulate(scenario, progress=progress, timeout=self.timeout, stop=self.stop)


def execute(request: RunRequest) -> RunRecord:
    """Run ``request``: the guarded simulation (an exception is the run's failure, reason ``exception``),
    its metrics, its log and metrics JSON when asked (a failed write fails the run, reason ``log_write``);
    the record of how it ended, never an exception for the run's own failure."""
    return finished(stage(request))


def stage(request: RunRequest) -> RunRecord | StagedRun:
    """``execute`` up to its log's write: with ``request.log_behind`` and a log to write, the ``StagedRun`` whose
    ``finish`` writes it; else the record, as ``execute`` gives it."""
    sc = request.scenario
    result, metrics = guarded_run(sc, request.transient, request.simulation)
    if request.scenario_yaml is not None:
        result.set_scenario_yaml(request.scenario_yaml)
    record = RunRecord.from_result(result, metrics, run_id=sc.name if request.run_id is None else request.run_id,
                                   controller=request.controller or sc.controller.name, keep_result=True,
                                   transient=request.transient,  # the hash of the scenario simulate stores, from sc:
                                   scenario_hash=model_hash(sc) if request.simulate is None else None)
    if request.log is not None:
        out = staged_log(record, request.log, request.transient, request.overwrite, sc.logging.compression,
                         request.metrics_json, request.keep_result)
        if isinstance(out, StagedRun):
            return out if request.log_behind else out.finish()
        record = out
    return record if request.keep_result else record.replace(result=None)


def with_metrics_json(record: RunRecord, overwrite: bool) -> RunRecord:
    """``record`` with its row written as the metrics JSON beside its log; when the write fails, the record
    of a failed run (reason ``log_write``)."""
    from auvctl.io.log import metrics_path, write_metrics_json

    assert record.log is not None, "a record without a log has no metrics JSON beside it"
    row = record.to_row()
    path = metrics_path(record.log)
    try:
        write_metrics_json(record.metrics, path, extra={k: v for k, v in row.items() if k not in METRICS_KEYS},
                           overwrite=overwrite)
    except Exception as exc:  # as a log that cannot be written: this run's failure
        return failed_record(record, f"its metrics could not be written to {path}: {exception_text(exc)}")
    return record


METRICS_KEYS = ("metrics", "metrics_status")  # written by ``write_metrics_json`` from the metrics themselves


def failed_record(record: RunRecord, note: str) -> RunRecord:
    """``record`` failed (reason ``log_write``) with ``note`` saying how, or with ``note`` added when it had failed."""
    if not record.ok:
        return record.replace(message=f"{record.message}; {note}")
    return record.replace(status=Status.FAILED, reason=Reason.LOG_WRITE, message=note)


def plan_run(path: Path, overrides: list[str], controller: str | None = None, params: Path | None = None,
             out: Path | None = None, overwrite: bool = False,
             notes: list[str] | None = None) -> tuple[Scenario, Path]:
    """``auvctl run``'s scenario (the file with ``controller``, the ``overrides`` and the tuned values of the
    overlay ``params``) and its log's path (default ``runs/NAME.h5``, ``runs/NAME-tuned.h5`` with
    ``params``, ``runs/NAME-HASH.h5`` with ``overrides``: ``auvctl.studies.folders.default_log``), checked
    to be writable (its folders made): an ``AuvctlError`` before anything runs."""
    from auvctl.config.overlay import read_overlay, with_params
    from auvctl.config.reading import load_scenario
    from auvctl.studies.folders import default_log, prepare_log

    sc = load_scenario(path, overrides, controller=controller, notes=notes)
    if params is not None:
        overlay = read_overlay(params)
        sc = with_params(sc, overlay.controller or sc.controller.name, overlay.set, path.resolve().parent)
    log = out if out is not None else default_log(sc.name, params is not None, overrides)
    prepare_log(log, overwrite)
    return sc, log
