"""The closed loop's Jacobian by hand (``auvctl.engine.closed_loop.closed_loop_jacobian``, from the controllers'
and vehicles' ``jacobian``): the oracle is a central-difference Jacobian of the closed loop itself, at random
states of every pair that gives one, with every option that changes the law, measurement noise, the paper's
model-uncertainty disturbances, saturated commands and every trajectory piece; and the integrator using it
steps as it does on the differenced one."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import auvctl
from auvctl.controllers import get_controller, list_controllers
from auvctl.controllers.check import ControllerCheckError, check_controller
from auvctl.engine.bind import bind
from auvctl.engine.closed_loop import closed_loop_jacobian
from auvctl.engine.loop import ClosedLoop
from auvctl.vehicles import get_vehicle, list_vehicles
from auvctl.vehicles.check import VehicleCheckError, check_vehicle
from tests.paths import SCENARIOS

CASE1, CASE2 = SCENARIOS / "paper_case1.yaml", SCENARIOS / "paper_case2.yaml"
ANALYTIC = [(c.name, v.name) for c in list_controllers() for v in list_vehicles()
            if c.jacobian is not None and v.jacobian is not None]
VARIANTS = {  # scenario, overrides: each changes a term of the law, the observer or the plant's inputs
    "case2": (CASE2, []),
    "case1 (model uncertainty)": (CASE1, []),
    "implicit_d_term": (CASE2, ["controller.options.implicit_d_term=true"]),
    "beta_dot_in_rs": (CASE2, ["controller.options.beta_dot_in_rs=true"]),
    "no m1 scaling": (CASE2, ["controller.options.neso1_m1_scaling=false"]),
    "sensor noise": (CASE2, ["sensors.position=0.5", "sensors.heading=0.05", "sensors.velocity=0.05",
                             "sensors.yaw_rate=0.01"]),
}


def central_jacobian(loop: ClosedLoop, t: float, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The closed loop's Jacobian by central differences, and each entry's error scale (the step's effect)."""
    n = loop.n_states
    J, scale = np.zeros((n, n)), np.zeros((n, n))
    for j in range(n):
        h = 1e-6 * max(abs(x[j]), 1e-2)
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        fu, fd = loop.rhs(t, up, k), loop.rhs(t, down, k)
        J[:, j] = (fu - fd) / (2.0 * h)
        scale[:, j] = (np.abs(fu) + np.abs(fd)) / h
    return J, scale


def analytic_jacobian(loop: ClosedLoop, t: float, x: np.ndarray, k: int) -> np.ndarray:
    """``closed_loop_jacobian`` (pure Python) at (t, x) on piece k, after the closed loop there (its contract)."""
    J = np.full((loop.n_states, loop.n_states), np.nan)
    loop.rhs(t, x, k)
    bind(closed_loop_jacobian, loop.bindings, compiled=False)(t, x.copy(), k, loop.params, loop.work, J,
                                                              loop.jacobian_work)
    return J


def test_the_paper_vehicles_controllers_give_their_jacobians():
    assert {("neso_backstepping", "paper"), ("no_neso", "paper")} <= set(ANALYTIC)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize(("controller", "vehicle"), ANALYTIC)
def test_the_jacobian_by_hand_is_the_closed_loops_at_random_states(controller, vehicle, variant):
    path, overrides = VARIANTS[variant]
    options = get_controller(controller).options.model_fields
    if any(o.startswith("controller.options.") and o.split(".")[2].split("=")[0] not in options for o in overrides):
        pytest.skip(f"{controller} has no such option")
    sc = auvctl.load_scenario(path, [f"controller.name={controller}", f"plant.vehicle={vehicle}",
                                     "integrator.compiled=false", *overrides])
    loop = ClosedLoop(sc)
    rng = np.random.default_rng(2027)
    x0 = loop.initial_state()
    n_pieces = len(loop.trajectory.breakpoints) - 1
    saturated = 0
    for trial in range(16):
        scale = 0.3 if trial < 8 else 10.0  # far states saturate the commands (eqs. 19-23) and floor u, u_d
        x = x0 + rng.normal(0.0, scale, loop.n_states) * (1.0 + np.abs(x0))
        t = float(rng.uniform(0.0, loop.t_end))
        k = int(rng.integers(0, max(n_pieces, 1)))
        J_fd, err = central_jacobian(loop, t, x, k)
        J = analytic_jacobian(loop, t, x, k)
        saturated += abs(loop.work.cmd[0]) > sc.actuator.tau1_max or abs(loop.work.cmd[1]) > sc.actuator.tau2_max
        bad = np.abs(J - J_fd) > 1e-6 * (1.0 + np.abs(J_fd)) + 1e-12 * err  # truncation, rounding
        assert not bad.any(), [(loop.state_names[i], loop.state_names[j], J[i, j], J_fd[i, j])
                               for i, j in np.argwhere(bad)][:8]
    assert saturated > 0  # the saturated branches were met


@pytest.mark.parametrize(("path", "overrides"), [(CASE2, []), (CASE1, ["sensors.position=0.2"])])
def test_rosenbrock_on_the_jacobian_by_hand_steps_as_on_the_differenced_one(path, overrides):
    """A W-method is of its order for any Jacobian; with the exact one it takes the same steps (to a few per
    mille) and lands within its tolerance of the differenced run: the two routes check each other."""
    runs = {}
    for how in ("auto", "finite_difference"):
        sc = auvctl.load_scenario(path, [f"integrator.jacobian={how}", *overrides])
        runs[how] = auvctl.simulate(sc)
        assert runs[how].ok
    auto, fd = runs["auto"], runs["finite_difference"]
    assert auto.stats["n_rhs"] < 0.4 * fd.stats["n_rhs"]  # 1 evaluation a Jacobian (f_t), not one per column group
    assert abs(auto.stats["n_steps"] - fd.stats["n_steps"]) <= 0.01 * fd.stats["n_steps"]
    np.testing.assert_allclose(auto["errors/pos_err"], fd["errors/pos_err"], atol=1e-3)


def test_check_controller_refuses_a_jacobian_that_is_not_its_rhs_partials():
    """A plugin's partials are checked where its spec is (``check_controller``, run at lookup too): one entry
    off is named with both values; the shipped ones pass."""
    spec = get_controller("neso_backstepping")

    def off_by_one(t, xp, ref, vp, ap, gp, kp, xc, sig, jc, dsig):
        spec.jacobian(t, xp, ref, vp, ap, gp, kp, xc, sig, jc, dsig)
        jc[0, 3] += 1.0  # d tau1/d u

    with pytest.raises(ControllerCheckError, match=r"jacobian differs .* d tau1/d u: \S+ by hand, \S+ differenced"):
        check_controller(dataclasses.replace(spec, jacobian=off_by_one), compiled=False)
    for name in ("neso_backstepping", "no_neso"):
        check_controller(get_controller(name), compiled=False)


def test_check_vehicle_refuses_a_jacobian_that_is_not_its_rhs_partials():
    vehicle = get_vehicle("paper")

    def dropped(xp, tau1, tau2, d1, d2, vp, ap, jp):
        vehicle.jacobian(xp, tau1, tau2, d1, d2, vp, ap, jp)
        jp[5, 3] = 0.0  # d r'/d u dropped

    with pytest.raises(VehicleCheckError, match=r"d r/d u: \S+ by hand, \S+ differenced"):
        check_vehicle(dataclasses.replace(vehicle, jacobian=dropped))
    check_vehicle(vehicle)
