"""Scenario files: the typed model of a run, strict YAML loading with file:line errors, and overrides.

Every key is documented in docs/scenario.md. Unknown keys are errors; every number that changes a
result (gains, limits, tolerances, step sizes) lives here with its default.
"""

from __future__ import annotations

import copy
import math
import os
import re
import stat
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import UnionType
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializeAsAny,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import ErrorDetails

from auvctl.config.paths import kink_message
from auvctl.config.strict_yaml import dump as dump_yaml
from auvctl.config.strict_yaml import gc_paused, load_value
from auvctl.config.strict_yaml import load as load_yaml
from auvctl.config.units import turns_hint
from auvctl.controllers import check_controller_reference, get_controller
from auvctl.controllers.base import ControllerGains, ControllerOptions
from auvctl.core.errors import AuvctlError, ScenarioError, ScenarioErrors, did_you_mean, shown
from auvctl.core.files import regular_input
from auvctl.core.registry import UnknownNameError, is_reference
from auvctl.core.strict import StrictModel
from auvctl.core.strict_json import dumps, loads
from auvctl.physics.currents import CurrentSpec
from auvctl.physics.disturbances import TERM_NAMES, DisturbanceSpec
from auvctl.physics.guidance import GuidanceParams
from auvctl.physics.lumped import ActuatorParams, VehicleParams
from auvctl.physics.sensors import SensorSpec
from auvctl.physics.trajectory import PIECE_NAMES, PieceError, Trajectory, TrajectorySpec
from auvctl.physics.units import Angle
from auvctl.vehicles import Mismatch, check_vehicle_reference, get_vehicle

MAX_SCENARIO_BYTES = 1_000_000


class IntegratorSpec(StrictModel):
    """How the closed loop is integrated; every method restarts at trajectory joins and disturbance steps."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    method: Literal["rosenbrock", "radau", "bdf", "rk4"] = Field(
        "rosenbrock",
        description="rosenbrock: compiled ROS34PW2 (L-stable, adaptive); radau/bdf: scipy implicit, "
        "adaptive; rk4: fixed step (cross-checks)",
    )
    # The defaults: the cheapest pair of the accuracy study that meets auvctl.analysis.accuracy.AccuracyRule on
    # every shipped scenario (results/accuracy/README.md; tests/test_accuracy.py holds it).
    rtol: float = Field(1e-5, gt=0, lt=1, description="relative tolerance (radau, bdf, rosenbrock) [-]")
    atol: float = Field(1e-6, gt=0, le=1e-2, description="absolute tolerance (radau, bdf, rosenbrock) [state units]; "
                        "at most 1e-2, the loosest that keeps Case 1's pos_err_final within about 1 mm of the "
                        "converged run (1e-1: 21 mm off, 1: 3.1 m, 1e300: the run diverges)")
    controller_rtol: float | None = Field(
        None, gt=0, lt=1, description="relative tolerance of the controller's states (rosenbrock) [-]; null: rtol")
    controller_atol: float | None = Field(
        None, gt=0, le=1e-2, description="absolute tolerance of the controller's states (rosenbrock) [state units]; "
                                         "null: atol; at most 1e-2, as atol")
    max_step: float | None = Field(
        None, gt=0, description="largest step (radau, bdf, rosenbrock) [s]; default: unbounded"
    )
    step: float = Field(5e-4, gt=0, description="fixed step (rk4) [s]; the observer needs <= 6.5e-4")
    max_steps: int | None = Field(
        10_000_000, gt=0, description="step budget: the run fails (reason step_budget) after this many steps; "
        "null: no budget",
    )
    compiled: bool = Field(
        True, description="rosenbrock, rk4: run compiled with numba (false: the pure-Python reference)"
    )


class SamplingSpec(StrictModel):
    """Sampled-data control: the controller updated every ``period`` with zero-order hold on its
    commands, its internal states advanced by ``discretisation`` (``auvctl.engine.kernels.sampled``)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    period: float | None = Field(None, gt=0, description="controller update period [s]; null: continuous control")
    substeps: int = Field(1, ge=1, le=10_000, description="steps of the controller's states per period [-]")
    discretisation: Literal["euler", "backward_euler", "zoh"] = Field(
        "euler", description="how the controller's states advance over a step T with the plant reading held: "
        "euler x+ = x + T f(x); backward_euler x+ = x + T f(x+) (Newton); zoh x+ = x + T phi1(T A) f(x), A = df/dx",
    )
    newton_iterations: int = Field(
        50, ge=1, le=1000, description="backward_euler: Newton iterations per step at most, a safety net: a step "
        "not converged by then fails the run (reason solver_not_converged) [-]",
    )
    newton_tolerance: float = Field(
        1e-10, gt=0, lt=1e-2, description="backward_euler: Newton converged when max |r_i|/(1 + |x_i|) of the "
        "residual r = x+ - x - T f(x+), or the Newton step scaled alike, is below it [-]",
    )


LogCompression = Literal["none", "gzip"]  # how the HDF5 log stores its signals (auvctl.io.log.write_log)


class LoggingSpec(StrictModel):
    """What is sampled into the log, and how the log is stored."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    interval: float = Field(0.05, gt=0, description="sampling interval of the log [s]")
    compression: LogCompression = Field(
        "none", description="how the HDF5 log stores its signals: none (contiguous, fastest to write) or gzip "
        "(deflate level 1 with byte shuffle, chunked along time: about 30 % smaller, about 4x the write time)",
    )


COUNT_CEILING = 2**53  # no limit may exceed it: counts stay exact in a float and far from int64's overflow


class LimitsSpec(StrictModel):
    """How much a scenario may ask for, checked at validation against its duration (``check_sizes``):
    a few bytes of YAML must not ask for gigabytes of tables or a run that is not a simulation; and
    where a run stops being a simulation, checked as it runs (``max_position_error``, ``max_speed``,
    ``max_state``: beyond one, the run fails with reason diverged)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    max_samples: int = Field(
        500_000, gt=0, le=COUNT_CEILING,
        description="log samples: duration / logging.interval + 1 (about 2 kB of memory each)",
    )
    max_grid_points: int = Field(
        2_000_000, gt=0, le=COUNT_CEILING,
        description="points of the sensor-noise grid (duration / sensors.dt, or / sampling.period) and of the "
        "current's grid (duration / current.dt)",
    )
    max_implied_steps: int = Field(
        1_000_000_000, gt=0, le=COUNT_CEILING,
        description="steps a step size implies: duration / integrator.step (rk4, sampled), duration / "
        "integrator.max_step, controller updates duration / sampling.period and their substeps",
    )
    max_position_error: float = Field(
        1e4, gt=0, description="distance from the reference (errors/pos_err) [m] beyond which the run fails as "
        "diverged; the shipped scenarios stay below 250 m",
    )
    max_speed: float = Field(
        100.0, gt=0, description="speed hypot(u, v) [m/s] beyond which the run fails as diverged; the shipped "
        "scenarios stay below 2.1 m/s",
    )
    max_state: float = Field(
        1e6, gt=0, description="magnitude of every other state (psi [rad], r [rad/s], T [N], tau_r [N m], the "
        "controller's) beyond which the run fails as diverged; the shipped scenarios stay below 1.5e3",
    )


class InitialState(StrictModel):
    """Plant state at t = 0."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    x: float = Field(0.0, description="north/x position [m]")
    y: float = Field(0.0, description="east/y position [m]")
    psi: Angle = Field(0.0, description="yaw [rad]")
    u: float = Field(0.0, description="surge speed [m/s]")
    v: float = Field(0.0, description="sway speed [m/s]")
    r: float = Field(0.0, description="yaw rate [rad/s]")
    T: float = Field(0.0, description="surge force [N]")
    tau_r: float = Field(0.0, description="yaw moment [N m]")

    def to_list(self) -> list[float]:
        """Values in plant-state order."""
        return [getattr(self, k) for k in type(self).model_fields]


def _search_dir(info: ValidationInfo) -> Path | None:
    """Where ``module:attribute`` controller references are looked for first: the scenario's folder."""
    return (info.context or {}).get("base_dir")


def _unimported(name: str, info: ValidationInfo) -> bool:
    """Whether ``name`` is a ``module:attribute`` reference this validation must not import (``auvctl validate``)."""
    return is_reference(name) and not (info.context or {}).get("import_plugins", True)


def _registered(
    name: str, info: ValidationInfo, check_reference: Callable[[str], object],
    get: Callable[[str, Path | None], object],
) -> str:
    """``name`` if the registry knows it; a reference ``validate`` must not import is checked for its form only."""
    try:
        if _unimported(name, info):
            check_reference(name)
        else:
            get(name, _search_dir(info))
    except UnknownNameError as exc:
        raise ValueError(str(exc)) from None
    return name


class ControllerConfig(StrictModel):
    """A registered controller and its gains and options (validated against the controller's spec)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    name: str = Field("neso_backstepping", description="registered controller name (auvctl controllers)")
    # Resolved against the named controller's spec; None only while the name itself is invalid.
    # SerializeAsAny: dumped with the controller's own fields (the declared base type has none).
    gains: SerializeAsAny[ControllerGains] | None = Field(
        default=None, validate_default=True, description="the controller's gains"
    )
    options: SerializeAsAny[ControllerOptions] | None = Field(
        default=None, validate_default=True, description="the controller's options"
    )

    @field_validator("name")
    @classmethod
    def _known(cls, name: str, info: ValidationInfo) -> str:
        return _registered(name, info, check_controller_reference, get_controller)

    @field_validator("gains", "options", mode="before")
    @classmethod
    def _against_spec(cls, value: Any, info: ValidationInfo) -> Any:
        # The name itself was invalid (reported there), or is a reference not imported here: unchecked.
        if "name" not in info.data or _unimported(info.data["name"], info):
            return None
        spec = get_controller(info.data["name"], _search_dir(info))
        model = spec.gains if info.field_name == "gains" else spec.options
        if isinstance(value, model):
            return value
        return model.model_validate({} if value is None else value)

    def model_dump_params(self) -> dict:
        """Gains and options as plain values, for logs and tables."""
        assert self.gains is not None and self.options is not None  # filled by the validators once the name is valid
        return {"gains": self.gains.model_dump(), "options": self.options.model_dump()}


class PlantConfig(StrictModel):
    """The plant vehicle (registered name, auvctl vehicles), its parameters and its mismatch."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    vehicle: str = Field("paper", description="registered vehicle name, or module:attribute of a VehicleSpec")
    params: SerializeAsAny[StrictModel] | None = Field(
        default=None, validate_default=True,
        description="the vehicle's parameters (default: its published values); "
                    "the paper vehicle's are the vehicle section",
    )
    mismatch: Mismatch = Field(
        default_factory=Mismatch, description="relative differences of the plant from its parameters",
    )

    @field_validator("vehicle")
    @classmethod
    def _known(cls, name: str, info: ValidationInfo) -> str:
        return _registered(name, info, check_vehicle_reference, get_vehicle)

    @field_validator("params", mode="before")
    @classmethod
    def _against_spec(cls, value: Any, info: ValidationInfo) -> Any:
        # The name itself was invalid (reported there), or is a reference not imported here: unchecked.
        if "vehicle" not in info.data or _unimported(info.data["vehicle"], info):
            return None
        spec = get_vehicle(info.data["vehicle"], _search_dir(info))
        if spec.scenario_section is not None:
            if value not in (None, {}):
                raise ValueError(f"the {spec.name} vehicle's parameters are the top-level {spec.scenario_section} "
                                 "section; leave plant.params out")
            return None
        if isinstance(value, spec.params):
            return value
        return spec.params.model_validate({} if value is None else value)


class Scenario(StrictModel):
    """One simulation: vehicle, actuators, guidance, trajectory, disturbances, controller and numerics."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    name: str = Field(
        min_length=1, max_length=200, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$",
        description="short identifier, used for file names: letters, digits, '_', '.', '-'",
    )
    description: str = Field("", description="free text")
    duration: float | None = Field(None, gt=0, description="simulated time [s]; default: the trajectory's length")
    integrator: IntegratorSpec = Field(default_factory=IntegratorSpec)
    logging: LoggingSpec = Field(default_factory=LoggingSpec)
    sampling: SamplingSpec = Field(default_factory=SamplingSpec)
    limits: LimitsSpec = Field(default_factory=LimitsSpec)
    vehicle: VehicleParams = Field(default_factory=VehicleParams)
    plant: PlantConfig = Field(default_factory=PlantConfig)
    model: VehicleParams | None = Field(
        None, description="the controller's nominal model (eq. 2); default: the plant vehicle's, without mismatch",
    )
    current: CurrentSpec = Field(default_factory=CurrentSpec)
    sensors: SensorSpec = Field(default_factory=SensorSpec)
    actuator: ActuatorParams = Field(default_factory=ActuatorParams)
    guidance: GuidanceParams = Field(default_factory=GuidanceParams)
    initial_state: InitialState = Field(default_factory=InitialState)
    trajectory: TrajectorySpec
    disturbances: DisturbanceSpec = Field(default_factory=DisturbanceSpec)
    controller: ControllerConfig = Field(default_factory=ControllerConfig)
    controllers: dict[str, ControllerConfig] = Field(
        default_factory=dict,
        description="gains and options for other controllers, used when this scenario is run with them",
    )

    @field_validator("controllers", mode="before")
    @classmethod
    def _named(cls, value: Any) -> Any:
        if not isinstance(value, dict):
            return value
        for key, entry in value.items():
            if isinstance(entry, dict) and entry.get("name", key) != key:
                raise ValueError(
                    f"the entry for '{key}' names another controller ('{entry['name']}'); leave its name out"
                )
        return {
            k: ({"name": k, **v} if isinstance(v, dict) else v if v is not None else {"name": k})
            for k, v in value.items()
        }

    def plugin_references(self) -> dict[str, str]:
        """The ``module:attribute`` names in this scenario by key path: code imported when it runs."""
        names = {"controller.name": self.controller.name, "plant.vehicle": self.plant.vehicle}
        names.update({f"controllers.{key}": key for key in self.controllers})
        return {path: name for path, name in names.items() if is_reference(name)}

    def with_controller(self, name: str) -> Scenario:
        """This scenario run with controller ``name``.

        Its gains and options come from ``controllers.NAME`` where given; otherwise the scenario's
        own controller values carry over for the parameters the two controllers share by name
        (e.g. the backstepping gains of neso_backstepping and no_neso), and the rest are defaults.
        """
        if name == self.controller.name:
            return self
        if name in self.controllers:
            return self.model_copy(update={"controller": self.controllers[name]})
        spec = get_controller(name)
        shared = {}
        for part, model in (("gains", spec.gains), ("options", spec.options)):
            mine = getattr(self.controller, part).model_dump()
            shared[part] = {k: v for k, v in mine.items() if k in model.model_fields}
        return self.model_copy(update={"controller": ControllerConfig.model_validate({"name": name, **shared})})

    @model_validator(mode="after")
    def _consistent(self) -> Scenario:
        try:
            traj = Trajectory(self.trajectory)
        except PieceError as exc:  # no start position, or numbers that overflow
            raise LocatedError(("trajectory", "pieces", exc.index), exc.message) from None
        if not self.trajectory.allow_jumps:
            for k, t, jump in traj.position_jumps():
                raise LocatedError(
                    ("trajectory", "pieces", traj.sources[k]),
                    f"position jumps by {jump:.6g} m at t = {t:g} s from the previous piece's end; "
                    "fix the piece or set trajectory.allow_jumps: true"
                    + turns_hint(self.trajectory.pieces[traj.sources[k]]),
                )
        if not self.trajectory.allow_kinks:
            for kink in traj.kinks():
                raise LocatedError(("trajectory", "pieces", traj.sources[kink.k]), kink_message(traj, kink))
        check_sizes(self, self.duration or traj.duration)
        period = self.sampling.period
        if period is not None:
            for loc, value, what in ((("logging", "interval"), self.logging.interval, "the logging interval"),
                                     (("duration",), self.duration or traj.duration, "the duration")):
                ratio = value / period
                if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
                    raise LocatedError(loc, f"{what} {value:g} s is not a whole number of sampling periods "
                                             f"({period:g} s); sampled runs log at sample times")
        if self.duration is not None and self.duration > traj.duration + 1e-9:
            raise LocatedError(
                ("duration",),
                f"duration {self.duration:g} s exceeds the trajectory's length {traj.duration:g} s",
            )
        return self

    @property
    def plant_params(self) -> StrictModel:
        """The plant vehicle's parameters: ``plant.params``, or the top-level section its spec names
        (``VehicleSpec.scenario_section``: the paper vehicle's are ``vehicle:``)."""
        section = get_vehicle(self.plant.vehicle).scenario_section
        params = getattr(self, section) if section is not None else self.plant.params
        assert isinstance(params, StrictModel)  # PlantConfig fills plant.params for every other vehicle
        return params

    @property
    def t_end(self) -> float:
        """End of the simulation [s]."""
        return self.duration if self.duration is not None else Trajectory(self.trajectory).duration

    def to_yaml(self) -> str:
        """The fully resolved scenario (every default filled in) as YAML that loads back to the same scenario."""
        return dump_yaml(self.model_dump(mode="json"))


def log_samples(t_end: float, interval: float) -> float:
    """Samples in a log of ``t_end`` [s] at ``interval`` (``auvctl.simulation.log_times``: 0, interval,
    ... and t_end itself); a float that may be huge or infinite."""
    ratio = t_end / interval
    if ratio >= 2.0**53:
        return ratio
    n = math.floor(ratio + 1e-9)
    return float(n + 1 + (t_end - n * interval > 1e-9))


def check_sizes(scenario: Scenario, t_end: float) -> None:
    """Refuse a step, period, interval or grid that gives no full step within ``t_end`` [s], or more steps,
    samples or grid points than ``scenario.limits`` allows; a ``LocatedError`` names the key.

    Only what the run uses is checked (``integrator.step`` under rk4 or sampling, ``max_step`` under the
    adaptive methods, ``sensors.dt`` with noise, ``current.dt`` for a gauss_markov current)."""
    limits, integ, sampling = scenario.limits, scenario.integrator, scenario.sampling

    def steps(h: float) -> float:  # equal steps of at most h [s] (the engine's ceil(t_end / h - 1e-9))
        ratio = t_end / h
        return float(math.ceil(ratio - 1e-9)) if ratio < 2.0**53 else ratio

    def refuse(loc: tuple, what: str, count: float, noun: str, limit_key: str, limit: int) -> None:
        if count > limit:
            raise LocatedError(loc, f"{what} asks for {count:.6g} {noun} over {t_end:g} s, more than the limit "
                                    f"limits.{limit_key} = {limit}; raise it in the scenario's limits section if "
                                    "this is meant")

    interval = scenario.logging.interval
    if interval > t_end:
        raise LocatedError(("logging", "interval"), f"the logging interval {interval:g} s is longer than the "
                                                    f"duration {t_end:g} s")
    refuse(("logging", "interval"), f"the logging interval {interval:g} s", log_samples(t_end, interval),
           "log samples", "max_samples", limits.max_samples)
    period = sampling.period
    if period is not None:  # the plant on RK4 steps <= integrator.step between samples
        refuse(("sampling", "period"), f"the sampling period {period:g} s", steps(period), "controller updates",
               "max_implied_steps", limits.max_implied_steps)
        refuse(("sampling", "substeps"), f"{sampling.substeps} substeps per period of {period:g} s",
               steps(period) * sampling.substeps, "forward-Euler steps", "max_implied_steps",
               limits.max_implied_steps)
        if integ.step < period:
            refuse(("integrator", "step"), f"the plant's step {integ.step:g} s", steps(integ.step), "steps",
                   "max_implied_steps", limits.max_implied_steps)
    elif integ.method == "rk4":
        if integ.step > t_end:
            raise LocatedError(("integrator", "step"), f"the fixed step {integ.step:g} s is longer than the "
                                                       f"duration {t_end:g} s")
        refuse(("integrator", "step"), f"the fixed step {integ.step:g} s", steps(integ.step), "steps",
               "max_implied_steps", limits.max_implied_steps)
    elif integ.max_step is not None:
        refuse(("integrator", "max_step"), f"the largest step {integ.max_step:g} s", steps(integ.max_step),
               "steps", "max_implied_steps", limits.max_implied_steps)
    sensors = scenario.sensors
    refuse(("sensors", "dt") if period is None else ("sampling", "period"),
           f"the noise grid of {sensors.dt if period is None else period:g} s", sensors.grid_points(t_end, period),
           "grid points", "max_grid_points", limits.max_grid_points)
    refuse(("current", "dt"), f"the current's grid of {scenario.current.dt:g} s",
           scenario.current.grid_points(t_end), "grid points", "max_grid_points", limits.max_grid_points)


class LocatedError(ValueError):
    """A model-level check that knows which key it is about."""

    def __init__(self, loc: tuple, message: str) -> None:
        super().__init__(message)
        self.loc = loc
        self.message = message


# ---------------------------------------------------------------------------------------------
# Loading


def node_marks(node: yaml.Node, path: tuple = (), marks: dict | None = None) -> dict[tuple, tuple[int, int]]:
    """Map each key path of a composed YAML tree to the 1-based (line, column) of its value.

    Keys themselves are recorded under ``("<key>",) + path`` for errors about the key (unknown keys).
    """
    if marks is None:
        marks = {}
    marks[path] = (node.start_mark.line + 1, node.start_mark.column + 1)
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            key = key_node.value
            marks[("<key>",) + path + (key,)] = (key_node.start_mark.line + 1, key_node.start_mark.column + 1)
            node_marks(value_node, path + (key,), marks)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            node_marks(item, path + (i,), marks)
    return marks


def _set_path(data: dict, dotted: str, value: Any) -> None:
    """Set ``a.b.0.c`` in nested dicts/lists, creating mappings as needed."""
    keys = dotted.split(".")
    target: Any = data
    for key in keys[:-1]:
        if isinstance(target, list):
            target = target[int(key)]
        else:
            target = target.setdefault(key, {})
            if not isinstance(target, (dict, list)):
                raise KeyError(key)
    last = keys[-1]
    if isinstance(target, list):
        target[int(last)] = value
    else:
        target[last] = value


def override_label(item: str) -> str:
    """How errors name an override by default: ``--set`` and its text, ``--set controler.name=x``."""
    return f"--set {shown(item)}"


def apply_overrides(data: dict, overrides: list[str] | tuple[str, ...], labels: Sequence[str] | None = None) -> dict:
    """Apply ``key.path=value`` overrides to raw scenario data; an error names the override by its label
    (``labels``, one per override; default ``override_label``).

    Values are read as YAML, in the dialect of scenario files (``auvctl.config.strict_yaml``); a value that
    is not valid YAML is taken as text.
    """
    for i, item in enumerate(overrides):
        label = override_label(item) if labels is None else labels[i]
        if "=" not in item:
            raise ScenarioError(label, "is not key.path=value")
        dotted, text = item.split("=", 1)
        dotted = dotted.strip()
        if not dotted:
            raise ScenarioError(label, "the key path is empty")
        value = load_value(text, label, dotted) if text.strip() else ""
        try:
            _set_path(data, dotted, value)
        except (KeyError, IndexError, ValueError, TypeError):
            raise ScenarioError(label, "no such place in the scenario", key_path=dotted,
                                hint=_place_hint(data, dotted)) from None
    return data


def _place_hint(data: dict, dotted: str) -> str | None:
    """Where an override could not be set: the first key of its path that the scenario does not have."""
    keys = dotted.split(".")
    target: Any = data
    for depth, key in enumerate(keys):
        if isinstance(target, list):
            if not re.fullmatch(r"-?[0-9]+", key) or not -len(target) <= int(key) < len(target):
                return f"{'.'.join(keys[:depth]) or 'the scenario'} is a list of {len(target)} item(s)"
            target = target[int(key)]
        elif isinstance(target, dict):
            target = target.get(key)
        else:
            return f"{'.'.join(keys[:depth])} is {_kind(target)}, not a mapping or a list"
    return None


def switch_controller(data: dict, name: str, label: str) -> dict:
    """The raw scenario ``data`` run with controller ``name`` from its defaults (``--controller NAME``): the
    ``controller`` section replaced by ``name`` and the scenario's ``controllers.NAME`` entry, if any."""
    entries = data.get("controllers")
    entry = entries.get(name) if isinstance(entries, dict) else None
    if entry is not None and not isinstance(entry, dict):
        raise ScenarioError(label, f"the scenario's controllers.{shown(name)} entry is not a mapping")
    data["controller"] = {**(entry or {}), "name": name}
    return data


def _name_changed(before: Any, after: Any) -> bool:
    """Whether the ``controller`` section ``after`` names another controller than ``before`` did."""
    default = ControllerConfig.model_fields["name"].default
    old = before.get("name", default) if isinstance(before, dict) else default
    return isinstance(after, dict) and isinstance(after.get("name"), str) and after["name"] != old


def drop_foreign_parameters(before: Any, data: dict, overrides: list[str] | tuple[str, ...], base_dir: Path | None,
                            import_plugins: bool) -> str | None:
    """After overrides that changed ``controller.name``, leave out the gains and options that the file
    gave the previous controller (``before``: a copy of the file's ``controller`` section) and the new one
    does not have; overridden ones stay (and are checked). Returns a one-line note naming them, or None."""
    section = data.get("controller")
    if not isinstance(before, dict) or not isinstance(section, dict):
        return None
    if not _name_changed(before, section):
        return None
    old, new = before.get("name", ControllerConfig.model_fields["name"].default), section["name"]
    if is_reference(new) and not import_plugins:
        return None
    try:
        spec = get_controller(new, base_dir)
    except AuvctlError:  # reported by the name's own validation
        return None
    keys = {o.split("=", 1)[0].strip() for o in overrides}
    dropped = []
    for part, model in (("gains", spec.gains), ("options", spec.options)):
        given, mine = before.get(part), section.get(part)
        if not isinstance(given, dict) or not isinstance(mine, dict) or keys & {"controller", f"controller.{part}"}:
            continue  # the file gave none, or an override replaced them all
        foreign = [k for k in mine
                   if k in given and k not in model.model_fields and f"controller.{part}.{k}" not in keys]
        for key in foreign:
            del mine[key]
        if foreign:
            dropped.append(f"{part} {', '.join(shown(k) for k in foreign)}")
    if not dropped:
        return None
    return (f"left out the file's {shown(old)} {' and '.join(dropped)}, which {shown(new)} does not have "
            f"(--controller {shown(new)} resets every gain and option)")


def _clean_loc(loc: tuple) -> tuple:
    """Drop pydantic's discriminator tags from an error location so it matches the YAML key path."""
    tags = {*PIECE_NAMES, *TERM_NAMES}
    out = []
    for i, part in enumerate(loc):
        if isinstance(part, str) and part in tags and i > 0 and isinstance(loc[i - 1], int):
            continue
        out.append(part)
    return tuple(out)


def _kind(value: Any) -> str:
    """What a YAML value is, in the words of an error message."""
    if value is None:
        return "null"
    words = ((bool, "a boolean"), ((int, float), "a number"), (str, "a string"), (list, "a list"), (dict, "a mapping"))
    for types_, word in words:
        if isinstance(value, types_):
            return word
    return type(value).__name__


_YAML11_BOOLS = {"yes", "no", "on", "off", "y", "n"}
_SEXAGESIMAL = re.compile(r"[-+]?[0-9][0-9_]*(:[0-5]?[0-9])+(\.[0-9_]*)?\Z")


# The lists whose items are chosen by their 'type', and the choices (for "the key 'type' is missing").
_DISCRIMINATED = {"pieces": ", ".join(PIECE_NAMES), "surge": ", ".join(TERM_NAMES), "yaw": ", ".join(TERM_NAMES)}


def _number_hint(text: str) -> str | None:
    if _SEXAGESIMAL.match(text):
        return f"YAML 1.2 reads {text} as text, not as a base-60 number; write the number in decimal"
    if re.match(r"[-+]?0[bBoOxX]", text):
        return "YAML 1.2 integers are decimal (010 is ten), 0o octal (0o17) or 0x hexadecimal (0x1F)"
    try:
        float(text)
    except ValueError:
        return None
    return "a quoted number is text; remove the quotes"


def _message(err: ErrorDetails, loc: tuple) -> tuple[str, str | None]:
    """The message (and hint) for one pydantic error on scenario data: say what was given where it helps.

    Models are strict (``auvctl.core.strict``), so text is never taken for a number or a boolean.
    """
    kind, value = err["type"], err.get("input")
    if kind in ("float_type", "int_type"):
        want = "a valid number" if kind == "float_type" else "a valid integer"
        if isinstance(value, int) and not isinstance(value, bool) and kind == "float_type":
            return "number too large", None  # an int beyond the range of a float
        if isinstance(value, str):
            return f"Input should be {want}, not a string", _number_hint(value)
        if isinstance(value, float) and kind == "int_type":
            return f"Input should be {want}, not {value!r}", "write a whole number, without a point or an exponent"
        return f"Input should be {want}, not {_kind(value)}", None
    if kind == "bool_type":
        hint = None
        if isinstance(value, str) and value.lower() in _YAML11_BOOLS:
            hint = f"YAML 1.2 reads {value} as text"
        return f"Input should be a valid boolean, `true` or `false`, not {_kind(value)}", hint
    if kind == "string_type":
        hint = "put it in quotes to make it text" if isinstance(value, (bool, int, float)) or value is None else None
        return f"Input should be a valid string, not {_kind(value)}", hint
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        hint = "leave the key out, or write {} for all defaults" if value is None else None
        return f"Input should be a mapping of keys, not {_kind(value)}", hint
    if kind in ("list_type", "tuple_type"):
        return f"Input should be a list, not {_kind(value)}", None
    if kind == "too_long" and isinstance(value, (list, tuple)):
        return f"too many items: at most {err['ctx']['max_length']}, not {len(value)}", None
    if kind == "union_tag_not_found":
        kinds = next((_DISCRIMINATED[p] for p in reversed(loc) if p in _DISCRIMINATED), None)
        choice = f" (one of: {kinds})" if kinds else ""
        return f"the key '{err['ctx']['discriminator'].strip(chr(39))}' is missing{choice}", None
    return err["msg"], None


def _validated_as(annotation: Any, value: Any) -> Any:
    """The type a raw ``value`` of a field declared ``annotation`` is validated as: ``Annotated`` and
    ``Optional`` unwrapped, a union of models resolved by the value's ``type`` key; None when unknown."""
    origin = get_origin(annotation)
    if origin is Annotated:
        return _validated_as(get_args(annotation)[0], value)
    if origin in (Union, UnionType):
        members = [_validated_as(a, value) for a in get_args(annotation) if a is not type(None)]
        if len(members) == 1:
            return members[0]
        tag = value.get("type") if isinstance(value, dict) else None
        return next((m for m in members if isinstance(m, type) and issubclass(m, BaseModel)
                     and "type" in m.model_fields and tag in get_args(m.model_fields["type"].annotation)), None)
    return annotation


def _registered_part(model: type[BaseModel], part: str, value: Any, base_dir: Path | None) -> Any:
    """The model of a controller's gains or options, or of a vehicle's parameters, named in ``value``;
    None when the name is unknown or a reference (nothing is imported to suggest a key)."""
    if model is ControllerConfig:
        name = value.get("name", model.model_fields["name"].default) if isinstance(value, dict) else None
        lookup: Any = get_controller
    else:
        name = value.get("vehicle", model.model_fields["vehicle"].default) if isinstance(value, dict) else None
        lookup = get_vehicle
    if not isinstance(name, str) or is_reference(name):
        return None
    try:
        spec = lookup(name, base_dir)
    except AuvctlError:
        return None
    return getattr(spec, part, None)


def allowed_keys(loc: tuple, data: Any, root: type[BaseModel] | None = None, base_dir: Path | None = None) -> list[str]:
    """The keys that the mapping at key path ``loc`` of raw ``data`` (a ``root`` file: a scenario by
    default) may hold, for a did-you-mean; empty where that is not known."""
    kind: Any = Scenario if root is None else root
    value = data
    for part in loc:
        kind = _validated_as(kind, value)
        if isinstance(kind, type) and issubclass(kind, BaseModel):
            if not isinstance(part, str) or part not in kind.model_fields:
                return []
            registered = (kind is ControllerConfig and part in ("gains", "options")
                          or kind is PlantConfig and part == "params")
            kind = _registered_part(kind, part, value, base_dir) if registered else kind.model_fields[part].annotation
        elif get_origin(kind) is list and isinstance(part, int):
            kind = get_args(kind)[0]
        elif get_origin(kind) is dict:
            kind = get_args(kind)[1]
        else:
            return []
        value = value.get(part) if isinstance(value, dict) else (
            value[part] if isinstance(value, list) and isinstance(part, int) and -len(value) <= part < len(value)
            else None)
    kind = _validated_as(kind, value)
    return list(kind.model_fields) if isinstance(kind, type) and issubclass(kind, BaseModel) else []


def _blamed(key_path: str, labels: Mapping[str, str]) -> str | None:
    """The label of the override (or option) that set ``key_path``, a key above it or below it: the
    most specific one, the later of equals; None when the file gave it."""
    found, depth = None, -1
    for path, label in labels.items():
        related = key_path == path or key_path.startswith(path + ".") or path.startswith(key_path + ".")
        if related and len(path) >= depth:
            found, depth = label, len(path)
    return found


def validation_errors(
    exc: ValidationError, file: str, marks: dict[tuple, tuple[int, int]], labels: Mapping[str, str],
    data: Any = None, root: type[BaseModel] | None = None, base_dir: Path | None = None, hint: str | None = None,
) -> ScenarioErrors:
    """Turn a pydantic error into located messages: ``FILE:LINE:COLUMN: key.path: message``, or
    ``--set key.path=value: key.path: message`` for a key that an override (``labels``: by key path, the
    label to blame) set; an unknown key of raw ``data`` (a ``root`` file) gets a did-you-mean, and an
    unknown gain or option the ``hint`` given for them (a switched controller)."""
    errors: list[ScenarioError] = []
    seen: set[str] = set()
    for err in exc.errors():
        ctx_err = (err.get("ctx") or {}).get("error")
        err_hint = None
        if isinstance(ctx_err, LocatedError):
            loc, msg = ctx_err.loc, ctx_err.message
        else:
            loc = _clean_loc(err["loc"])
            msg, err_hint = _message(err, loc)
            if err["type"] == "missing" and loc and isinstance(loc[-1], int):  # a short (x, y) pair
                loc, msg = loc[:-1], "too few items"
            if msg.startswith("Value error, "):
                msg = msg[len("Value error, "):]
            if err["type"] == "extra_forbidden":
                msg = "unknown key" + did_you_mean(str(loc[-1]), allowed_keys(loc[:-1], data, root, base_dir))
                if loc[:1] == ("controller",) and loc[1:2] in (("gains",), ("options",)):
                    err_hint = hint
        key_path = ".".join(str(p) for p in loc)
        source = _blamed(key_path, labels) or file
        probe = tuple(loc)
        if err["type"] == "extra_forbidden" and ("<key>",) + probe in marks:
            probe = ("<key>",) + probe
        while probe and probe not in marks:
            probe = probe[:-1]
        line, column = marks.get(probe, (None, None)) if source == file else (None, None)
        error = ScenarioError(source, msg, line=line, column=column, key_path=key_path or None, hint=err_hint)
        if str(error) not in seen:
            seen.add(str(error))
            errors.append(error)
    return ScenarioErrors(errors)


def parse_scenario(
    text: str, file: str = "<string>", overrides: list[str] | tuple[str, ...] = (), base_dir: Path | None = None,
    import_plugins: bool = True, controller: str | None = None, notes: list[str] | None = None,
    override_labels: Sequence[str] | None = None,
) -> Scenario:
    """Validate scenario YAML ``text``; errors name ``file``, the line and the key path, or the override
    (by its label in ``override_labels``, default ``--set key.path=value``).

    ``controller`` (``--controller NAME``) runs the scenario with that controller from its defaults (or
    the scenario's ``controllers.NAME`` entry) before the overrides apply. An override of
    ``controller.name`` leaves out the file's gains and options that the new controller does not have,
    with a line appended to ``notes`` (when given) naming them.
    A ``module:attribute`` name (controller, vehicle, ``controllers:`` key) is an error unless plugins
    are allowed (``auvctl.core.registry.allow_plugins``); then its module is imported, from ``base_dir``
    first. ``import_plugins=False`` (validate) imports nothing: a reference's syntax is checked, and the
    gains, options or parameters that its spec would validate are left unchecked (None).
    """
    node, data = load_yaml(text, file)
    if not isinstance(data, dict):
        raise ScenarioError(file, "a scenario must be a YAML mapping of keys (name, trajectory, ...)", line=1, column=1)
    if data and not set(data) & set(Scenario.model_fields):  # some other file: its keys (its lines) are not echoed
        raise ScenarioError(file, f"not a scenario: none of its {len(data)} top-level keys is a scenario key "
                            "(name, trajectory, ...)", line=1, column=1)
    with gc_paused():  # a large file makes some 100,000 objects; see strict_yaml.gc_paused
        marks = node_marks(node) if node is not None else {}
    labels: dict[str, str] = {}
    if controller is not None:
        labels["controller"] = f"--controller {shown(controller)}"
        data = switch_controller(data, controller, labels["controller"])
    before = copy.deepcopy(data.get("controller"))
    data = apply_overrides(data, overrides, override_labels)
    labels.update({o.split("=", 1)[0].strip(): override_label(o) if override_labels is None else override_labels[i]
                   for i, o in enumerate(overrides)})
    dropped = drop_foreign_parameters(before, data, overrides, base_dir, import_plugins)
    if dropped is not None and notes is not None:
        notes.append(f"{labels['controller.name']}: {dropped}" if "controller.name" in labels else dropped)
    hint = None
    if "controller.name" in labels and _name_changed(before, data.get("controller")):
        name = data["controller"]["name"]
        hint = (f"the controller is {shown(name)} ({labels['controller.name']}); --controller {shown(name)} "
                "starts from its own gains and options")
    try:
        with gc_paused():
            return Scenario.model_validate(data, context={"base_dir": base_dir, "import_plugins": import_plugins})
    except ValidationError as exc:
        raise validation_errors(exc, file, marks, labels, data, base_dir=base_dir, hint=hint) from None


def scenario_values(scenario: Scenario) -> str:
    """``scenario``'s values as JSON text (the data its ``to_yaml`` writes): what a study's run sends its worker,
    which reads it with ``scenario_from_values``."""
    return dumps(scenario.model_dump(mode="json"), refuse_nonfinite=True)


def scenario_from_values(values: str, base_dir: Path | None = None) -> Scenario:
    """The scenario of ``scenario_values`` text (a study's run, validated in its driver), validated again as
    ``parse_scenario`` validates its YAML (``module:attribute`` references imported, from ``base_dir`` first),
    without a YAML parse and its node marks: 0.5 ms of a worker's run, not 1.7 (strict JSON both ways)."""
    with gc_paused():
        return Scenario.model_validate(loads(values), context={"base_dir": base_dir, "import_plugins": True})


def load_scenario(
    path: str | Path, overrides: list[str] | tuple[str, ...] = (), import_plugins: bool = True,
    controller: str | None = None, notes: list[str] | None = None,
) -> Scenario:
    """Read and validate the scenario file at ``path``, run with ``controller`` if given, applying
    ``key.path=value`` overrides (``import_plugins``, ``notes``: see ``parse_scenario``; references are
    looked for beside the file first)."""
    path = Path(path)
    return parse_scenario(read_scenario_text(path), str(path), overrides, base_dir=path.resolve().parent,
                          import_plugins=import_plugins, controller=controller, notes=notes)


def read_input(path: str | Path, max_bytes: int = MAX_SCENARIO_BYTES, what: str = "scenario file") -> bytes:
    """The bytes of an input file (scenario, sweep, tune, overlay, baseline): the one place they are read.

    Only a regular file (or a link to one) is opened: a FIFO without a writer would block forever and a
    device may never end, so anything else is refused before it is opened, and again after (``fstat``)
    should the file have been replaced in between. At most ``max_bytes``; every problem is a ``ScenarioError``.
    """
    path = Path(path)
    name = str(path)
    try:
        path.stat()  # nothing there: "no such file" below
        if (problem := regular_input(path, what)) is not None:  # the one input check (auvctl.core.files)
            raise ScenarioError(name, problem)
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise ScenarioError(name, f"is no longer a regular file; a {what} must be a regular file")
            raw = fh.read(max_bytes + 1)
    except FileNotFoundError:
        raise ScenarioError(name, "no such file") from None
    except OSError as exc:
        raise ScenarioError(name, f"cannot be read: {exc.strerror or exc}") from None
    except ValueError as exc:  # e.g. a NUL character in the name
        raise ScenarioError(name, f"not a usable file name ({exc})") from None
    if len(raw) > max_bytes:
        raise ScenarioError(name, f"larger than {max_bytes} bytes; not a {what}")
    return raw


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"  # the first 8 bytes of an HDF5 file (an auvctl log)


def read_scenario_text(path: str | Path) -> str:
    """The text of a scenario (or sweep, tune, overlay) file: ``read_input``, decoded as UTF-8."""
    name = str(path)
    raw = read_input(path)
    if raw.startswith(HDF5_SIGNATURE):
        raise ScenarioError(name, "this is an HDF5 file (an auvctl log?), not a scenario",
                            hint=f"read a log with: auvctl report {shown(name)}, or auvctl plot {shown(name)}")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line_start = raw.rfind(b"\n", 0, exc.start) + 1
        raise ScenarioError(
            name, f"not a text file (not UTF-8): byte 0x{raw[exc.start]:02x} cannot be decoded",
            line=raw.count(b"\n", 0, exc.start) + 1, column=exc.start - line_start + 1,
            hint="save the file as UTF-8",
        ) from None
    return text
