"""Tuning: the objective language, tune-file errors in the project's format, the budget plan, a known
optimum found, penalised failures and constraints, reproducibility, resume, and the overlay."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from auvctl.analysis.plots import plot_convergence
from auvctl.config.overlay import load_overlay, read_overlay, with_params
from auvctl.config.reading import load_scenario
from auvctl.core.errors import AuvctlError, OutputError, ScenarioError, ScenarioErrors
from auvctl.io.study_folder import BEST, HISTORY
from auvctl.studies import batch, tune_spec
from auvctl.studies.batch import simulate_many
from auvctl.studies.objective import ObjectiveUndefined, parse_constraint, parse_objective, shortfall
from auvctl.studies.tune import read_history, run_tune
from auvctl.studies.tune_spec import TuneSpec, de_plan, load_tune, parse_range
from tests.paths import ROOT, SWEEP_DATA

SCENARIOS = ROOT / "scenarios"
KT = "controller.gains.kT"


def case2_spec(**kw) -> TuneSpec:
    """SMC's gains on Case 2 cut to 20 s (a run takes well under 0.1 s)."""
    base = dict(scenarios=["paper_case2.yaml"], controller="smc", params={KT: "0.2:50:log"}, objective="pos_err_rms",
                budget=30, set=["duration=20"])
    return TuneSpec.model_validate({**base, **kw})


# ---------------------------------------------------------------------------------------------
# The objective language


def test_objective_arithmetic_is_evaluated_by_hand_rules():
    obj = parse_objective("pos_err_rms + 0.001*effort_T - -2**2 / (1 + abs(-pos_err_max)) "
                          "+ min(pos_err_max, 3, 5) * max(1, pos_err_final) ** 0.5")
    m = {"pos_err_rms": 2.0, "effort_T": 1000.0, "pos_err_max": 4.0, "pos_err_final": 9.0}
    # 2 + 1 - (-(2**2)) / (1 + 4) + 3 * 9 ** 0.5 = 2 + 1 + 0.8 + 9
    assert obj.evaluate(m) == pytest.approx(12.8, rel=1e-15)
    assert obj.metrics == ("pos_err_rms", "effort_T", "pos_err_max", "pos_err_final")
    assert parse_objective("-pos_err_rms / 4").evaluate(m) == -0.5


@pytest.mark.parametrize("text, metrics, fragment", [
    ("pos_err_rms / (pos_err_max - 4)", {"pos_err_rms": 1.0, "pos_err_max": 4.0}, "undefined"),
    ("pos_err_rms", {"pos_err_rms": None}, "pos_err_rms is undefined"),
    ("pos_err_rms", {"pos_err_rms": math.nan}, "pos_err_rms is nan"),
    ("(-pos_err_rms) ** 0.5", {"pos_err_rms": 8.0}, "undefined"),
    ("pos_err_rms * 1e308 * 10", {"pos_err_rms": 1.0}, "not finite"),
    ("10 ** pos_err_rms", {"pos_err_rms": 1000.0}, "undefined"),
])
def test_an_objective_without_a_finite_value_is_undefined(text, metrics, fragment):
    with pytest.raises(ObjectiveUndefined, match=fragment):
        parse_objective(text).evaluate(metrics)


@pytest.mark.parametrize("text, fragment", [
    ("pos_er_rms", "unknown metric 'pos_er_rms'; did you mean 'pos_err_rms'"),
    ("__import__", "unknown metric '__import__'"),
    ("__import__('os').system('true')", "attribute access"),
    ("__import__('os')", "calling '__import__' is not allowed"),
    ("pos_err_rms.real", "attribute access"),
    ("().__class__", "attribute access"),
    ("exp(pos_err_rms)", "calling 'exp' is not allowed"),
    ("(lambda: 1)()", "calling that is not allowed"),
    ("lambda: 1", "a lambda is not allowed"),
    ("pos_err_rms % 2", "'%' is not allowed"),
    ("pos_err_rms // 2", "'//' is not allowed"),
    ("pos_err_rms if pos_err_max else 1", "'if ... else' is not allowed"),
    ("pos_err_rms[0]", "indexing"),
    ("pos_err_rms < 1", "a comparison is not allowed"),
    ("pos_err_rms and pos_err_max", "'and'/'or'"),
    ("+pos_err_rms", "unary plus is not allowed"),
    ("'pos_err_rms'", "is not a number"),
    ("True", "is not a number"),
    ("1j", "is not a number"),
    ("min(pos_err_rms)", "two or more arguments"),
    ("abs(pos_err_rms, 2)", "one argument"),
    ("max(pos_err_rms, key=1)", "no keyword arguments"),
    ("min + 1", "'min' is a function"),
    ("pos_err_rms +", "not a valid expression"),
    ("[pos_err_rms]", "List is not allowed"),
])
def test_forbidden_objectives_are_clear_errors(text, fragment):
    with pytest.raises(AuvctlError, match=fragment.replace("(", r"\(").replace("[", r"\[").replace("+", r"\+")):
        parse_objective(text)


def test_constraints_are_requirements_that_must_hold():
    c = parse_constraint("sat_frac_tau_r<=0.05")
    assert shortfall(c, 0.05) is None and shortfall(c, 0.01) is None
    assert shortfall(c, 0.08) == pytest.approx(0.03)
    assert shortfall(parse_constraint("pos_err_rms<1"), 1.0) == 0.0  # missed, by nothing
    assert shortfall(c, None) == 0.0
    assert shortfall(parse_constraint("T_max_abs >= 2"), 1.5) == pytest.approx(0.5)
    with pytest.raises(AuvctlError, match="unknown metric 'sat_frac_taur'"):
        parse_constraint("sat_frac_taur<=0.05")
    with pytest.raises(AuvctlError, match="a requirement that must hold"):
        parse_constraint("sat_frac_tau_r=<0.05")


# ---------------------------------------------------------------------------------------------
# The tune file and the budget


@pytest.mark.parametrize("text, fragment", [
    ("1:20", None), ("1e-3:2:log", None), ("-5:5", None), ("5:1", "low < high"), ("1:1", "low < high"),
    ("0:1:log", "low > 0"), ("1:2:lin", "is not low:high"), ("1", "is not low:high"), ("a:2", "must be numbers"),
    ("1:inf", "finite"), ("nan:1", "finite"),
])
def test_ranges(text, fragment):
    if fragment is None:
        r = parse_range(text)
        assert r.value(0.0) == r.low and r.value(1.0) == r.high and r.low < r.value(0.5) < r.high
    else:
        with pytest.raises(ValueError, match=fragment):
            parse_range(text, "k")


def test_log_ranges_map_the_unit_interval_geometrically():
    r = parse_range("1:100:log")
    assert r.value(0.5) == pytest.approx(10.0) and parse_range("1:100").value(0.5) == 50.5


def test_the_de_plan_stays_within_the_budget():
    assert de_plan(30, 1) == tune_spec.DEPlan(popsize=3, population=5, maxiter=5)
    assert de_plan(24, 1).evaluations == 20  # four batches of 5; the remaining 4 are not used
    assert de_plan(1000, 3) == tune_spec.DEPlan(popsize=15, population=45, maxiter=21)
    assert de_plan(16, 8).population == 8 and de_plan(16, 8).maxiter == 1
    for budget in range(10, 400, 7):
        for n in (1, 2, 5):
            assert de_plan(budget, n).evaluations <= budget
    with pytest.raises(ValueError, match=r"budget of 9 is too small .* at least 10 .* method: random"):
        de_plan(9, 1)
    with pytest.raises(ValueError, match="at least 16"):
        de_plan(15, 8)


def test_tune_file_errors_are_located(tmp_path):
    path = tmp_path / "t.yaml"
    path.write_text(
        "scenarios: [paper_case2.yaml]\ncontroller: smc\nparams:\n  controller.gains.kT: '5:1'\n"
        "objective: pos_err_rms + foo\nconstraints: [sat_frac_tau_r=<0.05]\nbudget: 0\nsurprise: 1\n")
    with pytest.raises(ScenarioErrors) as exc:
        load_tune(path)
    text = str(exc.value)
    assert f"{path}:4:24: params.controller.gains.kT: '5:1' for 'controller.gains.kT' needs low < high" in text
    assert f"{path}:5:12: objective: unknown metric 'foo'" in text
    assert f"{path}:6:15: constraints.0: constraint 'sat_frac_tau_r=<0.05'" in text
    assert f"{path}:7:9: budget: Input should be greater than or equal to 1" in text
    assert f"{path}:8:1: surprise: unknown key" in text
    path.write_text(f"scenarios: [{SCENARIOS / 'paper_case2.yaml'}]\ncontroller: smc\nparams:\n  {KT}: '1:5'\n"
                    "objective: pos_err_rms\nbudget: 9\n")
    with pytest.raises(ScenarioErrors, match=rf"{path}:6:9: budget: a budget of 9 is too small .* method: random"):
        load_tune(path)
    spec, base_dir = load_tune(path, {"method": "random", "set": ["duration=20"]})
    assert spec.method == "random" and spec.set == ["duration=20"] and base_dir == tmp_path


def test_ranges_are_checked_against_the_training_scenarios(tmp_path):
    path = tmp_path / "t.yaml"
    head = (f"scenarios: [{SCENARIOS / 'paper_case2.yaml'}]\ncontroller: smc\nobjective: pos_err_rms\nbudget: 20\n"
            "params:\n")
    path.write_text(head + "  controller.gains.k1: '1:20:log'\n")
    with pytest.raises(ScenarioErrors, match=rf"{path}:6:24: params.controller.gains.k1: the midpoint .* "
                                             r"controller.gains.k1: unknown key"):
        load_tune(path)
    path.write_text(head + f"  {KT}: '0:5'\n")
    with pytest.raises(ScenarioErrors, match=rf"params.{KT}: the low end 0.0 of '0:5' makes an invalid scenario .*"
                                             "greater than 0"):
        load_tune(path)
    path.write_text(head.replace("smc", "nope") + f"  {KT}: '1:5'\n")
    with pytest.raises(ScenarioError, match=rf"{path}:2:13: controller: cannot run .* 'nope'"):
        load_tune(path)
    path.write_text(head + f"  {KT}: '1:5'\nset: ['{KT}=2']\n")
    with pytest.raises(ScenarioErrors, match="also fixed in set"):
        load_tune(path)


# ---------------------------------------------------------------------------------------------
# Running


def test_tuning_lands_on_the_optimum_of_a_fine_grid(tmp_path):
    base = load_scenario(SCENARIOS / "paper_case2.yaml", ["duration=20"])
    grid = np.geomspace(0.2, 50, 49)
    runs = simulate_many([with_params(base, "smc", [f"{KT}={float(k)!r}"]) for k in grid], workers=2)
    errors = np.array([r.metrics["pos_err_rms"] for r in runs])
    k_best, e_best = float(grid[np.argmin(errors)]), float(errors.min())
    assert 0.5 < k_best < 20  # an interior optimum

    seen = []
    result = run_tune(case2_spec(budget=30), SCENARIOS, tmp_path, workers=2, progress=lambda *a: seen.append(a))
    assert not result.interrupted and 20 <= result.evaluations <= 30 and result.simulated == result.evaluations
    assert result.best_objective <= e_best * 1.001
    assert abs(math.log(result.best_params[KT] / k_best)) < math.log(1.5)
    assert seen[0] == (0, 30, None) and seen[-1] == (result.evaluations, 30, result.best_objective)
    rows = read_history(tmp_path)
    assert rows == result.history and [r.index for r in rows] == list(range(len(rows)))
    assert not any(r.penalised for r in rows)
    assert rows[0].runs[0].record.metrics["d1_est_rms_after"] is None  # smc has no observer: JSON null

    # the overlay gives exactly the tuned value, and that value gives exactly the best objective
    overlay = read_overlay(tmp_path / BEST)
    assert overlay.controller == "smc" and overlay.evaluations == result.evaluations
    assert overlay.best_objective == result.best_objective and overlay.objective == "pos_err_rms"
    tuned = with_params(base, overlay.controller, load_overlay(tmp_path / BEST))
    assert tuned.controller.gains.kT == result.best_params[KT]
    assert simulate_many([tuned], workers=1)[0].metrics["pos_err_rms"] == result.best_objective

    figure = plot_convergence(rows, tmp_path / "convergence.png")
    assert figure.exists() and figure.stat().st_size > 1000


def test_failed_runs_and_violated_constraints_are_penalised(tmp_path):
    # rk4 diverges above a step of about 0.3 s; kT above about 0.6 saturates the yaw command more than 20 %
    spec = case2_spec(params={"integrator.step": "0.05:0.6", KT: "0.3:5:log"}, constraints=["sat_frac_tau_r<=0.2"],
                      method="random", budget=12, seed=3, set=["duration=20", "integrator.method=rk4"])
    result = run_tune(spec, SCENARIOS, tmp_path, workers=2)
    rows = result.history
    assert len(rows) == 12 and rows == read_history(tmp_path)
    failed = [r for r in rows if r.runs[0].record.status != "success"]
    violated = [r for r in rows if r.runs[0].violations]
    clean = [r for r in rows if not r.penalised]
    assert failed and violated and clean
    for r in failed:
        assert r.penalised and r.objective == 1e6 * 2
        assert r.reasons == [f"paper_case2.yaml: the run failed (diverged: {r.runs[0].record.message})"]
        assert r.params["integrator.step"] > 0.25
    for r in violated:
        run = r.runs[0]
        sat = run.record.metrics["sat_frac_tau_r"]
        assert sat > 0.2
        assert run.violations == [{"constraint": "sat_frac_tau_r<=0.2", "value": sat, "amount": sat - 0.2}]
        assert r.penalised and r.objective == 1e6 * 2 + (sat - 0.2)
        assert "violates the constraint sat_frac_tau_r<=0.2" in r.reasons[0]
    for r in clean:
        metrics = r.runs[0].record.metrics
        assert r.objective == metrics["pos_err_rms"] and metrics["sat_frac_tau_r"] <= 0.2
    assert result.best_objective == min(r.objective for r in clean)


def test_values_that_make_an_invalid_scenario_are_penalised_without_a_run(tmp_path):
    # the log interval (0.05 s) must be a whole number of sampling periods: true at both ends and the midpoint
    spec = case2_spec(params={"sampling.period": f"{0.05 / 6!r}:0.025"}, method="random", budget=3)
    result = run_tune(spec, SCENARIOS, tmp_path, workers=2)
    for row in result.history:
        run = row.runs[0]
        assert row.penalised and row.objective == 2e6
        assert (run.record.status, run.record.reason, run.record.metrics) == ("failed", "invalid_scenario", {})
        assert "not a whole number of sampling periods" in row.reasons[0]


def test_a_run_that_kills_its_worker_is_penalised_and_the_tune_goes_on(tmp_path, monkeypatch):
    monkeypatch.setenv("AUVCTL_ALLOW_PLUGINS", "1")  # faulty:SPEC is a module:attribute reference: code, opted in
    spec = TuneSpec.model_validate(dict(
        scenarios=["base.yaml"], controller="faulty:SPEC", params={KT: "1:3"}, objective="pos_err_rms",
        method="random", budget=2, set=["controller.gains.mode=2"], penalty=10.0))
    result = run_tune(spec, SWEEP_DATA, tmp_path, workers=2)
    assert result.evaluations == 2 and result.found_nothing  # a penalty (20.0) is never the best (issue 23)
    assert result.best_objective is None and not (tmp_path / BEST).exists()
    for row in result.history:
        assert row.penalised and row.runs[0].record.reason == "worker_crashed"
        assert "killed by signal 9" in row.reasons[0]


def test_same_seed_same_history_and_resume_reproduces_the_uninterrupted_run(tmp_path, monkeypatch):
    spec = case2_spec(params={KT: "0.3:20:log", "controller.gains.lam1": "0.2:5"}, budget=20)
    whole = run_tune(spec, SCENARIOS, tmp_path / "whole", workers=2)
    assert whole.evaluations >= 15
    again = run_tune(spec, SCENARIOS, tmp_path / "again", workers=1)
    assert again.history == whole.history and again.best_params == whole.best_params
    other = run_tune(case2_spec(params=spec.params, budget=20, seed=1), SCENARIOS, tmp_path / "other", workers=2)
    assert other.history != whole.history

    part_dir = tmp_path / "part"
    part = run_tune(spec, SCENARIOS, part_dir, workers=2, stop=lambda: len(read_history(part_dir)) >= 7)
    assert part.interrupted and 7 <= part.evaluations < whole.evaluations
    assert part.history == whole.history[:part.evaluations]
    with (part_dir / HISTORY).open("a") as fh:
        fh.write('{"index": 99, "params": {"controller.gai')  # a driver killed mid-line
    with pytest.raises(OutputError, match="--resume"):
        run_tune(spec, SCENARIOS, part_dir)
    with pytest.raises(OutputError, match="different tune"):
        run_tune(case2_spec(params=spec.params, budget=20, seed=1), SCENARIOS, part_dir, resume=True)

    simulated = []
    real = batch.simulate_stream

    def counting(scenarios, workers, transient, stop=None, **where):
        simulated.extend(sc.controller.gains.kT for sc in scenarios)
        return real(scenarios, workers, transient, stop=stop, **where)

    monkeypatch.setattr(batch, "simulate_stream", counting)
    resumed = run_tune(spec, SCENARIOS, part_dir, workers=2, resume=True)
    assert not resumed.interrupted
    assert resumed.history == whole.history and read_history(part_dir) == read_history(tmp_path / "whole")
    assert resumed.best_params == whole.best_params and resumed.best_objective == whole.best_objective
    assert resumed.simulated == len(simulated) == whole.evaluations - part.evaluations
    done_before = {r.params[KT] for r in part.history}
    assert not done_before & set(simulated)
    assert (part_dir / BEST).read_text() == (tmp_path / "whole" / BEST).read_text()
    again = run_tune(spec, SCENARIOS, part_dir, workers=2, resume=True)  # finished: nothing left to run
    assert again.simulated == 0 and again.history == whole.history


def test_a_training_scenario_makes_the_yaml_its_sets_apply_to_once_per_controller(monkeypatch):
    """``Training.with_values`` is ``with_params`` (the same scenarios, set by set and controller by controller)
    while the YAML the sets apply to is made once per controller, not once per set."""
    base = load_scenario(SCENARIOS / "paper_case2.yaml")
    training = tune_spec.Training("case2", SCENARIOS, base)
    made: list[str] = []
    real = tune_spec.tuned_base
    monkeypatch.setattr(tune_spec, "tuned_base", lambda sc, controller: made.append(controller) or real(sc, controller))
    for controller, overrides in (("smc", [f"{KT}=1.5"]), ("smc", [f"{KT}=2.5"]), ("neso_backstepping", []),
                                  ("smc", ["initial_state.x=-1.5"]), ("neso_backstepping", ["initial_state.x=-2.5"])):
        got = training.with_values(controller, overrides)
        assert got == with_params(base, controller, overrides, SCENARIOS), (controller, overrides)
        assert got.controller.name == controller
    assert made == ["smc", "neso_backstepping"]
    assert training.with_values("smc", [f"{KT}=2.5"]).controller.gains.kT == 2.5


def test_overlay_round_trip_through_load_scenario(tmp_path):
    scenario = tmp_path / "smc_case2.yaml"
    scenario.write_text(load_scenario(SCENARIOS / "paper_case2.yaml").with_controller("smc").to_yaml())
    spec = TuneSpec.model_validate(dict(
        scenarios=[scenario.name], controller="smc", params={KT: "0.5:5:log", "controller.gains.eta2": "0:0.3"},
        objective="pos_err_rms + 0.001*effort_T", method="random", budget=3, seed=5, set=["duration=20"]))
    result = run_tune(spec, tmp_path, tmp_path / "out", workers=2)
    overrides = load_overlay(tmp_path / "out" / BEST)
    assert overrides == [f"{k}={v!r}" for k, v in result.best_params.items()]
    tuned = load_scenario(scenario, ["duration=20", *overrides])
    assert tuned.controller.gains.kT == result.best_params[KT]
    assert tuned.controller.gains.eta2 == result.best_params["controller.gains.eta2"]
    row = next(r for r in result.history if r.objective == result.best_objective)
    assert row.objective == pytest.approx(row.runs[0].record.metrics["pos_err_rms"]
                                             + 0.001 * row.runs[0].record.metrics["effort_T"], rel=1e-12)
    line = json.loads((tmp_path / "out" / HISTORY).read_text().splitlines()[0])
    assert set(line) == {"schema", "index", "params", "objective", "penalised", "reasons", "runs"}
    # each run: its RunRecord row without timings (a history is reproducible), its value and violations
    assert set(line["runs"][0]) == {"schema", "run_id", "scenario", "controller", "status", "reason", "message",
                                    "metrics", "metrics_status", "log", "failure_time", "transient",
                                    "scenario_hash", "auvctl_version", "value", "violations"}
    assert line["runs"][0]["run_id"] == scenario.name and line["runs"][0]["controller"] == "smc"


@pytest.mark.parametrize("text, fragment", [
    ("set: [controller.gains.kT]\n", r"o.yaml:1:7: set.0: 'controller.gains.kT' is not key.path=value"),
    ("set: 3\n", r"o.yaml:1:6: set: Input should be a list"),
    ("controller: smc\n", r"o.yaml:1:1: set: Field required"),
    ("set: []\nsurprise: 1\n", r"o.yaml:2:1: surprise: unknown key"),
    ("- a=1\n", r"o.yaml:1:1: a parameter overlay must be a YAML mapping"),
])
def test_overlay_errors_are_located(tmp_path, text, fragment):
    path = tmp_path / "o.yaml"
    path.write_text(text)
    with pytest.raises((ScenarioError, ScenarioErrors), match=fragment):
        load_overlay(path)


def test_a_tune_folder_stores_no_absolute_path_and_moves_with_its_scenarios(tmp_path, monkeypatch):
    import shutil

    from auvctl.io.study_folder import TUNE_SPEC
    from auvctl.studies.tune import spec_yaml
    from auvctl.studies.tune_spec import tune_from_scenarios

    old = tmp_path / "old"
    (old / "scen").mkdir(parents=True)
    shutil.copy(SCENARIOS / "paper_case2.yaml", old / "scen" / "case2.yaml")
    monkeypatch.chdir(old)
    extra = {"controller": "smc", "params": {KT: "0.2:50:log"}, "objective": "pos_err_rms", "budget": 2,
             "method": "random", "set": ["duration=5"]}
    spec, base = tune_from_scenarios(["scen/case2.yaml"], extra)
    done = run_tune(spec, base, Path("runs/t"), workers=1)
    stored = (old / "runs/t" / TUNE_SPEC).read_text()
    assert str(tmp_path) not in stored and "- ../../scen/case2.yaml" in stored
    assert {run.record.run_id for row in read_history(old / "runs/t") for run in row.runs} == {"scen/case2.yaml"}

    new = tmp_path / "new"
    shutil.move(old, new)  # the project moved: its tune folder resumes there (nothing left to run)
    monkeypatch.chdir(new)
    spec, base = tune_from_scenarios(["scen/case2.yaml"], extra)
    again = run_tune(spec, base, Path("runs/t"), workers=1, resume=True)
    assert again.simulated == 0 and again.history == done.history

    (new / "runs/t" / TUNE_SPEC).write_text(spec_yaml(spec, base, None))  # a folder written before: absolute
    assert str(new / "scen" / "case2.yaml") in (new / "runs/t" / TUNE_SPEC).read_text()
    assert run_tune(spec, base, Path("runs/t"), workers=1, resume=True).simulated == 0


def test_the_convergence_figure_labels_its_axes_in_plain_numbers_and_units():
    from auvctl.analysis.plots import figure_convergence, objective_label, pyplot

    def labels(rows, objective):
        fig = figure_convergence(rows, objective)
        fig.canvas.draw()
        ax = fig.axes[0]
        shown = ([t.get_text() for t in ax.get_yticklabels(which="both") if t.get_text()],
                 ax.get_ylabel(), [t.get_text() for t in ax.get_xticklabels() if t.get_text()])
        pyplot().close(fig)
        return shown

    from types import SimpleNamespace as Row  # what the figure reads of a HistoryRow

    rows = [Row(index=i, objective=v, penalised=False) for i, v in enumerate([0.5, 0.3, 0.08, 0.06, 0.05])]
    y, ylabel, x = labels(rows, "pos_err_rms_after")
    assert {"0.1", "0.2", "0.5"} <= set(y) and not any("10^" in t or "times" in t for t in y)  # not mathtext
    assert ylabel == "pos_err_rms_after [m]" and all(t.lstrip("\u2212").isdigit() for t in x)  # whole evaluations
    wide = [*rows, Row(index=5, objective=1e6, penalised=True)]
    y, _, _ = labels(wide, "pos_err_rms")
    assert "1e+06" in y and "0.1" in y and "0.2" not in y  # many decades: the decades only
    shifted = [Row(index=r.index, objective=1.21 + 0.01 * r.index, penalised=False) for r in rows]
    y, _, _ = labels(shifted, "pos_err_rms")
    assert y and all(float(t) < 2 for t in y)  # under a decade: linear, no offset text hiding the values
    assert objective_label("pos_err_rms_after + 0.001*effort_T") == (
        "pos_err_rms_after + 0.001*effort_T\n(effort_T [N^2 s], pos_err_rms_after [m])")


class OutOfOrder:
    """An executor that finishes a call's tasks in the ``order`` given (indices into its tasks), each a successful
    run whose ``pos_err_rms`` is its task's number, and reports how many history lines ``path`` held before each
    record it returns."""

    shares_files = False
    writes_behind = False

    def __init__(self, order: list[int], path: Path) -> None:
        self.order, self.path, self.lines_before = order, path, []

    def kept_warm(self):
        from contextlib import nullcontext

        return nullcontext()

    def run(self, fn, tasks, run_timeout, stop=None):
        from auvctl.result import RunRecord

        tasks = list(tasks)
        for i in self.order:
            if stop is not None and stop():
                return
            self.lines_before.append(len(self.path.read_text().splitlines()) if self.path.exists() else 0)
            key = tasks[i][0]
            yield key, RunRecord(run_id="", scenario="", controller="", status="success",
                                 metrics={"pos_err_rms": float(key)})


def test_each_set_is_written_once_it_and_every_set_before_it_have_finished(tmp_path):
    """The history gets a set's line as soon as its run and those of the sets before it are done, in the sets'
    order whatever order their runs end in; a stop keeps the lines written and drops the rest (BatchStopped)."""
    from auvctl.studies.batch import BatchStopped
    from auvctl.studies.tune_eval import Evaluator
    from auvctl.studies.tune_spec import training_scenarios

    spec = case2_spec(budget=4, method="random")
    training = training_scenarios(spec, SCENARIOS)
    path = tmp_path / HISTORY
    points = [[0.1], [0.3], [0.5], [0.7]]
    executor = OutOfOrder([1, 0, 3, 2], path)
    evaluator = Evaluator(spec, training, path, [], 1, None, None, executor)
    assert evaluator.batch(points) == [0.0, 1.0, 2.0, 3.0]
    assert executor.lines_before == [0, 0, 2, 2]  # sets 0 and 1 written together once 0 ended, then 2 and 3
    rows = read_history(tmp_path)
    assert [r.index for r in rows] == [0, 1, 2, 3] and [r.objective for r in rows] == [0.0, 1.0, 2.0, 3.0]
    assert [r.params[KT] for r in rows] == [evaluator.values(u)[0] for u in points] and evaluator.simulated == 4

    path2 = tmp_path / "stopped" / HISTORY
    path2.parent.mkdir()
    executor = OutOfOrder([1, 0, 3, 2], path2)
    stopped = Evaluator(spec, training, path2, [], 1, None, lambda: len(executor.lines_before) == 3, executor)
    with pytest.raises(BatchStopped):
        stopped.batch(points)
    assert [r.index for r in read_history(path2.parent)] == [0, 1] and stopped.simulated == 2
