"""Reference trajectories (x_t(t), y_t(t)) as a sequence of typed pieces that follow each other in time.

A piece starts where the previous one ends (in time); its position may be given explicitly or
continue from the previous piece's end. Each piece type is declared once, as a model below that
carries its kind code and packs its own table row, and is listed once, in the union ``Piece``
(``PIECE_TYPES``, ``PIECE_NAMES`` and the table width ``TABLE_COLUMNS`` derive from it). The
numerical core evaluates the packed table with ``trajectory_eval`` (lines and arcs, the other kinds
in ``other_piece_eval``), one branch per kind; joins between pieces are where integrators restart.

A line or an arc may also continue the previous piece tangentially (a length, or a turn angle and
side, and a speed), and ``Waypoints`` and ``Lawnmower`` are patterns: each ``resolve``s, once per
spec (``TrajectorySpec.packed``), into explicit lines and arcs from the previous piece's end ``Pose``,
so the table the core evaluates keeps its kinds. ``Trajectory.kinks`` finds joins that are not tangent.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, Any, ClassVar, Literal, NamedTuple, get_args

import numpy as np
from pydantic import Field, PrivateAttr, field_validator, model_validator

from auvctl.core.strict import StrictModel
from auvctl.physics.guidance import wrap_angle
from auvctl.physics.units import Angle

Point = tuple[float, float]

# Kind codes in the table's first column (bench/case2_rk4.c hard-codes LINE and ARC).
LINE, ARC, BEZIER = 0.0, 1.0, 2.0
REFERENCE_SIGNALS = ("xt", "yt", "xt_dot", "yt_dot", "xt_ddot", "yt_ddot")
REFERENCE_UNITS = ("m", "m", "m/s", "m/s", "m/s^2", "m/s^2")
JOIN_TOLERANCE = 1e-6  # [m] position mismatch at a join counted as continuous
KINK_TOLERANCE = 1e-3  # [rad] heading change at a join counted as tangent (0.06 deg)
STILL = 1e-9  # [m/s] reference speed below which a piece has no heading
OVERFLOW = "numbers too large: the piece's times, angles or positions overflow"


class PieceError(ValueError):
    """A piece that cannot be packed (no start position, numbers that overflow); ``index`` is its place in the list."""

    def __init__(self, index: int, message: str) -> None:
        super().__init__(f"piece {index}: {message}")
        self.index = index
        self.message = message


class PathPiece(StrictModel):
    """What every piece of a scenario's trajectory does: resolve, given where the previous piece ends,
    into the packed piece types (``PieceModel``) the numerical core evaluates."""

    @abstractmethod
    def resolve(self, previous: Pose | None) -> list[PieceModel]:
        """The packed pieces this piece is; ``previous`` is the previous piece's end, None for the first."""


class PieceModel(PathPiece):
    """What every packed piece type declares: its kind code, the names of its packed parameters (table
    columns p0, p1, ...), and how it packs its table row."""

    kind: ClassVar[float]
    params: ClassVar[tuple[str, ...]]

    @abstractmethod
    def row(self, t0: float, previous_end: Point | None) -> list[float]:
        """The table row (kind, t0, t1, parameters) of the piece starting at ``t0`` [s]; ``previous_end``
        is the previous piece's end position [m], None for the first piece."""

    def resolve(self, previous: Pose | None) -> list[PieceModel]:
        """A packed piece given in full is itself."""
        return [self]


class Pose(NamedTuple):
    """Where a piece ends: position [m] and the heading of the reference velocity there, from the x axis
    [rad]; heading None where the reference stands still."""

    x: float
    y: float
    heading: float | None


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


def start_pose(start: Point | None, heading: float | None, previous: Pose | None) -> Pose:
    """Where a continuing piece starts: its own ``start`` and ``heading`` where given, else the previous piece's end."""
    x, y = start_position(start, None if previous is None else (previous.x, previous.y))
    if heading is None:
        heading = None if previous is None else previous.heading
    if heading is None:
        where = "the first piece" if previous is None else "the previous piece ends standing still: this piece"
        raise ValueError(f"{where} must give its heading (the direction it starts in, e.g. heading: 90 deg)")
    return Pose(x, y, heading)


def given_form(model: StrictModel, what: str, explicit: tuple[str, ...], continuing: tuple[str, ...],
               optional: tuple[str, ...]) -> bool:
    """Whether ``model`` is given in its ``explicit`` form (True) or its ``continuing`` form (False, with
    the ``optional`` keys allowed); a mix, or a form not complete, is an error naming the keys."""
    given = {k for k in (*explicit, *continuing, *optional) if getattr(model, k) is not None}
    forms = (f"{what} is either {', '.join(explicit)} (explicit), or {', '.join(continuing)} (continuing the "
             "previous piece tangentially)")
    if given & set(explicit) and given & {*continuing, *optional}:
        raise ValueError(f"{forms}, not both: {', '.join(sorted(given & {*continuing, *optional}))} given with "
                         f"{', '.join(sorted(given & set(explicit)))}")
    form = explicit if given & set(explicit) else continuing
    missing = [k for k in form if k not in given]
    if missing:
        raise ValueError(f"{forms}: {', '.join(missing)} missing")
    return form is explicit


Turn = Literal["left", "right"]
# The heading's direction of change for each turn side: x north, y east, psi from north towards east,
# so a right (starboard) turn makes the heading grow and the arc's theta grow (rate > 0).
TURN_SIGN: dict[str, float] = {"right": 1.0, "left": -1.0}


class Line(PieceModel):
    """Straight line at constant velocity: (x, y) = start + velocity * (t - t0); or, continuing, ``length`` at
    ``speed`` along the previous piece's end heading (or ``heading``)."""

    kind: ClassVar[float] = LINE
    params: ClassVar[tuple[str, ...]] = ("x0", "y0", "vx", "vy")

    type: Literal["line"]
    velocity: Point | None = Field(
        None, description="earth-frame velocity (vx, vy) [m/s], with duration; or give length and speed")
    duration: float | None = Field(None, gt=0, description="length of the piece [s], with velocity")
    length: float | None = Field(
        None, gt=0, description="length [m], with speed: the line continues the previous piece's heading")
    speed: float | None = Field(None, gt=0, description="speed along the line [m/s], with length")
    heading: Angle | None = Field(
        None, description="direction of travel, from the x axis towards y [rad], with length and speed; "
        "default: the previous piece's end heading")
    start: Point | None = Field(
        None, description="position at the piece's start [m]; default: the previous piece's end"
    )

    @model_validator(mode="after")
    def _one_form(self) -> Line:
        given_form(self, "a line", ("velocity", "duration"), ("length", "speed"), ("heading",))
        return self

    def resolve(self, previous: Pose | None) -> list[PieceModel]:
        """Itself when explicit; continuing, the line from the previous piece's end along its heading."""
        if self.velocity is not None:
            return [self]
        assert self.length is not None and self.speed is not None  # the continuing form (_one_form)
        return [line_at(start_pose(self.start, self.heading, previous), self.length, self.speed)[0]]

    def row(self, t0: float, previous_end: Point | None) -> list[float]:
        """Start position and velocity."""
        assert self.velocity is not None and self.duration is not None, "resolve() a continuing line first"
        x0, y0 = start_position(self.start, previous_end)
        return pack_row(self.kind, t0, self.duration, (x0, y0, self.velocity[0], self.velocity[1]))


class Arc(PieceModel):
    """Circular arc: (x, y) = centre + radius (cos theta, sin theta), theta = phase + rate (t - t0); or,
    continuing, a turn by ``angle`` to the ``turn`` side at ``speed``, tangent to the previous piece's end."""

    kind: ClassVar[float] = ARC
    params: ClassVar[tuple[str, ...]] = ("cx", "cy", "radius", "phase", "rate")

    type: Literal["arc"]
    radius: float = Field(gt=0, description="radius [m]")
    centre: Point | None = Field(None, description="centre (x, y) [m], with phase, rate and duration")
    phase: Angle | None = Field(None, description="angle theta at the piece's start, from the x axis [rad]")
    rate: float | None = Field(
        None, description="angular rate d(theta)/dt [rad/s]; positive turns from x towards y (right, x north)")
    duration: float | None = Field(None, gt=0, description="length of the piece [s], with centre, phase and rate")
    angle: Angle | None = Field(
        None, gt=0, description="turn angle [rad], with turn and speed: the arc continues the previous piece "
        "tangentially")
    turn: Turn | None = Field(
        None, description="side of the turn, with angle and speed: right makes the heading grow (from x towards "
        "y: starboard with x north, y east), left makes it shrink")
    speed: float | None = Field(None, gt=0, description="speed along the arc [m/s], with angle and turn")
    start: Point | None = Field(
        None, description="position at the start [m], with angle, turn and speed; default: the previous piece's end")
    heading: Angle | None = Field(
        None, description="heading at the start [rad], with angle, turn and speed; default: the previous piece's")

    @model_validator(mode="after")
    def _one_form(self) -> Arc:
        given_form(self, "an arc (with its radius)", ("centre", "phase", "rate", "duration"),
                   ("angle", "turn", "speed"), ("start", "heading"))
        return self

    def resolve(self, previous: Pose | None) -> list[PieceModel]:
        """Itself when explicit; continuing, the tangent arc from the previous piece's end."""
        if self.centre is not None:
            return [self]
        assert self.angle is not None and self.turn is not None and self.speed is not None
        pose = start_pose(self.start, self.heading, previous)
        return [arc_at(pose, self.radius, self.angle, TURN_SIGN[self.turn], self.speed)[0]]

    def row(self, t0: float, previous_end: Point | None) -> list[float]:
        """Centre, radius, phase and rate; an arc fixes its own start."""
        assert self.centre is not None and self.phase is not None and self.rate is not None \
            and self.duration is not None, "resolve() a continuing arc first"
        return pack_row(self.kind, t0, self.duration, (*self.centre, self.radius, self.phase, self.rate))


def line_at(pose: Pose, length: float, speed: float) -> tuple[Line, Pose]:
    """The explicit line of ``length`` [m] at ``speed`` [m/s] from ``pose`` along its heading, and its end."""
    assert pose.heading is not None
    c, s = math.cos(pose.heading), math.sin(pose.heading)
    line = Line(type="line", start=(pose.x, pose.y), velocity=(speed * c, speed * s), duration=length / speed)
    return line, Pose(pose.x + length * c, pose.y + length * s, pose.heading)


def arc_at(pose: Pose, radius: float, angle: float, sign: float, speed: float) -> tuple[Arc, Pose]:
    """The explicit arc tangent to ``pose``'s heading, turning by ``angle`` [rad] to the side ``sign``
    (+1 right: theta and the heading grow), at ``speed`` [m/s], and its end.

    The velocity R w (-sin theta, cos theta) points along theta + sign pi/2, so theta0 = heading - sign pi/2
    and the centre is the start less R (cos theta0, sin theta0)."""
    assert pose.heading is not None
    theta0 = pose.heading - sign * 0.5 * math.pi
    cx, cy = pose.x - radius * math.cos(theta0), pose.y - radius * math.sin(theta0)
    theta1 = theta0 + sign * angle
    arc = Arc(type="arc", centre=(cx, cy), radius=radius, phase=theta0, rate=sign * speed / radius,
              duration=angle * radius / speed)
    return arc, Pose(cx + radius * math.cos(theta1), cy + radius * math.sin(theta1), pose.heading + sign * angle)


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


class Waypoints(PathPiece):
    """Straight legs through ``points`` joined by arcs of ``turn_radius`` tangent to both legs (the classic
    AUV mission form), all at ``speed``. At a point where the course turns by delta, the arc leaves and
    rejoins the legs turn_radius * tan(|delta| / 2) before and after the point."""

    type: Literal["waypoints"]
    points: list[Point] = Field(min_length=2, description="the waypoints (x, y) [m], the first the start")
    speed: float = Field(gt=0, description="speed along the path [m/s]")
    turn_radius: float = Field(gt=0, description="radius of the arcs that round each waypoint [m]")

    @field_validator("points", mode="before")
    @classmethod
    def _pairs(cls, value: Any) -> Any:
        # strict tuples: YAML gives each point as a list (StrictModel converts only a field's own lists)
        return [tuple(v) if isinstance(v, list) else v for v in value] if isinstance(value, list) else value

    def resolve(self, previous: Pose | None) -> list[PieceModel]:
        """Lines and tangent arcs; a leg too short for the arcs at its ends, or a course reversal, is an error."""
        p = np.array(self.points, dtype=np.float64)
        d = np.diff(p, axis=0)
        lengths = np.hypot(d[:, 0], d[:, 1])
        for j, length in enumerate(lengths):
            if length <= JOIN_TOLERANCE:
                raise ValueError(f"points {j} and {j + 1} coincide: a leg needs a length")
        course = np.arctan2(d[:, 1], d[:, 0])
        turns = [0.0, *(wrap_angle(float(course[j] - course[j - 1])) for j in range(1, len(course))), 0.0]
        for j, delta in enumerate(turns[1:-1], start=1):
            if abs(delta) > math.pi - KINK_TOLERANCE:
                raise ValueError(f"the path reverses at point {j}: no arc turns it by 180 deg; add a point beside it")
        cut = [self.turn_radius * math.tan(0.5 * abs(delta)) for delta in turns]
        pieces: list[PieceModel] = []
        pose = Pose(float(p[0, 0]), float(p[0, 1]), float(course[0]))
        for j, length in enumerate(lengths):
            straight = float(length) - cut[j] - cut[j + 1]
            if straight < -JOIN_TOLERANCE:
                raise ValueError(
                    f"the leg from point {j} to {j + 1} ({length:.6g} m) is shorter than the arcs of turn_radius "
                    f"{self.turn_radius:g} m at its ends need ({cut[j] + cut[j + 1]:.6g} m); lower turn_radius "
                    "or move the points apart")
            if straight > JOIN_TOLERANCE:
                line, pose = line_at(pose, straight, self.speed)
                pieces.append(line)
            delta = turns[j + 1]
            if abs(delta) > KINK_TOLERANCE:
                arc, pose = arc_at(pose, self.turn_radius, abs(delta), math.copysign(1.0, delta), self.speed)
                pieces.append(arc)
        return pieces


class Lawnmower(PathPiece):
    """A survey pattern: ``legs`` parallel legs of ``leg_length`` along ``heading``, ``spacing`` apart, joined
    by U-turns of ``turn_radius`` alternating sides from ``first_turn``, all at ``speed``. A U-turn is a half
    circle where turn_radius is half the spacing, else a quarter circle, a line across and a quarter circle."""

    type: Literal["lawnmower"]
    origin: Point | None = Field(None, description="start of the first leg [m]; default: the previous piece's end")
    heading: Angle | None = Field(
        None, description="direction of the first leg, from the x axis towards y [rad]; default: the previous "
        "piece's end heading")
    leg_length: float = Field(gt=0, description="length of each leg [m]")
    spacing: float = Field(gt=0, description="distance between neighbouring legs [m]")
    legs: int = Field(ge=1, le=10_000, description="number of legs [-]")
    turn_radius: float | None = Field(
        None, gt=0, description="radius of the U-turns [m], at most spacing / 2; default: spacing / 2")
    speed: float = Field(gt=0, description="speed along the path [m/s]")
    first_turn: Turn = Field(
        "right", description="side of the first U-turn (right: the heading grows, towards y from x); the next ones "
        "alternate")

    def resolve(self, previous: Pose | None) -> list[PieceModel]:
        """Legs and U-turns as lines and arcs; a turn radius above half the spacing is an error."""
        half = 0.5 * self.spacing
        radius = half if self.turn_radius is None else self.turn_radius
        if radius > half + JOIN_TOLERANCE:
            raise ValueError(f"turn_radius {radius:g} m is more than half the spacing ({half:g} m): a U-turn of "
                             "tangent arcs would overshoot the next leg; lower turn_radius or widen the spacing")
        pose = start_pose(self.origin, self.heading, previous)
        sign = TURN_SIGN[self.first_turn]
        across = self.spacing - 2.0 * radius
        pieces: list[PieceModel] = []
        for leg in range(self.legs):
            line, pose = line_at(pose, self.leg_length, self.speed)
            pieces.append(line)
            if leg == self.legs - 1:
                break
            if across <= JOIN_TOLERANCE:
                arc, pose = arc_at(pose, radius, math.pi, sign, self.speed)
                pieces.append(arc)
            else:
                first, pose = arc_at(pose, radius, 0.5 * math.pi, sign, self.speed)
                middle, pose = line_at(pose, across, self.speed)
                last, pose = arc_at(pose, radius, 0.5 * math.pi, sign, self.speed)
                pieces += [first, middle, last]
            sign = -sign
        return pieces


# The registry of piece types: add a new one here (a PieceModel: its branch in other_piece_eval; a
# pattern: what it resolves into).
Piece = Annotated[Line | Arc | Bezier | Waypoints | Lawnmower, Field(discriminator="type")]
PIECE_TYPES: tuple[type[PathPiece], ...] = get_args(get_args(Piece)[0])
PIECE_NAMES: tuple[str, ...] = tuple(get_args(p.model_fields["type"].annotation)[0] for p in PIECE_TYPES)
PACKED_TYPES: tuple[type[PieceModel], ...] = tuple(p for p in PIECE_TYPES if issubclass(p, PieceModel))
N_PARAMS = max(len(p.params) for p in PACKED_TYPES)
# Packed table columns: kind, start time, end time, then the pieces' parameters.
TABLE_COLUMNS = ("kind", "t0", "t1", *(f"p{i}" for i in range(N_PARAMS)))


@dataclass(frozen=True, eq=False)
class Packed:
    """A trajectory resolved into packed pieces: the table, and for each row its piece and the index of the
    scenario's piece it came from."""

    table: np.ndarray
    pieces: tuple[PieceModel, ...]
    sources: tuple[int, ...]

    def __eq__(self, other: object) -> bool:
        """Always equal to another or to none: a cache of its spec's pieces is never part of the spec's equality."""
        return other is None or isinstance(other, Packed)

    __hash__ = object.__hash__


class TrajectorySpec(StrictModel):
    """The reference path: pieces in time order, starting at t = 0."""

    pieces: list[Piece] = Field(min_length=1, description="trajectory pieces, in time order")
    allow_jumps: bool = Field(False, description="accept position jumps between pieces")
    allow_kinks: bool = Field(
        False, description="accept heading kinks and velocity reversals between pieces (joins that are not tangent)")
    _packed: Packed | None = PrivateAttr(None)

    def packed(self) -> Packed:
        """The pieces resolved and packed, once (the first call; later ones reuse it); ``PieceError`` names the
        piece that cannot be."""
        if self._packed is None:
            self._packed = pack(self.pieces)
        return self._packed


def pack(pieces: Sequence[PathPiece]) -> Packed:
    """Resolve each piece from the previous one's end and pack its rows; overflow is a ``PieceError``."""
    rows: list[list[float]] = []
    packed: list[PieceModel] = []
    sources: list[int] = []
    t0 = 0.0
    end: Pose | None = None
    buf = np.empty(len(REFERENCE_SIGNALS))
    for index, piece in enumerate(pieces):
        try:
            resolved = piece.resolve(end)
        except (ValueError, OverflowError, ZeroDivisionError) as exc:
            raise PieceError(index, str(exc) if isinstance(exc, ValueError) else OVERFLOW) from None
        for part in resolved:
            try:
                row = part.row(t0, None if end is None else (end.x, end.y))
            except ValueError as exc:
                raise PieceError(index, str(exc)) from None
            own = np.array([row], dtype=np.float64)  # the piece's row alone: packing stays linear in the pieces
            if not piece_is_finite(own, 0):
                raise PieceError(index, OVERFLOW)
            rows.append(row)
            packed.append(part)
            sources.append(index)
            t0 = row[2]
            trajectory_eval(t0, own, 0, buf)
            speed = math.hypot(buf[2], buf[3])
            end = Pose(float(buf[0]), float(buf[1]), math.atan2(buf[3], buf[2]) if speed > STILL else None)
    return Packed(np.array(rows, dtype=np.float64), tuple(packed), tuple(sources))


def trajectory_eval(t: float, table: np.ndarray, k: int, out: np.ndarray) -> None:
    """Write (xt, yt, xt', yt', xt'', yt'') of piece ``k`` at time ``t`` [s] into ``out``; NaN for an unknown kind.

    Lines and arcs here, every other kind in ``other_piece_eval``: this body stays small enough for LLVM's
    default inliner to inline it into the closed loop (one call and six shared stores; a Bezier branch here
    made the closed loop 2-3 % slower; the engine's own threshold, ``auvctl.engine.bind.INLINE_THRESHOLD``,
    inlines it either way)."""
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


class Kink(NamedTuple):
    """A join that is not tangent: the later row ``k``, its time [s], the headings [rad] and the reference
    velocities [m/s] before and after."""

    k: int
    t: float
    heading_before: float
    heading_after: float
    velocity_before: Point
    velocity_after: Point

    @property
    def turn(self) -> float:
        """The heading change [rad], in [-pi, pi)."""
        return wrap_angle(self.heading_after - self.heading_before)


class Trajectory:
    """A trajectory packed for the numerical core, with its joins and a convenience evaluator."""

    def __init__(self, spec: TrajectorySpec) -> None:
        """Pack ``spec`` (resolved once per spec: ``TrajectorySpec.packed``); a piece that cannot be packed or
        overflows raises ``PieceError``."""
        packed = spec.packed()
        self.spec = spec
        self.table = packed.table.copy()  # the engine's own: the spec's stays as resolved
        self.pieces = packed.pieces
        self.sources = packed.sources
        self.duration = float(self.table[-1, 2])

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

    def evaluate_piece(self, k: int, t: float) -> np.ndarray:
        """(xt, yt, xt', yt', xt'', yt'') of row ``k`` at ``t`` [s], also at its end (``evaluate``: the later row)."""
        out = np.empty(6)
        trajectory_eval(t, self.table, k, out)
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

    def kinks(self) -> list[Kink]:
        """Joins where the heading of the reference velocity turns by more than KINK_TOLERANCE (a velocity
        reversal among them); joins where either side stands still have no heading and are left out."""
        found = []
        before = np.empty(6)
        after = np.empty(6)
        for k in range(1, len(self.table)):
            t = float(self.table[k, 1])
            trajectory_eval(t, self.table, k - 1, before)
            trajectory_eval(t, self.table, k, after)
            v0, v1 = (float(before[2]), float(before[3])), (float(after[2]), float(after[3]))
            if math.hypot(*v0) <= STILL or math.hypot(*v1) <= STILL:
                continue
            h0, h1 = math.atan2(v0[1], v0[0]), math.atan2(v1[1], v1[0])
            if abs(wrap_angle(h1 - h0)) > KINK_TOLERANCE:
                found.append(Kink(k, t, h0, h1, v0, v1))
        return found

    def position_jumps(self) -> list[tuple[int, float, float]]:
        """Joins whose position jump exceeds JOIN_TOLERANCE: (index of the later piece, time, jump [m])."""
        return [
            (k + 1, t, dpos) for k, (t, dpos, _) in enumerate(self.joins()) if dpos > JOIN_TOLERANCE
        ]
