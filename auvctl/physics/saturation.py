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
