"""The labelled result of a simulation (time, named signals with units in groups, provenance and
status), and the one record of a finished run that every study keeps (``RunRecord``)."""

from __future__ import annotations

import dataclasses
import hashlib
import html
import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Literal, Self

import numpy as np
from pydantic import ConfigDict, Field, ValidationError, ValidationInfo, field_validator

from auvctl import __version__
from auvctl.core.errors import AuvctlError, shown
from auvctl.core.outcome import Reason, Status
from auvctl.core.registry import UnknownNameError
from auvctl.core.strict import StrictModel
from auvctl.core.strict_json import NONFINITE, dumps, is_finite_number, nonfinite_status, quoted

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


DEFERRED_YAML = "_make_scenario_yaml"  # where ``SimulationResult.defer_scenario_yaml`` keeps its maker


@dataclass
class SimulationResult:
    """Samples of every logged signal at ``time`` [s], grouped as in the HDF5 log.

    ``signals[group][name]`` is an array over time and ``units[group][name]`` its unit;
    ``result["plant/x"]`` is a shortcut. ``status`` is a ``Status`` (with ``reason``, "" on success,
    ``message`` and ``failure_time``); ``stats`` holds the integrator's statistics; ``path`` the reference
    path the run followed, where the simulation gives it (the path metrics then need not parse the scenario's
    YAML again; a log read back has its YAML parsed). ``defer_scenario_yaml`` leaves ``scenario_yaml`` to be made
    where it is first read.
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
    # the physics.trajectory.Trajectory run (not logged); Any: RunRecord's validator builds no schema of it
    path: Any = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.status = Status(self.status)  # a value read from a log becomes its enum member (ValueError if unknown)
        self.reason = Reason(self.reason) if self.reason else ""

    def defer_scenario_yaml(self, make: Callable[[], str]) -> None:
        """Make ``scenario_yaml`` by ``make()`` where it is first read, not now: a run's scenario YAML (~1.8 ms of a
        20-45 ms run, PyYAML's representer) is then made only where a log, a reader or a kept result asks for it,
        not for every run of a batch or a tune (``simulate`` gives ``scenario.to_yaml``)."""
        del self.__dict__["scenario_yaml"]
        self.__dict__[DEFERRED_YAML] = make

    def set_scenario_yaml(self, text: str) -> None:
        """Take ``text`` as ``scenario_yaml`` (its scenario's ``to_yaml``, made elsewhere already), deferred or not."""
        self.__dict__.pop(DEFERRED_YAML, None)
        self.scenario_yaml = text

    def __getattr__(self, name: str) -> Any:
        """``scenario_yaml``, made on its first read where ``defer_scenario_yaml`` left it to be."""
        make = self.__dict__.get(DEFERRED_YAML) if name == "scenario_yaml" else None
        if make is None:
            raise AttributeError(f"'{type(self).__name__}' object has no attribute '{name}'")
        self.__dict__["scenario_yaml"] = text = make()
        del self.__dict__[DEFERRED_YAML]
        return text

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
        from auvctl.config.reading import parse_scenario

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


ROW_SCHEMA = 1  # the version of ``RunRecord.to_row``'s shape: 1 added schema, transient, integrator and provenance
HASH_DIGITS = 12  # hex digits of a scenario's content hash (``scenario_hash``)


def scenario_hash(scenario_yaml: str) -> str:
    """The scenario's content hash: the first ``HASH_DIGITS`` hex digits of SHA-256 over the scenario's
    values that differ from their defaults, without its ``controller`` and ``controllers`` sections, as
    canonical JSON. The controller is compared by name on its own, so that a baseline of tuned gains and a
    log of new gains on the same problem are one scenario; a key that a later auvctl adds with a default
    leaves the hash as it was (``auvctl_version`` says which version made each). Text that is not a valid
    scenario (a plugin's, say, that cannot be validated without importing it) is hashed as its resolved data."""
    from auvctl.config.reading import parse_scenario
    from auvctl.config.strict_yaml import load

    try:
        data: object = parse_scenario(scenario_yaml, "the run's scenario", import_plugins=False).model_dump(
            mode="json", exclude_defaults=True)
    except AuvctlError:
        data = load(scenario_yaml, "the run's scenario")[1]
    return data_hash(data)


def model_hash(scenario: Scenario) -> str:
    """``scenario_hash(scenario.to_yaml())`` from the model in hand, without its YAML parsed back (a study run's
    share: 1.7 ms): the same values, as its YAML loads back to the same scenario. A vehicle given as
    ``module:attribute``, whose parameters the hash's parse leaves unchecked (None), is hashed through its YAML."""
    from auvctl.core.registry import is_reference

    if is_reference(scenario.plant.vehicle):
        return scenario_hash(scenario.to_yaml())
    return data_hash(scenario.model_dump(mode="json", exclude_defaults=True))


def data_hash(data: object) -> str:
    """``scenario_hash`` of a scenario's values (those that differ from their defaults): its first ``HASH_DIGITS``
    hex digits of SHA-256 over them as canonical JSON, its ``controller`` and ``controllers`` sections left out."""
    problem = {k: v for k, v in data.items() if k not in ("controller", "controllers")} if isinstance(data, dict) \
        else data
    return hashlib.sha256(dumps(key_sorted(problem), compact=True).encode()).hexdigest()[:HASH_DIGITS]


def stored_hash(scenario_yaml: str) -> str | None:
    """``scenario_hash`` of the scenario a result stores; None where it stores none, or text that does not
    parse (a damaged log), so that making a run's record never raises."""
    try:
        return scenario_hash(scenario_yaml) if scenario_yaml.strip() else None
    except AuvctlError:
        return None


def key_sorted(data: object) -> object:
    """``data`` with every mapping's keys in sorted order (at every depth): one text for one content."""
    if isinstance(data, dict):
        return {str(k): key_sorted(data[k]) for k in sorted(data, key=str)}
    if isinstance(data, list):
        return [key_sorted(v) for v in data]
    return data


def finite_metrics(metrics: dict[str, float | None]) -> dict[str, float | None]:
    """``metrics`` with every non-finite value (inf, NaN) as None, as JSON rows store them."""
    return {k: (v if v is not None and math.isfinite(v) else None) for k, v in metrics.items()}


RECORD_FIELDS = ("run_id", "scenario", "controller", "status", "reason", "message", "metrics", "log", "failure_time",
                 "wall_time", "integration_time", "transient", "integrator", "scenario_hash", "auvctl_version",
                 "result")


class RunRecord(StrictModel):
    """How one finished run ended: the one record that run, batch, compare, report, sweep and tune keep.

    ``run_id`` is what the study calls the run (a sweep's run id, a tune's training scenario, a
    report's log, a comparison's controller); ``log`` its HDF5 log when one was kept; the timings
    are in seconds; ``transient`` [s] is what the '_after' metrics leave out and ``integrator`` the
    integrator's statistics (``SimulationResult.stats``); ``scenario_hash`` and ``auvctl_version`` its
    provenance as a baseline (``scenario_hash``; the version that made the record). ``result`` holds the
    whole ``SimulationResult`` when the study keeps it (figures); it is not part of the row ``to_row``
    writes. A strict, frozen model (``auvctl.core.strict``) whose metrics may be non-finite; fields may be
    given in this order.
    """

    model_config = ConfigDict(allow_inf_nan=True, arbitrary_types_allowed=True)

    run_id: str
    scenario: str
    controller: str
    status: Status
    reason: Reason | None = None
    message: str = ""
    metrics: dict[str, float | None] = Field(default_factory=dict)
    log: Path | None = None
    failure_time: float | None = None
    wall_time: float | None = None
    integration_time: float | None = None
    transient: float | None = None
    integrator: dict[str, Any] | None = None
    scenario_hash: str | None = None
    auvctl_version: str | None = None
    result: SimulationResult | None = Field(default=None, repr=False, exclude=True)

    def __init__(self, *args: Any, **fields: Any) -> None:
        super().__init__(**dict(zip(RECORD_FIELDS, args, strict=False)), **fields)

    @field_validator("status", mode="before")
    @classmethod
    def _status(cls, value: Any) -> Status:
        try:
            return Status(value)
        except ValueError:
            raise ValueError(f"status must be one of {', '.join(Status)}, not {quoted(value)}") from None

    @field_validator("reason", mode="before")
    @classmethod
    def _reason(cls, value: Any) -> Reason | None:
        try:
            return Reason(value) if value not in ("", None) else None
        except ValueError:
            raise ValueError(f"reason must be empty or one of {', '.join(Reason)}, not {quoted(value)}") from None

    @field_validator("metrics", mode="before")
    @classmethod
    def _metrics(cls, value: Any) -> dict[str, float | None]:
        if not isinstance(value, dict) or not all(isinstance(k, str) and _number_or_none(v, nonfinite=True)
                                                  for k, v in value.items()):
            raise ValueError(f"metrics must map names to finite numbers or null, not {quoted(value)}")
        return {k: None if v is None else float(v) for k, v in value.items()}

    @field_validator("scenario_hash", "auvctl_version", mode="before")
    @classmethod
    def _provenance(cls, value: Any, info: ValidationInfo) -> str | None:
        if value is not None and not isinstance(value, str):
            raise ValueError(f"{info.field_name} must be a string or null, not {quoted(value)}")
        return value

    @field_validator("run_id", "scenario", "controller", "message", mode="before")
    @classmethod
    def _text(cls, value: Any, info: ValidationInfo) -> str:
        if not isinstance(value, str):
            raise ValueError(f"{info.field_name} must be a string, not {quoted(value)}")
        return value

    @field_validator("log", mode="before")
    @classmethod
    def _log(cls, value: Any) -> Path | None:
        if value is not None and not isinstance(value, (str, Path)):
            raise ValueError(f"log must be a path or null, not {quoted(value)}")
        return None if value is None else Path(value)

    @field_validator("failure_time", "wall_time", "integration_time", "transient", mode="before")
    @classmethod
    def _seconds(cls, value: Any, info: ValidationInfo) -> float | None:
        if not _number_or_none(value):
            raise ValueError(f"{info.field_name} must be a number of seconds or null, not {quoted(value)}")
        return None if value is None else float(value)

    @field_validator("integrator", mode="before")
    @classmethod
    def _integrator(cls, value: Any) -> dict[str, Any] | None:
        if value is not None and not isinstance(value, dict):
            raise ValueError(f"integrator must be an object or null, not {quoted(value)}")
        return value

    @property
    def ok(self) -> bool:
        """True when the run finished successfully."""
        return self.status.ok

    def select(self, names: list[str] | tuple[str, ...]) -> RunRecord:
        """This record with only the metrics ``names``, in that order (a name it lacks: undefined, None)."""
        return self.replace(metrics={k: self.metrics.get(k) for k in names})

    def replace(self, **changes: Any) -> RunRecord:
        """This record with ``changes`` (validated like a new record)."""
        return type(self)(**{**{k: getattr(self, k) for k in RECORD_FIELDS}, **changes})

    @classmethod
    def from_result(cls, result: SimulationResult, metrics: dict[str, float | None], *, run_id: str,
                    controller: str | None = None, log: Path | None = None, keep_result: bool = False,
                    transient: float | None = None, scenario_hash: str | None = None) -> RunRecord:
        """The record of ``result`` with its ``metrics`` (computed after ``transient``); ``controller``
        defaults to the one the result names, ``scenario_hash`` to that of the scenario the result stores
        (``stored_hash``; who ran the scenario passes ``model_hash`` of it, without its YAML parsed back)."""
        return cls(
            run_id, result.scenario_name, str(result.controller.get("name", "?")) if controller is None else controller,
            result.status, result.reason or None, result.message, metrics, log, result.failure_time,
            result.stats.get("wall_time"), result.stats.get("integration_time"), transient,
            dict(result.stats) or None,
            scenario_hash=stored_hash(result.scenario_yaml) if scenario_hash is None else scenario_hash,
            auvctl_version=__version__,
            result=result if keep_result else None,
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
            "transient": self.transient, "scenario_hash": self.scenario_hash, "auvctl_version": self.auvctl_version,
        }
        if timings:
            row.update(wall_time=self.wall_time, integration_time=self.integration_time, integrator=self.integrator)
        return row

    @classmethod
    def from_row(cls, row: Any) -> RunRecord:
        """The record of a row written by ``to_row`` (or by an older auvctl, whose rows lack some fields:
        version 0, before ``schema``).

        ``status``, ``reason``, ``message`` and ``metrics`` are required; the study's own fields are
        ignored. A metric null in the row with a ``metrics_status`` entry gets back its non-finite
        value. A missing or mistyped field is an ``AuvctlError`` naming it.
        """
        if not isinstance(row, dict):
            raise AuvctlError(f"a run record must be a JSON object, not {type(row).__name__}")
        for key in ("status", "reason", "message", "metrics"):
            if key not in row:
                raise AuvctlError(f"a run record needs '{key}'")
        schema = row.get("schema", 0)
        if not isinstance(schema, int) or isinstance(schema, bool) or not 0 <= schema <= ROW_SCHEMA:
            raise AuvctlError(f"a run record's schema must be a version up to {ROW_SCHEMA} (a newer auvctl "
                              f"wrote it?), not {quoted(schema)}")
        fields = {k: row[k] for k in RECORD_FIELDS[:-1] if k in row}
        fields |= {k: "" for k in ("run_id", "scenario", "controller") if k not in row}
        try:
            record = cls(**fields)
        except ValidationError as exc:
            raise AuvctlError(f"a run record's {validation_message(exc)}") from None
        if not all(_number_or_none(v) for v in row["metrics"].values()):  # a row holds finite numbers or null
            raise AuvctlError(f"a run record's metrics must map names to finite numbers or null, not "
                              f"{quoted(row['metrics'])}")
        return record.replace(metrics={**record.metrics, **_nonfinite(row.get("metrics_status", {}), record.metrics)})


NUMBER_OR_NULL = ["number", "null"]
TEXT = {"type": "string"}
ROW_PROPERTIES: dict[str, dict[str, Any]] = {  # ``RunRecord.to_row``'s keys, described (the timings last)
    "schema": {"const": ROW_SCHEMA, "description": "the version of the row's shape"},
    "run_id": {**TEXT, "description": "what the study calls the run (a sweep's run id, a log, a controller)"},
    "scenario": {**TEXT, "description": "the scenario's name"},
    "controller": {**TEXT, "description": "the controller's name"},
    "status": {"enum": [str(s) for s in Status], "description": "how the run ended"},
    "reason": {"enum": ["", *(str(r) for r in Reason)], "description": "why it did not succeed ('' when it did)"},
    "message": {**TEXT, "description": "what a user reads about how it ended"},
    "metrics_status": {"type": "object", "additionalProperties": {"enum": list(NONFINITE)},
                       "description": "the non-finite value of each metric written as null, by name"},
    "log": {"type": ["string", "null"], "description": "the run's HDF5 log, when one was kept"},
    "failure_time": {"type": NUMBER_OR_NULL, "description": "simulated time of the failure [s]"},
    "transient": {"type": NUMBER_OR_NULL, "description": "what the '_after' metrics leave out [s]"},
    "scenario_hash": {"type": ["string", "null"], "description": "the scenario's content hash (a baseline's key)"},
    "auvctl_version": {"type": ["string", "null"], "description": "the auvctl version that made the row"},
    "wall_time": {"type": NUMBER_OR_NULL, "description": "wall-clock time of the run [s] (timings only)"},
    "integration_time": {"type": NUMBER_OR_NULL, "description": "time spent integrating [s] (timings only)"},
    "integrator": {"type": ["object", "null"], "description": "the integrator's statistics (timings only)"},
}
TIMINGS = ("wall_time", "integration_time", "integrator")  # the keys ``to_row(timings=False)`` leaves out


def row_schema(metrics: dict[str, str]) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of ``RunRecord.to_row``'s row (``auvctl run --json``, NAME.metrics.json),
    ``metrics`` the registered metrics' names and descriptions: each a named property, others (a plugin
    not installed here) still numbers or null."""
    from auvctl.config.schema import DIALECT

    metric_values = {"type": "object", "description": "the run's metrics by name (a non-finite one is null)",
                     "properties": {name: {"type": NUMBER_OR_NULL, "description": text}
                                    for name, text in metrics.items()},
                     "additionalProperties": {"type": NUMBER_OR_NULL}}
    properties = {**ROW_PROPERTIES, "metrics": metric_values}
    return {
        "$schema": DIALECT,
        "$comment": "generated by `auvctl schema --kind run`: regenerate it, do not edit it",
        "additionalProperties": False,
        "description": "One run's row: how it ended, its metrics, provenance (auvctl run --json, NAME.metrics.json).",
        "properties": properties,
        "required": [k for k in properties if k not in TIMINGS],
        "title": "auvctl run row",
        "type": "object",
    }


def validation_message(exc: ValidationError) -> str:
    """The first error of a model's ``ValidationError``: as its validator worded it (pydantic's prefix dropped),
    or a field's constraint as 'FIELD must be ..., not VALUE'."""
    error = exc.errors()[0]
    if error["type"] == "value_error":
        return str(error["msg"]).removeprefix("Value error, ")
    where = ".".join(shown(part) for part in error["loc"])  # a key of the row's, on one line
    if error["type"] == "missing":
        return f"{where} is required"
    if error["type"] == "too_short":
        return f"{where} must not be empty"
    return f"{where} {str(error['msg']).replace('Input should be', 'must be')}, not {quoted(error['input'])}"


def _number_or_none(value: Any, nonfinite: bool = False) -> bool:
    if nonfinite and isinstance(value, float):
        return True
    return value is None or is_finite_number(value)


def _nonfinite(status: Any, metrics: dict) -> dict[str, float]:
    """The non-finite metrics a row's ``metrics_status`` names (each null in ``metrics``)."""
    if not isinstance(status, dict) or not all(
        isinstance(k, str) and metrics.get(k, 0) is None and v in NONFINITE for k, v in status.items()
    ):
        raise AuvctlError(f"a run record's metrics_status must map its null metrics to one of "
                          f"{', '.join(NONFINITE)}, not {quoted(status)}")
    return {k: NONFINITE[v] for k, v in status.items()}


class SweepCoordinates(StrictModel):
    """Where a sweep's run lies: its grid point and sample numbers and their values (absent from lines
    of runs that have none)."""

    point: int | None = Field(None, ge=0)
    sample: int | None = Field(None, ge=0)
    grid: dict[str, Any] = Field(default_factory=dict)
    random: dict[str, Any] = Field(default_factory=dict)


class ManifestRow(StrictModel):
    """A sweep manifest line (``manifest.jsonl``): the run's id and coordinates, then its ``RunRecord``'s
    row, flat (the record's ``schema`` is the line's)."""

    model_config = ConfigDict(arbitrary_types_allowed=True)

    run_id: str = Field(min_length=1)
    at: SweepCoordinates = Field(default_factory=SweepCoordinates)
    record: RunRecord

    def coordinates(self) -> dict[str, Any]:
        """The line's fields between its run id and its record's row: where the run lies."""
        return {"controller": self.record.controller, **self.at.model_dump()}

    def to_row(self) -> dict[str, Any]:
        """The manifest line: id and coordinates, then the record's row."""
        return {"run_id": self.run_id, **self.coordinates(), **self.record.replace(run_id=self.run_id).to_row()}

    @classmethod
    def from_row(cls, row: Any) -> Self:
        """The model of a manifest line (of any version, a subclass's fields included); an ``AuvctlError``
        names the first bad field."""
        run_id = row.get("run_id") if isinstance(row, dict) else None
        if not isinstance(run_id, str) or not run_id:
            raise AuvctlError(f"a manifest row needs a run_id string, not {quoted(run_id)}")
        own = {k: row[k] for k in cls.model_fields if k not in ManifestRow.model_fields and k in row}
        try:
            at = SweepCoordinates(**{k: row[k] for k in SweepCoordinates.model_fields if k in row})
            return cls(run_id=run_id, at=at, record=RunRecord.from_row(row), **own)
        except ValidationError as exc:
            raise AuvctlError(f"run {run_id}: a manifest row's {validation_message(exc)}") from None
        except AuvctlError as exc:
            raise AuvctlError(f"run {run_id}: {exc.message}") from None


class SuiteManifestRow(ManifestRow):
    """A suite run's manifest line: its id, case, entry (label), seed and the envelope's draws, then its
    ``RunRecord``'s row (no sweep coordinates)."""

    case: str
    entry: str
    seed: int
    draws: dict[str, Any] = Field(default_factory=dict)

    def coordinates(self) -> dict[str, Any]:
        """The run's case, entry, seed and draws."""
        return {"case": self.case, "entry": self.entry, "seed": self.seed, "draws": self.draws}


HISTORY_SCHEMA = 1  # the version of ``HistoryRow.to_row``'s shape: 1 added schema


class HistoryRun(StrictModel):
    """One run of a tune's parameter set: its record (run id: the training scenario), the objective's
    value on it (None where the run failed or a metric was undefined) and the constraints it violated."""

    model_config = ConfigDict(arbitrary_types_allowed=True)

    record: RunRecord
    value: float | None = None
    violations: list[dict[str, Any]] = Field(default_factory=list)

    def to_row(self) -> dict[str, Any]:
        """The record's reproducible row (no timings) with the value and violations."""
        return {**self.record.to_row(timings=False), "value": self.value, "violations": self.violations}


class HistoryRow(StrictModel):
    """A tune history line (``history.jsonl``): the set's number and values, its (penalised) objective
    and why, and each training scenario's run."""

    model_config = ConfigDict(arbitrary_types_allowed=True)

    params: dict[str, float] = Field(min_length=1)
    index: int
    objective: float
    penalised: bool
    reasons: list[str]
    runs: list[HistoryRun]

    def to_row(self) -> dict[str, Any]:
        """The history line."""
        return {"schema": HISTORY_SCHEMA, "index": self.index, "params": self.params, "objective": self.objective,
                "penalised": self.penalised, "reasons": self.reasons, "runs": [run.to_row() for run in self.runs]}

    @classmethod
    def from_row(cls, row: dict) -> HistoryRow:
        """The model of a history line (of any version); an ``AuvctlError`` names the first bad field."""
        schema = row.get("schema", 0)
        if not isinstance(schema, int) or isinstance(schema, bool) or not 0 <= schema <= HISTORY_SCHEMA:
            raise AuvctlError(f"a history row's schema must be a version up to {HISTORY_SCHEMA} (a newer auvctl "
                              f"wrote it?), not {quoted(schema)}")
        fields: dict[str, Any] = {k: row.get(k) for k in ("params", "index", "objective", "penalised", "reasons")}
        try:
            cls.model_validate({**fields, "runs": []})
        except ValidationError as exc:
            raise AuvctlError(f"a history row's {validation_message(exc)}") from None
        runs = row.get("runs")
        if not isinstance(runs, list):
            raise AuvctlError(f"a history row's runs must be a list, not {quoted(runs)}")
        return cls(**fields, runs=[HistoryRun(record=RunRecord.from_row(run), value=_value(run),
                                              violations=_violations(run)) for run in runs])


def _value(run: dict) -> float | None:
    value: Any = run.get("value")
    return float(value) if is_finite_number(value) else None


def _violations(run: dict) -> list[dict[str, Any]]:
    violations = run.get("violations")
    return [v for v in violations if isinstance(v, dict)] if isinstance(violations, list) else []


@dataclass
class Comparison:
    """All runs of one comparison (``auvctl.studies.compare.compare``), in the order asked for (each
    keeps its result, None if it raised),
    the baseline's name, by controller each metric's ratio to the baseline's (None for a metric without
    a direction), and the tuned values applied to each tuned controller."""

    scenario: str
    baseline: str
    transient: float
    runs: list[RunRecord]
    ratios: dict[str, dict[str, float | None]]
    tuned: dict[str, list[str]] = field(default_factory=dict)

    def select(self, names: list[str]) -> Comparison:
        """This comparison with only the metrics ``names`` (``--metrics``), in that order."""
        runs = [r.replace(metrics={k: r.metrics[k] for k in names if k in r.metrics}) for r in self.runs]
        ratios = {c: {k: by[k] for k in names if k in by} for c, by in self.ratios.items()}
        return dataclasses.replace(self, runs=runs, ratios=ratios)

    @property
    def all_ok(self) -> bool:
        """True when every run succeeded."""
        return all(r.ok for r in self.runs)

    def to_dict(self) -> dict:
        """JSON-able summary (no signals): each run's row (``RunRecord.to_row``; its non-finite metrics named
        in ``metrics_status``) with its tuned values and its ratios to the baseline."""
        return {
            "scenario": self.scenario,
            "baseline": self.baseline,
            "transient": self.transient,
            "runs": [{**r.to_row(), "tuned": self.tuned.get(r.controller), "ratios": self.ratios[r.controller]}
                     for r in self.runs],
        }
