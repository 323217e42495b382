"""Ocean currents in the earth frame: none, constant, or first-order Gauss-Markov speed and direction.

The vehicle's u, v are velocities through the water, so a current adds its earth-frame velocity
(V_c cos beta_c, V_c sin beta_c) to the position rates: the relative-velocity formulation for an
irrotational current in Fossen (2021, Handbook of Marine Craft Hydrodynamics and Motion Control,
2nd ed., ocean-current models), with the slowly varying current's own acceleration neglected.
In ``gauss_markov`` the deviations of V_c and beta_c from their initial values are first-order
Gauss-Markov processes, x' + mu x = w with w white (Fossen's model), discretised exactly on a
grid of ``dt`` from a seeded generator, the speed clipped to [0, speed_max]; the closed loop
interpolates linearly, so every integrator sees the same deterministic function of time.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from auvctl.core.strict import StrictModel
from auvctl.physics.units import Angle


class CurrentSpec(StrictModel):
    """The current: ``none``, ``constant`` (speed, direction) or ``gauss_markov`` around them."""

    type: Literal["none", "constant", "gauss_markov"] = Field("none", description="current model")
    speed: float = Field(0.0, ge=0, description="speed V_c (gauss_markov: initial value) [m/s]")
    direction: Angle = Field(
        0.0, description="direction beta_c it flows towards, from the x axis (gauss_markov: initial) [rad]"
    )
    mu_speed: float = Field(0.01, gt=0, description="gauss_markov: speed's inverse time constant mu [1/s]")
    sigma_speed: float = Field(
        0.01, ge=0, description="gauss_markov: intensity of the speed's white noise w [m/s^2 per sqrt(Hz)]"
    )
    speed_max: float = Field(1.0, gt=0, description="gauss_markov: upper limit on the speed [m/s]")
    mu_direction: float = Field(0.01, gt=0, description="gauss_markov: direction's inverse time constant [1/s]")
    sigma_direction: float = Field(
        0.005, ge=0, description="gauss_markov: intensity of the direction's white noise [rad/s per sqrt(Hz)]"
    )
    dt: float = Field(1.0, gt=0, description="gauss_markov: grid on which the process is drawn and interpolated [s]")
    seed: int = Field(0, ge=0, description="gauss_markov: seed of the white noise")

    @model_validator(mode="after")
    def _speed_within_limit(self) -> CurrentSpec:
        if self.type == "gauss_markov" and self.speed > self.speed_max:
            raise ValueError(f"speed {self.speed:g} m/s exceeds speed_max {self.speed_max:g} m/s")
        return self

    def grid_points(self, t_end: float) -> float:
        """Rows of ``to_table(t_end)``, as a float that may be huge or infinite (checked against the
        scenario's ``limits.max_grid_points`` before any table is built)."""
        if self.type != "gauss_markov":
            return 1.0
        ratio = t_end / self.dt
        return float(math.ceil(ratio) + 1) if ratio < 2.0**53 else ratio

    def to_table(self, t_end: float) -> np.ndarray:
        """Rows (t [s], V_x [m/s], V_y [m/s]) covering [0, t_end]; one row for a constant current."""
        if self.type == "none":
            return np.zeros((1, 3))
        if self.type == "constant":
            return np.array([[0.0, self.speed * math.cos(self.direction), self.speed * math.sin(self.direction)]])
        n = int(self.grid_points(t_end))
        rng = np.random.default_rng(self.seed)
        speed = np.empty(n)
        beta = np.empty(n)
        speed[0], beta[0] = self.speed, self.direction
        for name, x, mu, sigma in (("speed", speed, self.mu_speed, self.sigma_speed),
                                   ("direction", beta, self.mu_direction, self.sigma_direction)):
            a = math.exp(-mu * self.dt)  # exact discretisation of x' = -mu x + w, w white of intensity sigma
            s = sigma * math.sqrt((1.0 - a * a) / (2.0 * mu))
            w = rng.standard_normal(n - 1)
            mean = x[0]
            for i in range(1, n):  # around the initial value, so that V_c starts where the scenario says
                x[i] = mean + a * (x[i - 1] - mean) + s * w[i - 1]
                if name == "speed":
                    x[i] = min(max(x[i], 0.0), self.speed_max)
        t = np.arange(n) * self.dt
        return np.column_stack([t, speed * np.cos(beta), speed * np.sin(beta)])


def current_eval(t: float, table: np.ndarray) -> tuple[float, float]:
    """The earth-frame current (V_x, V_y) [m/s] at time t, linear between the table's rows."""
    n = table.shape[0]
    if n == 1 or t <= table[0, 0]:
        return table[0, 1], table[0, 2]
    if t >= table[n - 1, 0]:
        return table[n - 1, 1], table[n - 1, 2]
    dt = table[1, 0] - table[0, 0]
    i = min(int((t - table[0, 0]) / dt), n - 2)
    w = (t - table[i, 0]) / dt
    return table[i, 1] + w * (table[i + 1, 1] - table[i, 1]), table[i, 2] + w * (table[i + 1, 2] - table[i, 2])
