"""Reference trajectories: Line, Arc and Bezier pieces, joins, derivatives, the paper's Case 1 / Case 2
paths, and the piece registry (every declared type round-trips: YAML -> model -> table -> eval)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvctl.config.reading import load_scenario, parse_scenario
from auvctl.config.scenario import Scenario
from auvctl.core.errors import ScenarioErrors
from auvctl.io.log import read_log
from auvctl.physics.trajectory import (
    ARC,
    LINE,
    N_PARAMS,
    PACKED_TYPES,
    PIECE_NAMES,
    PIECE_TYPES,
    REFERENCE_SIGNALS,
    TABLE_COLUMNS,
    PieceError,
    Trajectory,
    TrajectorySpec,
    trajectory_eval,
)
from tests.paths import ROOT

SCENARIOS = ROOT / "scenarios"
PI = math.pi


def traj_of(path: str) -> Trajectory:
    return Trajectory(load_scenario(SCENARIOS / path).trajectory)


@pytest.fixture(scope="module")
def case2() -> Trajectory:
    return traj_of("paper_case2.yaml")


@pytest.fixture(scope="module")
def case2_printed() -> Trajectory:
    return traj_of("paper_case2_printed.yaml")


@pytest.fixture(scope="module")
def case1() -> Trajectory:
    return traj_of("paper_case1.yaml")


def eval_piece(traj: Trajectory, k: int, t: float) -> np.ndarray:
    out = np.full(6, np.nan)
    trajectory_eval(t, traj.table, k, out)
    return out


# ---------------------------------------------------------------------------------------------
# Line and Arc pieces


def test_line_piece_values():
    traj = Trajectory(TrajectorySpec.model_validate(
        {"pieces": [{"type": "line", "start": [2.0, -3.0], "velocity": [0.5, 1.5], "duration": 10.0}]}))
    ref = traj.evaluate(4.0)
    assert ref.tolist() == pytest.approx([2.0 + 0.5 * 4.0, -3.0 + 1.5 * 4.0, 0.5, 1.5, 0.0, 0.0])
    assert traj.duration == 10.0


def test_arc_piece_values():
    # centre (1, 2), R = 3, theta = 0.5 - 0.2 (t - 0) at t = 2: theta = 0.1
    traj = Trajectory(TrajectorySpec.model_validate(
        {"pieces": [{"type": "arc", "centre": [1.0, 2.0], "radius": 3.0, "phase": 0.5, "rate": -0.2,
                     "duration": 5.0}]}))
    ref = traj.evaluate(2.0)
    th, w = 0.1, -0.2
    expected = [1.0 + 3.0 * math.cos(th), 2.0 + 3.0 * math.sin(th),
                -3.0 * w * math.sin(th), 3.0 * w * math.cos(th),
                -3.0 * w * w * math.cos(th), -3.0 * w * w * math.sin(th)]
    assert ref.tolist() == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_piece_times_and_continuation():
    spec = TrajectorySpec.model_validate({"pieces": [
        {"type": "arc", "centre": [0.0, 0.0], "radius": 2.0, "phase": 0.0, "rate": PI / 4, "duration": 2.0},
        {"type": "line", "velocity": [0.0, -1.0], "duration": 3.0},  # starts at the arc's end (0, 2)
    ]})
    traj = Trajectory(spec)
    assert traj.breakpoints.tolist() == [0.0, 2.0, 5.0]
    assert traj.duration == 5.0
    # second piece starts at theta = pi/2 -> (0, 2), continues down at 1 m/s
    assert traj.evaluate(3.0)[:2].tolist() == pytest.approx([0.0, 1.0], abs=1e-12)
    assert traj.piece_index(1.999) == 0
    assert traj.piece_index(2.0) == 1  # the later piece at a join
    assert traj.piece_index(5.0) == 1
    times = np.array([-1.0, 0.0, 1.999, 2.0, 2.5, 5.0, 6.0])  # the recorder's lookup: the same, at once
    assert traj.piece_indices(times).tolist() == [traj.piece_index(float(t)) for t in times] == [0, 0, 0, 1, 1, 1, 1]
    (t, dpos, dvel), = traj.joins()
    assert t == 2.0
    assert dpos == pytest.approx(0.0, abs=1e-12)
    # arc velocity at pi/2: (-R w, 0) = (-pi/2, 0); line (0, -1)
    assert dvel == pytest.approx(math.hypot(PI / 2, 1.0), rel=1e-12)
    assert traj.position_jumps() == []


def test_first_line_needs_start():
    with pytest.raises(PieceError, match="the first piece must give its start position") as exc:
        Trajectory(TrajectorySpec.model_validate(
            {"pieces": [{"type": "line", "velocity": [1.0, 0.0], "duration": 1.0}]}))
    assert exc.value.index == 0


# ---------------------------------------------------------------------------------------------
# Bezier pieces

# A line along +x at 1 m/s, a smooth 90-degree turn to +y in 15 s, a line along +y at 1 m/s: the
# control points P1 = P0 + v_in T/3 and P2 = P3 - v_out T/3 make the velocity continuous.
TURN = [
    {"type": "line", "start": [0.0, 0.0], "velocity": [1.0, 0.0], "duration": 20.0},
    {"type": "bezier", "control1": [25.0, 0.0], "control2": [30.0, 5.0], "end": [30.0, 10.0], "duration": 15.0},
    {"type": "line", "velocity": [0.0, 1.0], "duration": 10.0},
]


def test_bezier_piece_values():
    # P0 (0, 0), P1 (1, 0), P2 (2, 1), P3 (2, 2), T = 4, at t = 2: s = 1/2, Bernstein weights (1, 3, 3, 1)/8.
    # B = (0 + 3 + 6 + 2, 0 + 0 + 3 + 2)/8 = (1.375, 0.625)
    # B'(s) = 3 [(P1-P0)/4 + (P2-P1)/2 + (P3-P2)/4] = 3 (0.75, 0.75); / T -> (0.5625, 0.5625)
    # B''(s) = 6 [(P2-2P1+P0)/2 + (P3-2P2+P1)/2] = 6 ((0, 1) + (-1, 0))/2 = (-3, 3); / T^2 -> (-0.1875, 0.1875)
    traj = Trajectory(TrajectorySpec.model_validate({"pieces": [
        {"type": "bezier", "start": [0.0, 0.0], "control1": [1.0, 0.0], "control2": [2.0, 1.0], "end": [2.0, 2.0],
         "duration": 4.0}]}))
    assert traj.evaluate(2.0).tolist() == pytest.approx([1.375, 0.625, 0.5625, 0.5625, -0.1875, 0.1875], abs=1e-15)
    # ends: P0 and P3, leaving along 3 (P1 - P0) / T and arriving along 3 (P3 - P2) / T
    assert traj.evaluate(0.0)[:4].tolist() == pytest.approx([0.0, 0.0, 0.75, 0.0], abs=1e-15)
    assert traj.evaluate(4.0)[:4].tolist() == pytest.approx([2.0, 2.0, 0.0, 0.75], abs=1e-15)
    assert traj.table[0].tolist() == [2.0, 0.0, 4.0, 0.0, 0.0, 1.0, 0.0, 2.0, 1.0, 2.0, 2.0]


def test_bezier_turn_joins_smoothly():
    traj = Trajectory(TrajectorySpec.model_validate({"pieces": TURN}))
    assert traj.breakpoints.tolist() == [0.0, 20.0, 35.0, 45.0]
    assert traj.table[1, 3:5].tolist() == [20.0, 0.0]  # P0: the line's end
    for t, dpos, dvel in traj.joins():
        assert dpos == pytest.approx(0.0, abs=1e-12), t
        assert dvel == pytest.approx(0.0, abs=1e-12), t
    assert traj.evaluate(35.0)[:4].tolist() == pytest.approx([30.0, 10.0, 0.0, 1.0], abs=1e-12)
    assert traj.evaluate(45.0)[:2].tolist() == pytest.approx([30.0, 20.0], abs=1e-12)  # the last line from P3
    assert_derivatives_match_finite_differences(traj)


def test_bezier_with_its_own_start_may_jump():
    pieces = [TURN[0], {**TURN[1], "start": [21.0, 0.0]}]
    assert Trajectory(TrajectorySpec.model_validate({"pieces": pieces})).position_jumps() == [(1, 20.0, 1.0)]


# ---------------------------------------------------------------------------------------------
# Case 1


def test_case1_arc_is_the_paper_circle(case1):
    assert case1.duration == pytest.approx(628.0)
    for t in np.linspace(0.0, 628.0, 37):
        ref = case1.evaluate(float(t))
        assert ref[0] == pytest.approx(100 * math.sin(0.01 * t), abs=1e-9)
        assert ref[1] == pytest.approx(100 * math.cos(0.01 * t), abs=1e-9)
        assert ref[2] == pytest.approx(math.cos(0.01 * t), abs=1e-12)
        assert ref[3] == pytest.approx(-math.sin(0.01 * t), abs=1e-12)
        assert ref[4] == pytest.approx(-0.01 * math.sin(0.01 * t), abs=1e-12)
        assert ref[5] == pytest.approx(-0.01 * math.cos(0.01 * t), abs=1e-12)


# ---------------------------------------------------------------------------------------------
# Case 2, continuous reconstruction (the printed y offsets of pieces 3 and 4 dropped; docs/scenario.md)


def case2_formula(t: float) -> tuple[float, float]:
    if t < 50:
        return t, t + 50
    if t < 100:
        return t, 100.0
    if t < 200:
        return 100 * math.sin((t - 100) * PI / 200) + 100, 100 * math.cos((t - 100) * PI / 200)
    if t < 250:
        return 50 * math.sin((t - 250) * PI / 100) + 250, -50 * math.cos((t - 250) * PI / 100)
    if t < 300:
        return 250 + 1.5 * (t - 250), -50.0
    return 25 + t, t - 350


CASE2_TIMES = [0.0, 12.5, 49.9, 50.0, 75.0, 100.0, 130.0, 150.0, 199.0, 200.0, 220.0, 249.0,
               250.0, 280.0, 300.0, 350.0, 399.0, 400.0]


@pytest.mark.parametrize("t", CASE2_TIMES)
def test_case2_pieces_match_the_table(case2, t):
    ref = case2.evaluate(t)
    xt, yt = case2_formula(t)
    assert ref[0] == pytest.approx(xt, abs=1e-9)
    assert ref[1] == pytest.approx(yt, abs=1e-9)


def test_case2_layout(case2):
    assert case2.breakpoints.tolist() == pytest.approx([0, 50, 100, 200, 250, 300, 400])
    assert case2.duration == pytest.approx(400.0)


def test_case2_continuous_in_position(case2):
    joins = case2.joins()
    assert [t for t, _, _ in joins] == pytest.approx([50, 100, 200, 250, 300])
    for t, dpos, _ in joins:
        assert dpos < 1e-9, f"position jump {dpos} m at t = {t}"
        # and both pieces agree with the table on either side of the join
        k = case2.piece_index(t)
        before = eval_piece(case2, k - 1, t)
        assert before[:2].tolist() == pytest.approx(list(case2_formula(t)), abs=1e-9)
    assert case2.position_jumps() == []


def test_case2_velocity_jumps(case2):
    dvel = {round(t): dv for t, _, dv in case2.joins()}
    # t=50: (1,1)->(1,0); t=100: (1,0)->(pi/2,0); t=200: (0,-pi/2) both sides;
    # t=250: (pi/2,0)->(1.5,0); t=300: (1.5,0)->(1,1)
    assert dvel[50] == pytest.approx(1.0, rel=1e-9)
    assert dvel[100] == pytest.approx(PI / 2 - 1.0, rel=1e-9)
    assert dvel[200] == pytest.approx(0.0, abs=1e-9)
    assert dvel[250] == pytest.approx(PI / 2 - 1.5, rel=1e-9)
    assert dvel[300] == pytest.approx(math.hypot(0.5, 1.0), rel=1e-9)


def test_case2_printed_jumps(case2_printed):
    joins = {round(t): dpos for t, dpos, _ in case2_printed.joins()}
    assert joins[50] == pytest.approx(0.0, abs=1e-9)
    assert joins[100] == pytest.approx(100.0, rel=1e-9)
    assert joins[200] == pytest.approx(150.0, rel=1e-9)
    assert joins[250] == pytest.approx(250.0, rel=1e-9)
    assert joins[300] == pytest.approx(0.0, abs=1e-9)
    jumps = case2_printed.position_jumps()
    assert [(k, round(t)) for k, t, _ in jumps] == [(2, 100), (3, 200), (4, 250)]


def test_case2_printed_arcs_keep_their_offsets(case2_printed):
    # printed: pieces 3, 4 carry y offsets +100 and +250
    for t in (120.0, 170.0):
        x, y = case2_formula(t)
        assert case2_printed.evaluate(t)[:2].tolist() == pytest.approx([x, y + 100.0], abs=1e-9)
    for t in (210.0, 240.0):
        x, y = case2_formula(t)
        assert case2_printed.evaluate(t)[:2].tolist() == pytest.approx([x, y + 250.0], abs=1e-9)


def test_printed_case2_needs_allow_jumps():
    data = load_scenario(SCENARIOS / "paper_case2_printed.yaml").model_dump(mode="json")
    data["trajectory"]["allow_jumps"] = False
    with pytest.raises(Exception, match="jumps by 100"):
        Scenario.model_validate(data)


# ---------------------------------------------------------------------------------------------
# Derivatives against central finite differences, inside every piece


def assert_derivatives_match_finite_differences(traj: Trajectory, h: float = 1e-4, acc2_tol: float = 5e-3) -> None:
    """Velocity and acceleration of every piece against central differences of position and velocity."""
    for k in range(len(traj.table)):
        t0, t1 = traj.table[k, 1], traj.table[k, 2]
        for t in np.linspace(t0 + 2 * h, t1 - 2 * h, 9):
            p = eval_piece(traj, k, t + h)
            m = eval_piece(traj, k, t - h)
            c = eval_piece(traj, k, t)
            vel_fd = (p[:2] - m[:2]) / (2 * h)
            acc_fd = (p[2:4] - m[2:4]) / (2 * h)
            acc_fd2 = (p[:2] - 2 * c[:2] + m[:2]) / h**2
            assert c[2:4] == pytest.approx(vel_fd, abs=1e-6), (k, t)
            assert c[4:6] == pytest.approx(acc_fd, abs=1e-7), (k, t)
            assert c[4:6] == pytest.approx(acc_fd2, abs=acc2_tol), (k, t)


@pytest.mark.parametrize("path", ["paper_case1.yaml", "paper_case2.yaml", "paper_case2_printed.yaml"])
def test_derivatives_match_finite_differences(path):
    assert_derivatives_match_finite_differences(traj_of(path))


# ---------------------------------------------------------------------------------------------
# Property tests


finite = dict(allow_nan=False, allow_infinity=False)


@settings(max_examples=150, deadline=None)
@given(
    cx=st.floats(-500, 500, **finite),
    cy=st.floats(-500, 500, **finite),
    radius=st.floats(0.5, 300, **finite),
    phase=st.floats(-2 * PI, 2 * PI, **finite),
    rate=st.floats(-0.2, 0.2, **finite).filter(lambda w: abs(w) > 1e-4),
    duration=st.floats(1.0, 500.0, **finite),
    frac=st.floats(0.0, 1.0, **finite),
)
def test_arc_geometry_property(cx, cy, radius, phase, rate, duration, frac):
    spec = TrajectorySpec.model_validate({"pieces": [
        {"type": "arc", "centre": [cx, cy], "radius": radius, "phase": phase, "rate": rate, "duration": duration}]})
    traj = Trajectory(spec)
    t = frac * duration
    x, y, vx, vy, ax, ay = traj.evaluate(t)
    dx, dy = x - cx, y - cy
    assert math.hypot(dx, dy) == pytest.approx(radius, rel=1e-9)
    # velocity perpendicular to the radius, speed R |rate|
    assert dx * vx + dy * vy == pytest.approx(0.0, abs=1e-9 * radius * radius * abs(rate) + 1e-9)
    assert math.hypot(vx, vy) == pytest.approx(radius * abs(rate), rel=1e-9)
    # turning direction: cross(r, v) = R^2 rate
    assert dx * vy - dy * vx == pytest.approx(radius**2 * rate, rel=1e-9)
    # centripetal acceleration, magnitude R rate^2, pointing at the centre
    assert ax == pytest.approx(-rate * rate * dx, rel=1e-9, abs=1e-12)
    assert ay == pytest.approx(-rate * rate * dy, rel=1e-9, abs=1e-12)
    # the angle advances at the given rate from the given phase
    theta = phase + rate * t
    assert x == pytest.approx(cx + radius * math.cos(theta), abs=1e-9 * (1 + radius))
    assert y == pytest.approx(cy + radius * math.sin(theta), abs=1e-9 * (1 + radius))


@settings(max_examples=100, deadline=None)
@given(
    radius=st.floats(0.5, 100, **finite),
    phase=st.floats(-PI, PI, **finite),
    rate=st.floats(-0.5, 0.5, **finite),
    dur1=st.floats(0.5, 50, **finite),
    vel=st.tuples(st.floats(-3, 3, **finite), st.floats(-3, 3, **finite)),
    dur2=st.floats(0.5, 50, **finite),
)
def test_line_continues_from_arc_end(radius, phase, rate, dur1, vel, dur2):
    spec = TrajectorySpec.model_validate({"pieces": [
        {"type": "arc", "centre": [0.0, 0.0], "radius": radius, "phase": phase, "rate": rate, "duration": dur1},
        {"type": "line", "velocity": list(vel), "duration": dur2},
    ]})
    traj = Trajectory(spec)
    (t, dpos, _), = traj.joins()
    assert t == pytest.approx(dur1)
    assert dpos < 1e-9 * (1 + radius)
    end = (radius * math.cos(phase + rate * dur1), radius * math.sin(phase + rate * dur1))
    x, y = traj.evaluate(dur1 + dur2)[:2]
    assert x == pytest.approx(end[0] + vel[0] * dur2, abs=1e-9 * (1 + radius))
    assert y == pytest.approx(end[1] + vel[1] * dur2, abs=1e-9 * (1 + radius))


@settings(max_examples=150, deadline=None)
@given(
    points=st.lists(st.tuples(st.floats(-100, 100, **finite), st.floats(-100, 100, **finite)), min_size=4, max_size=4),
    duration=st.floats(5.0, 100.0, **finite),
)
def test_bezier_derivatives_property(points, duration):
    p0, p1, p2, p3 = (np.array(p) for p in points)
    traj = Trajectory(TrajectorySpec.model_validate({"pieces": [
        {"type": "bezier", "start": points[0], "control1": points[1], "control2": points[2], "end": points[3],
         "duration": duration}]}))
    start, end = traj.evaluate(0.0), traj.evaluate(duration)
    assert start[:2] == pytest.approx(p0, abs=1e-12)
    assert end[:2] == pytest.approx(p3, abs=1e-12)
    assert start[2:4] == pytest.approx(3 * (p1 - p0) / duration, abs=1e-12)
    assert end[2:4] == pytest.approx(3 * (p3 - p2) / duration, abs=1e-12)
    assert start[4:6] == pytest.approx(6 * (p2 - 2 * p1 + p0) / duration**2, abs=1e-12)
    assert end[4:6] == pytest.approx(6 * (p3 - 2 * p2 + p1) / duration**2, abs=1e-12)
    assert_derivatives_match_finite_differences(traj, acc2_tol=1e-4)


# ---------------------------------------------------------------------------------------------
# The registry: every declared piece type round-trips, and the hints and the table derive from it

# One valid piece per declared type; a new type must add its own here.
PIECE_EXAMPLES = {
    "line": {"type": "line", "start": [1.0, 2.0], "velocity": [0.5, -0.25], "duration": 8.0},
    "arc": {"type": "arc", "centre": [1.0, 2.0], "radius": 5.0, "phase": 0.3, "rate": -0.1, "duration": 8.0},
    "bezier": {"type": "bezier", "start": [1.0, 2.0], "control1": [4.0, 2.0], "control2": [6.0, 5.0],
               "end": [6.0, 9.0], "duration": 8.0},
    "waypoints": {"type": "waypoints", "points": [[1.0, 2.0], [5.0, 2.0]], "speed": 0.5, "turn_radius": 1.0},
    "lawnmower": {"type": "lawnmower", "origin": [1.0, 2.0], "heading": 0.0, "leg_length": 4.0, "spacing": 2.0,
                  "legs": 1, "speed": 0.5},
}
PACKED_NAMES = [name for name, cls in zip(PIECE_NAMES, PIECE_TYPES, strict=True) if cls in PACKED_TYPES]


def scenario_text(pieces: list[dict], name: str = "pieces") -> str:
    return f"name: {name}\ntrajectory:\n  pieces:\n" + "".join(f"    - {json.dumps(p)}\n" for p in pieces)


def test_every_piece_type_has_an_example_and_its_own_kind():
    assert set(PIECE_EXAMPLES) == set(PIECE_NAMES)
    kinds = [cls.kind for cls in PACKED_TYPES]
    assert len(set(kinds)) == len(kinds)
    assert (LINE, ARC) == (0.0, 1.0)  # bench/case2_rk4.c hard-codes these codes
    assert TABLE_COLUMNS[:3] == ("kind", "t0", "t1") and len(TABLE_COLUMNS) == 3 + N_PARAMS
    assert N_PARAMS == max(len(cls.params) for cls in PACKED_TYPES)


@pytest.mark.parametrize("name", PACKED_NAMES)
def test_every_piece_type_round_trips(name):
    cls = PIECE_TYPES[PIECE_NAMES.index(name)]
    scenario = parse_scenario(scenario_text([PIECE_EXAMPLES[name]]))
    (piece,) = scenario.trajectory.pieces
    assert type(piece) is cls
    traj = Trajectory(scenario.trajectory)
    assert traj.table.shape == (1, len(TABLE_COLUMNS))
    assert traj.table[0, :3].tolist() == [cls.kind, 0.0, 8.0]
    assert not traj.table[0, 3 + len(cls.params):].any()  # unused columns are zero
    assert np.isfinite(traj.evaluate(4.0)).all()
    assert_derivatives_match_finite_differences(traj)
    # the resolved YAML loads back to the same table
    assert np.array_equal(Trajectory(parse_scenario(scenario.to_yaml()).trajectory).table, traj.table)


@pytest.mark.parametrize("name", PIECE_NAMES)
def test_every_piece_type_continues_into_the_next(name):
    # after each type, a line without a start continues from that piece's end
    traj = Trajectory(TrajectorySpec.model_validate({"pieces": [
        PIECE_EXAMPLES[name], {"type": "line", "velocity": [1.0, 0.0], "duration": 2.0}]}))
    end = eval_piece(traj, 0, 8.0)
    assert traj.table[1, 3:5].tolist() == end[:2].tolist()
    assert traj.position_jumps() == []


def test_error_hints_list_every_piece_type():
    with pytest.raises(ScenarioErrors) as missing:
        parse_scenario(scenario_text([{"start": [0.0, 0.0], "duration": 1.0}]), "x.yaml")
    assert f"trajectory.pieces.0: the key 'type' is missing (one of: {', '.join(PIECE_NAMES)})" in str(missing.value)
    with pytest.raises(ScenarioErrors) as unknown:
        parse_scenario(scenario_text([{"type": "spiral", "duration": 1.0}]), "x.yaml")
    assert "expected tags: " + ", ".join(f"'{n}'" for n in PIECE_NAMES) in str(unknown.value)


@pytest.mark.parametrize("name", [n for n in PIECE_NAMES if "start" in PIECE_EXAMPLES[n]])
def test_first_piece_without_start_is_located(name):
    piece = {k: v for k, v in PIECE_EXAMPLES[name].items() if k != "start"}
    with pytest.raises(ScenarioErrors, match=r"x.yaml:4:7: trajectory.pieces.0: the first piece must give its start"):
        parse_scenario(scenario_text([piece]), "x.yaml")


def compiled_trajectory_eval():
    """trajectory_eval compiled as the engine compiles it (``auvctl.engine.bind``): nopython, with the
    functions it calls (``other_piece_eval``) compiled alike."""
    pytest.importorskip("numba")
    from auvctl.engine.bind import Bindings, bind
    from auvctl.engine.closed_loop import unbound

    return bind(trajectory_eval, Bindings("none", unbound, "none", unbound), compiled=True)


@pytest.mark.parametrize("compiled", [False, True])
def test_unknown_kind_evaluates_to_nan(compiled):
    fn = compiled_trajectory_eval() if compiled else trajectory_eval
    table = np.zeros((1, len(TABLE_COLUMNS)))
    table[0, :3] = (99.0, 0.0, 1.0)
    out = np.zeros(6)
    fn(0.5, table, 0, out)
    assert np.isnan(out).all()
    # and the declared kinds agree, compiled and not
    traj = Trajectory(TrajectorySpec.model_validate({"pieces": TURN}))
    for t in (5.0, 27.5, 40.0):
        k = traj.piece_index(t)
        fn(t, traj.table, k, out)
        assert out.tolist() == eval_piece(traj, k, t).tolist()


def test_run_with_a_bezier_turn(tmp_path, auvctl_subprocess):
    """auvctl run on a short scenario with a Bezier turn: it succeeds and tracks the turn."""
    text = scenario_text(TURN, "bezier_turn") + "initial_state: {u: 1.0}\nlogging: {interval: 0.5}\n"
    (tmp_path / "turn.yaml").write_text(text)
    log = tmp_path / "turn.h5"
    proc = auvctl_subprocess("run", tmp_path / "turn.yaml", "--out", log, "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["status"] == "success" and data["integrator"]["n_segments"] == 3  # restarts at both joins
    # the compiled engine logged the reference that the Python evaluation gives
    result = read_log(log)
    traj = Trajectory(TrajectorySpec.model_validate({"pieces": TURN}))
    expected = np.array([traj.evaluate(float(t)) for t in result.time])
    logged = np.column_stack([result.signals["reference"][name] for name in REFERENCE_SIGNALS])
    assert np.allclose(logged, expected, rtol=0, atol=1e-12)
