"""Metrics on a synthetic result with hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvctl.analysis.metrics import METRICS, compute_metrics
from auvctl.result import SimulationResult


def synthetic(with_observer: bool = True) -> SimulationResult:
    t = np.arange(0.0, 5.0)  # 0, 1, 2, 3, 4 s
    xe = np.array([3.0, 0.0, 1.0, 0.0, 0.6])
    ye = np.array([4.0, 2.0, 0.0, 0.0, 0.8])
    controller = {"d1_hat": np.array([0.0, 0.0, 1.0, 1.0, 1.0]), "d2_hat": np.zeros(5)} if with_observer else {}
    signals = {
        "errors": {"xe": xe, "ye": ye, "pos_err": np.hypot(xe, ye)},  # 5, 2, 1, 0, 1
        "plant": {"T": np.array([0.0, 1.0, -2.0, 1.0, 0.0]), "tau_r": np.array([1.0, 1.0, 1.0, 1.0, -3.0])},
        "inputs": {"sat_tau1": np.array([1, 0, 0, 0, 0], np.int8), "sat_tau2": np.array([1, 1, 0, 0, 0], np.int8)},
        "guidance": {"gamma_e": np.array([0.5, -0.4, 0.3, -0.2, 0.1])},
        "disturbance": {"d1": np.array([1.0, 1.0, 1.0, 1.0, 3.0]), "d2": np.array([0.0, 0.0, 0.0, 2.0, 0.0])},
        "controller": controller,
    }
    return SimulationResult(t, signals, {}, "synthetic", "", {}, "success")


def test_hand_computed_values():
    m = compute_metrics(synthetic(), transient=2.0)
    assert m["pos_err_max"] == pytest.approx(5.0)
    assert m["pos_err_max_time"] == 0.0
    assert m["pos_err_rms"] == pytest.approx(math.sqrt((25 + 4 + 1 + 0 + 1) / 5))
    assert m["pos_err_mean"] == pytest.approx(9 / 5)
    assert m["pos_err_max_after"] == pytest.approx(1.0)  # samples t = 2, 3, 4: 1, 0, 1
    assert m["pos_err_rms_after"] == pytest.approx(math.sqrt(2 / 3))
    assert m["pos_err_mean_after"] == pytest.approx(2 / 3)
    assert m["pos_err_final"] == pytest.approx(1.0)
    assert m["T_max_abs"] == 2.0
    assert m["tau_r_max_abs"] == 3.0
    # trapezoid of T^2 = 0, 1, 4, 1, 0 with dt = 1: 0.5 + 2.5 + 2.5 + 0.5
    assert m["effort_T"] == pytest.approx(6.0)
    # tau_r^2 = 1, 1, 1, 1, 9: 1 + 1 + 1 + 5
    assert m["effort_tau_r"] == pytest.approx(8.0)
    assert m["sat_frac_T"] == pytest.approx(0.2)
    assert m["sat_frac_tau_r"] == pytest.approx(0.4)
    assert m["gamma_e_max_after"] == pytest.approx(0.3)
    # d1^ - d1 after t >= 2: 0, 0, -2 -> rms sqrt(4/3); d2^ - d2: 0, -2, 0 -> sqrt(4/3)
    assert m["d1_est_rms_after"] == pytest.approx(math.sqrt(4 / 3))
    assert m["d2_est_rms_after"] == pytest.approx(math.sqrt(4 / 3))


def test_estimate_metrics_do_not_apply_without_an_observer():
    m = compute_metrics(synthetic(with_observer=False))
    assert m["d1_est_rms_after"] is None and m["d2_est_rms_after"] is None


def test_transient_longer_than_the_run_gives_none_not_an_error():
    m = compute_metrics(synthetic(), transient=100.0)
    assert m["pos_err_max_after"] is None and m["pos_err_rms_after"] is None
    assert m["pos_err_max"] == pytest.approx(5.0)


def test_every_metric_has_unit_definition_and_direction():
    for name, m in METRICS.items():
        assert m.name == name
        assert m.unit
        assert m.definition and m.definition.endswith(".")
        assert m.lower_is_better in (True, False, None)
