"""Sensors: the controller sees measured position, heading and velocities, not the plant's state.

Each measured signal is the true one plus seeded noise drawn on a grid of ``dt`` seconds and
interpolated linearly in between (so every integrator sees the same deterministic signal): white
noise of a given standard deviation on x, y, psi, u, v, r, and on the heading also a bias that
walks randomly (b_k = b_k-1 + sigma_b sqrt(dt) N(0, 1), from b_0 = 0). Under sampled-data control
the grid is the sampling period, so each sample gets its own draw. Between draws (continuous
control) the white noise's standard deviation is sqrt(w^2 + (1 - w)^2) of the one set, at a fraction w
of the interval: 1/sqrt(2) midway, 0.82 in RMS over time. The actuator states T, tau_r are the
controller's own outputs and are known exactly.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from auvctl.core.strict import StrictModel
from auvctl.physics.units import Angle

MEASURED = ("x", "y", "psi", "u", "v", "r")  # the first six plant states
MEASURED_UNITS = ("m", "m", "rad", "m/s", "m/s", "rad/s")


class SensorSpec(StrictModel):
    """Noise on the measurements the controller uses; all zero (the default): it sees the true state."""

    position: float = Field(0.0, ge=0, description="standard deviation of the x and y noise [m]")
    heading: Angle = Field(0.0, ge=0, description="standard deviation of the heading noise [rad]")
    heading_bias_walk: float = Field(0.0, ge=0, description="intensity of the heading bias random walk [rad/sqrt(s)]")
    velocity: float = Field(0.0, ge=0, description="standard deviation of the u and v noise [m/s]")
    yaw_rate: float = Field(0.0, ge=0, description="standard deviation of the r noise [rad/s]")
    dt: float = Field(0.1, gt=0, description="grid the noise is drawn on [s] (sampled-data control: the period)")
    seed: int = Field(0, ge=0, description="seed of the noise")

    @property
    def noiseless(self) -> bool:
        """True when the controller sees the true state."""
        return not (self.position or self.heading or self.heading_bias_walk or self.velocity or self.yaw_rate)

    def grid_points(self, t_end: float, dt: float | None = None) -> float:
        """Rows of ``to_table(t_end, dt)``, as a float that may be huge or infinite (checked against
        the scenario's ``limits.max_grid_points`` before any table is built)."""
        if self.noiseless:
            return 1.0
        ratio = t_end / (self.dt if dt is None else dt)
        return float(math.ceil(ratio - 1e-9) + 1) if ratio < 2.0**53 else ratio

    def to_table(self, t_end: float, dt: float | None = None) -> np.ndarray:
        """Rows (t [s], noise on x, y, psi, u, v, r) covering [0, t_end]; one zero row when noiseless.

        ``dt`` overrides the grid (the sampling period under sampled-data control)."""
        if self.noiseless:
            return np.zeros((1, 1 + len(MEASURED)))
        dt = self.dt if dt is None else dt
        n = int(self.grid_points(t_end, dt))
        rng = np.random.default_rng(self.seed)
        sd = np.array([self.position, self.position, self.heading, self.velocity, self.velocity, self.yaw_rate])
        noise = rng.standard_normal((n, len(MEASURED))) * sd
        walk = np.concatenate([[0.0], np.cumsum(rng.standard_normal(n - 1))]) * self.heading_bias_walk * math.sqrt(dt)
        noise[:, 2] += walk
        return np.column_stack([np.arange(n) * dt, noise])


def measure(t: float, xp: np.ndarray, table: np.ndarray, xm: np.ndarray) -> None:
    """Write the measured plant state at time t into ``xm``: xp plus the noise interpolated from
    ``table`` on x, y, psi, u, v, r; the actuator states unchanged. numba's subset."""
    n = table.shape[0]
    i, w = 0, 0.0
    if n > 1:
        dt = table[1, 0] - table[0, 0]
        i = min(max(int(t / dt), 0), n - 2)
        w = min(max((t - table[i, 0]) / dt, 0.0), 1.0)
    i1 = min(i + 1, n - 1)
    for j in range(xp.shape[0]):
        xm[j] = xp[j]
    for j in range(6):
        xm[j] += table[i, 1 + j] + w * (table[i1, 1 + j] - table[i, 1 + j])
