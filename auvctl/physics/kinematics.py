"""The planar kinematics of eq. (1): body-frame velocities (u, v, r) rotated into the earth frame.

Every vehicle shares them (the plant state starts x, y, psi, u, v, r); written once here, in numba's
subset, so each vehicle's right-hand side calls it rather than restating it.
"""

from __future__ import annotations

import math

import numpy as np


def planar_kinematics(xp: np.ndarray, dxp: np.ndarray) -> None:
    """Write x', y' [m/s] and psi' [rad/s] of eq. (1) into ``dxp[0:3]`` from psi, u, v, r in ``xp[2:6]``."""
    psi = xp[2]
    u = xp[3]
    v = xp[4]
    c = math.cos(psi)
    s = math.sin(psi)
    dxp[0] = u * c - v * s  # eq. (1)
    dxp[1] = u * s + v * c
    dxp[2] = xp[5]


def planar_kinematics_jacobian(xp: np.ndarray, jp: np.ndarray) -> None:
    """Write the partials of eq. (1)'s x', y', psi' over the plant state into rows 0-2 of ``jp`` (columns: the
    plant state, then any inputs; only psi's, u's, v's and r's columns are written: the others stay as given)."""
    psi = xp[2]
    u = xp[3]
    v = xp[4]
    c = math.cos(psi)
    s = math.sin(psi)
    jp[0, 2] = -u * s - v * c  # d(u c - v s)
    jp[0, 3] = c
    jp[0, 4] = -s
    jp[1, 2] = u * c - v * s  # d(u s + v c)
    jp[1, 3] = s
    jp[1, 4] = c
    jp[2, 5] = 1.0
