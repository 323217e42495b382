"""Disturbances d1 [N] (surge) and d2 [N m] (yaw) of eq. (2), each a sum of typed terms.

Terms: a constant, a step, a sinusoid, and the paper's model-uncertainty fraction
(Case 1: d1 = 0.2 + 0.3 sin(0.05 t) + 0.2 M1(-Xu u + a23 v r), d2 = 0.2 + 0.1 sin(0.05 t)
+ 0.2 M3(-Nr r + a23 u v), with a23 in d2 as printed). The core evaluates a packed table.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import ConfigDict, Field

from auvctl.core.strict import StrictModel
from auvctl.physics.lumped import A12, A23, M1, M3, NR, XU

# Packed table columns: channel (0 = surge d1, 1 = yaw d2), kind, then three parameters.
SURGE, YAW = 0.0, 1.0
CONSTANT, STEP, SINUSOID, MODEL_UNCERTAINTY = 0.0, 1.0, 2.0, 3.0
COUPLINGS = {"a23": 0.0, "a12": 1.0}


class Constant(StrictModel):
    """d = value."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    type: Literal["constant"]
    value: float = Field(description="disturbance [N or N m]")


class Step(StrictModel):
    """d = value for t >= time, 0 before."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    type: Literal["step"]
    value: float = Field(description="disturbance after the step [N or N m]")
    time: float = Field(ge=0, description="time of the step [s]")


class Sinusoid(StrictModel):
    """d = amplitude sin(omega t + phase)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    type: Literal["sinusoid"]
    amplitude: float = Field(description="amplitude [N or N m]")
    omega: float = Field(description="angular frequency [rad/s]")
    phase: float = Field(0.0, description="phase [rad]")


class ModelUncertainty(StrictModel):
    """The paper's lumped model uncertainty: a fraction of the modelled dynamics.

    Surge: fraction * M1 (-Xu u + a23 v r). Yaw: fraction * M3 (-Nr r + a u v) with a = a23 as
    printed in the paper (``coupling: a23``) or the model's own a12 (``coupling: a12``).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    type: Literal["model_uncertainty"]
    fraction: float = Field(description="fraction of the modelled dynamics [-]")
    coupling: Literal["a23", "a12"] = Field("a23", description="yaw channel only: the u v coefficient")


Term = Annotated[Constant | Step | Sinusoid | ModelUncertainty, Field(discriminator="type")]


class DisturbanceSpec(StrictModel):
    """Disturbance terms per channel; an empty list means no disturbance in that channel."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    surge: list[Term] = Field(default_factory=list, description="terms of d1 [N]")
    yaw: list[Term] = Field(default_factory=list, description="terms of d2 [N m]")

    def to_table(self) -> np.ndarray:
        """Pack all terms into rows (channel, kind, p0, p1, p2)."""
        rows = [[0.0, -1.0, 0.0, 0.0, 0.0]]  # a no-op row keeps the table two-dimensional
        for channel, terms in ((SURGE, self.surge), (YAW, self.yaw)):
            for term in terms:
                if isinstance(term, Constant):
                    rows.append([channel, CONSTANT, term.value, 0.0, 0.0])
                elif isinstance(term, Step):
                    rows.append([channel, STEP, term.value, term.time, 0.0])
                elif isinstance(term, Sinusoid):
                    rows.append([channel, SINUSOID, term.amplitude, term.omega, term.phase])
                else:
                    rows.append([channel, MODEL_UNCERTAINTY, term.fraction, COUPLINGS[term.coupling], 0.0])
        return np.array(rows, dtype=np.float64)


def disturbance_eval(t: float, xp: np.ndarray, table: np.ndarray, vp: np.ndarray) -> tuple[float, float]:
    """Return (d1 [N], d2 [N m]) at time ``t`` [s] and plant state ``xp``; ``vp`` is the plant's model."""
    u = xp[3]
    v = xp[4]
    r = xp[5]
    d1 = 0.0
    d2 = 0.0
    for i in range(table.shape[0]):
        kind = table[i, 1]
        if kind == CONSTANT:
            d = table[i, 2]
        elif kind == STEP:
            d = table[i, 2] if t >= table[i, 3] else 0.0
        elif kind == SINUSOID:
            d = table[i, 2] * math.sin(table[i, 3] * t + table[i, 4])
        elif kind == MODEL_UNCERTAINTY:
            if table[i, 0] == SURGE:
                d = table[i, 2] * vp[M1] * (-vp[XU] * u + vp[A23] * v * r)  # Case 1, d1
            else:
                a_uv = vp[A23] if table[i, 3] == 0.0 else vp[A12]
                d = table[i, 2] * vp[M3] * (-vp[NR] * r + a_uv * u * v)  # Case 1, d2
        else:
            continue
        if table[i, 0] == SURGE:
            d1 += d
        else:
            d2 += d
    return d1, d2
