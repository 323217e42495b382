"""How a scenario's trajectory reads back to its author: the join that is not tangent, and the packed
pieces a continuing piece or a pattern became (``auvctl validate --explain``)."""

from __future__ import annotations

import math

from auvctl.physics.trajectory import PIECE_NAMES, PIECE_TYPES, Kink, Trajectory


def _deg(a: float) -> str:
    return f"{math.degrees(a):.4g} deg"


def _m(x: float) -> str:
    """A position [m] to the micrometre, without the rounding noise of a computed zero (-0, 6.9e-15)."""
    return f"{round(float(x), 6) + 0.0:.8g}"


def _vector(v: tuple[float, float]) -> str:
    return f"({_m(v[0])}, {_m(v[1])})"


def join_name(traj: Trajectory, k: int) -> str:
    """The join before packed row ``k`` in the scenario's words: between pieces i and j, or inside piece i."""
    before, after = traj.sources[k - 1], traj.sources[k]
    if before == after:
        part = k - traj.sources.index(after)
        return f"the join inside piece {after} ({traj.spec.pieces[after].type}, after its part {part})"
    return f"the join of pieces {before} and {after}"


def kink_message(traj: Trajectory, kink: Kink) -> str:
    """One line on a join that is not tangent: where, the headings and velocities, and the way out."""
    turn = kink.turn
    what = "the velocity reverses" if abs(turn) > 0.5 * math.pi else "the heading kinks"
    hint = ("an arc's rate sign or turn side may be flipped, " if abs(turn) > 0.5 * math.pi else "")
    return (f"{what} by {_deg(abs(turn))} at {join_name(traj, kink.k)} (t = {kink.t:g} s): heading "
            f"{_deg(kink.heading_before)} -> {_deg(kink.heading_after)}, velocity {_vector(kink.velocity_before)} -> "
            f"{_vector(kink.velocity_after)} m/s; {hint}make the pieces meet tangentially (a continuing line or arc "
            "does) or set trajectory.allow_kinks: true")


def explain(traj: Trajectory) -> list[str]:
    """One line per packed piece: its row, the scenario piece it came from, its type, start and end
    position [m] and its times [s]."""
    lines = []
    for k, piece in enumerate(traj.pieces):
        t0, t1 = float(traj.table[k, 1]), float(traj.table[k, 2])
        a, b = traj.evaluate_piece(k, t0), traj.evaluate_piece(k, t1)
        source = traj.sources[k]
        kind = PIECE_NAMES[PIECE_TYPES.index(type(piece))]
        lines.append(f"{k:3d}  piece {source} ({traj.spec.pieces[source].type}): {kind:6s} "
                     f"start ({_m(a[0])}, {_m(a[1])}) end ({_m(b[0])}, {_m(b[1])}) m, "
                     f"t = {t0:g} .. {t1:g} s ({t1 - t0:.6g} s)")
    return lines
