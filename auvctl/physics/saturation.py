"""Hard input saturation (eq. 19) and its smooth tanh approximation H_M (eq. 20)."""

from __future__ import annotations

import math


def sat(z: float, limit: float) -> float:
    """sat(z) = sign(z) * limit for |z| >= limit, z otherwise (eq. 19)."""
    if z > limit:
        return limit
    if z < -limit:
        return -limit
    return z


def smooth_sat(z: float, amplitude: float) -> float:
    """H_M(z) = M tanh(z / M) (eq. 20): smooth, odd, slope 1 at 0, bounded by M."""
    return amplitude * math.tanh(z / amplitude)


def sat_slope(z: float, limit: float) -> float:
    """d sat(z)/dz: 1 where ``sat`` passes z through (|z| <= limit), 0 where it clips."""
    return 1.0 if -limit <= z <= limit else 0.0


def smooth_sat_slope(z: float, amplitude: float) -> float:
    """d H_M(z)/dz = 1 - tanh(z / M)^2 (eq. 20)."""
    th = math.tanh(z / amplitude)
    return 1.0 - th * th
