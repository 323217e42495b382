"""Pieces that continue, waypoints and the lawnmower pattern, and the join checks: each resolves into
lines and arcs whose positions and headings are checked against hand-computed geometry."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest
from jsonschema import Draft202012Validator

from auvctl import simulate
from auvctl.analysis.metrics import METRICS, compute_metrics
from auvctl.config.lint import lint_scenario
from auvctl.config.reading import load_scenario, parse_scenario
from auvctl.config.schema import scenario_schema
from auvctl.config.strict_yaml import load
from auvctl.config.units import angle_values
from auvctl.core.errors import ScenarioErrors
from auvctl.physics.paths import path_errors
from auvctl.physics.trajectory import ARC, LINE, PieceError, Trajectory, TrajectorySpec
from auvctl.physics.units import ExpressionError, parse_angle
from auvctl.result import SimulationResult
from tests.paths import SCENARIOS

PI = math.pi


def traj(*pieces: dict) -> Trajectory:
    return Trajectory(TrajectorySpec.model_validate({"pieces": list(pieces)}))


def scenario_text(pieces: list[dict], extra: str = "") -> str:
    return "name: p\ntrajectory:\n" + extra + "  pieces:\n" + "".join(f"    - {json.dumps(p)}\n" for p in pieces)


def end_of(t: Trajectory) -> np.ndarray:
    return t.evaluate_piece(len(t.table) - 1, t.duration)


def test_a_continuing_line_follows_the_previous_heading():
    # an arc turning right from heading 0 (x north) by 90 deg ends at (10, 10) heading +y; the line goes on
    t = traj({"type": "line", "start": [0.0, 0.0], "heading": 0.0, "length": 20.0, "speed": 2.0},
             {"type": "arc", "radius": 10.0, "angle": "90 deg", "turn": "right", "speed": 2.0},
             {"type": "line", "length": 30.0, "speed": 1.0})
    assert t.table[:, 0].tolist() == [LINE, ARC, LINE]
    assert t.table[:, 2].tolist() == pytest.approx([10.0, 10.0 + 2.5 * PI, 40.0 + 2.5 * PI])  # 5 pi m at 2 m/s
    assert t.table[1, 3:8].tolist() == pytest.approx([20.0, 10.0, 10.0, -PI / 2, 0.2])  # centre, R, phase, rate
    end = end_of(t)
    assert end[:4].tolist() == pytest.approx([30.0, 40.0, 0.0, 1.0], abs=1e-12)
    assert t.kinks() == [] and t.position_jumps() == []


def test_a_left_turn_decreases_the_heading():
    t = traj({"type": "arc", "start": [0.0, 0.0], "heading": "90 deg", "radius": 5.0, "angle": "pi", "turn": "left",
              "speed": 1.0})
    # heading +y (east, x north), left (port, towards +x north): centre (5, 0), ends at (10, 0) heading -y
    assert t.table[0, 3:8].tolist() == pytest.approx([5.0, 0.0, 5.0, PI, -0.2], abs=1e-12)
    assert end_of(t)[:4].tolist() == pytest.approx([10.0, 0.0, 0.0, -1.0], abs=1e-12)


@pytest.mark.parametrize(("piece", "message"), [
    ({"type": "arc", "radius": 5.0, "angle": 1.0, "speed": 1.0}, "turn missing"),
    ({"type": "arc", "radius": 5.0, "angle": 1.0, "turn": "left", "speed": 1.0, "rate": 0.1},
     "not both: angle, speed, turn given with rate"),
    ({"type": "line", "length": 3.0}, "speed missing"),
    ({"type": "line", "velocity": [1.0, 0.0], "duration": 2.0, "heading": 0.0}, "not both: heading given with"),
])
def test_a_mixed_or_incomplete_form_is_located(piece, message):
    with pytest.raises(ScenarioErrors, match=r"x.yaml:5:7: trajectory.pieces.1: .*" + message):
        parse_scenario(scenario_text([{"type": "line", "start": [0.0, 0.0], "velocity": [1.0, 0.0], "duration": 1.0},
                                      piece]), "x.yaml")


def test_the_first_continuing_piece_needs_a_heading():
    with pytest.raises(PieceError, match="the first piece must give its heading"):
        traj({"type": "line", "start": [0.0, 0.0], "length": 3.0, "speed": 1.0})


def test_a_flipped_rate_sign_is_a_reversal_naming_the_join():
    # the mistake: the U-turn's rate sign flipped makes the arc double back at both joins
    pieces = [{"type": "line", "start": [0.0, 0.0], "velocity": [2.0, 0.0], "duration": 50.0},
              {"type": "arc", "centre": [100.0, 10.0], "radius": 10.0, "phase": "-90 deg", "rate": -0.2,
               "duration": 5 * PI},
              {"type": "line", "velocity": [-2.0, 0.0], "duration": 50.0}]
    with pytest.raises(ScenarioErrors) as exc:
        parse_scenario(scenario_text(pieces), "x.yaml")
    assert str(exc.value).startswith(
        "x.yaml:5:7: trajectory.pieces.1: the velocity reverses by 180 deg at the join of pieces 0 and 1 "
        "(t = 50 s): heading 0 deg -> -180 deg, velocity (2, 0) -> (-2, 0) m/s; an arc's rate sign or turn side "
        "may be flipped")
    # the right sign is tangent at both joins
    pieces[1]["rate"] = 0.2
    assert len(parse_scenario(scenario_text(pieces)).trajectory.pieces) == 3
    # and allow_kinks accepts the flipped one
    pieces[1]["rate"] = -0.2
    parse_scenario(scenario_text(pieces, "  allow_kinks: true\n"))


def test_a_corner_is_a_kink_and_a_speed_change_is_not():
    t = traj({"type": "line", "start": [0.0, 0.0], "velocity": [1.0, 1.0], "duration": 1.0},
             {"type": "line", "velocity": [2.0, 0.0], "duration": 1.0},
             {"type": "line", "velocity": [4.0, 0.0], "duration": 1.0},
             {"type": "line", "velocity": [0.0, 0.0], "duration": 1.0},  # standing still: no heading
             {"type": "line", "velocity": [0.0, 1.0], "duration": 1.0})
    (kink,) = t.kinks()
    assert (kink.k, kink.t) == (1, 1.0)
    assert kink.turn == pytest.approx(-PI / 4)


def test_waypoints_are_legs_and_tangent_arcs():
    # a square corner: 90 deg turns of radius 10 cut 10 m (R tan 45 deg) from each leg
    t = traj({"type": "waypoints", "points": [[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]], "speed": 2.0,
              "turn_radius": 10.0})
    assert t.table[:, 0].tolist() == [LINE, ARC, LINE]
    assert t.table[1, 3:8].tolist() == pytest.approx([90.0, 10.0, 10.0, -PI / 2, 0.2])
    assert t.duration == pytest.approx((90.0 + 5.0 * PI + 90.0) / 2.0)
    assert end_of(t)[:4].tolist() == pytest.approx([100.0, 100.0, 0.0, 2.0], abs=1e-9)
    assert t.kinks() == [] and t.position_jumps() == []
    # a 60 deg left turn: tangent points R tan 30 deg from the waypoint
    t = traj({"type": "waypoints", "points": [[0.0, 0.0], [50.0, 0.0], [50.0 + 50.0 * math.cos(PI / 3),
              -50.0 * math.sin(PI / 3)]], "speed": 1.0, "turn_radius": 6.0})
    cut = 6.0 * math.tan(PI / 6)
    assert t.table[0, 2] == pytest.approx(50.0 - cut)
    assert t.table[1, 7] == pytest.approx(-1.0 / 6.0)  # left: rate < 0
    assert t.table[1, 2] - t.table[1, 1] == pytest.approx(6.0 * PI / 3)


@pytest.mark.parametrize(("points", "message"), [
    ([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]], r"the leg from point 0 to 1 \(10 m\) is shorter than the arcs"),
    ([[0.0, 0.0], [100.0, 0.0], [0.0, 0.0]], "the path reverses at point 1"),
    ([[0.0, 0.0], [0.0, 0.0]], "points 0 and 1 coincide"),
])
def test_impossible_waypoints_are_located(points, message):
    with pytest.raises(ScenarioErrors, match=r"x.yaml:4:7: trajectory.pieces.0: " + message):
        parse_scenario(scenario_text([{"type": "waypoints", "points": points, "speed": 1.0, "turn_radius": 20.0}]),
                       "x.yaml")


LAWNMOWER = {"type": "lawnmower", "origin": [0.0, 0.0], "heading": "0 deg", "leg_length": 100.0, "spacing": 20.0,
             "legs": 3, "speed": 2.0}


def test_lawnmower_legs_and_u_turns():
    # three legs along x, 20 m apart towards +y (first turn right), half-circle U-turns of radius 10
    t = traj(LAWNMOWER)
    assert t.table[:, 0].tolist() == [LINE, ARC, LINE, ARC, LINE]
    assert t.duration == pytest.approx((300.0 + 2 * 10.0 * PI) / 2.0)
    assert t.table[1, 3:8].tolist() == pytest.approx([100.0, 10.0, 10.0, -PI / 2, 0.2])
    assert t.table[3, 3:8].tolist() == pytest.approx([0.0, 30.0, 10.0, 3 * PI / 2, -0.2], abs=1e-9)
    assert end_of(t)[:4].tolist() == pytest.approx([100.0, 40.0, 2.0, 0.0], abs=1e-9)
    assert t.kinks() == [] and t.position_jumps() == []
    # a smaller turn radius: quarter circle, 10 m across, quarter circle; first turn left goes towards -y
    t = traj({**LAWNMOWER, "turn_radius": 5.0, "legs": 2, "first_turn": "left"})
    assert t.table[:, 0].tolist() == [LINE, ARC, LINE, ARC, LINE]
    assert end_of(t)[:4].tolist() == pytest.approx([0.0, -20.0, -2.0, 0.0], abs=1e-9)
    assert t.kinks() == []


def test_lawnmower_turn_radius_above_half_the_spacing_is_located():
    with pytest.raises(ScenarioErrors, match=r"x.yaml:4:7: trajectory.pieces.0: turn_radius 11 m is more than half "
                                             r"the spacing \(10 m\)"):
        parse_scenario(scenario_text([{**LAWNMOWER, "turn_radius": 11.0}]), "x.yaml")


def test_lawnmower_continues_from_the_previous_piece_and_names_its_pieces():
    t = traj({"type": "line", "start": [5.0, 5.0], "velocity": [0.0, 1.0], "duration": 10.0},
             {k: v for k, v in LAWNMOWER.items() if k not in ("origin", "heading")})
    assert t.sources == (0, 1, 1, 1, 1, 1)
    assert t.table[1, 3:7].tolist() == pytest.approx([5.0, 15.0, 0.0, 2.0])  # heading +y, from (5, 15)
    assert t.kinks() == []


def test_a_position_jump_after_a_pattern_names_the_scenario_piece():
    pieces = [LAWNMOWER, {"type": "line", "start": [0.0, 0.0], "velocity": [2.0, 0.0], "duration": 1.0}]
    with pytest.raises(ScenarioErrors, match=r"x.yaml:5:7: trajectory.pieces.1: position jumps by"):
        parse_scenario(scenario_text(pieces), "x.yaml")


def test_resolved_pieces_round_trip_through_the_resolved_yaml():
    sc = parse_scenario(scenario_text([LAWNMOWER, {"type": "arc", "radius": 3.0, "angle": 1.0, "turn": "left",
                                                   "speed": 1.0}]))
    again = parse_scenario(sc.to_yaml())
    assert again == sc
    assert np.array_equal(Trajectory(again.trajectory).table, Trajectory(sc.trajectory).table)


# ---------------------------------------------------------------------------------------------
# Angles: units and expressions in every angle key, the degrees lint


@pytest.mark.parametrize(("text", "radians"), [
    ("90 deg", PI / 2), ("1.5708 rad", 1.5708), ("pi/2", PI / 2), ("-(180 - 45) deg", -0.75 * PI),
    ("2*pi*100", 200 * PI), ("-pi", -PI), ("1e-3 rad", 1e-3), (" .5 ", 0.5), ("3 * (1 + 1) / 4 deg", 1.5 * PI / 180),
])
def test_angle_text_is_read_by_the_small_parser(text, radians):
    assert parse_angle(text) == pytest.approx(radians, rel=1e-15)
    assert parse_angle(1.25) == 1.25  # a plain number is radians, left as it is


@pytest.mark.parametrize(("text", "message"), [
    ("pi/", "the text ends at character 4"), ("3 4", "'4' is left over at character 3"),
    ("1/0", "division by zero"), ("__import__('os')", "unexpected text at character 12"),
    ("e", "'e' is not a number, pi or '('"), ("90 degrees", "left over"),
    ("(1 + 2", "')' expected"), ("1e999", "not finite"),
])
def test_angle_text_that_is_not_an_expression_is_refused(text, message):
    with pytest.raises(ExpressionError, match=re.escape(message)):
        parse_angle(text)


ANGLES = """name: a
initial_state: {psi: 90 deg}
current: {type: constant, speed: 0.05, direction: pi/2}
sensors: {heading: 0.5 deg}
disturbances:
  yaw: [{type: sinusoid, amplitude: 1.0, omega: 0.1, phase: -pi/4}]
trajectory:
  pieces:
    - {type: line, start: [0, 0], heading: 45 deg, length: 10, speed: 1}
    - {type: arc, radius: 5, angle: 180 deg, turn: left, speed: 1}
"""


def test_every_angle_key_takes_units_and_expressions():
    sc = parse_scenario(ANGLES)
    assert sc.initial_state.psi == pytest.approx(PI / 2)
    assert sc.current.direction == pytest.approx(PI / 2)
    assert sc.sensors.heading == pytest.approx(PI / 360)
    assert sc.disturbances.yaw[0].phase == pytest.approx(-PI / 4)
    assert sc.trajectory.pieces[1].angle == pytest.approx(PI)
    assert lint_scenario(sc) == []
    # the angle keys the lint and the hints find are exactly those declared Angle
    assert {path for path, _ in angle_values(sc)} >= {"initial_state.psi", "current.direction", "sensors.heading",
                                                     "disturbances.yaw.0.phase", "trajectory.pieces.0.heading",
                                                     "trajectory.pieces.1.angle"}


def test_a_bad_angle_is_located():
    with pytest.raises(ScenarioErrors, match=r"^x.yaml:3:51: current.direction: cannot read 'pi/ deg' as an angle"):
        parse_scenario(ANGLES.replace("pi/2", "pi/ deg"), "x.yaml")


def test_degrees_in_an_angle_key_are_a_lint_naming_degrees():
    sc = parse_scenario(ANGLES.replace("90 deg", "90").replace("180 deg", "180"))
    assert [str(f) for f in lint_scenario(sc)] == [
        "initial_state.psi: 90 rad is more than a full turn (2 pi = 6.283 rad): a plain number in an angle key is "
        "radians; if 90 is in degrees, write '90 deg'",
        "trajectory.pieces.1.angle: 180 rad is more than a full turn (2 pi = 6.283 rad): a plain number in an angle "
        "key is radians; if 180 is in degrees, write '180 deg'"]


def test_a_phase_in_degrees_is_named_in_the_position_jump():
    pieces = [{"type": "line", "start": [0.0, 0.0], "velocity": [1.0, 0.0], "duration": 100.0},
              {"type": "arc", "centre": [100.0, 10.0], "radius": 10.0, "phase": -90, "rate": 0.1, "duration": 31.4}]
    with pytest.raises(ScenarioErrors, match=r"position jumps by .*; its phase = -90 rad is more than a full turn: "
                                             r"a plain number is radians, for degrees write '-90 deg'"):
        parse_scenario(scenario_text(pieces))


def test_the_schema_accepts_angle_text():
    schema = scenario_schema()
    validator = Draft202012Validator(schema)
    assert list(validator.iter_errors(load(ANGLES, "a.yaml")[1])) == []
    bad = load(ANGLES.replace("pi/2", "north"), "a.yaml")[1]
    assert list(validator.iter_errors(bad)) != []


# ---------------------------------------------------------------------------------------------
# The projection onto the current piece: cross-track (right of the path) and along-track (lag) errors


def errors(t: Trajectory, *samples: tuple[float, float, float]) -> list[float]:
    ts, xs, ys = (np.array(v, dtype=float) for v in zip(*samples, strict=True))
    cross, along = path_errors(t, ts, xs, ys)
    return [v for pair in zip(cross.tolist(), along.tolist(), strict=True) for v in pair]


def close(pairs: list[tuple[float, float]], tol: float) -> object:
    """``pytest.approx`` of (cross, along) pairs, flat as ``errors`` gives them."""
    return pytest.approx([v for pair in pairs for v in pair], abs=tol)


def test_projection_on_a_line():
    # heading 45 deg at sqrt(2) m/s: T = (1, 1)/sqrt(2), N = (-1, 1)/sqrt(2); at t = 10 the reference is at (10, 10)
    line = traj({"type": "line", "start": [0.0, 0.0], "velocity": [1.0, 1.0], "duration": 20.0})
    r2 = math.sqrt(2.0)
    assert errors(line, (10.0, 10.0, 10.0), (10.0, 9.0, 11.0), (10.0, 8.0, 8.0), (10.0, 12.0, 11.0)) == close([
        (0.0, 0.0),          # on the reference point
        (r2, 0.0),           # 1 left in x, 1 right in y: sqrt(2) to the right of the path, level with it
        (0.0, 2 * r2),       # on the path, 2 sqrt(2) m behind
        (-1 / r2, -3 / r2),  # (2, 1) from the reference: left of the path and ahead
    ], 1e-12)
    # beyond the end the line goes on: 5 m past its end at t = 20 is 5 m ahead
    assert errors(line, (20.0, 20.0 + 5 / r2, 20.0 + 5 / r2)) == close([(0.0, -5.0)], 1e-12)


def test_projection_on_an_arc():
    # right turn (rate > 0) about (0, 0), R = 10, from theta = -pi/2 at 1 m/s: the centre is right of the path
    arc = traj({"type": "arc", "centre": [0.0, 0.0], "radius": 10.0, "phase": -PI / 2, "rate": 0.1,
                "duration": 10 * PI})
    t = 5 * PI  # the reference at theta = 0: (10, 0), heading +y
    assert errors(arc, (t, 10.0, 0.0), (t, 8.0, 0.0), (t, 12.0, 0.0)) == close(
        [(0.0, 0.0), (2.0, 0.0), (-2.0, 0.0)], 1e-12)
    # 30 deg behind on the circle, 3 m outside it: 10 pi/6 m lag along the path
    c, s = math.cos(-PI / 6), math.sin(-PI / 6)
    assert errors(arc, (t, 13.0 * c, 13.0 * s)) == close([(-3.0, 10 * PI / 6)], 1e-12)
    # before the start (theta < -pi/2), the arc goes on along its start tangent (+x) at (0, -10)
    assert errors(arc, (0.0, -4.0, -9.0)) == close([(1.0, 4.0)], 1e-12)


def test_projection_at_a_join_uses_the_later_piece():
    # a line along x to (10, 0), then a right turn R = 10 about (10, 10)
    t = traj({"type": "line", "start": [0.0, 0.0], "heading": 0.0, "length": 10.0, "speed": 1.0},
             {"type": "arc", "radius": 10.0, "angle": "90 deg", "turn": "right", "speed": 1.0})
    # at the join (t = 10) the arc is current: a vehicle 2 m behind on the line is 2 m behind the arc's start
    # (its start tangent), and 1 m to its left
    assert errors(t, (10.0, 8.0, -1.0)) == close([(-1.0, 2.0)], 1e-12)
    # just before the join the line is current: the same numbers (the path is tangent)
    assert errors(t, (10.0 - 1e-9, 8.0, -1.0)) == close([(-1.0, 2.0 - 1e-9)], 1e-9)


def test_projection_on_a_bezier_matches_the_line_it_draws():
    # collinear control points: a straight Bezier from (0, 0) to (30, 0) at 1 m/s
    t = traj({"type": "bezier", "start": [0.0, 0.0], "control1": [10.0, 0.0], "control2": [20.0, 0.0],
              "end": [30.0, 0.0], "duration": 30.0})
    assert errors(t, (10.0, 8.0, 1.0), (10.0, 12.0, -2.0), (0.0, -2.0, 0.0), (30.0, 33.0, 1.0)) == close(
        [(1.0, 2.0), (-2.0, -2.0), (0.0, 2.0), (1.0, -3.0)], 1e-9)


def test_cross_track_metrics_of_a_synthetic_run():
    # the vehicle 1 m right of a line along x, level with the reference, then 2 m right and 3 m behind
    yaml = "name: s\ntrajectory:\n  pieces:\n    - {type: line, start: [0, 0], velocity: [1, 0], duration: 10}\n"
    time = np.array([0.0, 5.0, 10.0])
    plant = {"x": np.array([0.0, 5.0, 7.0]), "y": np.array([1.0, 1.0, 2.0])}
    result = SimulationResult(time, {"plant": plant}, {}, "s", yaml, {}, "success")
    m = {name: METRICS[name].fn(result, 4.0) for name in METRICS if "_track_" in name}
    assert m == pytest.approx({
        "cross_track_rms": math.sqrt(6 / 3), "cross_track_max": 2.0, "cross_track_mean_after": 1.5,
        "cross_track_final": 2.0, "along_track_rms": math.sqrt(9 / 3), "along_track_max": 3.0,
        "along_track_mean_after": 1.5, "along_track_final": 3.0})
    assert METRICS["cross_track_rms"].fn(SimulationResult(time, {}, {}, "s", "", {}, "success"), 4.0) is None
    # the path a simulation gives (``path``) is the one measured against, its YAML not parsed again: 1 m left
    shifted = traj({"type": "line", "start": [0.0, 1.0], "velocity": [1.0, 0.0], "duration": 10.0})
    on_it = SimulationResult(time, {"plant": plant}, {}, "s", yaml, {}, "success", path=shifted)
    assert METRICS["cross_track_max"].fn(on_it, 0.0) == pytest.approx(1.0)


# ---------------------------------------------------------------------------------------------
# The shipped survey


def test_the_shipped_lawnmower_survey_tracks_its_path():
    sc = load_scenario(SCENARIOS / "remus_lawnmower_current.yaml")
    t = Trajectory(sc.trajectory)
    assert len(sc.trajectory.pieces) == 1 and t.table[:, 0].tolist() == [LINE, ARC] * 3 + [LINE]
    assert t.duration == pytest.approx((4 * 200.0 + 3 * 25.0 * PI) / 1.5)
    assert end_of(t)[:2].tolist() == pytest.approx([0.0, 150.0], abs=1e-9)  # four legs: back at x = 0, 150 m east
    result = simulate(sc)
    assert result.ok, result.message
    m = compute_metrics(result)
    assert result.path is not None  # the simulation's own path; its scenario's YAML names the same one:
    assert compute_metrics(dataclasses.replace(result, path=None)) == m
    # measured (los_pid, its defaults): cross-track RMS 0.313 m, at most 2.0 m (the start), 0.008 m at the end
    assert m["cross_track_rms"] < 0.5 and m["cross_track_max"] < 3.0 and m["cross_track_final"] < 0.1
    assert m["cross_track_rms"] <= m["pos_err_rms"]  # the path is nearer than the moving point on it
