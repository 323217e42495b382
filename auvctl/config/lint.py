"""The scenario lint: settings that validate but cannot work as meant, reported as warnings, never errors.

Each lint is a function of a valid ``Scenario`` that returns its findings, justified by the model it
checks (documented in docs/scenario.md, "Lints"): a current faster than the guidance can correct
(eq. 5), a surge-speed floor above the reference speed (eq. 7), a reference that needs more thrust or
yaw moment than the actuator limits give in steady state (eqs. 2, 29), a noise grid that sampled
control does not use, and an angle beyond a full turn (degrees written as radians). ``run``,
``validate``, ``compare`` and ``sweep`` print them on stderr as ``warning: FILE: key.path: message``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from auvctl.config.scenario import Scenario
from auvctl.config.units import angle_values
from auvctl.controllers import get_controller
from auvctl.core.registry import is_reference
from auvctl.physics.guidance import GUIDANCE_SIGNALS
from auvctl.physics.sensors import SensorSpec
from auvctl.physics.trajectory import Trajectory, trajectory_eval
from auvctl.physics.units import FULL_TURN

CURRENT_SIGMAS = 3.0  # a Gauss-Markov current speed is taken to reach its initial value + 3 stationary deviations
PIECE_SAMPLES = 65  # reference samples per trajectory piece (ends included) for its speed and turn rate
LUMPED_PLANT = "paper"  # the plant whose steady state eq. (2) gives exactly (the actuator lint)


@dataclass(frozen=True)
class Lint:
    """One finding: the key whose setting cannot work, and why (with the way out)."""

    key_path: str
    message: str

    def __str__(self) -> str:
        return f"{self.key_path}: {self.message}"


@dataclass(frozen=True)
class PieceReference:
    """The reference along one trajectory piece (within the duration): its slowest and fastest speed
    [m/s] and its largest turn rate [rad/s]."""

    index: int
    t0: float
    t1: float
    speed_min: float
    speed_max: float
    turn_rate_max: float


def piece_references(scenario: Scenario) -> list[PieceReference]:
    """Each trajectory piece that starts before the end of the run, sampled ``PIECE_SAMPLES`` times."""
    table = Trajectory(scenario.trajectory).table
    out = np.empty(6)
    pieces = []
    for k in range(len(table)):
        t0, t1 = float(table[k, 1]), min(float(table[k, 2]), scenario.t_end)
        if t0 >= scenario.t_end:
            break
        speeds, turns = [], []
        for t in np.linspace(t0, t1, PIECE_SAMPLES):
            trajectory_eval(float(t), table, k, out)
            vx, vy, ax, ay = out[2], out[3], out[4], out[5]
            speed = math.hypot(vx, vy)
            speeds.append(speed)
            turns.append(abs(vx * ay - vy * ax) / speed**2 if speed > 1e-9 else 0.0)
        pieces.append(PieceReference(k, t0, t1, min(speeds), max(speeds), max(turns)))
    return pieces


def runs_proposition_1(scenario: Scenario) -> bool:
    """Whether the scenario's controller steers by the guidance of Proposition 1 (eq. 5, gains kx, ky): it
    logs the guidance's signals as its own (neso_backstepping, no_neso, smc; not los_pid). A
    ``module:attribute`` reference is not imported to find out (``validate`` imports nothing): False."""
    name = scenario.controller.name
    if is_reference(name):
        return False
    return set(GUIDANCE_SIGNALS) <= set(get_controller(name).shared)


def current_beyond_guidance(scenario: Scenario) -> list[Lint]:
    """A current component at least as fast as the guidance gain of its axis, for a controller that runs
    Proposition 1's guidance (``runs_proposition_1``): eq. (5) asks for the
    earth-frame velocity x_t' - kx tanh(x_e), whose correction is at most kx [m/s], and the current
    adds its velocity to the vehicle's (the guidance does not know it), so x_e' -> V_cx - kx tanh(x_e)
    has no equilibrium when |V_cx| >= kx: the error grows by about |V_cx| - kx every second."""
    current, guidance = scenario.current, scenario.guidance
    if current.type == "none" or not runs_proposition_1(scenario):
        return []
    found = []
    components = (("x", current.speed * math.cos(current.direction), guidance.kx, "kx"),
                  ("y", current.speed * math.sin(current.direction), guidance.ky, "ky"))
    for axis, v, gain, key in components:
        if abs(v) >= gain:
            found.append(Lint("current.speed", (
                f"the current's {axis} component {abs(v):.3g} m/s is at least guidance.{key} = {gain:g} m/s, the "
                f"most the guidance corrects (eq. 5): the {axis} error grows by about {abs(v) - gain:.3g} m/s while "
                f"the run reports success; raise guidance.{key} above {abs(v):.3g} m/s or slow the current")))
    if found or current.type != "gauss_markov":
        return found
    reach = min(current.speed_max,
                current.speed + CURRENT_SIGMAS * current.sigma_speed / math.sqrt(2.0 * current.mu_speed))
    gain = min(guidance.kx, guidance.ky)
    if reach >= gain:
        found.append(Lint("current.speed_max", (
            f"the Gauss-Markov current may reach {reach:.3g} m/s (its speed + {CURRENT_SIGMAS:g} stationary "
            f"deviations sigma_speed / sqrt(2 mu_speed), at most speed_max) in any direction, at least "
            f"min(guidance.kx, guidance.ky) = {gain:g} m/s, the most the guidance corrects (eq. 5): while it "
            "does, the position error grows")))
    return found


def floor_above_reference(scenario: Scenario) -> list[Lint]:
    """A surge-speed floor above the reference speed: eq. (7) floors the desired surge speed u_d at
    u_min, so where the reference is slower the vehicle cannot slow down to it and runs ahead."""
    u_min = scenario.guidance.u_min
    return [
        Lint("guidance.u_min", (
            f"u_min = {u_min:g} m/s is above the reference speed ({p.speed_min:.3g} m/s) on trajectory piece "
            f"{p.index} (t = {p.t0:g} to {p.t1:g} s): the desired surge speed is floored at u_min (eq. 7), so the "
            "vehicle cannot slow down to the reference there and runs ahead of it; lower guidance.u_min"))
        for p in piece_references(scenario) if p.speed_min < u_min
    ]


def actuator_limits(scenario: Scenario) -> list[Lint]:
    """A reference faster, or turning faster, than the actuator limits allow in steady state, on the
    lumped plant: eq. (29) bounds the steady surge force |T| <= tau1_max / c1 and yaw moment
    |tau_r| <= tau2_max / c2, and eq. (2) at rest in sway needs T = Xu u and tau_r = Nr r, so the vehicle
    cannot hold u > tau1_max / (c1 Xu) or r > tau2_max / (c2 Nr) (the plant's damping, mismatch included)."""
    if scenario.plant.vehicle != LUMPED_PLANT:
        return []
    act, vehicle, damping = scenario.actuator, scenario.vehicle, 1.0 + scenario.plant.mismatch.damping
    u_top = act.tau1_max / (act.c1 * vehicle.Xu * damping) if vehicle.Xu * damping > 0 else math.inf
    r_top = act.tau2_max / (act.c2 * vehicle.Nr * damping) if vehicle.Nr * damping > 0 else math.inf
    found = []
    for p in piece_references(scenario):
        if p.speed_max > u_top:
            found.append(Lint("actuator.tau1_max", (
                f"trajectory piece {p.index} asks for {p.speed_max:.3g} m/s, more than the {u_top:.3g} m/s that the "
                f"steady surge force tau1_max / c1 = {act.tau1_max / act.c1:g} N holds against the damping Xu "
                "(eqs. 2, 29): the vehicle falls behind; raise actuator.tau1_max or slow the reference")))
        if p.turn_rate_max > r_top:
            found.append(Lint("actuator.tau2_max", (
                f"trajectory piece {p.index} turns at {p.turn_rate_max:.3g} rad/s, more than the {r_top:.3g} rad/s "
                f"that the steady yaw moment tau2_max / c2 = {act.tau2_max / act.c2:g} N m holds against the damping "
                "Nr (eqs. 2, 29): the vehicle cannot follow the turn; raise actuator.tau2_max or widen the turn")))
    return found


def unused_noise_grid(scenario: Scenario) -> list[Lint]:
    """A sensor-noise grid under sampled-data control, which draws the noise once per sampling period
    instead (``auvctl.physics.sensors``): the setting has no effect."""
    sensors, period = scenario.sensors, scenario.sampling.period
    if period is None or sensors.noiseless or sensors.dt == SensorSpec.model_fields["dt"].default:
        return []
    return [Lint("sensors.dt", (
        f"{sensors.dt:g} s is not used: under sampled-data control the noise is drawn once per sampling period "
        f"({period:g} s); leave sensors.dt out"))]


def angles_beyond_a_turn(scenario: Scenario) -> list[Lint]:
    """An angle key (``auvctl.physics.units.Angle``) whose value is more than a full turn, 2 pi [rad]: a
    plain number is radians, so ``psi: 90`` meant as degrees is 14 turns. The lint sees the value, not
    how it was written: an arc's turn angle of ``720 deg`` (two loops) is reported too."""
    return [Lint(path, (f"{value:g} rad is more than a full turn (2 pi = {FULL_TURN:.4g} rad): a plain number in an "
                        f"angle key is radians; if {value:g} is in degrees, write '{value:g} deg'"))
            for path, value in angle_values(scenario) if abs(value) > FULL_TURN]


LINTS: tuple[Callable[[Scenario], list[Lint]], ...] = (
    current_beyond_guidance, floor_above_reference, actuator_limits, unused_noise_grid, angles_beyond_a_turn,
)


def lint_scenario(scenario: Scenario) -> list[Lint]:
    """Every lint's findings for ``scenario``, in ``LINTS`` order."""
    return [finding for lint in LINTS for finding in lint(scenario)]
