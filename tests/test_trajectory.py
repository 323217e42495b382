"""Reference trajectories: Line and Arc pieces, joins, derivatives, and the paper's Case 1 / Case 2 paths."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvctl.config.scenario import Scenario, load_scenario
from auvctl.physics.trajectory import Trajectory, TrajectorySpec, trajectory_eval

ROOT = Path(__file__).resolve().parents[1]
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
    (t, dpos, dvel), = traj.joins()
    assert t == 2.0
    assert dpos == pytest.approx(0.0, abs=1e-12)
    # arc velocity at pi/2: (-R w, 0) = (-pi/2, 0); line (0, -1)
    assert dvel == pytest.approx(math.hypot(PI / 2, 1.0), rel=1e-12)
    assert traj.position_jumps() == []


def test_first_line_needs_start():
    with pytest.raises(ValueError):
        Trajectory(TrajectorySpec.model_validate(
            {"pieces": [{"type": "line", "velocity": [1.0, 0.0], "duration": 1.0}]}))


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


@pytest.mark.parametrize("path", ["paper_case1.yaml", "paper_case2.yaml", "paper_case2_printed.yaml"])
def test_derivatives_match_finite_differences(path):
    traj = traj_of(path)
    h = 1e-4
    for k in range(len(traj.table)):
        t0, t1 = traj.table[k, 1], traj.table[k, 2]
        for t in np.linspace(t0 + 2 * h, t1 - 2 * h, 9):
            p = eval_piece(traj, k, t + h)
            m = eval_piece(traj, k, t - h)
            c = eval_piece(traj, k, t)
            vel_fd = (p[:2] - m[:2]) / (2 * h)
            acc_fd = (p[2:4] - m[2:4]) / (2 * h)
            acc_fd2 = (p[:2] - 2 * c[:2] + m[:2]) / h**2
            assert c[2:4] == pytest.approx(vel_fd, abs=1e-6), (path, k, t)
            assert c[4:6] == pytest.approx(acc_fd, abs=1e-7), (path, k, t)
            assert c[4:6] == pytest.approx(acc_fd2, abs=5e-3), (path, k, t)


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
