"""Reference trajectories (x_t(t), y_t(t)) as a sequence of typed pieces that follow each other in time.

A piece starts where the previous one ends (in time); its position may be given explicitly or
continue from the previous piece's end. Each piece type is declared once, as a model below that
carries its kind code and packs its own table row, and is listed once, in the union ``Piece``
(``PIECE_TYPES``, ``PIECE_NAMES`` and the table width ``TABLE_COLUMNS`` derive from it). The
numerical core evaluates the packed table with ``trajectory_eval`` (lines and arcs, the other kinds
in ``other_piece_eval``), one branch per kind; joins between pieces are where integrators restart.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from collections.abc import Sequence
from typing import Annotated, ClassVar, Literal, get_args

import numpy as np
from pydantic import Field

from auvctl.core.strict import StrictModel

Point = tuple[float, float]

# Kind codes in the table's first column (bench/case2_rk4.c hard-codes LINE and ARC).
LINE, ARC, BEZIER = 0.0, 1.0, 2.0
REFERENCE_SIGNALS = ("xt", "yt", "xt_dot", "yt_dot", "xt_ddot", "yt_ddot")
REFERENCE_UNITS = ("m", "m", "m/s", "m/s", "m/s^2", "m/s^2")
JOIN_TOLERANCE = 1e-6  # [m] position mismatch at a join counted as continuous
OVERFLOW = "numbers too large: the piece's times, angles or positions overflow"


class PieceError(ValueError):
    """A piece that cannot be packed (no start position, numbers that overflow); ``index`` is its place in the list."""

    def __init__(self, index: int, message: str) -> None:
        super().__init__(f"piece {index}: {message}")
        self.index = index
        self.message = message


class PieceModel(StrictModel):
    """What every piece type declares: its kind code, the names of its packed parameters (table
    columns p0, p1, ...), and how it packs its table row."""

    kind: ClassVar[float]
    params: ClassVar[tuple[str, ...]]

    @abstractmethod
    def row(self, t0: float, previous_end: Point | None) -> list[float]:
        """The table row (kind, t0, t1, parameters) of the piece starting at ``t0`` [s]; ``previous_end``
        is the previous piece's end position [m], None for the first piece."""


def pack_row(kind: float, t0: float, duration: float, params: Sequence[float]) -> list[float]:
    """A table row: kind, start and end time [s], the piece's parameters, zeros in the columns it does not use."""
    return [kind, t0, t0 + duration, *params] + [0.0] * (N_PARAMS - len(params))


def start_position(start: Point | None, previous_end: Point | None) -> Point:
    """A piece's start: its own ``start`` if given, else the previous piece's end."""
    if start is not None:
        return start
    if previous_end is None:
        raise ValueError("the first piece must give its start position")
    return previous_end


class Line(PieceModel):
    """Straight line at constant velocity: (x, y) = start + velocity * (t - t0)."""

    kind: ClassVar[float] = LINE
    params: ClassVar[tuple[str, ...]] = ("x0", "y0", "vx", "vy")

    type: Literal["line"]
    velocity: Point = Field(description="earth-frame velocity (vx, vy) [m/s]")
    duration: float = Field(gt=0, description="length of the piece [s]")
    start: Point | None = Field(
        None, description="position at the piece's start [m]; default: the previous piece's end"
    )

    def row(self, t0: float, previous_end: Point | None) -> list[float]:
        """Start position and velocity."""
        x0, y0 = start_position(self.start, previous_end)
        return pack_row(self.kind, t0, self.duration, (x0, y0, self.velocity[0], self.velocity[1]))


class Arc(PieceModel):
    """Circular arc: (x, y) = centre + radius (cos theta, sin theta), theta = phase + rate (t - t0)."""

    kind: ClassVar[float] = ARC
    params: ClassVar[tuple[str, ...]] = ("cx", "cy", "radius", "phase", "rate")

    type: Literal["arc"]
    centre: Point = Field(description="centre (x, y) [m]")
    radius: float = Field(gt=0, description="radius [m]")
    phase: float = Field(description="angle theta at the piece's start, from the x axis [rad]")
    rate: float = Field(description="angular rate d(theta)/dt [rad/s]; negative is clockwise")
    duration: float = Field(gt=0, description="length of the piece [s]")

    def row(self, t0: float, previous_end: Point | None) -> list[float]:
        """Centre, radius, phase and rate; an arc fixes its own start."""
        return pack_row(self.kind, t0, self.duration, (*self.centre, self.radius, self.phase, self.rate))


class Bezier(PieceModel):
    """Cubic Bezier curve from P0 (start) to P3 (end), leaving towards P1 and arriving from P2:
    (x, y) = (1-s)^3 P0 + 3 (1-s)^2 s P1 + 3 (1-s) s^2 P2 + s^3 P3, with s = (t - t0) / duration."""

    kind: ClassVar[float] = BEZIER
    params: ClassVar[tuple[str, ...]] = ("x0", "y0", "x1", "y1", "x2", "y2", "x3", "y3")

    type: Literal["bezier"]
    control1: Point = Field(description="control point P1 [m]; the velocity at the start is 3 (P1 - P0) / duration")
    control2: Point = Field(description="control point P2 [m]; the velocity at the end is 3 (P3 - P2) / duration")
    end: Point = Field(description="position P3 at the piece's end [m]")
    duration: float = Field(gt=0, description="length of the piece [s]")
    start: Point | None = Field(
        None, description="position P0 at the piece's start [m]; default: the previous piece's end"
    )

    def row(self, t0: float, previous_end: Point | None) -> list[float]:
        """The four control points P0 .. P3."""
        p0 = start_position(self.start, previous_end)
        return pack_row(self.kind, t0, self.duration, (*p0, *self.control1, *self.control2, *self.end))


# The registry of piece types: add a new one here (and its branch in other_piece_eval).
Piece = Annotated[Line | Arc | Bezier, Field(discriminator="type")]
PIECE_TYPES: tuple[type[PieceModel], ...] = get_args(get_args(Piece)[0])
PIECE_NAMES: tuple[str, ...] = tuple(get_args(p.model_fields["type"].annotation)[0] for p in PIECE_TYPES)
N_PARAMS = max(len(p.params) for p in PIECE_TYPES)
# Packed table columns: kind, start time, end time, then the pieces' parameters.
TABLE_COLUMNS = ("kind", "t0", "t1", *(f"p{i}" for i in range(N_PARAMS)))


class TrajectorySpec(StrictModel):
    """The reference path: pieces in time order, starting at t = 0."""

    pieces: list[Piece] = Field(min_length=1, description="trajectory pieces, in time order")
    allow_jumps: bool = Field(False, description="accept position jumps between pieces")


def trajectory_eval(t: float, table: np.ndarray, k: int, out: np.ndarray) -> None:
    """Write (xt, yt, xt', yt', xt'', yt'') of piece ``k`` at time ``t`` [s] into ``out``; NaN for an unknown kind.

    Lines and arcs here, every other kind in ``other_piece_eval``: this body stays small enough for the
    compiler to inline it into the closed loop (one call and six shared stores; a Bezier branch here
    made the closed loop 2-3 % slower)."""
    tau = t - table[k, 1]
    if table[k, 0] == LINE:
        vx = table[k, 5]
        vy = table[k, 6]
        x = table[k, 3] + vx * tau
        y = table[k, 4] + vy * tau
        ax = 0.0
        ay = 0.0
    elif table[k, 0] == ARC:
        radius = table[k, 5]
        w = table[k, 7]
        theta = table[k, 6] + w * tau
        c = math.cos(theta)
        s = math.sin(theta)
        x = table[k, 3] + radius * c
        y = table[k, 4] + radius * s
        vx = -radius * w * s
        vy = radius * w * c
        ax = -radius * w * w * c
        ay = -radius * w * w * s
    else:
        other_piece_eval(tau, table[k], out)
        return
    out[0] = x
    out[1] = y
    out[2] = vx
    out[3] = vy
    out[4] = ax
    out[5] = ay


def other_piece_eval(tau: float, row: np.ndarray, out: np.ndarray) -> None:
    """``trajectory_eval`` of a piece neither line nor arc (its table row ``row``), ``tau`` [s] after its
    start: a Bezier curve, or NaN for a kind not declared (the run then fails as non-finite)."""
    if row[0] == BEZIER:
        # B(s) and its derivatives in s, divided by the duration T once (velocity) or twice (acceleration).
        T = row[2] - row[1]
        s = tau / T
        u = 1.0 - s
        x0, y0, x1, y1 = row[3], row[4], row[5], row[6]
        x2, y2, x3, y3 = row[7], row[8], row[9], row[10]
        b0, b1, b2, b3 = u * u * u, 3.0 * u * u * s, 3.0 * u * s * s, s * s * s
        out[0] = b0 * x0 + b1 * x1 + b2 * x2 + b3 * x3
        out[1] = b0 * y0 + b1 * y1 + b2 * y2 + b3 * y3
        d0, d1, d2 = 3.0 * u * u / T, 6.0 * u * s / T, 3.0 * s * s / T
        out[2] = d0 * (x1 - x0) + d1 * (x2 - x1) + d2 * (x3 - x2)
        out[3] = d0 * (y1 - y0) + d1 * (y2 - y1) + d2 * (y3 - y2)
        a0, a1 = 6.0 * u / (T * T), 6.0 * s / (T * T)
        out[4] = a0 * (x2 - 2.0 * x1 + x0) + a1 * (x3 - 2.0 * x2 + x1)
        out[5] = a0 * (y2 - 2.0 * y1 + y0) + a1 * (y3 - 2.0 * y2 + y1)
    else:
        for i in range(len(REFERENCE_SIGNALS)):
            out[i] = math.nan


def piece_is_finite(table: np.ndarray, k: int) -> bool:
    """Whether row ``k`` and the reference at its start, middle and end are finite: each number may be
    finite while a product or a sum of them is not (rate * duration of an arc, the total length)."""
    if not np.isfinite(table[k]).all():
        return False
    out = np.empty(len(REFERENCE_SIGNALS))
    t0, t1 = table[k, 1], table[k, 2]
    with np.errstate(over="ignore", invalid="ignore"):
        for t in (t0, t0 + 0.5 * (t1 - t0), t1):
            try:
                trajectory_eval(t, table, k, out)
            except ValueError:  # math.cos of an infinite angle
                return False
            if not np.isfinite(out).all():
                return False
    return True


class Trajectory:
    """A trajectory packed for the numerical core, with its joins and a convenience evaluator."""

    def __init__(self, spec: TrajectorySpec) -> None:
        """Pack ``spec``; a piece that cannot be packed or overflows raises ``PieceError``."""
        rows: list[list[float]] = []
        t0 = 0.0
        end: Point | None = None
        buf = np.empty(len(REFERENCE_SIGNALS))
        for k, piece in enumerate(spec.pieces):
            try:
                rows.append(piece.row(t0, end))
            except ValueError as exc:
                raise PieceError(k, str(exc)) from None
            own = np.array(rows[k:], dtype=np.float64)  # the piece's row alone: packing stays linear in the pieces
            if not piece_is_finite(own, 0):
                raise PieceError(k, OVERFLOW)
            t1 = rows[k][2]
            trajectory_eval(t1, own, 0, buf)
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
        """Index of the piece active at ``t`` [s] (the later piece at a join)."""
        return int(self.piece_indices(np.asarray(t)))

    def piece_indices(self, t: np.ndarray) -> np.ndarray:
        """``piece_index`` of every time in ``t`` [s] at once."""
        k = np.searchsorted(self.table[:, 1], t, side="right") - 1
        return np.clip(k, 0, len(self.table) - 1).astype(np.int64)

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
