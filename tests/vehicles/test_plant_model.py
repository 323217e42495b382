"""The plant kept apart from the controller's model: vehicles, mismatch, ocean currents, and the
disturbance the controller's model sees."""

from __future__ import annotations

import math

import numpy as np
import pytest

import auvctl
from auvctl.config.reading import parse_scenario
from auvctl.controllers import ControllerSpec, temporary
from auvctl.controllers.smc import SMC
from auvctl.core.errors import ScenarioErrors
from auvctl.physics.currents import CurrentSpec, current_eval
from auvctl.physics.lumped import VehicleParams
from auvctl.vehicles import Mismatch, get_vehicle, list_vehicles
from tests.paths import SCENARIOS

CASE2 = SCENARIOS / "paper_case2.yaml"


def case2(*overrides: str, duration: float = 20.0):
    return auvctl.load_scenario(CASE2, [f"duration={duration}", *overrides])


def same_datasets(a, b) -> bool:
    return a.names() == b.names() and all(np.array_equal(a[n], b[n]) for n in a.names())


def test_the_paper_vehicle_is_registered():
    spec = get_vehicle("paper")
    assert spec in list_vehicles() and spec.params is VehicleParams
    p = VehicleParams()
    assert spec.nominal(p) == p
    assert spec.describe()["params"]["M1"]["default"] == 0.25


def test_paper_mismatch_hand_checked():
    p = get_vehicle("paper").apply_mismatch(VehicleParams(), Mismatch(mass=0.25, damping=-0.5))
    assert p.M1 == pytest.approx(0.25 / 1.25) and p.M3 == pytest.approx(0.2 / 1.25)
    assert (p.Xu, p.Yv, p.Nr) == pytest.approx((10.0, 22.5, 15.0))
    assert (p.a12, p.a13, p.a23) == pytest.approx((25.0, 50.0, 75.0))


def test_zero_mismatch_and_an_explicit_equal_model_reproduce_the_single_model_run_exactly():
    base = auvctl.simulate(case2())
    model = ", ".join(f"{k}: {v!r}" for k, v in VehicleParams().model_dump().items())
    explicit = auvctl.simulate(case2("plant.mismatch.mass=0.0", "plant.mismatch.damping=0.0", f"model={{{model}}}"))
    assert same_datasets(base, explicit)
    np.testing.assert_allclose(base["disturbance/d1_lumped"], base["disturbance/d1"], atol=1e-12)
    np.testing.assert_allclose(base["disturbance/d2_lumped"], base["disturbance/d2"], atol=1e-12)


def test_mismatch_is_what_the_controller_model_cannot_explain():
    r = auvctl.simulate(case2("plant.mismatch.mass=0.2", "plant.mismatch.damping=-0.3"))
    base = auvctl.simulate(case2())
    assert r.ok and not np.array_equal(r["plant/x"], base["plant/x"])
    gap = np.abs(r["disturbance/d1_lumped"] - r["disturbance/d1"])
    assert gap.max() > 0.1  # the mismatched damping and inertia show up as disturbance
    # the observer estimates the lumped disturbance, not the injected one (after its transient)
    after = r.time > 5.0
    est = r["controller/d1_hat"][after]
    assert np.sqrt(np.mean((est - r["disturbance/d1_lumped"][after]) ** 2)) < np.sqrt(
        np.mean((est - r["disturbance/d1"][after]) ** 2))


def _zero_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    cmd[0] = 0.0
    cmd[1] = 0.0
    for i in range(sig.shape[0]):
        sig[i] = 0.0


ZERO = ControllerSpec(name="test_zero", description="commands nothing (tests)", version="0", gains=SMC.gains,
                      options=SMC.options, states=(), state_units=(), signals=SMC.signals,
                      signal_units=SMC.signal_units, rhs=_zero_rhs, initial_state=SMC.initial_state,
                      shared=SMC.shared)


@pytest.fixture
def zero_controller():
    """ZERO registered for one test only."""
    with temporary(ZERO):
        yield


@pytest.mark.parametrize("method", ["rosenbrock", "rk4"])
def test_a_constant_current_drifts_a_vehicle_without_control_at_its_velocity(method, zero_controller):
    sc = case2("controller.name=test_zero", "controller.gains=null", "controller.options=null",
               "initial_state={x: 1.0, y: 2.0, psi: 0.7}", "disturbances={surge: [], yaw: []}",
               "current={type: constant, speed: 0.3, direction: 2.0}", f"integrator.method={method}", duration=40.0)
    r = auvctl.simulate(sc)
    assert r.ok
    np.testing.assert_allclose(r["plant/x"], 1.0 + 0.3 * math.cos(2.0) * r.time, atol=1e-9)
    np.testing.assert_allclose(r["plant/y"], 2.0 + 0.3 * math.sin(2.0) * r.time, atol=1e-9)
    np.testing.assert_allclose(r["plant/u"], 0.0, atol=1e-12)
    assert r["environment/current_x"] == pytest.approx(0.3 * math.cos(2.0))


def test_gauss_markov_current_is_seeded_bounded_and_starts_where_told():
    spec = CurrentSpec(type="gauss_markov", speed=0.4, direction=1.0, sigma_speed=0.05, speed_max=0.5, seed=3)
    a, b = spec.to_table(500.0), spec.to_table(500.0)
    assert np.array_equal(a, b) and a.shape == (501, 3) and a[-1, 0] == 500.0
    other = spec.model_copy(update={"seed": 4}).to_table(500.0)
    assert not np.array_equal(a, other)
    speed = np.hypot(a[:, 1], a[:, 2])
    assert speed[0] == pytest.approx(0.4) and speed.max() <= 0.5 + 1e-12 and speed.min() >= 0.0
    assert np.std(np.diff(speed)) > 0
    assert current_eval(0.5, a) == pytest.approx(((a[0, 1] + a[1, 1]) / 2, (a[0, 2] + a[1, 2]) / 2))
    assert current_eval(1e6, a) == (a[-1, 1], a[-1, 2])
    r = auvctl.simulate(case2(
        "current={type: gauss_markov, speed: 0.2, direction: 0.5, sigma_speed: 0.02, seed: 1}", duration=10.0))
    r2 = auvctl.simulate(case2(
        "current={type: gauss_markov, speed: 0.2, direction: 0.5, sigma_speed: 0.02, seed: 1}", duration=10.0))
    assert r.ok and same_datasets(r, r2)


def test_plant_section_errors_are_located():
    text = CASE2.read_text() + "plant:\n  vehicle: remuss\n"
    with pytest.raises(ScenarioErrors, match=r"plant.vehicle: unknown vehicle 'remuss'"):
        parse_scenario(text, "x.yaml")
    text = CASE2.read_text() + "plant:\n  params: {M1: 0.3}\n"
    with pytest.raises(ScenarioErrors, match=r"plant.params: the paper vehicle's parameters are the top-level vehicle"):
        parse_scenario(text, "x.yaml")
    text = CASE2.read_text() + "plant:\n  mismatch: {mass: -1.5}\n"
    with pytest.raises(ScenarioErrors, match=r"plant.mismatch.mass: Input should be greater than -1"):
        parse_scenario(text, "x.yaml")
    text = CASE2.read_text() + "current: {type: gauss_markov, speed: 2.0, speed_max: 1.0}\n"
    with pytest.raises(ScenarioErrors, match=r"current: .*exceeds speed_max"):
        parse_scenario(text, "x.yaml")


# ---------------------------------------------------------------------------------------------
# Sampled-data control


def test_sampled_control_at_a_high_rate_converges_to_the_continuous_controller():
    cont = auvctl.simulate(case2())
    fast = auvctl.simulate(case2("sampling.period=1e-4"))
    assert fast.ok and fast.stats["method"] == "sampled" and fast.stats["sampling"]["stable"]
    assert np.max(np.abs(fast["errors/pos_err"] - cont["errors/pos_err"])) < 1e-3  # [m]
    slower = auvctl.simulate(case2("sampling.period=2e-4"))
    gap = lambda r: np.max(np.abs(r["errors/pos_err"] - cont["errors/pos_err"]))  # noqa: E731
    assert gap(fast) < gap(slower)


@pytest.mark.parametrize("period", ["5e-4", "2e-3"])
def test_a_rate_too_low_for_the_observer_is_reported_not_successful(period):
    r = auvctl.simulate(case2(f"sampling.period={period}"))
    assert r.status == "failed" and r.reason in ("unstable_sampling", "nonfinite", "diverged")
    assert "unstable at this sampling" in r.message and not r.stats["sampling"]["stable"]
    assert r.stats["sampling"]["largest_stable_step"] == pytest.approx(3.13e-4, rel=0.01)


def test_substeps_make_a_slow_rate_stable_for_the_observer():
    r = auvctl.simulate(case2("sampling.period=0.002", "sampling.substeps=20", "logging.interval=0.1"))
    assert r.ok and r.stats["sampling"]["step"] == pytest.approx(1e-4)
    # Commands held for 2 ms stay close to continuous control: observed gap 0.25 m (largest errors
    # 14.13 against 13.88 m); the bound, twice that, fails for a diverging observer (which a
    # failed status would already show) and for a hold that loses the track.
    cont = auvctl.simulate(case2())
    gap = np.abs(r["errors/pos_err"] - np.interp(r.time, cont.time, cont["errors/pos_err"]))
    assert gap.max() < 0.5  # [m]


def test_the_commands_are_held_between_samples():
    r = auvctl.simulate(case2("controller.name=smc", "controller.gains=null", "controller.options=null",
                              "sampling.period=0.05", "logging.interval=0.05"))
    assert r.ok
    T = r["plant/T"]  # T' = -c1 T + sat(tau1) with tau1 held: T is smooth, tau1 a staircase
    assert len(np.unique(r["inputs/tau1"])) > 10 and np.all(np.isfinite(T))


def test_sampling_periods_must_divide_the_log_interval_and_the_duration():
    with pytest.raises(ScenarioErrors, match=r"logging.interval: the logging interval 0.05 s is not a whole number"):
        case2("sampling.period=0.03")
    with pytest.raises(ScenarioErrors, match=r"duration: the duration 20.01 s is not a whole number"):
        case2("sampling.period=0.02", "logging.interval=0.02", duration=20.01)


# ---------------------------------------------------------------------------------------------
# The REMUS 100 plant in the closed loop


@pytest.mark.parametrize("name", ["remus_case1", "remus_case2", "remus_current_noise"])
def test_remus_scenarios_run_and_the_observer_sees_the_unmodelled_dynamics(name):
    sc = auvctl.load_scenario(SCENARIOS / f"{name}.yaml", ["duration=30"])
    assert sc.plant.vehicle == "remus100"
    r = auvctl.simulate(sc)
    assert r.ok, r.message
    assert r["errors/pos_err"][-1] < 20.0  # [m]: not lost after 30 s (the start costs up to 12 m on Case 2)
    # the lumped model cannot explain the REMUS (quadratic drag, rudder side force, ...): d1_lumped != d1
    assert np.max(np.abs(r["disturbance/d1_lumped"] - r["disturbance/d1"])) > 0.01
    if name == "remus_current_noise":
        assert np.ptp(r["environment/current_y"]) > 0  # a varying current
        assert 0.3 < np.std(r["measured/x"] - r["plant/x"]) < 0.7  # 0.5 m position noise


def test_remus_mismatch_changes_the_plant_not_the_controller_model():
    from auvctl.engine.loop import ClosedLoop

    a = ClosedLoop(auvctl.load_scenario(SCENARIOS / "remus_case2.yaml"))
    b = ClosedLoop(auvctl.load_scenario(SCENARIOS / "remus_case2.yaml", ["plant.mismatch.mass=0.2"]))
    pa, pb = a.params, b.params
    assert np.array_equal(pa.vp_model, pb.vp_model) and not np.array_equal(pa.vp_plant, pb.vp_plant)
    assert pb.vp_plant[0] == pytest.approx(1.2 * pa.vp_plant[0])  # m


# ---------------------------------------------------------------------------------------------
# Sensors


NOISE = "sensors={position: 0.2, heading: 0.01, heading_bias_walk: 0.002, velocity: 0.02, yaw_rate: 0.005, seed: 5}"


def test_zero_noise_reproduces_the_noiseless_run_and_noise_is_seeded():
    base = auvctl.simulate(case2())
    zero = auvctl.simulate(case2("sensors={position: 0.0, heading: 0.0, velocity: 0.0, seed: 9}"))
    assert same_datasets(base, zero) and np.array_equal(base["measured/psi"], base["plant/psi"])
    a, b = auvctl.simulate(case2(NOISE)), auvctl.simulate(case2(NOISE))
    assert same_datasets(a, b)
    c = auvctl.simulate(case2(NOISE.replace("seed: 5", "seed: 6")))
    assert not np.array_equal(a["measured/x"], c["measured/x"])
    assert not np.array_equal(a["plant/x"], base["plant/x"])  # the controller acts on what it measures
    np.testing.assert_array_equal(a["errors/pos_err"] >= 0, True)


def test_noise_statistics_and_the_heading_bias_walk():
    from auvctl.physics.sensors import SensorSpec, measure

    spec = SensorSpec(position=0.5, heading=0.0, heading_bias_walk=0.01, velocity=0.1, dt=0.1, seed=2)
    table = spec.to_table(10_000.0)
    assert table.shape == (100_001, 7)
    assert np.std(table[:, 1]) == pytest.approx(0.5, rel=0.02) and np.std(table[:, 4]) == pytest.approx(0.1, rel=0.02)
    increments = np.diff(table[:, 3])  # heading: the walk alone (no white noise)
    assert np.std(increments) == pytest.approx(0.01 * math.sqrt(0.1), rel=0.02) and table[0, 3] == 0.0
    xp = np.arange(8.0)
    xm = np.empty(8)
    measure(0.15, xp, table, xm)  # halfway between the rows at 0.1 and 0.2 s
    np.testing.assert_allclose(xm[:6], xp[:6] + 0.5 * (table[1, 1:] + table[2, 1:]))
    assert list(xm[6:]) == [6.0, 7.0]  # the actuator states are not measured with noise
    midway = []  # the interpolated white noise dips to 1/sqrt(2) of its standard deviation (docs/scenario.md)
    for k in range(20_000):
        measure((k + 0.5) * 0.1, np.zeros(8), table, xm)
        midway.append(xm[0])
    assert np.std(midway) == pytest.approx(0.5 / math.sqrt(2.0), rel=0.03)


def test_sampled_control_draws_one_measurement_per_sample():
    r = auvctl.simulate(case2("sampling.period=1e-4", "logging.interval=0.05", NOISE))
    from auvctl.engine.loop import ClosedLoop

    loop = ClosedLoop(case2("sampling.period=1e-4", "logging.interval=0.05", NOISE))
    assert loop.params.noise[1, 0] == pytest.approx(1e-4)
    assert r.ok and np.std(r["measured/x"] - r["plant/x"]) == pytest.approx(0.2, rel=0.1)
