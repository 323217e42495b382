"""The labelled result of a simulation (time, named signals with units in groups, provenance and
status), and the one record of a finished run that every study keeps (``RunRecord``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from auvctl.core.errors import AuvctlError
from auvctl.core.outcome import Reason, Status
from auvctl.core.strict_json import NONFINITE, is_finite_number, nonfinite_status, quoted

GROUPS = ("plant", "measured", "inputs", "reference", "guidance", "errors", "disturbance", "environment", "controller")


@dataclass
class SimulationResult:
    """Samples of every logged signal at ``time`` [s], grouped as in the HDF5 log.

    ``signals[group][name]`` is an array over time and ``units[group][name]`` its unit;
    ``result["plant/x"]`` is a shortcut. ``status`` is a ``Status`` (with ``reason``, "" on success,
    ``message`` and ``failure_time``); ``stats`` holds the integrator's statistics.
    """

    time: np.ndarray
    signals: dict[str, dict[str, np.ndarray]]
    units: dict[str, dict[str, str]]
    scenario_name: str
    scenario_yaml: str
    controller: dict
    status: Status
    reason: Reason | Literal[""] = ""
    message: str = ""
    failure_time: float | None = None
    stats: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.status = Status(self.status)  # a value read from a log becomes its enum member (ValueError if unknown)
        self.reason = Reason(self.reason) if self.reason else ""

    @property
    def ok(self) -> bool:
        """True when the run finished successfully."""
        return self.status.ok

    def __getitem__(self, key: str) -> np.ndarray:
        group, _, name = key.partition("/")
        try:
            return self.signals[group][name]
        except KeyError:
            raise KeyError(f"no signal '{key}'; groups: {', '.join(self.signals)}") from None

    def names(self) -> list[str]:
        """All signals as 'group/name'."""
        return [f"{g}/{n}" for g, sigs in self.signals.items() for n in sigs]

    def to_dict(self) -> dict:
        """Plain-Python form: 'group/name' -> list, plus time and provenance."""
        return {
            "time": self.time.tolist(),
            "signals": {k: self[k].tolist() for k in self.names()},
            "units": {f"{g}/{n}": u for g, us in self.units.items() for n, u in us.items()},
            "scenario_name": self.scenario_name,
            "controller": self.controller,
            "status": self.status,
            "reason": self.reason,
            "message": self.message,
            "failure_time": self.failure_time,
            "stats": self.stats,
        }


ROW_SCHEMA = 1  # the version of ``RunRecord.to_row``'s shape: 1 added schema, transient and integrator


def finite_metrics(metrics: dict[str, float | None]) -> dict[str, float | None]:
    """``metrics`` with every non-finite value (inf, NaN) as None, as JSON rows store them."""
    return {k: (v if v is not None and math.isfinite(v) else None) for k, v in metrics.items()}


@dataclass
class RunRecord:
    """How one finished run ended: the one record that batch, compare, report, sweep and tune keep.

    ``run_id`` is what the study calls the run (a sweep's run id, a tune's training scenario, a
    report's log, a comparison's controller); ``log`` its HDF5 log when one was kept; the timings
    are in seconds; ``transient`` [s] is what the '_after' metrics leave out and ``integrator`` the
    integrator's statistics (``SimulationResult.stats``). ``result`` holds the whole ``SimulationResult``
    when the study keeps it (figures);
    it is not part of the row ``to_row`` writes.
    """

    run_id: str
    scenario: str
    controller: str
    status: Status
    reason: Reason | None = None
    message: str = ""
    metrics: dict[str, float | None] = field(default_factory=dict)
    log: Path | None = None
    failure_time: float | None = None
    wall_time: float | None = None
    integration_time: float | None = None
    transient: float | None = None
    integrator: dict[str, Any] | None = None
    result: SimulationResult | None = field(default=None, repr=False, compare=False)

    @property
    def ok(self) -> bool:
        """True when the run finished successfully."""
        return self.status.ok

    @classmethod
    def from_result(cls, result: SimulationResult, metrics: dict[str, float | None], *, run_id: str,
                    controller: str | None = None, log: Path | None = None, keep_result: bool = False,
                    transient: float | None = None) -> RunRecord:
        """The record of ``result`` with its ``metrics`` (computed after ``transient``); ``controller``
        defaults to the one the result names."""
        return cls(
            run_id, result.scenario_name, str(result.controller.get("name", "?")) if controller is None else controller,
            result.status, result.reason or None, result.message, metrics, log, result.failure_time,
            result.stats.get("wall_time"), result.stats.get("integration_time"), transient,
            dict(result.stats) or None, result if keep_result else None,
        )

    @classmethod
    def failed(cls, reason: Reason, message: str, *, run_id: str = "", scenario: str = "",
               controller: str = "") -> RunRecord:
        """A run that produced no result (it raised, its worker died, it was killed, its scenario was invalid)."""
        return cls(run_id, scenario, controller, Status.FAILED, reason, message)

    def to_row(self, timings: bool = True) -> dict[str, Any]:
        """The one JSON shape of a run (``auvctl run --json`` and its metrics file, a manifest or history
        line, a report's, batch's and comparison's rows): its ``schema`` version, non-finite metrics
        as None with their status in ``metrics_status`` (``auvctl.core.strict_json``), no reason as "",
        the log as a string. Without ``timings`` (wall and integration time, and the integrator's
        statistics, which hold them) the row is reproducible: the same run always gives the same row."""
        row: dict[str, Any] = {
            "schema": ROW_SCHEMA, "run_id": self.run_id, "scenario": self.scenario, "controller": self.controller,
            "status": str(self.status), "reason": "" if self.reason is None else str(self.reason),
            "message": self.message, "metrics": finite_metrics(self.metrics),
            "metrics_status": nonfinite_status(self.metrics),
            "log": None if self.log is None else str(self.log), "failure_time": self.failure_time,
            "transient": self.transient,
        }
        if timings:
            row.update(wall_time=self.wall_time, integration_time=self.integration_time, integrator=self.integrator)
        return row

    @classmethod
    def from_row(cls, row: Any) -> RunRecord:
        """The record of a row written by ``to_row`` (or by an older auvctl, whose rows lack some fields).

        ``status``, ``reason``, ``message`` and ``metrics`` are required; the study's own fields are
        ignored. A metric null in the row with a ``metrics_status`` entry gets back its non-finite
        value. A missing or mistyped field is an ``AuvctlError`` naming it.
        """
        if not isinstance(row, dict):
            raise AuvctlError(f"a run record must be a JSON object, not {type(row).__name__}")
        for key in ("status", "reason", "message", "metrics"):
            if key not in row:
                raise AuvctlError(f"a run record needs '{key}'")
        try:
            status = Status(row["status"])
        except ValueError:
            raise AuvctlError(f"a run record's status must be one of {', '.join(Status)}, "
                              f"not {quoted(row['status'])}") from None
        try:
            reason = Reason(row["reason"]) if row["reason"] not in ("", None) else None
        except ValueError:
            raise AuvctlError(f"a run record's reason must be empty or one of {', '.join(Reason)}, "
                              f"not {quoted(row['reason'])}") from None
        metrics = row["metrics"]
        if not isinstance(metrics, dict) or not all(isinstance(k, str) and _number_or_none(v)
                                                    for k, v in metrics.items()):
            raise AuvctlError(f"a run record's metrics must map names to finite numbers or null, not "
                              f"{quoted(metrics)}")
        metrics = {**metrics, **_nonfinite(row.get("metrics_status", {}), metrics)}
        log = row.get("log")
        if log is not None and not isinstance(log, str):
            raise AuvctlError(f"a run record's log must be a path or null, not {quoted(log)}")
        schema = row.get("schema", 0)  # rows before the version field are version 0: the same fields, fewer
        if not isinstance(schema, int) or isinstance(schema, bool) or not 0 <= schema <= ROW_SCHEMA:
            raise AuvctlError(f"a run record's schema must be a version up to {ROW_SCHEMA} (a newer auvctl "
                              f"wrote it?), not {quoted(schema)}")
        integrator = row.get("integrator")
        if integrator is not None and not isinstance(integrator, dict):
            raise AuvctlError(f"a run record's integrator must be an object or null, not {quoted(integrator)}")
        return cls(
            _text(row, "run_id"), _text(row, "scenario"), _text(row, "controller"), status, reason,
            _text(row, "message"), metrics, None if log is None else Path(log), _time(row, "failure_time"),
            _time(row, "wall_time"), _time(row, "integration_time"), _time(row, "transient"), integrator,
        )


def _number_or_none(value: Any) -> bool:
    return value is None or is_finite_number(value)


def _nonfinite(status: Any, metrics: dict) -> dict[str, float]:
    """The non-finite metrics a row's ``metrics_status`` names (each null in ``metrics``)."""
    if not isinstance(status, dict) or not all(
        isinstance(k, str) and metrics.get(k, 0) is None and v in NONFINITE for k, v in status.items()
    ):
        raise AuvctlError(f"a run record's metrics_status must map its null metrics to one of "
                          f"{', '.join(NONFINITE)}, not {quoted(status)}")
    return {k: NONFINITE[v] for k, v in status.items()}


def _text(row: dict, key: str) -> str:
    value = row.get(key, "")
    if not isinstance(value, str):
        raise AuvctlError(f"a run record's {key} must be a string, not {quoted(value)}")
    return value


def _time(row: dict, key: str) -> float | None:
    value = row.get(key)
    if not _number_or_none(value):
        raise AuvctlError(f"a run record's {key} must be a number of seconds or null, not {quoted(value)}")
    return None if value is None else float(value)
