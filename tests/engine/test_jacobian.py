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
from auvctl.physics.lumped import PLANT_STATES
from auvctl.vehicles import get_vehicle, list_vehicles
from auvctl.vehicles.check import VehicleCheckError, check_vehicle
from tests.paths import ROOT, SCENARIOS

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
    # the REMUS's own scenarios: current and noise on Prestero's; Fossen's (strip sum, fading, speed-limited thrust)
    "remus current and noise": (SCENARIOS / "remus_current_noise.yaml", []),
    "fossen's remus": (ROOT / "auvctl" / "suites" / "auv-track-v1" / "scenarios" / "AUVT1-remus-circle-mismatch.yaml",
                       []),
}
VEHICLE_OF = {"remus current and noise": "remus100", "fossen's remus": "remus100"}  # the others: any vehicle
# Variants that change only the controller's own partials (its law's options): the chain through the plant is the
# same code on every vehicle, so they run on the paper vehicle alone (CI's time).
CONTROLLER_ONLY = {"implicit_d_term", "beta_dot_in_rs", "no m1 scaling"}


STEPS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)  # relative steps of the reference differences (central_jacobians)


def central_jacobians(loop: ClosedLoop, t: float, x: np.ndarray, k: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The closed loop's Jacobian by central differences at steps h and h/2, Richardson-extrapolated (error
    O(h^4)), for each relative step h of ``STEPS``, with each entry's rounding scale. No one step serves every
    entry on the run's own states: the observer's tanh (slope g kth = 4000) curves within 1e-4 m of a position
    (at 200 m it wants a step of 1e-8 of it), while the command filters' rates cancel terms of hundreds, so their
    rounding swamps steps below 1e-5 there; and where the observer has converged (x^11 - u_e ~ 1e-10 on the REMUS),
    d^1' = -g k12 tanh(g kth (x^11 - u_e)) amplifies the rounding of u_e by g k12 g kth = 3.2e7, so that its slope
    over v (~1e-2 m/s there) is off by 2e-6 even at a step of 1e-5 m/s: hence the largest step, 1e-2 relative."""
    n = loop.n_states
    out = []
    for rel in STEPS:
        J, scale = np.zeros((n, n)), np.zeros((n, n))
        for j in range(n):
            h = rel * max(abs(x[j]), 1e-2)
            d = []
            for step in (h, h / 2.0):
                up, down = x.copy(), x.copy()
                up[j] += step
                down[j] -= step
                fu, fd = loop.rhs(t, up, k), loop.rhs(t, down, k)
                d.append((fu - fd) / (2.0 * step))
                scale[:, j] = np.maximum(scale[:, j], (np.abs(fu) + np.abs(fd)) / step)
            J[:, j] = (4.0 * d[1] - d[0]) / 3.0
        out.append((J, scale))
    return out


def analytic_jacobian(loop: ClosedLoop, t: float, x: np.ndarray, k: int) -> np.ndarray:
    """``closed_loop_jacobian`` (pure Python) at (t, x) on piece k, after the closed loop there (its contract)."""
    J = np.full((loop.n_states, loop.n_states), np.nan)
    loop.rhs(t, x, k)
    bind(closed_loop_jacobian, loop.bindings, compiled=False)(t, x.copy(), k, loop.params, loop.work, J,
                                                              loop.jacobian_work)
    return J


def test_the_paper_vehicles_controllers_give_their_jacobians():
    assert {("neso_backstepping", "paper"), ("no_neso", "paper")} <= set(ANALYTIC)


def visited_states(loop: ClosedLoop, rng: np.random.Generator) -> list[tuple[float, np.ndarray, int]]:
    """(t, state, piece) at samples of the run itself (compiled): 4 at random and, where the run has them, 2 with each
    command inside its limit (far from the run, the random states below saturate nearly always)."""
    sc = loop.scenario.model_copy(update={"integrator": loop.scenario.integrator.model_copy(update={"compiled": True})})
    r = auvctl.simulate(sc)
    assert r.ok
    X = np.column_stack([r.signals["plant" if name in r.signals["plant"] else "controller"][name]
                         for name in loop.state_names])
    picks = list(rng.integers(1, len(r.time), 4))
    for command, limit in (("tau1", sc.actuator.tau1_max), ("tau2", sc.actuator.tau2_max)):
        inside = np.flatnonzero(np.abs(r[f"inputs/{command}"]) <= limit)
        picks += list(rng.choice(inside[inside > 0], min(2, len(inside)), replace=False)) if len(inside) else []
    return [(float(r.time[i]), X[i].copy(), loop.trajectory.piece_index(float(r.time[i]))) for i in picks]


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize(("controller", "vehicle"), ANALYTIC)
def test_the_jacobian_by_hand_is_the_closed_loops_at_random_and_visited_states(controller, vehicle, variant):
    path, overrides = VARIANTS[variant]
    if VEHICLE_OF.get(variant, vehicle) != vehicle:
        pytest.skip(f"the {variant} scenario is for {VEHICLE_OF[variant]}")
    if variant in CONTROLLER_ONLY and vehicle != "paper":
        pytest.skip(f"{variant} changes the controller's partials alone: checked on the paper vehicle")
    options = get_controller(controller).options.model_fields
    if any(o.startswith("controller.options.") and o.split(".")[2].split("=")[0] not in options for o in overrides):
        pytest.skip(f"{controller} has no such option")
    sc = auvctl.load_scenario(path, [f"controller.name={controller}", f"plant.vehicle={vehicle}",
                                     "integrator.compiled=false", *overrides])
    loop = ClosedLoop(sc)
    rng = np.random.default_rng(2027)
    x0 = loop.initial_state()
    n_pieces = len(loop.trajectory.breakpoints) - 1
    states = []
    for trial in range(16):
        scale = 0.3 if trial < 8 else 10.0  # far states saturate the commands (eqs. 19-23) and floor u, u_d
        x = x0 + rng.normal(0.0, scale, loop.n_states) * (1.0 + np.abs(x0))
        states.append((float(rng.uniform(0.0, loop.t_end)), x, int(rng.integers(0, max(n_pieces, 1)))))
    states += visited_states(loop, rng)
    limits = (sc.actuator.tau1_max, sc.actuator.tau2_max)
    saturated, inside = np.zeros(2, int), np.zeros(2, int)
    for t, x, k in states:
        references = central_jacobians(loop, t, x, k)
        J = analytic_jacobian(loop, t, x, k)
        over = np.abs(loop.work.cmd) > limits
        saturated += over
        inside += ~over
        # an entry is right where the differences agree with it at one step at least (truncation, rounding)
        bad = np.all([np.abs(J - J_fd) > 1e-6 * (1.0 + np.abs(J_fd)) + 1e-12 * err for J_fd, err in references],
                     axis=0)
        J_fd = references[1][0]
        assert not bad.any(), [(loop.state_names[i], loop.state_names[j], J[i, j], J_fd[i, j])
                               for i, j in np.argwhere(bad)][:8]
    assert saturated.all() and inside.all(), (saturated, inside)  # both sides of both saturations were met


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


@pytest.mark.parametrize("by_hand", [True, False])
def test_check_controller_refuses_reads_that_leave_out_what_its_rhs_reads(by_hand):
    """The engine differences and factorises the closed loop's Jacobian on the declared reads: one left out is
    named with its partial, whether the spec gives a Jacobian by hand or not."""
    spec = get_controller("neso_backstepping")
    assert spec.reads is not None and "u" in spec.reads["tau1"]
    reads = {**spec.reads, "tau1": tuple(name for name in spec.reads["tau1"] if name != "u")}
    narrow = dataclasses.replace(spec, reads=reads, jacobian=spec.jacobian if by_hand else None)
    with pytest.raises(ControllerCheckError, match=r"reads leaves out .* d tau1/d u = \S+ \(differenced\)"):
        check_controller(narrow, compiled=False)


def test_check_vehicle_refuses_reads_that_leave_out_what_its_rhs_reads():
    vehicle = get_vehicle("paper")
    assert vehicle.reads is not None and "tau_r" in vehicle.reads["r"]
    reads = {**vehicle.reads, "r": tuple(name for name in vehicle.reads["r"] if name != "tau_r")}
    with pytest.raises(VehicleCheckError, match=r"reads leaves out .* d r/d tau_r = \S+ \(differenced\)"):
        check_vehicle(dataclasses.replace(vehicle, reads=reads))
    for name in list_vehicles():
        check_vehicle(get_vehicle(name.name))
    for spec in list_controllers():
        check_controller(spec, compiled=False)


def test_check_controller_refuses_a_jacobian_entry_its_reads_leave_out():
    """A partial by hand outside the declared reads, too small for the comparison with differences (1e-9 against
    their 0), is named too: the step's LU would drop it."""
    spec = get_controller("neso_backstepping")
    assert spec.reads is not None and "alpha3c" not in spec.reads["tau1"]
    column = len(PLANT_STATES) + spec.states.index("alpha3c")

    def stray(t, xp, ref, vp, ap, gp, kp, xc, sig, jc, dsig):
        spec.jacobian(t, xp, ref, vp, ap, gp, kp, xc, sig, jc, dsig)
        jc[0, column] = 1e-9  # d tau1/d alpha3c

    with pytest.raises(ControllerCheckError, match=r"reads leaves out .* d tau1/d alpha3c = 1e-09 \(by hand\)"):
        check_controller(dataclasses.replace(spec, jacobian=stray), compiled=False)
