"""Gain tuning: search a box of scenario values for the lowest objective over training scenarios.

A tune file names training scenarios, a controller, parameter ranges (``key.path: "low:high"`` or
``"low:high:log"``), an objective (an arithmetic expression over metric names), constraints and an
evaluation budget. The objective of a parameter set is the mean over the training scenarios of the
expression on each run's metrics. A failed run, an undefined metric or a violated constraint does
not drop the set: its objective becomes ``penalty * (1 + failures + violations) + sum of the
violation amounts``, so the optimiser still ranks it (worse than every clean set) and the history
says why.

Objectives and constraints are parsed by ``auvctl.studies.objective``. Constraints are
*requirements*: ``sat_frac_tau_r<=0.05`` must hold, and is violated (by ``|value - limit|``) when it
does not.

The optimiser is ``scipy.optimize.differential_evolution``: well kept, derivative-free, bounded,
tolerant of the noise and jumps of an objective built from simulations (saturation, penalised
failures), reproducible from its seed, and able to evaluate a whole population at once through its
``workers`` map-like callable, which here runs every population member on every training scenario
as one ``auvctl.studies.batch.simulate_many`` batch, on the executor given (warm local processes by
default, or Dask, as sweeps). scipy is already a dependency. It searches the unit
hypercube, mapped to each range linearly or logarithmically; the values are applied to each
training scenario after switching it to ``controller`` (``auvctl.config.overlay.with_params``), so
``controller.gains.X`` is that controller's gain. ``method: random`` evaluates
``budget`` uniform points of ``numpy.random.default_rng(seed)`` instead.

Budget: DE evaluates its population S = max(5, popsize * N) once at the start and once per
generation, S * (maxiter + 1) sets in all. ``de_plan`` takes popsize = budget // (10 N), clamped to
1..15 (scipy's default), aiming at about ten generations, and maxiter = budget // S - 1; so at
most ``budget`` sets are evaluated (up to S - 1 fewer). With tol = atol = 0 DE stops early only
when every member of the population has the same objective. A budget below 2 * max(5, N) leaves
no generation to evolve and is an error that suggests ``method: random``.

Output folder (names in ``auvctl.io.study_folder``): ``tune.yaml`` (the resolved spec),
``history.jsonl`` (one line per evaluated set, a batch's lines appended and fsynced together when it
finishes: its values, objective, why it was penalised, and per training scenario the run's
``RunRecord`` row with its objective value and violated constraints) and ``best.yaml`` (the best set as an overlay of
``key.path=value`` overrides, written atomically). Resuming re-runs the optimiser from the same
seed with every set in the history as a cache keyed by the exact parameter values, so nothing
done is simulated again and the result is that of an uninterrupted run.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from auvctl.analysis.metrics import DEFAULT_TRANSIENT
from auvctl.analysis.plots import pyplot, save
from auvctl.config.overlay import Overlay, with_params
from auvctl.config.scenario import LocatedError, Scenario
from auvctl.config.specfile import SpecSource, read_spec, top_level_keys, validate_spec
from auvctl.core.bounds import finite_width
from auvctl.core.errors import AuvctlError, ScenarioError, ScenarioErrors
from auvctl.core.outcome import Reason, Status
from auvctl.core.strict import StrictModel
from auvctl.core.strict_json import is_finite_number, quoted
from auvctl.io.atomic import atomic_write_text
from auvctl.io.jsonl import append_lines, end_torn_line, line_error, read_objects
from auvctl.io.study_folder import (
    BEST,
    CONVERGENCE,
    HISTORY,
    TUNE_SPEC,
    content_hash,
    prepare_study_folder,
    study_locked,
)
from auvctl.result import RunRecord, finite_metrics
from auvctl.studies.executors import Executor, LocalExecutor
from auvctl.studies.objective import ObjectiveUndefined, parse_constraint, parse_objective, shortfall

MAX_POPSIZE = 15  # scipy's default popsize: the population is at most 15 members per parameter


# ---------------------------------------------------------------------------------------------
# The tune file


@dataclass(frozen=True)
class ParamRange:
    """One tuned value: ``low..high``, searched on a log scale when ``log``."""

    low: float
    high: float
    log: bool

    def value(self, u: float) -> float:
        """The value at ``u`` in [0, 1] (linear or logarithmic): exactly low and high at the ends, inside between."""
        if u <= 0.0 or u >= 1.0:
            return self.low if u <= 0.0 else self.high
        if self.log:
            v = math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        else:
            v = self.low + u * (self.high - self.low)
        return min(max(v, self.low), self.high)


def parse_range(text: str, key: str = "") -> ParamRange:
    """``"low:high"`` or ``"low:high:log"``: finite numbers with low < high (and low > 0 for log)."""
    parts = [p.strip() for p in text.split(":")]
    log = len(parts) == 3 and parts[2] == "log"
    if len(parts) not in (2, 3) or len(parts) == 3 and not log:
        raise ValueError(f"'{text}' for '{key}' is not low:high or low:high:log")
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"'{text}' for '{key}': low and high must be numbers") from None
    if not (math.isfinite(low) and math.isfinite(high)):
        raise ValueError(f"'{text}' for '{key}': low and high must be finite")
    if not low < high:
        raise ValueError(f"'{text}' for '{key}' needs low < high")
    if not finite_width(low, high):  # u * (high - low) would overflow (issue 23)
        raise ValueError(f"'{text}' for '{key}': high - low is wider than a float can hold")
    if log and not low > 0:
        raise ValueError(f"'{text}' for '{key}': a log range needs low > 0")
    return ParamRange(low, high, log)


@dataclass(frozen=True)
class DEPlan:
    """Differential evolution's sizes for a budget: popsize, population S and maxiter generations."""

    popsize: int
    population: int
    maxiter: int

    @property
    def evaluations(self) -> int:
        """Sets evaluated when no generation is cut short: S * (maxiter + 1) <= budget."""
        return self.population * (self.maxiter + 1)


def de_plan(budget: int, n_params: int) -> DEPlan:
    """popsize = budget // (10 N) in 1..15, S = max(5, popsize N), maxiter = budget // S - 1 >= 1."""
    popsize = max(1, min(MAX_POPSIZE, budget // (10 * n_params)))
    population = max(5, popsize * n_params)
    maxiter = budget // population - 1
    if maxiter < 1:
        raise ValueError(f"a budget of {budget} is too small for differential evolution with {n_params} "
                         f"parameter(s): it needs at least {2 * population} (a population of {population} and "
                         "one generation); raise the budget or use method: random")
    return DEPlan(popsize, population, maxiter)


class TuneSpec(StrictModel):
    """A tuning problem: training scenarios, the controller, ranges, objective, constraints, budget."""

    scenarios: list[str] = Field(min_length=1,
                                 description="training scenario files (relative: from the tune file's folder)")
    controller: str = Field(min_length=1, description="the controller tuned; params address the scenario run with it")
    params: dict[str, str] = Field(min_length=1, description='key.path -> "low:high" or "low:high:log"')
    objective: str = Field(description="expression over metric names to minimise, "
                                       "e.g. pos_err_rms_after + 0.001*effort_T")
    constraints: list[str] = Field(default_factory=list,
                                   description="requirements METRIC OP NUMBER that must hold in every run, "
                                               "e.g. sat_frac_tau_r<=0.05")
    budget: int = Field(ge=1, le=1_000_000, description="parameter sets evaluated, at most")
    method: Literal["de", "random"] = Field("de", description="de: differential evolution; random: uniform draws")
    seed: int = Field(0, ge=0, description="seed of the optimiser")
    set: list[str] = Field(default_factory=list, description="key.path=value overrides applied to every run")
    transient: float = Field(DEFAULT_TRANSIENT, ge=0, description="seconds excluded from the '_after' metrics [s]")
    penalty: float = Field(1e6, gt=0, description="objective of a set with failures: penalty * (1 + count) + amounts")

    @field_validator("params")
    @classmethod
    def _ranges(cls, params: dict[str, str]) -> dict[str, str]:
        for key, text in params.items():
            if not key.strip() or "=" in key:
                raise LocatedError(("params", key), f"'{key}' is not a key.path")
            try:
                parse_range(text, key)
            except ValueError as exc:
                raise LocatedError(("params", key), str(exc)) from None
        return params

    @field_validator("objective")
    @classmethod
    def _objective(cls, text: str) -> str:
        try:
            parse_objective(text)
        except AuvctlError as exc:
            raise ValueError(exc.message) from None
        return text

    @field_validator("constraints")
    @classmethod
    def _constraints(cls, items: list[str]) -> list[str]:
        for i, text in enumerate(items):
            try:
                parse_constraint(text)
            except AuvctlError as exc:
                raise LocatedError(("constraints", i), exc.message) from None
        return items

    @model_validator(mode="after")
    def _consistent(self) -> TuneSpec:
        fixed = {item.split("=", 1)[0].strip() for item in self.set}
        for key in self.params:
            if key in fixed:
                raise LocatedError(("params", key), f"'{key}' is also fixed in set; tune it or fix it, not both")
        if self.method == "de":
            try:
                de_plan(self.budget, len(self.params))
            except ValueError as exc:
                raise LocatedError(("budget",), str(exc)) from None
        return self

    @property
    def ranges(self) -> list[ParamRange]:
        """The parsed ranges, in the order of ``params``."""
        return [parse_range(text, key) for key, text in self.params.items()]


def load_tune(path: str | Path, extra: dict | None = None) -> tuple[TuneSpec, Path]:
    """Read a tune YAML file (validated like scenarios, errors at FILE:LINE:COLUMN: key.path); ``extra``
    entries (from the command line) are merged in: params added, set and constraints appended, the
    rest replaced. The ranges are checked against the training scenarios. Returns the spec and its folder."""
    source = read_spec(path, "a tune file must be a YAML mapping (scenarios, controller, params, ...)")
    base_dir = Path(path).resolve().parent
    return tune_of(source, base_dir, extra), base_dir


def tune_of(source: SpecSource, base_dir: Path, extra: dict | None = None) -> TuneSpec:
    """The tune of a file already read (``read_spec``) from folder ``base_dir``, checked as ``load_tune`` does."""
    spec = source.validate(TuneSpec, extra, merged=("params",), appended=("set", "constraints"))
    training_scenarios(spec, base_dir, source.file, source.marks)
    return spec


def tune_from_scenarios(scenarios: list[str | Path], extra: dict) -> tuple[TuneSpec, Path]:
    """A tune of the scenario files ``scenarios`` described by command-line ``extra`` entries alone."""
    data = {"scenarios": [str(Path(p).resolve()) for p in scenarios], **extra}
    spec = validate_spec(TuneSpec, data, "<command line>")
    training_scenarios(spec, Path.cwd(), "<command line>", {})
    return spec, Path.cwd()


def is_tune_file(path: str | Path) -> bool:
    """True when the YAML file at ``path`` is a tune file (a mapping with ``scenarios``, no ``trajectory``)."""
    keys = top_level_keys(path)
    return "scenarios" in keys and "trajectory" not in keys


# ---------------------------------------------------------------------------------------------
# Training scenarios and parameter sets


@dataclass(frozen=True)
class Training:
    """One training scenario: its name in the spec, its folder and the scenario with ``set`` applied."""

    label: str
    base_dir: Path
    scenario: Scenario = field(repr=False)

    def with_values(self, controller: str, overrides: list[str]) -> Scenario:
        """This scenario with a parameter set's overrides (``ScenarioErrors`` if they make it invalid)."""
        return with_params(self.scenario, controller, overrides, self.base_dir, self.label)


def _resolve(base_dir: Path, name: str) -> Path:
    return Path(name) if Path(name).is_absolute() else base_dir / name


def overrides_for(spec: TuneSpec, values: tuple[float, ...] | list[float]) -> list[str]:
    """A parameter set as ``key.path=value`` overrides (floats as their exact repr)."""
    return [f"{key}={float(v)!r}" for key, v in zip(spec.params, values, strict=True)]


def training_scenarios(spec: TuneSpec, base_dir: Path, file: str = "<tune>",
                       marks: dict | None = None) -> list[Training]:
    """Load every training scenario (``set`` applied) and check that each range's low end, midpoint
    and high end make valid scenarios with the controller; a problem is located at ``params.KEY``."""
    from auvctl.config.scenario import load_scenario
    from auvctl.controllers import get_controller

    out = []
    for name in spec.scenarios:
        path = _resolve(base_dir, name)
        sc = load_scenario(path, spec.set)
        out.append(Training(name, path.resolve().parent, sc))
    marks = marks or {}
    for t in out:
        try:
            get_controller(spec.controller, t.base_dir)  # a module:attribute reference: beside the scenario first
            t.with_values(spec.controller, [])
        except AuvctlError as exc:
            line, column = marks.get(("controller",), (None, None))
            raise ScenarioError(file, f"cannot run {t.label} with it: {'; '.join(str(exc).splitlines())}",
                                line=line, column=column, key_path="controller") from None
    errors = []
    for (key, text), rng in zip(spec.params.items(), spec.ranges, strict=True):
        mid = rng.value(0.5)
        for value, what in ((mid, "the midpoint"), (rng.low, "the low end"), (rng.high, "the high end")):
            problem = _first_problem(spec, out, [f"{key}={value!r}"])
            if problem:
                line, column = marks.get(("params", key), (None, None))
                errors.append(ScenarioError(file, f"{what} {value!r} of '{text}' makes {problem}",
                                            line=line, column=column, key_path=f"params.{key}"))
                break
    if errors:
        raise ScenarioErrors(errors)
    return out


def _first_problem(spec: TuneSpec, training: list[Training], overrides: list[str]) -> str | None:
    for t in training:
        try:
            t.with_values(spec.controller, overrides)
        except (ScenarioError, ScenarioErrors) as exc:
            return f"an invalid scenario of {t.label}: {'; '.join(str(exc).splitlines())}"
    return None


# ---------------------------------------------------------------------------------------------
# Running a batch of parameter sets


class _Stopped(Exception):
    """Raised out of the optimiser's objective when ``stop()`` asks to end the run."""


class _Evaluator:
    """The objective of parameter sets, as DE's ``workers`` map: each call is one batch of runs.

    Sets found in the cache (this run's and the history's evaluations) are not simulated again;
    each new one is appended to the history as soon as its batch has finished.
    """

    def __init__(self, spec: TuneSpec, training: list[Training], history_path: Path, rows: list[dict],
                 workers: int | None, progress: Callable[[int, int, float | None], None] | None,
                 stop: Callable[[], bool] | None, executor: Executor | None = None) -> None:
        self.spec, self.training, self.path, self.rows = spec, training, history_path, rows
        self.workers, self.progress, self.stop, self.executor = workers, progress, stop, executor
        self.ranges = spec.ranges
        self.objective = parse_objective(spec.objective)
        self.constraints = [parse_constraint(c) for c in spec.constraints]
        self.cache = {tuple(float(row["params"][k]) for k in spec.params): row for row in rows}
        self.best = best_row(rows) if rows else None
        self.simulated = 0
        end_torn_line(history_path)

    def values(self, u) -> tuple[float, ...]:
        """A point of the unit hypercube as parameter values."""
        return tuple(r.value(float(x)) for r, x in zip(self.ranges, u, strict=True))

    def one(self, u) -> float:
        """The objective of one point: DE's ``func``, which the map (``__call__``) batches instead."""
        return self.batch([u])[0]

    def __call__(self, func: Callable, points) -> list[float]:
        """DE's ``workers`` map: ``func`` over ``points`` as one batch."""
        return self.batch(points)

    def batch(self, points) -> list[float]:
        """Objectives of ``points`` (unit-hypercube vectors); the new sets run as one batch."""
        keys = [self.values(u) for u in points]
        new = [k for k in dict.fromkeys(keys) if k not in self.cache]
        if new:
            if self.stop is not None and self.stop():
                raise _Stopped
            self._run(new)
        return [self.cache[k]["objective"] for k in keys]

    def _run(self, keys: list[tuple[float, ...]]) -> None:
        """Simulate the sets ``keys`` on every training scenario as one ``simulate_many`` batch (a run
        that kills its worker fails alone) and append their history lines."""
        from auvctl.studies.batch import simulate_many

        slots: list[list[RunRecord | int]] = []
        scenarios: list[Scenario] = []
        folders: list[Path] = []
        for key in keys:
            overrides = overrides_for(self.spec, key)
            slot: list[RunRecord | int] = []
            for t in self.training:
                try:
                    scenarios.append(t.with_values(self.spec.controller, overrides))
                    folders.append(t.base_dir)
                    slot.append(len(scenarios) - 1)
                except (ScenarioError, ScenarioErrors) as exc:
                    slot.append(RunRecord.failed(Reason.INVALID_SCENARIO, "; ".join(str(exc).splitlines()),
                                                 scenario=t.scenario.name, controller=self.spec.controller))
            slots.append(slot)
        records = simulate_many(scenarios, workers=self.workers, transient=self.spec.transient, stop=self.stop,
                                executor=self.executor, folders=folders)
        self.simulated += len(keys)
        rows: list[dict] = []
        for key, slot in zip(keys, slots, strict=True):
            runs = [records[s] if isinstance(s, int) else s for s in slot]
            rows.append(self._row(key, runs, len(self.rows) + len(rows)))
        append_lines(self.path, rows)  # the batch's lines, in one write and one fsync
        for key, row in zip(keys, rows, strict=True):
            self.rows.append(row)
            self.cache[key] = row
            if self.best is None or row["objective"] < self.best["objective"]:
                self.best = row
            if self.progress is not None:
                self.progress(len(self.rows), self.spec.budget, self.best["objective"])

    def _row(self, key: tuple[float, ...], records: list[RunRecord], index: int) -> dict:
        """The history line of set number ``index``: per training scenario its run's record (run id: the
        scenario's label) with its objective value and violations, the (penalised) objective and why."""
        runs: list[dict[str, Any]] = []
        reasons: list[str] = []
        values: list[float] = []
        amounts = 0.0
        for t, record in zip(self.training, records, strict=True):
            metrics = finite_metrics(record.metrics)
            run = {**dataclasses.replace(record, run_id=t.label).to_row(timings=False), "value": None,
                   "violations": []}
            runs.append(run)
            if not record.ok:
                reasons.append(f"{t.label}: the run failed ({record.reason or ''}: {record.message})")
                continue
            try:
                run["value"] = self.objective.evaluate(metrics)
                values.append(run["value"])
            except ObjectiveUndefined as exc:
                reasons.append(f"{t.label}: {exc}")
            for c in self.constraints:
                missed = shortfall(c, metrics.get(c.metric))
                if missed is not None:
                    value = metrics.get(c.metric)
                    run["violations"].append({"constraint": str(c), "value": value, "amount": missed})
                    amounts += missed
                    shown = "undefined" if value is None else f"{value:.6g}"
                    reasons.append(f"{t.label}: {c.metric} = {shown} violates the constraint {c}")
        penalised = bool(reasons)
        objective = (self.spec.penalty * (1 + len(reasons)) + amounts) if penalised else sum(values) / len(values)
        return {"index": index, "params": dict(zip(self.spec.params, key, strict=True)),
                "objective": objective, "penalised": penalised, "reasons": reasons, "runs": runs}


# ---------------------------------------------------------------------------------------------
# The driver


@dataclass
class TuneResult:
    """What ``run_tune`` found: the best set and its objective, every evaluation, and what ran now."""

    folder: Path
    best_params: dict[str, float]
    best_objective: float | None
    evaluations: int
    simulated: int
    history: list[dict]
    interrupted: bool = False

    @property
    def every_set_failed(self) -> bool:
        """True when every evaluated set had a run that failed: the best set is a penalised one."""
        return bool(self.history) and all(any(run["status"] != Status.SUCCESS for run in row["runs"])
                                          for row in self.history)

    @property
    def found_nothing(self) -> bool:
        """True when every evaluated set was penalised (a failed run, an objective undefined for a run, a
        violated constraint): the "best" would be a penalty, so there is none (no best.yaml)."""
        return bool(self.history) and all(row["penalised"] for row in self.history)


def best_row(rows: list[dict]) -> dict:
    """The evaluation with the lowest objective (the earliest of equals)."""
    return min(rows, key=lambda row: row["objective"])


def read_history(folder: str | Path) -> list[dict]:
    """The rows of ``folder/history.jsonl`` in order; a parameter set on several lines counts once,
    with its last line's row (at its first line's place). Torn lines (a driver killed mid-write)
    are skipped; any other malformed line is an ``AuvctlError`` at FILE:LINE. Empty when there is
    no history."""
    path = Path(folder) / HISTORY
    try:
        lines = read_objects(path)
    except FileNotFoundError:
        return []
    rows: dict[tuple, dict] = {}
    for number, row in lines:
        try:
            _check_history_row(row)
            first = next(iter(rows.values()), row)
            if list(row["params"]) != list(first["params"]):
                raise AuvctlError(f"a history row's params must be {', '.join(first['params'])}, as on the "
                                  f"first row, not {', '.join(row['params']) or 'none'}")
        except AuvctlError as exc:
            raise line_error(path, number, exc.message) from None
        rows[tuple(row["params"].values())] = row
    return list(rows.values())


def _check_history_row(row: dict) -> None:
    """Check the fields of a history line that resuming and reports read (``AuvctlError`` naming one)."""
    params = row.get("params")
    if not isinstance(params, dict) or not params or not all(is_finite_number(v) for v in params.values()):
        raise AuvctlError(f"a history row's params must map keys to finite numbers, not {quoted(params)}")
    index, objective = row.get("index"), row.get("objective")
    if not isinstance(index, int) or isinstance(index, bool):
        raise AuvctlError(f"a history row's index must be an integer, not {quoted(index)}")
    if not is_finite_number(objective):
        raise AuvctlError(f"a history row's objective must be a finite number, not {quoted(objective)}")
    if not isinstance(row.get("penalised"), bool):
        raise AuvctlError(f"a history row's penalised must be true or false, not {quoted(row.get('penalised'))}")
    reasons, runs = row.get("reasons"), row.get("runs")
    if not isinstance(reasons, list) or not all(isinstance(r, str) for r in reasons):
        raise AuvctlError(f"a history row's reasons must be a list of strings, not {quoted(reasons)}")
    if not isinstance(runs, list):
        raise AuvctlError(f"a history row's runs must be a list, not {quoted(runs)}")
    for run in runs:
        RunRecord.from_row(run)


def _spec_yaml(spec: TuneSpec, base_dir: Path) -> str:
    from auvctl.config.strict_yaml import dump

    scenarios = [str(_resolve(base_dir, s).resolve()) for s in spec.scenarios]
    return dump({**spec.model_dump(mode="json"), "scenarios": scenarios})


def tune_sources(spec: TuneSpec, base_dir: Path, training: list[Training]) -> dict[str, str]:
    """What a tune's resume must find unchanged: each training scenario file's bytes and resolved scenario."""
    out = {}
    for name, t in zip(spec.scenarios, training, strict=True):
        path = _resolve(base_dir, name).resolve()
        out[f"scenario file {path}"] = content_hash(path)
        out[f"resolved scenario {name}"] = content_hash(t.scenario.to_yaml())
    return out


def _chunk(workers: int | None, n_scenarios: int) -> int:
    """Sets per batch of the random method: about two runs per worker."""
    return max(1, -(-2 * max(1, workers or os.cpu_count() or 1) // n_scenarios))


@study_locked
def run_tune(
    spec: TuneSpec, base_dir: Path, out_dir: str | Path, workers: int | None = None, resume: bool = False,
    progress: Callable[[int, int, float | None], None] | None = None, stop: Callable[[], bool] | None = None,
    executor: Executor | None = None,
) -> TuneResult:
    """Tune ``spec`` into ``out_dir`` on ``executor`` (default: ``workers`` local processes, all cores
    by default), persisting each evaluation; ``resume`` continues the tune there.
    ``progress(evaluated, budget, best_objective)`` is called after each evaluation; ``stop()``
    returning True before a batch ends the run early (``interrupted``; the history keeps what
    finished). Writes ``best.yaml`` when anything was evaluated."""
    from scipy.optimize import differential_evolution

    from auvctl.studies.batch import BatchStopped

    folder = Path(out_dir)
    training = training_scenarios(spec, base_dir)
    prepare_study_folder(folder, TUNE_SPEC, _spec_yaml(spec, base_dir), resume, "tune", HISTORY,
                         files=(BEST, CONVERGENCE), sources=tune_sources(spec, base_dir, training))
    rows = read_history(folder)
    if rows and set(rows[0]["params"]) != set(spec.params):
        raise AuvctlError(f"{folder / HISTORY}: its rows tune {', '.join(rows[0]['params'])}, not the spec's "
                          f"{', '.join(spec.params)}")
    executor = executor or LocalExecutor(workers)
    evaluator = _Evaluator(spec, training, folder / HISTORY, rows, workers, progress, stop, executor)
    if progress is not None:
        progress(len(rows), spec.budget, None if evaluator.best is None else evaluator.best["objective"])
    n = len(spec.params)
    interrupted = False
    try:
        with executor.kept_warm():  # one set of workers for every batch, kept warm between them
            if spec.method == "de":
                plan = de_plan(spec.budget, n)
                differential_evolution(
                    evaluator.one, [(0.0, 1.0)] * n, strategy="best1bin", maxiter=plan.maxiter, popsize=plan.popsize,
                    tol=0.0, atol=0.0, init="latinhypercube", polish=False, updating="deferred", workers=evaluator,
                    seed=spec.seed,
                )
            elif spec.method == "random":
                points = np.random.default_rng(spec.seed).random((spec.budget, n))
                size = _chunk(workers, len(training))
                for start in range(0, spec.budget, size):
                    evaluator.batch(points[start:start + size])
            else:
                raise ValueError(f"unknown tuning method '{spec.method}' (de or random)")
    except (_Stopped, BatchStopped):  # before a batch, or during one (its runs are dropped; --resume reruns them)
        interrupted = True
    result = TuneResult(folder, {}, None, len(rows), evaluator.simulated, rows, interrupted)
    if evaluator.best is not None and not evaluator.best["penalised"]:  # a penalty is never the "best" (issue 23)
        best = evaluator.best
        result.best_params, result.best_objective = dict(best["params"]), best["objective"]
        write_best(folder / BEST, spec, best, len(rows))
    return result


# ---------------------------------------------------------------------------------------------
# The overlay of the best values, and the convergence figure


def write_best(path: Path, spec: TuneSpec, row: dict, evaluations: int) -> Path:
    """Write the overlay of ``row``'s values atomically (exact float reprs)."""
    overlay = Overlay(controller=spec.controller, set=overrides_for(spec, [row["params"][k] for k in spec.params]),
                      objective=spec.objective, best_objective=float(row["objective"]), evaluations=evaluations)
    return atomic_write_text(path, overlay.to_yaml(), overwrite=True)


def plot_convergence(history_rows: list[dict], path: str | Path) -> Path:
    """Each evaluation's objective (penalised ones marked) and the best so far against its index."""
    plt = pyplot()
    index = np.array([row["index"] for row in history_rows], dtype=int)
    objective = np.array([row["objective"] for row in history_rows], dtype=float)
    penalised = np.array([bool(row["penalised"]) for row in history_rows], dtype=bool)
    fig, ax = plt.subplots(figsize=(9, 5))
    ax.plot(index[~penalised], objective[~penalised], "o", ms=4, alpha=0.6, label="evaluation")
    if penalised.any():
        ax.plot(index[penalised], objective[penalised], "x", color="tab:red", ms=5, label="penalised")
    ax.step(index, np.minimum.accumulate(objective), where="post", color="k", lw=1.5, label="best so far")
    if objective.size and (objective > 0).all():
        ax.set_yscale("log")
    ax.set(xlabel="evaluation", ylabel="objective", title="tuning convergence")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return save(fig, Path(path))
