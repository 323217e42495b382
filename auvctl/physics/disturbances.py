"""Disturbances d1 [N] (surge) and d2 [N m] (yaw) of eq. (2), each a sum of typed terms.

Terms: a constant, a step, a sinusoid, and the paper's model-uncertainty fraction
(Case 1: d1 = 0.2 + 0.3 sin(0.05 t) + 0.2 M1(-Xu u + a23 v r), d2 = 0.2 + 0.1 sin(0.05 t)
+ 0.2 M3(-Nr r + a23 u v), with a23 in d2 as printed). Each term type is declared once, as a model
below that carries its kind code, packs its table row and names its breakpoints, and is listed once,
in the union ``Term`` (``TERM_TYPES``, ``TERM_NAMES`` and ``TABLE_COLUMNS`` derive from it). The core
evaluates the packed table with ``disturbance_eval``, one branch per kind.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from typing import Annotated, ClassVar, Literal, get_args

import numpy as np
from pydantic import Field

from auvctl.core.strict import StrictModel
from auvctl.physics.lumped import A12, A23, M1, M3, NR, XU
from auvctl.physics.units import Angle

# Table codes (bench/case2_rk4.c hard-codes them): the channel, and each term's kind.
SURGE, YAW = 0.0, 1.0
NO_TERM, CONSTANT, STEP, SINUSOID, MODEL_UNCERTAINTY = -1.0, 0.0, 1.0, 2.0, 3.0
COUPLING_A23, COUPLING_A12 = 0.0, 1.0
COUPLINGS = {"a23": COUPLING_A23, "a12": COUPLING_A12}


class TermModel(StrictModel):
    """What every term type declares: its kind code, the names of its packed parameters (table
    columns p0, p1, ...), their values, and the times where it is discontinuous."""

    kind: ClassVar[float]
    params: ClassVar[tuple[str, ...]]

    @abstractmethod
    def values(self) -> tuple[float, ...]:
        """The packed parameters, in the order of ``params``."""

    def row(self, channel: float) -> list[float]:
        """The table row (channel, kind, parameters), zeros in the columns the term does not use."""
        values = self.values()
        return [channel, self.kind, *values] + [0.0] * (N_PARAMS - len(values))

    def breakpoints(self) -> tuple[float, ...]:
        """Times [s] where the term jumps, where the integrators restart; none unless a term says so."""
        return ()


class Constant(TermModel):
    """d = value."""

    kind: ClassVar[float] = CONSTANT
    params: ClassVar[tuple[str, ...]] = ("value",)

    type: Literal["constant"]
    value: float = Field(description="disturbance [N or N m]")

    def values(self) -> tuple[float, ...]:
        """The value."""
        return (self.value,)


class Step(TermModel):
    """d = value for t >= time, 0 before."""

    kind: ClassVar[float] = STEP
    params: ClassVar[tuple[str, ...]] = ("value", "time")

    type: Literal["step"]
    value: float = Field(description="disturbance after the step [N or N m]")
    time: float = Field(ge=0, description="time of the step [s]")

    def values(self) -> tuple[float, ...]:
        """Value and step time."""
        return (self.value, self.time)

    def breakpoints(self) -> tuple[float, ...]:
        """The step time."""
        return (float(self.time),)


class Sinusoid(TermModel):
    """d = amplitude sin(omega t + phase)."""

    kind: ClassVar[float] = SINUSOID
    params: ClassVar[tuple[str, ...]] = ("amplitude", "omega", "phase")

    type: Literal["sinusoid"]
    amplitude: float = Field(description="amplitude [N or N m]")
    omega: float = Field(description="angular frequency [rad/s]")
    phase: Angle = Field(0.0, description="phase [rad]")

    def values(self) -> tuple[float, ...]:
        """Amplitude, angular frequency and phase."""
        return (self.amplitude, self.omega, self.phase)


class ModelUncertainty(TermModel):
    """The paper's lumped model uncertainty: a fraction of the modelled dynamics.

    Surge: fraction * M1 (-Xu u + a23 v r). Yaw: fraction * M3 (-Nr r + a u v) with a = a23 as
    printed in the paper (``coupling: a23``) or the model's own a12 (``coupling: a12``).
    """

    kind: ClassVar[float] = MODEL_UNCERTAINTY
    params: ClassVar[tuple[str, ...]] = ("fraction", "coupling")

    type: Literal["model_uncertainty"]
    fraction: float = Field(description="fraction of the modelled dynamics [-]")
    coupling: Literal["a23", "a12"] = Field("a23", description="yaw channel only: the u v coefficient")

    def values(self) -> tuple[float, ...]:
        """The fraction and the code of the coupling."""
        return (self.fraction, COUPLINGS[self.coupling])


# The registry of term types: add a new one here (and its branch in disturbance_eval).
Term = Annotated[Constant | Step | Sinusoid | ModelUncertainty, Field(discriminator="type")]
TERM_TYPES: tuple[type[TermModel], ...] = get_args(get_args(Term)[0])
TERM_NAMES: tuple[str, ...] = tuple(get_args(t.model_fields["type"].annotation)[0] for t in TERM_TYPES)
N_PARAMS = max(len(t.params) for t in TERM_TYPES)
# Packed table columns: channel (SURGE d1, YAW d2), kind, then the terms' parameters.
TABLE_COLUMNS = ("channel", "kind", *(f"p{i}" for i in range(N_PARAMS)))


class DisturbanceSpec(StrictModel):
    """Disturbance terms per channel; an empty list means no disturbance in that channel."""

    surge: list[Term] = Field(default_factory=list, description="terms of d1 [N]")
    yaw: list[Term] = Field(default_factory=list, description="terms of d2 [N m]")

    def to_table(self) -> np.ndarray:
        """Pack all terms into rows (channel, kind, p0, p1, ...), after a no-op row that keeps the table
        two-dimensional."""
        rows = [[SURGE, NO_TERM] + [0.0] * N_PARAMS]
        rows += [term.row(SURGE) for term in self.surge]
        rows += [term.row(YAW) for term in self.yaw]
        return np.array(rows, dtype=np.float64)

    def breakpoints(self) -> list[float]:
        """Times [s] where a term jumps (step times), sorted, each once."""
        return sorted({t for term in (*self.surge, *self.yaw) for t in term.breakpoints()})


def disturbance_eval(t: float, xp: np.ndarray, table: np.ndarray, vp: np.ndarray) -> tuple[float, float]:
    """Return (d1 [N], d2 [N m]) at time ``t`` [s] and plant state ``xp``; ``vp`` is the plant's model.

    A row of an unknown kind or coupling makes its channel NaN, one of an unknown channel both: the run
    then fails as non-finite."""
    u = xp[3]
    v = xp[4]
    r = xp[5]
    d1 = 0.0
    d2 = 0.0
    unknown_channel = False  # flagged, not NaN-filled, in the loop: d1, d2 stay plain sums there (faster)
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
                d = table[i, 2] * vp[M3] * (-vp[NR] * r + uv_coupling(table[i, 3], vp) * u * v)  # Case 1, d2
        elif kind == NO_TERM:
            continue
        else:
            d = math.nan
        if table[i, 0] == SURGE:
            d1 += d
        else:
            d2 += d
            unknown_channel |= table[i, 0] != YAW
    if unknown_channel:
        return math.nan, math.nan
    return d1, d2


def disturbance_jacobian(t: float, xp: np.ndarray, table: np.ndarray, vp: np.ndarray, dd: np.ndarray) -> None:
    """The partials of ``disturbance_eval``'s (d1, d2) over the plant state into rows 0, 1 of ``dd`` (zeroed by
    the caller): only the model-uncertainty terms read the state (u, v, r); an unknown coupling gives NaN, as there."""
    u = xp[3]
    v = xp[4]
    r = xp[5]
    for i in range(table.shape[0]):
        if table[i, 1] != MODEL_UNCERTAINTY:
            continue
        fraction = table[i, 2]
        if table[i, 0] == SURGE:  # fraction M1 (-Xu u + a23 v r)
            dd[0, 3] += -fraction * vp[M1] * vp[XU]
            dd[0, 4] += fraction * vp[M1] * vp[A23] * r
            dd[0, 5] += fraction * vp[M1] * vp[A23] * v
        elif table[i, 0] == YAW:  # fraction M3 (-Nr r + a u v)
            a_uv = uv_coupling(table[i, 3], vp)
            dd[1, 3] += fraction * vp[M3] * a_uv * v
            dd[1, 4] += fraction * vp[M3] * a_uv * u
            dd[1, 5] += -fraction * vp[M3] * vp[NR]


def uv_coupling(code: float, vp: np.ndarray) -> float:
    """The u v coefficient a yaw model-uncertainty term names by ``code`` (``COUPLINGS``): the model's a23 or a12;
    NaN for an unknown code (the run then fails as non-finite)."""
    if code == COUPLING_A23:
        return vp[A23]
    if code == COUPLING_A12:
        return vp[A12]
    return math.nan
