"""Nonlinear extended state observers NESO1 and NESO2 (eqs. 10-13) for the disturbances d1, d2.

x~ = x^ - x is the estimate minus the measurement; d^_i = x^_i2. NESO1 as printed lacks the
factor M1 on x^12 (then x^12 estimates M1 d1); ``m1_scaling`` selects the version with it.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import ConfigDict, Field

from auvctl.core.strict import StrictModel


class NesoParams(StrictModel):
    """Table 3's observer gains. Stiff: poles near -2000 +/- 2000j and -2000 +/- 2960j [1/s]."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    g: float = Field(40.0, gt=1, description="high-gain coefficient [-]")
    kth: float = Field(100.0, gt=0, description="tanh slope coefficient [1/(unit of the output error): s/m, s/rad]")
    k11: float = Field(100.0, gt=0, description="NESO1 output-error gain [1/s]")
    k12: float = Field(200.0, gt=0, description="NESO1 disturbance gain [N/s]")
    k21: float = Field(100.0, gt=0, description="NESO2 output-error gain [1/s]")
    k22: float = Field(400.0, gt=0, description="NESO2 disturbance gain [N m/s]")


def neso1_rhs(
    x11h: float, x12h: float, u_e: float, f_u_plus_T: float, u_d_dot: float, M1: float,
    g: float, kth: float, k11: float, k12: float, m1_scaling: bool,
) -> tuple[float, float]:
    """(x^11', x^12') of eq. (12); x11 = u_e [m/s], x12 ~ d1 [N]; f_u_plus_T = M1(-Xu u + a23 v r + T)."""
    x11t = x11h - u_e
    gain = M1 if m1_scaling else 1.0
    x11h_dot = gain * x12h - g * k11 * x11t + f_u_plus_T - u_d_dot
    x12h_dot = -g * k12 * math.tanh(g * kth * x11t)
    return x11h_dot, x12h_dot


def neso2_rhs(
    x21h: float, x22h: float, r: float, m_uv_plus_tau: float, M3: float, Nr: float,
    g: float, kth: float, k21: float, k22: float,
) -> tuple[float, float]:
    """(x^21', x^22') of eq. (13); x21 = r [rad/s], x22 = d2 [N m]; m_uv_plus_tau = M3(a12 u v + tau_r)."""
    x21t = x21h - r
    x21h_dot = -M3 * Nr * x21h + M3 * x22h + m_uv_plus_tau - g * k21 * x21t
    x22h_dot = -g * k22 * math.tanh(g * kth * x21t)
    return x21h_dot, x22h_dot


def neso1_partials(
    x11h: float, u_e: float, M1: float, g: float, kth: float, k11: float, k12: float, m1_scaling: bool,
) -> tuple[float, float, float]:
    """The partials of ``neso1_rhs``: (d x^11'/d x^11, d x^11'/d x^12, d x^12'/d x^11); over u_e they are the
    negatives of those over x^11, x^11' reads f_u_plus_T and u_d_dot with slopes 1 and -1, and x^12' no x^12."""
    th = math.tanh(g * kth * (x11h - u_e))
    return -g * k11, (M1 if m1_scaling else 1.0), -g * k12 * (1.0 - th * th) * g * kth


def neso2_partials(
    x21h: float, r: float, M3: float, Nr: float, g: float, kth: float, k21: float, k22: float,
) -> tuple[float, float, float]:
    """The partials of ``neso2_rhs``: (d x^21'/d x^21, d x^21'/d x^22, d x^22'/d x^21); d x^21'/d r = g k21,
    d x^22'/d r = -d x^22'/d x^21, x^21' reads m_uv_plus_tau with slope 1, and x^22' no x^22."""
    th = math.tanh(g * kth * (x21h - r))
    return -M3 * Nr - g * k21, M3, -g * k22 * (1.0 - th * th) * g * kth


def neso_poles(params: NesoParams, M1: float = 0.25, M3: float = 0.2, Nr: float = 30.0) -> np.ndarray:
    """Poles [1/s] of both observers linearised at zero error (tanh(z) ~ z), to show their stiffness.

    NESO1 is taken with the M1 scaling of x^12 (the default option ``neso1_m1_scaling``).
    """
    g = params.g
    a1 = np.array([[-g * params.k11, M1], [-g * params.k12 * g * params.kth, 0.0]])
    a2 = np.array([[-M3 * Nr - g * params.k21, M3], [-g * params.k22 * g * params.kth, 0.0]])
    return np.concatenate([np.linalg.eigvals(a1), np.linalg.eigvals(a2)])
