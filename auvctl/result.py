"""The labelled result of a simulation (time, named signals with units in groups, provenance and
status), and the one record of a finished run that every study keeps (``RunRecord``)."""

from __future__ import annotations

import html
import importlib
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from auvctl.core.errors import AuvctlError
from auvctl.core.outcome import Reason, Status
from auvctl.core.registry import UnknownNameError
from auvctl.core.strict_json import NONFINITE, is_finite_number, nonfinite_status, quoted

if TYPE_CHECKING:  # optional packages (the ``data`` extra) and the scenario's model, imported on use only
    import pandas
    import xarray

    from auvctl.config.scenario import Scenario

GROUPS = ("plant", "measured", "inputs", "reference", "guidance", "errors", "disturbance", "environment", "controller")
# What each group holds: the ``description`` attribute of its signals in ``to_xarray``.
GROUP_DESCRIPTIONS = {
    "plant": "true state and actuator outputs of the vehicle",
    "measured": "the state as the controller's sensors measure it",
    "inputs": "commanded and applied control inputs (eq. 19)",
    "reference": "the reference trajectory",
    "guidance": "guidance-law quantities (eqs. 3-8)",
    "errors": "tracking errors",
    "disturbance": "true and lumped disturbances (eq. 2)",
    "environment": "the ocean current at the vehicle",
    "controller": "the controller's own signals and states",
}
DATA_EXTRA = "pip install 'auvctl[data]'"  # the optional packages of to_xarray, to_dataframe, read_sweep, read_tune


def optional_module(name: str, what: str) -> ModuleType:
    """The optional package ``name`` (xarray, pandas), or an ``AuvctlError`` saying that ``what`` needs
    it and which extra installs it: the package itself imports without them."""
    try:
        return importlib.import_module(name)
    except ImportError:
        raise AuvctlError(f"{what} needs {name}, which is not installed", hint=DATA_EXTRA) from None


class UnknownSignalError(UnknownNameError):
    """A signal a result does not have (with the closest 'group/name' it has)."""

    kind = "signal"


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
            raise UnknownSignalError(key, self.names(), f"groups: {', '.join(self.signals) or 'none'}") from None

    @property
    def duration(self) -> float:
        """Simulated time covered by the samples [s] (0 without samples)."""
        return float(self.time[-1] - self.time[0]) if len(self.time) else 0.0

    @cached_property
    def scenario(self) -> Scenario:
        """The effective scenario of the run: the stored one, validated without importing any plugin, with
        its defaults filled in (``duration``: the trajectory's length where the file left it out)."""
        from auvctl.config.scenario import parse_scenario

        sc = parse_scenario(self.scenario_yaml, f"{self.scenario_name} (the run's scenario)", import_plugins=False)
        return sc if sc.duration is not None else sc.model_copy(update={"duration": sc.t_end})

    def __repr__(self) -> str:
        """One line: scenario, controller, status, duration, samples, groups (not the samples themselves)."""
        status = str(self.status) + (f" ({self.reason})" if self.reason else "")
        return (f"SimulationResult(scenario={self.scenario_name!r}, controller={self.controller.get('name', '?')!r}, "
                f"status={status!r}, duration={self.duration:g} s, samples={len(self.time)}, "
                f"groups=[{', '.join(f'{g}: {len(s)}' for g, s in self.signals.items())}])")

    def _repr_html_(self) -> str:
        """A notebook's view: the run's provenance and one row per group with its signals and units."""
        e = html.escape
        head = (f"<b>SimulationResult</b> {e(self.scenario_name)} / {e(str(self.controller.get('name', '?')))}: "
                f"{e(str(self.status))}{e(f' ({self.reason})' if self.reason else '')}, "
                f"{self.duration:g} s, {len(self.time)} samples")
        message = f"<br><i>{e(self.message)}</i>" if self.message else ""
        rows = "".join(
            f"<tr><th style='text-align:left'>{e(g)}</th><td style='text-align:left'>"
            f"{', '.join(f'{e(n)} [{e(self.units[g][n])}]' for n in sigs)}</td></tr>"
            for g, sigs in self.signals.items())
        return f"<div>{head}{message}<table>{rows}</table></div>"

    def to_xarray(self) -> xarray.Dataset:
        """The result as one xarray ``Dataset``: coordinate ``time`` [s], one variable per signal named
        ``GROUP_NAME`` (``plant_x``, ``errors_pos_err``; netCDF allows no '/'), each with its ``units``,
        ``description`` (its group's), ``group`` and ``signal`` attributes; the run's provenance as the
        dataset's attributes. Needs xarray (the ``data`` extra)."""
        xr = optional_module("xarray", "to_xarray()")
        variables = {
            column_name(g, n): ("time", data, {"units": self.units[g][n], "description": GROUP_DESCRIPTIONS.get(g, g),
                                               "group": g, "signal": n})
            for g, sigs in self.signals.items() for n, data in sigs.items()}
        time = ("time", self.time, {"units": "s", "long_name": "simulation time"})
        return xr.Dataset(variables, coords={"time": time}, attrs=self.provenance())

    def to_dataframe(self) -> pandas.DataFrame:
        """The result as a pandas ``DataFrame``: index ``time`` [s], one column per signal named as in
        ``to_xarray`` (``plant_x``); units in ``DataFrame.attrs['units']``, provenance in ``attrs``.
        Needs pandas (the ``data`` extra)."""
        pd = optional_module("pandas", "to_dataframe()")
        columns = {column_name(g, n): data for g, sigs in self.signals.items() for n, data in sigs.items()}
        frame = pd.DataFrame(columns, index=pd.Index(self.time, name="time"))
        frame.attrs.update(self.provenance(), units={column_name(g, n): u for g, us in self.units.items()
                                                     for n, u in us.items()})
        return frame

    def provenance(self) -> dict[str, str | float]:
        """The run's provenance as flat attributes (netCDF-safe: text and numbers only)."""
        return {"scenario_name": self.scenario_name, "controller_name": str(self.controller.get("name", "")),
                "status": str(self.status), "reason": str(self.reason), "message": self.message,
                "failure_time": math.nan if self.failure_time is None else self.failure_time,
                "scenario": self.scenario_yaml}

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


def column_name(group: str, name: str) -> str:
    """A signal's column in ``to_xarray`` and ``to_dataframe``: ``GROUP_NAME``."""
    return f"{group}_{name}"


def finite_metrics(metrics: dict[str, float | None]) -> dict[str, float | None]:
    """``metrics`` with every non-finite value (inf, NaN) as None, as JSON rows store them."""
    return {k: (v if v is not None and math.isfinite(v) else None) for k, v in metrics.items()}


@dataclass
class RunRecord:
    """How one finished run ended: the one record that batch, compare, report, sweep and tune keep.

    ``run_id`` is what the study calls the run (a sweep's run id, a tune's training scenario, a
    report's log, a comparison's controller); ``log`` its HDF5 log when one was kept; the timings
    are in seconds. ``result`` holds the whole ``SimulationResult`` when the study keeps it (figures);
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
    result: SimulationResult | None = field(default=None, repr=False, compare=False)

    @property
    def ok(self) -> bool:
        """True when the run finished successfully."""
        return self.status.ok

    @classmethod
    def from_result(cls, result: SimulationResult, metrics: dict[str, float | None], *, run_id: str,
                    controller: str | None = None, log: Path | None = None, keep_result: bool = False) -> RunRecord:
        """The record of ``result`` with its ``metrics``; ``controller`` defaults to the one the result names."""
        return cls(
            run_id, result.scenario_name, str(result.controller.get("name", "?")) if controller is None else controller,
            result.status, result.reason or None, result.message, metrics, log, result.failure_time,
            result.stats.get("wall_time"), result.stats.get("integration_time"), result if keep_result else None,
        )

    @classmethod
    def failed(cls, reason: Reason, message: str, *, run_id: str = "", scenario: str = "",
               controller: str = "") -> RunRecord:
        """A run that produced no result (it raised, its worker died, it was killed, its scenario was invalid)."""
        return cls(run_id, scenario, controller, Status.FAILED, reason, message)

    def to_row(self, timings: bool = True) -> dict[str, Any]:
        """The record as a JSON-able row (a manifest or history line): non-finite metrics as None
        with their status in ``metrics_status`` (``auvctl.core.strict_json``), no reason as "", the
        log as a string. Without ``timings`` (wall and integration time) the row is reproducible:
        the same run always gives the same row."""
        row: dict[str, Any] = {
            "run_id": self.run_id, "scenario": self.scenario, "controller": self.controller,
            "status": str(self.status), "reason": "" if self.reason is None else str(self.reason),
            "message": self.message, "metrics": finite_metrics(self.metrics),
            "metrics_status": nonfinite_status(self.metrics),
            "log": None if self.log is None else str(self.log), "failure_time": self.failure_time,
        }
        if timings:
            row.update(wall_time=self.wall_time, integration_time=self.integration_time)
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
        return cls(
            _text(row, "run_id"), _text(row, "scenario"), _text(row, "controller"), status, reason,
            _text(row, "message"), metrics, None if log is None else Path(log), _time(row, "failure_time"),
            _time(row, "wall_time"), _time(row, "integration_time"),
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
