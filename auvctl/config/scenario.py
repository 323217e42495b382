"""Scenario models: the typed model of a run, its validators and its size checks.

Every key is documented in docs/scenario.md. Unknown keys are errors; every number that changes a
result (gains, limits, tolerances, step sizes) lives here with its default. Reading a file into a
``Scenario`` is ``auvctl.config.reading``; ``--set`` overrides ``auvctl.config.overrides``; the located
messages of a failed validation ``auvctl.config.errors``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

from pydantic import (
    ConfigDict,
    Field,
    SerializeAsAny,
    ValidationInfo,
    field_validator,
    model_validator,
)

from auvctl.config.paths import kink_message
from auvctl.config.strict_yaml import dump_sections
from auvctl.config.units import turns_hint
from auvctl.controllers import check_controller_reference, get_controller
from auvctl.controllers.base import ControllerGains, ControllerOptions
from auvctl.core.errors import LocatedError
from auvctl.core.registry import UnknownNameError, is_reference
from auvctl.core.strict import StrictModel
from auvctl.physics.currents import CurrentSpec
from auvctl.physics.disturbances import DisturbanceSpec
from auvctl.physics.guidance import GuidanceParams
from auvctl.physics.lumped import ActuatorParams, VehicleParams
from auvctl.physics.sensors import SensorSpec
from auvctl.physics.trajectory import PieceError, Trajectory, TrajectorySpec
from auvctl.physics.units import Angle
from auvctl.vehicles import Mismatch, check_vehicle_reference, get_vehicle


class IntegratorSpec(StrictModel):
    """How the closed loop is integrated; every method restarts at trajectory joins and disturbance steps."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    method: Literal["rosenbrock", "radau", "bdf", "rk4"] = Field(
        "rosenbrock",
        description="rosenbrock: compiled ROS34PW2 (L-stable, adaptive); radau/bdf: scipy implicit, "
        "adaptive; rk4: fixed step (cross-checks)",
    )
    # The defaults: the cheapest pair of the accuracy study that meets auvctl.analysis.accuracy.AccuracyRule on
    # every shipped scenario (results/accuracy/README.md; tests/analysis/test_accuracy.py holds it).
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
    # The Jacobian's rule (auvctl.engine.kernels.rosenbrock.ros_run; a W-method is of its order for any matrix
    # in I - h gamma W). Off by default (a new Jacobian every step, h following the estimate), measured (issue 27,
    # results/accuracy/README.md): at age 20, interval 0.1 s, hold 1.2 every shipped scenario still meets the
    # accuracy rule at the default tolerances and the REMUS runs are 1.2-1.7x faster (Case 2 no faster), but the
    # ladder is no longer monotone: tighter tolerances land further from the reference on the saturated REMUS
    # runs (remus_case2 at 1e-6:1e-8 0.244 m off, bound 0.16 m) and atol 1e-3 no longer keeps 1 mm; opt in per
    # scenario where the accuracy study for it says so.
    jacobian_age: int = Field(
        1, ge=1, le=1_000_000, description="rosenbrock: accepted steps one finite-difference Jacobian "
        "serves at most; a new one sooner at each segment's start and before retrying a step rejected on a kept "
        "one; 1: a new Jacobian every step [-]")
    jacobian_interval: float | None = Field(
        0.1, gt=0, description="rosenbrock: simulated time one Jacobian serves at most [s] (the right-hand "
        "side's dependence on the state moves with the vehicle: on long steps a kept one fails more steps than "
        "it saves; with jacobian_age > 1); null: no limit")
    jacobian: Literal["auto", "finite_difference"] = Field(
        "auto", description="rosenbrock: the closed loop's Jacobian; auto: by hand where the controller and the "
        "vehicle give theirs (their specs' jacobian: neso_backstepping, no_neso on the paper vehicle), else finite "
        "differences over their declared pattern; finite_difference: always differenced (the checked reference)")
    hold_growth: float = Field(
        1.0, ge=1, le=100, description="rosenbrock: a step size the error estimate would grow by less than this "
        "factor is held, so that the LU of I - h gamma J is kept across those steps; 1: h follows the estimate "
        "every step [-]")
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
        return dump_sections(self.model_dump(mode="json"))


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
