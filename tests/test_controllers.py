"""Every built-in controller closes the loop; no_neso differs from neso_backstepping only by the estimates."""

from __future__ import annotations

import numpy as np
import pytest

import auvctl

from conftest import SCENARIOS

# Case 2's first 90 s: the initial offset, and the velocity jump at t = 50 s.
SHORT = ["duration=90"]


@pytest.fixture(scope="module")
def short():
    return auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", SHORT)


@pytest.mark.parametrize("name", ["neso_backstepping", "no_neso", "smc"])
def test_closes_the_loop(short, name):
    """Observed on this window: final error 0.27-0.86 m, max 7.9-14.4 m (during the first straight line)."""
    r = auvctl.simulate(short.with_controller(name))
    assert r.ok, r.message
    m = r.metrics()
    assert m["pos_err_max"] < 20.0
    assert m["pos_err_final"] < 2.0  # converged back after the t = 50 s turn
    assert m["sat_frac_T"] < 0.5 and m["sat_frac_tau_r"] < 0.5  # not pinned at a limit
    assert m["gamma_e_max_after"] < np.pi / 2


def test_no_neso_is_neso_backstepping_without_the_estimates(tmp_path):
    """Without disturbances the observer estimates stay ~0, so the two controllers must coincide."""
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", ["duration=60", "disturbances={}"])
    neso = auvctl.simulate(sc)
    plain = auvctl.simulate(sc.with_controller("no_neso"))
    assert np.max(np.abs(neso["controller/d1_hat"])) < 1e-6
    assert np.max(np.abs(neso["errors/pos_err"] - plain["errors/pos_err"])) < 1e-4
    for state in ("alpha1c", "alpha2c", "alpha3c", "xi1", "xi3", "xi5"):
        np.testing.assert_allclose(neso[f"controller/{state}"], plain[f"controller/{state}"], atol=1e-4)
    assert "d1_hat" not in plain.signals["controller"]


def test_no_neso_differs_under_disturbances():
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", ["duration=60"])
    neso = auvctl.simulate(sc).metrics()
    plain = auvctl.simulate(sc.with_controller("no_neso")).metrics()
    assert abs(neso["pos_err_final"] - plain["pos_err_final"]) > 0.1
