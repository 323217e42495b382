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
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from auvctl.analysis.metrics import METRICS, compute_metrics
from auvctl.config.scenario import LogCompression, Scenario
from auvctl.core.outcome import Reason, Status
from auvctl.result import RunRecord, SimulationResult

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
    from auvctl.io.log import write_log

    assert record.result is not None, "a record without its result has no log to write"
    try:
        write_log(record.result, path, record.metrics, transient, overwrite=overwrite, compression=compression)
    except Exception as exc:  # a full disk, a vanished folder, an HDF5 error: this run's failure
        note = f"its log could not be written to {path}: {exception_text(exc)}"
        if not record.ok:
            return dataclasses.replace(record, message=f"{record.message}; {note}", log=None)
        return dataclasses.replace(record, status=Status.FAILED, reason=Reason.LOG_WRITE, message=note, log=None)
    return dataclasses.replace(record, log=path)
