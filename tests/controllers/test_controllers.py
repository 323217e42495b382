"""Every built-in controller closes the loop; no_neso differs from neso_backstepping only by the estimates."""

from __future__ import annotations

import numpy as np
import pytest

import auvctl
from auvctl.analysis.metrics import compute_metrics
from auvctl.engine.closed_loop import N_PLANT
from auvctl.engine.loop import ClosedLoop
from tests.paths import SCENARIOS

# Case 2's first 90 s: the initial offset, and the velocity jump at t = 50 s.
SHORT = ["duration=90"]


@pytest.fixture(scope="module")
def short():
    return auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", SHORT)


# Largest and final position error [m] on this window. The two backstepping maxima (at t = 24.45 and
# 25.95 s, inside the window) are the independent reference values of Case 2 (reconstruction
# reference table; see tests/simulation/test_simulation.py); the SMC's and the final errors are this implementation's
# observed values, to 0.2 % like the reference values.
CLOSES = {"neso_backstepping": (14.03, 0.2749), "no_neso": (14.37, 0.8558), "smc": (7.852, 0.6306)}


@pytest.mark.parametrize("name", ["neso_backstepping", "no_neso", "smc"])
def test_closes_the_loop(short, name):
    """Each controller recovers the initial 2.83 m offset and the t = 50 s velocity jump."""
    r = auvctl.simulate(short.with_controller(name))
    assert r.ok, r.message
    m = compute_metrics(r)
    e_max, e_final = CLOSES[name]
    assert m["pos_err_max"] == pytest.approx(e_max, rel=2e-3)
    assert m["pos_err_final"] == pytest.approx(e_final, rel=2e-3)  # converged back after the t = 50 s turn
    assert m["sat_frac_T"] < 0.5 and m["sat_frac_tau_r"] < 0.5  # not pinned at a limit
    assert m["gamma_e_max_after"] < np.pi / 2


def test_no_neso_law_is_the_neso_law_with_zero_estimates():
    """Same gains, same filters, same compensators: with d1^ = d2^ = 0 the right-hand sides agree exactly."""
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml")
    neso = ClosedLoop(sc)
    plain = ClosedLoop(sc.with_controller("no_neso"))
    n_neso = len(neso.spec.states) - len(plain.spec.states)
    assert neso.spec.states[n_neso:] == plain.spec.states
    rng = np.random.default_rng(3)
    for _ in range(50):
        X = neso.initial_state() + rng.normal(scale=0.5, size=neso.n_states)
        X[N_PLANT + 1] = X[N_PLANT + 3] = 0.0  # d1^ = d2^ = 0
        t = float(rng.uniform(0.0, sc.t_end))
        k = neso.trajectory.piece_index(t)
        X_plain = np.concatenate([X[:N_PLANT], X[N_PLANT + n_neso:]])
        dX = neso.rhs(t, X, k)
        dX_plain = plain.rhs(t, X_plain, k)
        np.testing.assert_array_equal(dX[:N_PLANT], dX_plain[:N_PLANT])
        np.testing.assert_array_equal(dX[N_PLANT + n_neso:], dX_plain[N_PLANT:])


def test_no_neso_tracks_like_neso_backstepping_without_disturbances():
    """No disturbance: the estimates stay below 1e-5, and on the same fixed steps the two runs coincide.

    (An adaptive method would choose different steps for the stiffer NESO loop, and the runs would
    differ by its error tolerance instead, ~mm over a minute.)
    """
    sc = auvctl.load_scenario(
        SCENARIOS / "paper_case2.yaml", ["duration=5", "disturbances={}", "integrator.method=rk4"]
    )
    neso = auvctl.simulate(sc)
    plain = auvctl.simulate(sc.with_controller("no_neso"))
    assert np.max(np.abs(neso["controller/d1_hat"])) < 1e-5  # [N]; the observer's start-up transient
    np.testing.assert_allclose(neso["errors/pos_err"], plain["errors/pos_err"], atol=1e-7)
    for state in ("alpha1c", "alpha2c", "alpha3c", "xi1", "xi3", "xi5"):
        np.testing.assert_allclose(neso[f"controller/{state}"], plain[f"controller/{state}"], atol=1e-6)
    assert "d1_hat" not in plain.signals["controller"]


def test_no_neso_differs_under_disturbances():
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", ["duration=60"])
    neso = compute_metrics(auvctl.simulate(sc))
    plain = compute_metrics(auvctl.simulate(sc.with_controller("no_neso")))
    assert abs(neso["pos_err_final"] - plain["pos_err_final"]) > 0.1
