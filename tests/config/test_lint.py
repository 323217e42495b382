"""The scenario lint (auvctl.config.lint): settings that validate but cannot work as meant, warned about on
stderr by run, validate, compare and sweep, never an error. Each lint is checked on the edge of its
condition, and the first one against what the model does."""

from __future__ import annotations

import os
from functools import partial

import numpy as np
import pytest

import auvctl
from auvctl.config.lint import lint_scenario, piece_references
from auvctl.config.reading import parse_scenario
from tests.conftest import spawn_cli
from tests.paths import SCENARIOS

ENV = {**os.environ, "COLUMNS": "80"}
# A 1 m/s straight line for 100 s, the paper's controller and guidance gains (kx = ky = 0.1 m/s).
LINE = """
name: lint
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 100.0}
"""


def findings(*overrides: str, text: str = LINE) -> list[str]:
    return [str(f) for f in lint_scenario(parse_scenario(text, "l.yaml", list(overrides)))]


def keys(*overrides: str, text: str = LINE) -> list[str]:
    return [f.key_path for f in lint_scenario(parse_scenario(text, "l.yaml", list(overrides)))]


auvctl_cli = partial(spawn_cli, env=ENV)


def test_a_plain_scenario_and_the_paper_cases_have_no_findings():
    assert findings() == []
    for name in ("paper_case1", "paper_case2", "paper_case2_printed", "remus_case1", "remus_case2"):
        assert lint_scenario(auvctl.load_scenario(SCENARIOS / f"{name}.yaml")) == [], name


@pytest.mark.parametrize(("current", "expected"), [
    ("{type: constant, speed: 0.099}", []),
    ("{type: constant, speed: 0.1}", ["current.speed"]),  # at the gain: no equilibrium left
    ("{type: constant, speed: 0.15, direction: 1.5707963267948966}", ["current.speed"]),  # across: ky
    ("{type: constant, speed: 0.13, direction: 0.7853981633974483}", []),  # 0.092 m/s on each axis
    ("{type: constant, speed: 0.15, direction: 0.7853981633974483}", ["current.speed", "current.speed"]),
    ("{type: gauss_markov, speed: 0.02, sigma_speed: 0.001, speed_max: 1.0}", []),  # reaches 0.041 m/s
    ("{type: gauss_markov, speed: 0.02, sigma_speed: 0.01, speed_max: 1.0}", ["current.speed_max"]),  # 0.232
    ("{type: gauss_markov, speed: 0.02, sigma_speed: 0.01, speed_max: 0.05}", []),  # clipped below kx
])
def test_a_current_the_guidance_cannot_correct(current, expected):
    assert keys(f"current={current}") == expected


def test_the_current_finding_says_what_grows_and_how_to_fix_it():
    (text,) = findings("current={type: constant, speed: 0.15}")
    assert text.startswith("current.speed: the current's x component 0.15 m/s is at least guidance.kx = 0.1 m/s")
    assert "grows by about 0.05 m/s while the run reports success; raise guidance.kx above 0.15 m/s" in text
    assert keys("current={type: constant, speed: 0.15}", "guidance.kx=0.2") == []


def test_the_current_lint_is_for_the_controllers_that_run_proposition_1():
    current = "current={type: constant, speed: 0.3}"
    for name in ("neso_backstepping", "no_neso", "smc"):
        assert keys(current, f"controller={{name: {name}}}") == ["current.speed"], name
    assert keys(current, "controller={name: los_pid}") == []  # its own LOS guidance, not eq. (5)


def test_the_current_lint_matches_the_model():
    """Above kx the x error grows by about V - kx every second while the run succeeds; below, it settles."""
    def error_growth(speed: float) -> tuple[str, float]:
        sc = auvctl.load_scenario(SCENARIOS / "paper_case1.yaml",
                                  [f"current={{type: constant, speed: {speed}}}", "duration=400", "logging.interval=1"])
        r = auvctl.simulate(sc)
        e = r["errors/pos_err"]
        return r.status, float(e[np.searchsorted(r.time, 400.0)] - e[np.searchsorted(r.time, 200.0)]) / 200.0
    status, rate = error_growth(0.15)
    assert status == "success" and rate == pytest.approx(0.05, abs=0.01)
    status, rate = error_growth(0.05)
    assert status == "success" and abs(rate) < 0.002
    sc = auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", ["current={type: constant, speed: 0.15}"])
    assert [f.key_path for f in lint_scenario(sc)] == ["current.speed"]


def test_a_surge_floor_above_the_reference_speed():
    assert keys("guidance.u_min=0.99") == []
    (text,) = findings("guidance.u_min=1.2")
    assert text.startswith("guidance.u_min: u_min = 1.2 m/s is above the reference speed (1 m/s) on trajectory piece 0")
    hold = LINE + "    - {type: line, velocity: [0.0, 0.0], duration: 10.0}\n"  # a hold: speed 0 < u_min
    (text,) = findings(text=hold)
    assert "trajectory piece 1 (t = 100 to 110 s)" in text
    assert findings("duration=100", text=hold) == []  # the hold lies after the end of the run


def test_a_reference_beyond_the_actuator_limits():
    # |T| <= tau1_max / c1 = 15 N holds u <= 15 / Xu = 0.75 m/s against the paper's damping Xu = 20 kg/s
    (text,) = findings("actuator.tau1_max=3")
    assert text.startswith("actuator.tau1_max: trajectory piece 0 asks for 1 m/s, more than the 0.75 m/s")
    assert keys("actuator.tau1_max=4") == []  # 1 m/s exactly: still held
    assert keys("actuator.tau1_max=3", "plant.mismatch.damping=-0.5") == []  # half the damping: 1.5 m/s
    assert keys("actuator.tau1_max=3", "plant.vehicle=remus100") == []  # not the lumped plant: not judged
    # |tau_r| <= tau2_max / c2 = 10 N m holds r <= 10 / Nr = 0.33 rad/s; a 1 m/s arc of radius 2 turns at 0.5
    arc = LINE.replace("{type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 100.0}",
                       "{type: arc, centre: [0.0, 0.0], radius: 2.0, phase: 0.0, rate: 0.5, duration: 20.0}")
    assert keys(text=arc) == ["actuator.tau2_max"]
    assert keys("actuator.tau2_max=3.1", text=arc) == []
    (piece,) = piece_references(parse_scenario(arc, "a.yaml"))
    assert (piece.speed_min, piece.turn_rate_max) == (pytest.approx(1.0), pytest.approx(0.5))


def test_a_noise_grid_that_sampled_control_does_not_use():
    sampled = ("sampling.period=0.05", "integrator.step=0.05", "logging.interval=0.05")
    assert keys(*sampled, "sensors={position: 0.1, dt: 0.01}") == ["sensors.dt"]
    assert keys(*sampled, "sensors={position: 0.1}") == []  # the default: not set
    assert keys(*sampled, "sensors={dt: 0.01}") == []  # no noise
    assert keys("sensors={position: 0.1, dt: 0.01}") == []  # continuous control uses it


def test_validate_and_run_warn_on_stderr_and_succeed(tmp_path):
    path = tmp_path / "windy.yaml"
    path.write_text(LINE + "current: {type: constant, speed: 0.2}\n")
    p = auvctl_cli("validate", str(path))
    assert p.returncode == 0 and p.stdout.startswith(f"{path}: ok: ")
    assert p.stderr.startswith(f"warning: {path}: current.speed: the current's x component 0.2 m/s")
    assert len(p.stderr.splitlines()) == 1  # one line, not wrapped
    p = auvctl_cli("run", str(path), "--set", "duration=2", "--out", str(tmp_path / "w.h5"), "--json")
    assert p.returncode == 0 and f"warning: {path}: current.speed: " in p.stderr
    assert p.stdout.lstrip().startswith("{")  # stdout stays data
    p = auvctl_cli("validate", str(path), "--set", "guidance={kx: 0.3, ky: 0.3}")
    assert p.returncode == 0 and "warning" not in p.stderr


def test_compare_and_sweep_warn_too(tmp_path):
    path = tmp_path / "windy.yaml"
    path.write_text(LINE + "current: {type: constant, speed: 0.2}\n")
    p = auvctl_cli("compare", str(path), "-c", "smc", "--set", "duration=1", "--out", str(tmp_path / "c"), "--json")
    assert p.returncode == 0 and f"warning: {path}: current.speed: " in p.stderr
    p = auvctl_cli("sweep", str(path), "--grid", "guidance.u_min=0.05", "--set", "duration=1", "--workers", "1",
                   "--out", str(tmp_path / "s"))
    assert p.returncode == 0 and f"warning: {path}: current.speed: " in p.stderr
