"""The integrator's default tolerances against the accuracy rule (auvctl.analysis.accuracy): every shipped
scenario, run as shipped, has its paper metrics within the rule's bounds of a converged reference.

The references' metrics are stored in tests/data/accuracy_reference.json, written by the command it
names (bench/accuracy.py, rosenbrock at rtol = 1e-9, atol = 1e-11); one is recomputed here, so the file
cannot drift from the engine unseen. results/accuracy/README.md has the study the defaults come from."""

from __future__ import annotations

import importlib.util

import pytest

import auvctl
from auvctl.analysis.accuracy import AccuracyRule
from auvctl.config.scenario import IntegratorSpec
from auvctl.core import strict_json
from tests.paths import ROOT, SCENARIOS

REFERENCE = strict_json.loads((ROOT / "tests" / "data" / "accuracy_reference.json").read_text())
SHIPPED = sorted(path.stem for path in SCENARIOS.glob("*.yaml"))


def test_every_shipped_scenario_has_a_reference():
    assert sorted(REFERENCE["scenarios"]) == SHIPPED, "rerun the command in tests/data/accuracy_reference.json"


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenario_meets_the_accuracy_rule(name):
    """Each scenario as shipped (its integrator settings: the defaults) within the rule of its reference."""
    result = auvctl.simulate(auvctl.load_scenario(SCENARIOS / f"{name}.yaml"))
    assert result.ok, result.message
    entry = REFERENCE["scenarios"][name]
    errors = AccuracyRule(**entry["rule"]).errors(auvctl.compute_metrics(result), entry["metrics"])
    beyond = {metric: f"{err * 1e3:.3f} mm > {bound * 1e3:.3f} mm" for metric, (err, bound) in errors.items()
              if err > bound}
    assert not beyond, beyond


def test_shipped_scenarios_use_the_default_tolerances():
    """The study chose the defaults; a scenario that sets its own would not be held by it. (A scenario may loosen
    its controller states' tolerances, ``controller_rtol`` and ``controller_atol``: the rule above still holds it,
    as shipped.)"""
    default = IntegratorSpec()
    for name in SHIPPED:
        integ = auvctl.load_scenario(SCENARIOS / f"{name}.yaml").integrator
        assert (integ.method, integ.rtol, integ.atol) == (default.method, default.rtol, default.atol), name


def test_the_references_solve_every_state_to_their_tolerances():
    """bench/accuracy.py runs each reference with ``EVERY_STATE``: a scenario's own looser controller tolerances
    (remus_current_noise sets both to 1e-3) apply to its ladder's rungs, never to its reference."""
    spec = importlib.util.spec_from_file_location("bench_accuracy", ROOT / "bench" / "accuracy.py")
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    shipped = auvctl.load_scenario(SCENARIOS / "remus_current_noise.yaml").integrator
    assert (shipped.controller_rtol, shipped.controller_atol) == (1e-3, 1e-3)
    reference = auvctl.load_scenario(SCENARIOS / "remus_current_noise.yaml", list(bench.EVERY_STATE)).integrator
    assert (reference.controller_rtol, reference.controller_atol) == (None, None)


@pytest.mark.slow
def test_stored_reference_is_the_engines():
    """Case 2 at the reference tolerances reproduces the stored reference metrics (to 1 um)."""
    ref = REFERENCE["reference"]
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml",
                              [f"integrator.rtol={ref['rtol']}", f"integrator.atol={ref['atol']}"])
    metrics = auvctl.compute_metrics(auvctl.simulate(sc))
    for name, value in REFERENCE["scenarios"]["paper_case2"]["metrics"].items():
        assert metrics[name] == pytest.approx(value, abs=1e-6), name


def test_rule_bounds():
    """1 mm, or 1e-4 of a metric over 10 m; 25 % of an estimation error (hand-computed)."""
    rule = AccuracyRule()
    assert rule.bound("pos_err_max", 2.0) == 1e-3 and rule.bound("pos_err_max", -2.0) == 1e-3
    assert rule.bound("pos_err_rms", 250.0) == pytest.approx(2.5e-2)
    assert rule.bound("d1_est_rms_after", 4e-6) == pytest.approx(1e-6)
    ref = dict.fromkeys(rule.metrics, 1.0) | {"d1_est_rms_after": 4e-6, "d2_est_rms_after": 1e-6}
    run = ref | {"pos_err_final": 1.0011}
    assert rule.worst(run, ref) == ("pos_err_final", pytest.approx(1.1e-3), 1e-3)
    assert not rule.holds(run, ref)
    assert rule.holds(ref | {"pos_err_max": 1.0009, "d1_est_rms_after": 4.9e-6}, ref)
    assert not rule.holds(ref | {"d1_est_rms_after": 5.1e-6}, ref)
    no_observer = {k: v for k, v in ref.items() if k not in rule.estimates}
    assert rule.holds(no_observer, no_observer)  # estimates undefined on both sides: not applicable
    with pytest.raises(ValueError, match="pos_err_max"):
        rule.errors(run | {"pos_err_max": None}, ref)
    with pytest.raises(ValueError, match="d1_est_rms_after"):
        rule.errors(run | {"d1_est_rms_after": None}, ref)
