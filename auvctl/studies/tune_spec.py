"""The tune file and its training scenarios: parameter ranges (``"low:high"``, ``"low:high:log"``),
differential evolution's plan for a budget (``de_plan``; see ``auvctl.studies.tune``), the validated
``TuneSpec`` and each training scenario with a parameter set's values applied (``Training``); every
range's ends and midpoint checked against them, each problem located at ``params.KEY``."""


from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator, model_validator

from auvctl.analysis.metrics import DEFAULT_TRANSIENT
from auvctl.config.overlay import tuned_base, with_params
from auvctl.config.scenario import Scenario
from auvctl.config.specfile import SpecSource, read_spec, top_level_keys, validate_spec
from auvctl.core.bounds import finite_width
from auvctl.core.errors import AuvctlError, LocatedError, ScenarioError, ScenarioErrors
from auvctl.core.strict import StrictModel
from auvctl.studies.objective import parse_constraint, parse_objective

MAX_POPSIZE = 15  # scipy's default popsize: the population is at most 15 members per parameter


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


BOUND_FRACTION = 0.01  # a best value this close to an end of its range (a fraction of it; log-scaled) sits on it


def on_bounds(spec: TuneSpec, best: dict[str, float]) -> list[tuple[str, float, str, float]]:
    """The best values that sit on an end of their range (within ``BOUND_FRACTION`` of its width, on its
    scale): (key, value, "lower" or "upper", the bound). The optimum may lie beyond: widen the range."""
    hits = []
    for (key, _), rng in zip(spec.params.items(), spec.ranges, strict=True):
        if key not in best:
            continue
        scale = math.log if rng.log else float
        at = (scale(best[key]) - scale(rng.low)) / (scale(rng.high) - scale(rng.low))
        if at <= BOUND_FRACTION:
            hits.append((key, best[key], "lower", rng.low))
        elif at >= 1.0 - BOUND_FRACTION:
            hits.append((key, best[key], "upper", rng.high))
    return hits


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
    """A tune of the scenario files ``scenarios`` described by command-line ``extra`` entries alone; each is
    named (in the history's run ids) as given, relative to the working folder."""
    data = {"scenarios": [str(p) for p in scenarios], **extra}
    spec = validate_spec(TuneSpec, data, "<command line>")
    training_scenarios(spec, Path.cwd(), "<command line>", {})
    return spec, Path.cwd()


@dataclass(frozen=True)
class TuneRequest:
    """What ``auvctl tune`` asks for: a tune file or the training scenario files, the entries its options
    add (``params``: KEY -> range text), the output folder (None: ``runs/tune/CONTROLLER``) and where a copy
    of the convergence figure goes (``plots``, in ``figure_format``; None: only the output folder's)."""

    sources: list[Path]
    controller: str | None = None
    params: dict[str, str] = field(default_factory=dict)
    objective: str | None = None
    constraints: list[str] = field(default_factory=list)
    budget: int | None = None
    method: str | None = None
    seed: int | None = None
    set: list[str] = field(default_factory=list)
    out: Path | None = None
    plots: Path | None = None
    figure_format: str = "png"

    def extra(self) -> dict[str, object]:
        """The tune entries the options give."""
        scalars = {"controller": self.controller, "objective": self.objective, "budget": self.budget,
                   "method": self.method, "seed": self.seed}
        lists = {"params": dict(self.params), "constraints": list(self.constraints), "set": list(self.set)}
        return {**{k: v for k, v in lists.items() if v}, **{k: v for k, v in scalars.items() if v is not None}}


@dataclass(frozen=True)
class TunePlan:
    """A checked tune: its spec, the folder its relative paths start from, its output folder and the
    ``--plots`` copy of its convergence figure (its place checked; None when not asked for)."""

    spec: TuneSpec
    base_dir: Path
    folder: Path
    figure: Path | None


def plan_tune(request: TuneRequest) -> TunePlan:
    """The tune ``request`` asks for, its ranges checked against the training scenarios and the figure's
    place checked, before anything runs."""
    from auvctl.io.atomic import check_folder_target, check_target
    from auvctl.studies.folders import default_tune_folder

    extra = request.extra()
    if len(request.sources) == 1 and is_tune_file(request.sources[0]):
        spec, base_dir = load_tune(request.sources[0], extra)
    else:
        spec, base_dir = tune_from_scenarios(list(request.sources), extra)
    figure = None if request.plots is None else check_target(
        check_folder_target(request.plots) / f"convergence.{request.figure_format}", overwrite=True)
    folder = request.out if request.out is not None else default_tune_folder(spec.controller)
    return TunePlan(spec, base_dir, folder, figure)


def is_tune_file(path: str | Path) -> bool:
    """True when the YAML file at ``path`` is a tune file (a mapping with ``scenarios``, no ``trajectory``)."""
    keys = top_level_keys(path)
    return "scenarios" in keys and "trajectory" not in keys


@dataclass(frozen=True)
class Training:
    """One training scenario: its name in the spec, its folder and the scenario with ``set`` applied."""

    label: str
    base_dir: Path
    scenario: Scenario = field(repr=False)
    bases: dict[str, str] = field(default_factory=dict, repr=False, compare=False)  # tuned_base by controller

    def with_values(self, controller: str, overrides: list[str]) -> Scenario:
        """This scenario with a parameter set's overrides (``ScenarioErrors`` if they make it invalid); the YAML
        they apply to is made once per controller, not once per set (1.8 ms of each tune run's driver)."""
        if controller not in self.bases:
            self.bases[controller] = tuned_base(self.scenario, controller)
        return with_params(self.scenario, controller, overrides, self.base_dir, self.label, self.bases[controller])


def resolve_path(base_dir: Path, name: str) -> Path:
    """A tune file's path ``name``, relative to ``base_dir`` unless absolute."""
    return Path(name) if Path(name).is_absolute() else base_dir / name


def overrides_for(spec: TuneSpec, values: tuple[float, ...] | list[float]) -> list[str]:
    """A parameter set as ``key.path=value`` overrides (floats as their exact repr)."""
    return [f"{key}={float(v)!r}" for key, v in zip(spec.params, values, strict=True)]


def training_scenarios(spec: TuneSpec, base_dir: Path, file: str = "<tune>",
                       marks: dict | None = None) -> list[Training]:
    """Load every training scenario (``set`` applied) and check that each range's low end, midpoint
    and high end make valid scenarios with the controller; a problem is located at ``params.KEY``."""
    from auvctl.config.reading import load_scenario
    from auvctl.controllers import get_controller

    out = []
    for name in spec.scenarios:
        path = resolve_path(base_dir, name)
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
