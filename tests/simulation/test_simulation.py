"""The closed loop against the independent reference values, bounds, integrator agreement and failures.

Reference values (independent reconstruction, reference values table, Cases 1 and 2; copied below)
come from an independent implementation of the same reconstruction, integrated with RK4 at
h = 2.5e-4 s and sampled every 0.05 s. With the same
equations an implementation should agree to well under 1 %; the tolerances below are 0.2 % on
errors and inputs and one log sample (0.05 s) on the time of the largest error; this
implementation agrees to about four significant figures.
"""

from __future__ import annotations

import numpy as np
import pytest

import auvctl
from auvctl.analysis.metrics import compute_metrics
from tests.conftest import run_cached
from tests.paths import SCENARIOS

NO_NESO = ("controller.name=no_neso", "controller.gains={}", "controller.options={}")

# case, overrides, max error [m], time of max [s], RMS after 20 s [m], max after 200 s [m], max |T| [N],
# max |tau_r| [N m]
REFERENCE = [
    ("paper_case1", (), 8.017, 20.9, 1.960, 0.00105, 22.55, 0.935),
    ("paper_case1", NO_NESO, 8.210, 22.15, 2.187, 0.257, 22.23, 0.943),
    ("paper_case2", (), 14.03, 24.45, 5.683, 10.81, 34.27, 4.864),
    ("paper_case2", NO_NESO, 14.37, 25.95, 6.044, 10.64, 33.88, 4.798),
]


def _row_id(row):
    return f"{row[0]}-{'no_neso' if row[1] else 'neso_backstepping'}"


@pytest.mark.parametrize("row", REFERENCE, ids=_row_id)
def test_matches_reference_values(row):
    name, overrides, e_max, t_max, rms20, max200, T_max, tau_max = row
    r = run_cached(name, *overrides)
    assert r.ok, r.message
    m = compute_metrics(r, transient=20.0)
    rel = 2e-3  # the printed reference values have 3-4 significant figures
    assert m["pos_err_max"] == pytest.approx(e_max, rel=rel)
    assert m["pos_err_max_time"] == pytest.approx(t_max, abs=0.051)
    assert m["pos_err_rms_after"] == pytest.approx(rms20, rel=rel)
    e200 = r["errors/pos_err"][r.time >= 200.0].max()
    assert e200 == pytest.approx(max200, rel=0.01)  # 0.00105 is printed with 3 figures
    assert m["T_max_abs"] == pytest.approx(T_max, rel=rel)
    assert m["tau_r_max_abs"] == pytest.approx(tau_max, rel=rel)


def test_observer_tracks_case1_disturbances():
    """Reference: RMS(d1^ - d1) ~ 5e-6 N and RMS(d2^ - d2) ~ 1e-6 N m after 20 s, against RMS(d) 0.84, 0.24."""
    r = run_cached("paper_case1")
    m = compute_metrics(r)
    assert m["d1_est_rms_after"] < 2e-5
    assert m["d2_est_rms_after"] < 5e-6
    after = r.time >= 20
    assert np.sqrt(np.mean(r["disturbance/d1"][after] ** 2)) == pytest.approx(0.84, abs=0.01)
    assert np.sqrt(np.mean(r["disturbance/d2"][after] ** 2)) == pytest.approx(0.24, abs=0.01)


def test_case1_error_after_200s_is_small_and_bounded():
    """Observed: max 0.00105 m after 200 s (NESO). The bound, 0.01 m, leaves room for integrator
    tolerances but fails for any real loss of tracking: the no-NESO variant stays near 0.26 m."""
    r = run_cached("paper_case1")
    e = r["errors/pos_err"][r.time >= 200.0]
    assert np.all(np.isfinite(e))
    assert e.max() < 0.01
    assert r["errors/pos_err"][-1] < 0.01


def test_neso_tracks_better_than_no_neso_in_case1():
    neso = compute_metrics(run_cached("paper_case1"))
    plain = compute_metrics(run_cached("paper_case1", *NO_NESO))
    assert neso["pos_err_rms_after"] < plain["pos_err_rms_after"]
    assert neso["pos_err_max_after"] <= plain["pos_err_max_after"]


def test_integrator_restarts_at_every_join():
    r = run_cached("paper_case2")
    assert r.stats["n_segments"] == 6  # joins at 50, 100, 200, 250, 300 s


PAPER_METRICS = ("pos_err_max", "pos_err_rms", "pos_err_mean", "pos_err_max_after", "pos_err_rms_after",
                 "pos_err_mean_after", "pos_err_final")


@pytest.mark.slow
@pytest.mark.parametrize("method", ["rosenbrock", "radau"])
def test_fine_step_rk4_agrees_with_the_adaptive_methods_within_1mm(method):
    """Case 2 (velocity jumps at four joins): compiled RK4 at h = 2.5e-4 s against each adaptive method.

    (At h = 5e-4 s, near RK4's stability limit of ~6.5e-4 s, RK4's own error reaches ~1 mm at the end
    of the run: pos_err_final 2.61170 m against 2.61072 m from every finer computation.)
    """
    adaptive = auvctl.simulate(auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", [f"integrator.method={method}"]))
    fine = auvctl.simulate(
        auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", ["integrator.method=rk4", "integrator.step=2.5e-4"])
    )
    assert fine.ok and adaptive.ok
    m_fine, m_ad = compute_metrics(fine), compute_metrics(adaptive)
    for name in PAPER_METRICS:
        assert abs(m_fine[name] - m_ad[name]) < 1e-3, name
    assert np.max(np.abs(fine["errors/pos_err"] - adaptive["errors/pos_err"])) < 1e-3
    assert m_fine["T_max_abs"] == pytest.approx(m_ad["T_max_abs"], abs=1e-2)
    assert m_fine["tau_r_max_abs"] == pytest.approx(m_ad["tau_r_max_abs"], abs=1e-3)


def test_divergent_run_is_reported_failed_with_partial_data():
    sc = auvctl.load_scenario(
        SCENARIOS / "paper_case2.yaml", ["integrator.method=rk4", "integrator.step=2e-3", "duration=5"]
    )
    r = auvctl.simulate(sc)
    assert r.status == "failed" and r.reason == "diverged"  # beyond limits.max_state before it overflows
    assert 0 < r.failure_time < 5
    assert "diverged" in r.message and "6.5e-4" in r.message
    assert len(r.time) > 0 and r.time[-1] <= r.failure_time
    for key in r.names():
        assert np.all(np.isfinite(r[key])), key


def test_printed_case2_runs_with_its_jumps():
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2_printed.yaml", ["duration=120"])
    r = auvctl.simulate(sc)
    assert r.ok
    e = r["errors/pos_err"]
    assert e[(r.time > 100.0) & (r.time < 100.2)].max() > 90.0  # the 100 m jump at t = 100 s


def test_progress_is_reported():
    seen = []
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", ["duration=10"])
    auvctl.simulate(sc, progress=seen.append)
    assert seen and seen[-1] == pytest.approx(10.0) and all(np.diff(seen) >= 0)


def test_the_scenario_yaml_is_made_where_first_read_and_travels_made(monkeypatch):
    """``simulate`` defers its result's scenario YAML (a batch's or a tune's run never reads it): the text is not
    made until read, is then the scenario's own ``to_yaml``, loads back to the scenario, is made once, and a
    result pickled (as a kept result travels from a worker) or copied carries it."""
    import copy
    import functools
    import pickle

    from auvctl.config.scenario import Scenario

    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", ["duration=1"])
    made = []
    original = Scenario.to_yaml

    @functools.wraps(original)
    def to_yaml(self):
        made.append(self.name)
        return original(self)

    monkeypatch.setattr(Scenario, "to_yaml", to_yaml)
    result = auvctl.simulate(sc)
    assert made == []  # simulated, not yet read
    expected = original(sc)
    for other in (pickle.loads(pickle.dumps(result)), copy.deepcopy(result)):
        assert other.scenario_yaml == expected
    assert result.scenario_yaml == expected and auvctl.parse_scenario(result.scenario_yaml) == sc
    count = len(made)
    assert result.scenario_yaml is result.scenario_yaml and len(made) == count  # made once, then kept
