"""Reference trajectories (x_t(t), y_t(t)) as a sequence of typed pieces that follow each other in time.

A piece starts where the previous one ends (in time); its position may be given explicitly or
continue from the previous piece's end. The numerical core evaluates a packed table
(``TABLE_COLUMNS``) with ``trajectory_eval``; joins between pieces are where integrators restart.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import ConfigDict, Field

from auvctl.core.strict import StrictModel

# Packed table columns: kind, start time, end time, then the piece's parameters.
TABLE_COLUMNS = ("kind", "t0", "t1", "p0", "p1", "p2", "p3", "p4")
LINE, ARC = 0.0, 1.0
REFERENCE_SIGNALS = ("xt", "yt", "xt_dot", "yt_dot", "xt_ddot", "yt_ddot")
REFERENCE_UNITS = ("m", "m", "m/s", "m/s", "m/s^2", "m/s^2")
JOIN_TOLERANCE = 1e-6  # [m] position mismatch at a join counted as continuous


class Line(StrictModel):
    """Straight line at constant velocity: (x, y) = start + velocity * (t - t0)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    type: Literal["line"]
    velocity: tuple[float, float] = Field(description="earth-frame velocity (vx, vy) [m/s]")
    duration: float = Field(gt=0, description="length of the piece [s]")
    start: tuple[float, float] | None = Field(
        None, description="position at the piece's start [m]; default: the previous piece's end"
    )


class Arc(StrictModel):
    """Circular arc: (x, y) = centre + radius (cos theta, sin theta), theta = phase + rate (t - t0)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    type: Literal["arc"]
    centre: tuple[float, float] = Field(description="centre (x, y) [m]")
    radius: float = Field(gt=0, description="radius [m]")
    phase: float = Field(description="angle theta at the piece's start, from the x axis [rad]")
    rate: float = Field(description="angular rate d(theta)/dt [rad/s]; negative is clockwise")
    duration: float = Field(gt=0, description="length of the piece [s]")


Piece = Annotated[Line | Arc, Field(discriminator="type")]


class TrajectorySpec(StrictModel):
    """The reference path: pieces in time order, starting at t = 0."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    pieces: list[Piece] = Field(min_length=1, description="trajectory pieces, in time order")
    allow_jumps: bool = Field(False, description="accept position jumps between pieces")


def trajectory_eval(t: float, table: np.ndarray, k: int, out: np.ndarray) -> None:
    """Write (xt, yt, xt', yt', xt'', yt'') of piece ``k`` at time ``t`` [s] into ``out``."""
    tau = t - table[k, 1]
    if table[k, 0] == LINE:
        vx = table[k, 5]
        vy = table[k, 6]
        out[0] = table[k, 3] + vx * tau
        out[1] = table[k, 4] + vy * tau
        out[2] = vx
        out[3] = vy
        out[4] = 0.0
        out[5] = 0.0
    else:
        radius = table[k, 5]
        w = table[k, 7]
        theta = table[k, 6] + w * tau
        c = math.cos(theta)
        s = math.sin(theta)
        out[0] = table[k, 3] + radius * c
        out[1] = table[k, 4] + radius * s
        out[2] = -radius * w * s
        out[3] = radius * w * c
        out[4] = -radius * w * w * c
        out[5] = -radius * w * w * s


class Trajectory:
    """A trajectory packed for the numerical core, with its joins and a convenience evaluator."""

    def __init__(self, spec: TrajectorySpec) -> None:
        rows = []
        t0 = 0.0
        end: tuple[float, float] | None = None
        for piece in spec.pieces:
            t1 = t0 + piece.duration
            if isinstance(piece, Line):
                start = piece.start if piece.start is not None else end
                if start is None:
                    raise ValueError("the first piece must give its start position")
                rows.append([LINE, t0, t1, start[0], start[1], piece.velocity[0], piece.velocity[1], 0.0])
            else:
                rows.append([ARC, t0, t1, piece.centre[0], piece.centre[1], piece.radius, piece.phase, piece.rate])
            buf = np.empty(6)
            trajectory_eval(t1, np.array(rows), len(rows) - 1, buf)
            end = (float(buf[0]), float(buf[1]))
            t0 = t1
        self.spec = spec
        self.table = np.array(rows, dtype=np.float64)
        self.duration = t0

    @property
    def breakpoints(self) -> np.ndarray:
        """Start times of all pieces and the end time [s]."""
        return np.append(self.table[:, 1], self.table[-1, 2])

    def piece_index(self, t: float) -> int:
        """Index of the piece active at ``t`` (the later piece at a join)."""
        k = int(np.searchsorted(self.table[:, 1], t, side="right")) - 1
        return min(max(k, 0), len(self.table) - 1)

    def evaluate(self, t: float) -> np.ndarray:
        """(xt, yt, xt', yt', xt'', yt'') at ``t`` [s]."""
        out = np.empty(6)
        trajectory_eval(t, self.table, self.piece_index(t), out)
        return out

    def joins(self) -> list[tuple[float, float, float]]:
        """For each join between pieces: (time [s], position jump [m], velocity jump [m/s])."""
        result = []
        before = np.empty(6)
        after = np.empty(6)
        for k in range(1, len(self.table)):
            t = self.table[k, 1]
            trajectory_eval(t, self.table, k - 1, before)
            trajectory_eval(t, self.table, k, after)
            dpos = math.hypot(after[0] - before[0], after[1] - before[1])
            dvel = math.hypot(after[2] - before[2], after[3] - before[3])
            result.append((float(t), dpos, dvel))
        return result

    def position_jumps(self) -> list[tuple[int, float, float]]:
        """Joins whose position jump exceeds JOIN_TOLERANCE: (index of the later piece, time, jump [m])."""
        return [
            (k + 1, t, dpos) for k, (t, dpos, _) in enumerate(self.joins()) if dpos > JOIN_TOLERANCE
        ]
