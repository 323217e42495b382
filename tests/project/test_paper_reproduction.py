"""results/paper/reproduce.py: its verdict rules on hand-made numbers, and the whole script in --quick mode."""

from __future__ import annotations

import importlib.util
import json
import sys

import pytest

from tests.paths import ROOT


def _load_script():
    spec = importlib.util.spec_from_file_location("reproduce_paper", ROOT / "results/paper/reproduce.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up here
    spec.loader.exec_module(module)
    return module


reproduce = _load_script()


def _runs(**errors):
    keys = ("pos_err_max", "pos_err_rms_after", "pos_err_max_after", "pos_err_final", "pos_err_max_turns")
    return {name: dict(zip(keys, values, strict=True)) for name, values in errors.items()}


def _verdicts(case1_neso, case2_smc_max, reductions=(0.3,)):
    case1 = {"runs": _runs(neso_backstepping=case1_neso, no_neso=(8.0, 2.0, 1.0, 0.3, 1.0))}
    case2 = {"runs": _runs(neso_backstepping=(10.0, 5.0, 5.0, 1.0, 4.0), smc=(case2_smc_max, 5.0, 5.0, 1.0, 8.0))}
    sweep = {"points": [{"reduction": r} for r in reductions]}
    return reproduce.verdicts(case1, case2, sweep, {})


@pytest.mark.parametrize(
    "case1_neso, verdict",
    [((7.0, 1.0, 0.5, 0.001, 1.0), "supported"),
     ((9.0, 1.0, 0.5, 0.001, 1.0), "partly supported"),
     ((9.0, 3.0, 2.0, 0.5, 1.0), "not supported")],
)
def test_claim1_needs_neso_better_on_every_error_metric(case1_neso, verdict):
    assert _verdicts(case1_neso, 15.0)["claim1"] == verdict


@pytest.mark.parametrize(
    "smc_max, verdict, reduction",
    [(15.0, "supported", 1 / 3),  # 10 m vs 15 m: the paper's 33.3 %
     (11.0, "direction only", 1 / 11),
     (8.0, "not supported", -0.25)],
)
def test_claim2_reads_about_33_percent_as_a_band(smc_max, verdict, reduction):
    v = _verdicts((7.0, 1.0, 0.5, 0.001, 1.0), smc_max)
    assert v["claim2"] == verdict
    assert v["reduction"] == pytest.approx(reduction)
    assert v["turns_reduction"] == pytest.approx(0.5)  # 4 m vs 8 m from the turns on


def test_sweep_counts_wins_and_band():
    v = _verdicts((7.0, 1.0, 0.5, 0.001, 1.0), 15.0, reductions=(-0.5, 0.1, 0.3, 0.4, None))
    assert (v["sweep_points"], v["sweep_neso_wins"], v["sweep_in_band"]) == (4, 3, 2)
    assert v["sweep_reduction_range"] == (-0.5, 0.4)


@pytest.mark.parametrize(
    "baseline, verdict, better_on",
    [((9.0, 3.0, 9.0, 1.0), "supported", 8),  # NESO below los_pid on every error metric of both cases
     ((9.0, 0.5, 9.0, 1.0), "partly supported", 6),  # los_pid's RMS after the transient is the smaller
     ((5.0, 0.5, 4.0, 0.001), "not supported", 0)],
)
def test_baseline_verdict_counts_every_error_metric_of_both_cases(baseline, verdict, better_on):
    neso = (8.0, 1.0, 8.0, 0.5)
    case = {"runs": {"neso_backstepping": dict(zip(reproduce.ERROR_METRICS, neso, strict=True)),
                     reproduce.BASELINE: dict(zip(reproduce.ERROR_METRICS, baseline, strict=True))}}
    v = reproduce.baseline_verdict(case, case)
    assert (v["claim"], len(v["neso_better_on"]), len(v["compared"])) == (verdict, better_on, 8)


@pytest.mark.slow
def test_quick_reproduction_writes_every_result(tmp_path):
    """The whole study, shortened: tables, sweep, printed variants, figures and a README from the numbers."""
    assert reproduce.main(["--quick", "--out", str(tmp_path)]) == 0
    for name in ("README.md", "case1_metrics.md", "case1_metrics.csv", "case2_metrics.md", "case2_metrics.csv",
                 "smc_sweep.md", "smc_sweep.csv", "printed_variants.md", "summary.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    for case in ("case1", "case2", "case2_printed"):
        for fig in ("trajectory", "tracking", "disturbances", "inputs"):
            assert (tmp_path / "figures" / f"{case}_{fig}.png").stat().st_size > 10_000
    summary = json.loads((tmp_path / "summary.json").read_text())
    readme = (tmp_path / "README.md").read_text()
    assert "Quick mode" in readme
    for claim in ("claim1", "claim2"):
        assert f"**{summary['verdicts'][claim]}**" in readme
    runs = summary["case2"]["runs"]
    assert {r["status"] for r in runs.values()} == {"success"}
    for controller in ("neso_backstepping", "smc"):
        assert f"{runs[controller]['pos_err_max']:.4g} m" in readme
    assert "| neso_backstepping | success |" in (tmp_path / "case1_metrics.md").read_text()
    assert f"| {reproduce.BASELINE} | success |" in (tmp_path / "case2_metrics.md").read_text()
    assert f"**{summary['verdicts']['baseline']['claim']}**" in readme
