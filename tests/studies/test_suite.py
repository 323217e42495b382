"""The benchmark suite auv-track-v1: shipped as package data and frozen, its envelope and cost, the paper
cases' reproduction, a 2-case 2-seed tier end to end through the CLI (run, resume, compare), and the gate
on a constructed regression, a constructed improvement and bad input."""

from __future__ import annotations

import copy
import fnmatch
import json
import math
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET
import zlib
from functools import partial
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest

import auvctl
from auvctl.analysis.metrics import compute_metrics
from auvctl.analysis.scorecard import CostModel, case_results, ranks
from auvctl.analysis.sweep_stats import read_manifest
from auvctl.core.errors import AuvctlError
from auvctl.result import ROW_SCHEMA, SuiteManifestRow
from auvctl.studies.suite_spec import CASE_ID, Entry, case_scenario, content_hash, envelope_values, load_suite
from tests.conftest import spawn_cli
from tests.paths import ROOT

# A change of any file of a released suite must be a new version (a new folder), never an edit: the hash
# below is pinned. (Written when the suite was released, from content_hash.)
FROZEN = {"auv-track-v1": "fb5fc9c4ecd27d156f78c097766396855f85cefb18ec194f87b4cb06b563e4d0"}
TWO_CASES = "AUVT1-remus-circle-offsets,AUVT1-remus-line-pathchange"


def test_the_suite_loads_from_the_package_and_every_file_ships():
    folder = files("auvctl.suites") / "auv-track-v1"
    assert (folder / "suite.yaml").is_file()  # importlib.resources, as an installed package is read
    loaded = load_suite("auv-track-v1")
    assert 8 <= len(loaded.spec.cases) <= 12
    for case in loaded.spec.cases:
        assert CASE_ID.match(case.id) and case.id.startswith("AUVT1-")
        assert loaded.scenario_path(case.id).is_file() and loaded.page(case.id).is_file()
    # every file of the suite folder matches a package-data pattern of pyproject.toml (so a wheel ships it)
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    patterns = setuptools["package-data"]["auvctl.suites"]
    root = ROOT / "auvctl" / "suites"
    shipped = [p.relative_to(root).as_posix() for p in (root / "auv-track-v1").rglob("*") if p.is_file()
               and "__pycache__" not in p.parts]
    assert shipped and all(any(fnmatch.fnmatch(f, pat) for pat in patterns) for f in shipped), shipped


def test_a_built_package_carries_the_suite(tmp_path):
    """setuptools' build_py (what a wheel holds) on a copy of the sources: the suite loads from the built
    package with the same hash, by importlib.resources."""
    import shutil

    src = tmp_path / "src"
    shutil.copytree(ROOT / "auvctl", src / "auvctl", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", src)
    (src / "README.md").write_text("x\n")
    build = tmp_path / "build"
    r = subprocess.run([sys.executable, "-c", "from setuptools import setup; setup()", "-q", "build_py",
                        "--build-lib", str(build)], cwd=src, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    code = ("import sys; sys.meta_path = [f for f in sys.meta_path if '__editable__' not in type(f).__module__]; "
            "import auvctl.studies.suite_spec as s; l = s.load_suite(); print(s.__file__, l.folder, l.hash)")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                       env={"PYTHONPATH": str(build), "PATH": "/usr/bin:/bin"})  # not an editable install's finder
    assert r.returncode == 0, r.stderr
    module, folder, digest = r.stdout.split()
    assert Path(module).is_relative_to(build) and Path(folder) == build / "auvctl" / "suites" / "auv-track-v1"
    assert digest == FROZEN["auv-track-v1"]


def test_released_suites_are_frozen():
    for name, pinned in FROZEN.items():
        assert content_hash(load_suite(name).folder) == pinned, f"{name} changed: make a new version instead"


def test_envelope_draws_are_the_sweeps_and_the_same_for_every_controller():
    loaded = load_suite()
    case = loaded.case("AUVT1-remus-lawnmower-gmcurrent")
    values = envelope_values(case, 4)
    assert values["current.seed"] == 4
    rng = np.random.default_rng([4, 0, zlib.crc32(b"current.direction")])  # sample 0 of a sweep seeded 4
    assert values["current.direction"] == float(rng.uniform(0.0, 2 * math.pi))
    assert envelope_values(case, 5)["current.direction"] != values["current.direction"]
    scenarios = [case_scenario(loaded, case, 4, Entry(c, c)) for c in ("smc", "los_pid")]
    assert scenarios[0].current == scenarios[1].current and scenarios[0].current.seed == 4
    assert [s.controller.name for s in scenarios] == ["smc", "los_pid"]


def test_cost_and_ranks_by_hand():
    cost = CostModel({"pos_err_rms_after": (1.0, 1.0), "sat_frac_tau_r": (2.0, 0.1)}, failure_cost=100.0)
    assert cost.of(True, {"pos_err_rms_after": 0.5, "sat_frac_tau_r": 0.05}) == pytest.approx(0.5 + 2 * 0.5)
    assert cost.of(False, {"pos_err_rms_after": 0.5, "sat_frac_tau_r": 0.05}) == 100.0
    assert cost.of(True, {"pos_err_rms_after": None, "sat_frac_tau_r": 0.05}) == 100.0
    assert ranks({"a": 2.0, "b": 1.0, "c": 2.0, "d": None}) == {"a": 2, "b": 1, "c": 2, "d": None}


# Two suite manifest lines as auvctl wrote them before rows had a schema (version 0): a success with a NaN metric
# (null, its status beside it) and a timeout.
OLD_SUITE_LINES = (
    '{"run_id": "AUVT1-x/smc/s1", "case": "AUVT1-x", "entry": "smc", "seed": 1, "draws": {"current.vx": 0.1}, '
    '"scenario": "x", "controller": "smc", "status": "success", "reason": "", "message": "completed", "metrics": '
    '{"pos_err_rms_after": 0.5, "sat_frac_tau_r": null}, "metrics_status": {"sat_frac_tau_r": "nan"}, '
    '"log": "runs/x.h5", "failure_time": null, "wall_time": 1.0, "integration_time": 0.9}\n'
    '{"run_id": "AUVT1-x/smc/s2", "case": "AUVT1-x", "entry": "smc", "seed": 2, "draws": {"current.vx": 0.2}, '
    '"scenario": "x", "controller": "smc", "status": "failed", "reason": "timeout", "message": "too slow", '
    '"metrics": {}, "metrics_status": {}, "log": null, "failure_time": 3.0, "wall_time": 9.0, '
    '"integration_time": 8.9}\n'
)


def test_an_old_suite_manifest_reads_as_models_and_scores_by_hand(tmp_path):
    (tmp_path / "manifest.jsonl").write_text(OLD_SUITE_LINES)
    rows = read_manifest(tmp_path, SuiteManifestRow)
    assert [(r.case, r.entry, r.seed, r.draws, r.record.reason) for r in rows] == [
        ("AUVT1-x", "smc", 1, {"current.vx": 0.1}, None), ("AUVT1-x", "smc", 2, {"current.vx": 0.2}, "timeout")]
    assert math.isnan(rows[0].record.metrics["sat_frac_tau_r"])
    cost = CostModel({"pos_err_rms_after": (2.0, 4.0)}, failure_cost=100.0)
    res = case_results(rows, ["smc"], [1, 2, 3], ["pos_err_rms_after", "sat_frac_tau_r"], cost)["smc"]
    assert res["per_seed"] == {
        "1": {"status": "success", "reason": "", "cost": 0.25, "metrics": {"pos_err_rms_after": 0.5,
                                                                         "sat_frac_tau_r": None}},
        "2": {"status": "failed", "reason": "timeout", "cost": 100.0,
              "metrics": {"pos_err_rms_after": None, "sat_frac_tau_r": None}}}
    assert (res["n"], res["missing"], res["failures"], res["cost"]["mean"]) == (2, [3], {"timeout": 1}, 50.125)
    old = json.loads(OLD_SUITE_LINES.splitlines()[0])
    again = rows[0].to_row()
    assert again["schema"] == ROW_SCHEMA and {k: again[k] for k in old} == old  # every old field as it was
    with pytest.raises(AuvctlError, match="run AUVT1-x/smc/s1: a manifest row's case is required"):
        SuiteManifestRow.from_row({k: v for k, v in old.items() if k != "case"})  # a sweep's line is no suite's


@pytest.mark.parametrize("case_id, reference", [
    # results/paper/README.md (neso_backstepping, Table 3): within the case pages' 1 % band
    ("AUVT1-paper-circle-case1", {"pos_err_max": 8.017, "pos_err_rms_after": 1.96}),
    ("AUVT1-paper-lines-case2", {"pos_err_max": 14.03, "pos_err_rms_after": 5.683, "pos_err_final": 2.611}),
])
def test_paper_cases_reproduce_within_their_band(case_id, reference):
    loaded = load_suite()
    sc = case_scenario(loaded, loaded.case(case_id), 0, Entry("neso_backstepping", "neso_backstepping"))
    result = auvctl.simulate(sc)
    metrics = compute_metrics(result, loaded.spec.transient)
    assert result.ok
    for name, value in reference.items():
        assert metrics[name] == pytest.approx(value, rel=0.01), name


cli = partial(spawn_cli, timeout=600)


@pytest.fixture(scope="module")
def tier(tmp_path_factory) -> Path:
    """A 2-case, 2-seed tier of two controllers, run through the CLI."""
    out = tmp_path_factory.mktemp("suite") / "run"
    r = cli("suite", "run", "--cases", TWO_CASES, "--seeds", "2", "--controllers", "smc,los_pid", "--out", str(out),
            "--workers", "2")
    assert r.returncode == 0, r.stderr
    return out


def test_a_two_case_two_seed_tier_end_to_end(tier):
    card = json.loads((tier / "scorecard.json").read_text())
    assert card["suite"]["name"] == "auv-track-v1" and card["suite"]["version"] == 1
    assert [c["id"] for c in card["cases"]] == TWO_CASES.split(",")
    assert all(c["seeds"] == [1, 2] for c in card["cases"])
    lines = (tier / "manifest.jsonl").read_text().splitlines()
    assert len(lines) == 2 * 2 * 2
    for case in card["cases"]:
        ranks_ = sorted(case["results"][k]["rank"] for k in ("smc", "los_pid"))
        assert ranks_ in ([1, 2], [1, 1])
        for res in case["results"].values():
            costs = [s["cost"] for s in res["per_seed"].values()]
            assert res["cost"]["mean"] == pytest.approx(np.mean(costs))
            assert res["cost"]["ci_low"] <= res["cost"]["mean"] <= res["cost"]["ci_high"]
            metric = res["metrics"]["pos_err_rms_after"]
            assert metric["ci_low"] <= metric["mean"] <= metric["ci_high"] and metric["n"] == 2
            for seed in res["per_seed"].values():  # the distance to the path is at most the distance to the
                m = seed["metrics"]                 # reference point, on it: its RMS at most the largest error
                assert 0 < m["cross_track_rms"] <= m["pos_err_max"]
    md = (tier / "scorecard.md").read_text()
    assert "## Leaderboard" in md and "AUVT1-remus-line-pathchange" in md
    assert sorted(p.name for p in (tier / "figures").iterdir()) == sorted(
        f"{c}-{kind}.png" for c in TWO_CASES.split(",") for kind in ("cost", "paths"))
    assert len(list((tier / "runs").glob("*.h5"))) == 2 * 2  # the first seed's log per case and controller
    r = cli("suite", "run", "--cases", TWO_CASES, "--seeds", "2", "--controllers", "smc,los_pid", "--out", str(tier),
            "--resume")
    assert r.returncode == 0 and "8 runs (8 done before), 0 run now" in r.stderr
    assert len((tier / "manifest.jsonl").read_text().splitlines()) == 8
    r = cli("suite", "run", "--cases", TWO_CASES, "--seeds", "2", "--controllers", "smc", "--out", str(tier))
    assert r.returncode == 2 and "holds a suite run already" in r.stderr


def edited(card: dict, factor: float, shift: float) -> dict:
    """``card`` with every cost of smc on the path-change case scaled by ``factor`` and shifted by ``shift``."""
    out = copy.deepcopy(card)
    for case in out["cases"]:
        if case["id"] == "AUVT1-remus-line-pathchange":
            for s in case["results"]["smc"]["per_seed"].values():
                s["cost"] = s["cost"] * factor + shift
    return out


def test_the_gate_fails_a_constructed_regression_and_passes_an_improvement(tier, tmp_path):
    card = json.loads((tier / "scorecard.json").read_text())
    worse, better = tmp_path / "worse.json", tmp_path / "better.json"
    worse.write_text(json.dumps(edited(card, 1.5, 0.3)))
    better.write_text(json.dumps(edited(card, 0.7, 0.0)))
    r = cli("suite", "compare", str(tier), str(tier))
    assert r.returncode == 0, r.stderr
    assert "gate passed" in r.stderr and r.stdout.count("non-inferior") == 4
    junit = tmp_path / "gate.xml"
    r = cli("suite", "compare", str(worse), str(tier / "scorecard.json"), "--junit", str(junit))
    assert r.returncode == 1, r.stderr
    assert "FAIL AUVT1-remus-line-pathchange smc: cost worse" in r.stderr
    suite = ET.parse(junit).getroot().find("testsuite")
    assert (suite.get("tests"), suite.get("failures")) == ("4", "1")
    failed = [c for c in suite.iter("testcase") if c.find("failure") is not None]
    assert [(c.get("classname"), c.get("name")) for c in failed] == [("AUVT1-remus-line-pathchange",
                                                                       "smc: cost vs baseline")]
    r = cli("suite", "compare", str(better), str(tier))
    assert r.returncode == 0, r.stderr


def test_report_shows_a_suite_run_and_gates_it_on_a_baseline(tier, tmp_path):
    """``auvctl report`` takes a suite run (folder or scorecard): its scorecard, and with --baseline the
    gate of ``suite compare`` (--max-regression and --abs-tolerance its margins, --junit)."""
    card = json.loads((tier / "scorecard.json").read_text())
    r = cli("report", str(tier), "--format", "json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == card
    r = cli("report", str(tier), "--format", "csv")
    rows = r.stdout.splitlines()
    assert rows[0] == "case,entry,rank,cost,ci_low,ci_high,n,failed_runs" and len(rows) == 1 + 2 * 2 + 2
    smc = card["cases"][1]["results"]["smc"]
    assert f"AUVT1-remus-line-pathchange,smc,{smc['rank']},{smc['cost']['mean']!r}," in r.stdout
    worse, better = tmp_path / "worse.json", tmp_path / "better.json"
    worse.write_text(json.dumps(edited(card, 1.5, 0.3)))
    better.write_text(json.dumps(edited(card, 0.7, 0.0)))
    junit = tmp_path / "gate.xml"
    r = cli("report", str(worse), "--baseline", str(tier), "--junit", str(junit))
    assert r.returncode == 1, r.stderr
    assert "FAIL AUVT1-remus-line-pathchange smc: cost worse" in r.stderr
    suite = ET.parse(junit).getroot().find("testsuite")
    assert (suite.get("tests"), suite.get("failures")) == ("4", "1")
    r = cli("report", str(better), "--baseline", str(tier / "scorecard.json"), "--format", "json")
    assert r.returncode == 0, r.stderr
    gate = json.loads(r.stdout)
    assert gate["margin"] == {"relative": 0.05, "absolute": 0.01} and gate["quantity"] == "cost"
    assert not any(f["fails"] for f in gate["findings"]) and len(gate["findings"]) == 4
    # a margin as wide as the constructed regression lets it through: the margins are the report's options
    r = cli("report", str(worse), "--baseline", str(tier), "--max-regression", "100%", "--abs-tolerance", "1",
            "--format", "json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["margin"] == {"relative": 1.0, "absolute": 1.0}


@pytest.mark.parametrize("args, message", [
    (["--fail-if", "pos_err_max>1"], "--fail-if checks logs"),
    (["--junit", "x.xml"], "--max-regression, --abs-tolerance and --junit gate a suite run on a baseline"),
    (["--baseline", "BASE", "--abs-tolerance", "pos_err_max=1"], "on suite runs --abs-tolerance is one AMOUNT"),
    (["--baseline", "BASE", "--metrics", "pos_err_max,pos_err_final"], "a suite gate compares one quantity"),
    (["--baseline", "BASE", "--max-regression", "5"], "did you mean 5%?"),
])
def test_report_on_a_suite_run_refuses_what_does_not_apply(tier, tmp_path, args, message):
    args = [str(tier) if a == "BASE" else str(tmp_path / a) if a == "x.xml" else a for a in args]
    r = cli("report", str(tier), *args)
    assert r.returncode == 2 and message in r.stderr and len(r.stderr.strip().splitlines()) <= 2, r.stderr
    assert not (tmp_path / "x.xml").exists()


def test_suite_compare_formats_are_the_one_renderers(tier, tmp_path):
    card = json.loads((tier / "scorecard.json").read_text())
    (tmp_path / "worse.json").write_text(json.dumps(edited(card, 1.5, 0.3)))
    r = cli("suite", "compare", str(tmp_path / "worse.json"), str(tier), "--format", "csv")
    assert r.returncode == 1, r.stderr
    rows = [line.split(",") for line in r.stdout.splitlines()]
    assert rows[0][:4] == ["case", "entry", "quantity", "n"] and len(rows) == 5
    failing = [row for row in rows[1:] if row[11] == "True"]
    assert [(row[0], row[1], row[10]) for row in failing] == [("AUVT1-remus-line-pathchange", "smc", "worse")]
    base = [s["cost"] for s in card["cases"][1]["results"]["smc"]["per_seed"].values()]
    assert float(failing[0][4]) == pytest.approx(np.mean(base))  # the baseline's mean cost
    assert float(failing[0][6]) == pytest.approx(np.mean(base) * 0.5 + 0.3)  # new - baseline
    r = cli("suite", "compare", str(tier), str(tier), "--format", "markdown")
    assert r.returncode == 0 and r.stdout.count("| non-inferior |") == 4


def test_the_gate_refuses_scorecards_that_do_not_pair(tier, tmp_path):
    card = json.loads((tier / "scorecard.json").read_text())
    other = copy.deepcopy(card)
    other["cases"][0]["seeds"] = [1, 3]
    (tmp_path / "seeds.json").write_text(json.dumps(other))
    r = cli("suite", "compare", str(tmp_path / "seeds.json"), str(tier))
    assert r.returncode == 2 and "seeds differ" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    other = copy.deepcopy(card)
    other["suite"]["version"] = 2
    (tmp_path / "version.json").write_text(json.dumps(other))
    r = cli("suite", "compare", str(tmp_path / "version.json"), str(tier))
    assert r.returncode == 2 and "suite version differs" in r.stderr
    r = cli("suite", "compare", str(tmp_path / "nothing"), str(tier))
    assert r.returncode == 2 and "no scorecard.json" in r.stderr


def card_of(costs: dict[str, list[float]], seeds: list[int]) -> dict:
    """A minimal scorecard: one entry 'c' with the given per-seed costs per case."""
    return {"suite": {"name": "s", "version": 1}, "metrics": [], "entries": [{"label": "c"}],
            "cases": [{"id": case, "seeds": seeds, "results": {"c": {"per_seed": {
                str(s): {"status": "success", "cost": v, "metrics": {}} for s, v in zip(seeds, values, strict=True)}}}}
                for case, values in costs.items()]}


def test_paired_t_bounds_and_verdicts_by_hand():
    from auvctl.analysis.gate import GateVerdict, Margin, gate, paired_bounds

    # diffs 1, 2, 3: mean 2, s = 1, t(0.95, 2 dof) = 2.919986 (tables): half-width 2.919986 / sqrt(3) = 1.6858545
    assert paired_bounds([1.0, 2.0, 3.0], 0.95) == pytest.approx((2.0, 0.3141455, 3.6858545), abs=1e-6)
    assert paired_bounds([0.4], 0.95) == (0.4, 0.4, 0.4)  # one seed: the difference itself
    base = card_of({"A": [10.0, 10.0, 10.0]}, [1, 2, 3])
    margin = Margin(relative=0.05, absolute=0.01)  # delta = max(0.01, 0.05 * 10) = 0.5
    cases = {"inconclusive": [11.0, 12.0, 13.0],  # bounds [0.314, 3.686] straddle 0.5
             "worse": [12.0, 13.0, 14.0],  # low 1.314 > 0.5
             "non-inferior": [10.1, 10.2, 10.3],  # high 0.2 + 0.16859 = 0.36859 <= 0.5
             }
    for verdict, values in cases.items():
        (finding,) = gate(card_of({"A": values}, [1, 2, 3]), base, margin=margin)
        assert finding.verdict is GateVerdict(verdict) and finding.margin == pytest.approx(0.5)
    (finding,) = gate(card_of({"A": [11.0, 12.0, 13.0]}, [1, 2, 3]), base, margin=margin)
    assert not finding.fails(strict=False) and finding.fails(strict=True)


def test_dask_gives_the_local_processes_scores(tier, tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "dask"
    r = cli("suite", "run", "--executor", "dask", "--workers", "1", "--cases", "AUVT1-remus-line-pathchange",
            "--seeds", "2", "--controllers", "smc", "--out", str(out), "--no-figures")
    assert r.returncode == 0, r.stderr
    local = json.loads((tier / "scorecard.json").read_text())["cases"][1]["results"]["smc"]["per_seed"]
    dask = json.loads((out / "scorecard.json").read_text())["cases"][0]["results"]["smc"]["per_seed"]
    assert {s: v["cost"] for s, v in dask.items()} == {s: v["cost"] for s, v in local.items()}


def test_a_sampled_case_keeps_its_manifest_line(tmp_path):
    """A 10 Hz sampled-data run's integrator statistics hold an inf (largest_stable_step), which a JSON line
    refuses; its manifest line leaves them to its log, as a sweep's does, and the suite finishes."""
    out = tmp_path / "s"
    r = cli("suite", "run", "--cases", "AUVT1-remus-circle-sampled10hz", "--seeds", "1", "--controllers", "los_pid",
            "--out", str(out), "--no-figures")
    assert r.returncode == 0, r.stderr
    (line,) = [json.loads(x) for x in (out / "manifest.jsonl").read_text().splitlines()]
    assert line["status"] == "success" and line["integrator"] is None
    assert line["case"] == "AUVT1-remus-circle-sampled10hz"
    res = json.loads((out / "scorecard.json").read_text())["cases"][0]["results"]["los_pid"]
    assert res["n"] == 1 and res["failures"] == {}


def test_a_failed_run_is_scored_and_counted_by_reason(tmp_path):
    out = tmp_path / "timeout"
    r = cli("suite", "run", "--cases", "AUVT1-remus-line-pathchange", "--seeds", "2", "--controllers", "smc",
            "--run-timeout", "0.0001", "--out", str(out), "--no-figures")
    assert r.returncode == 3, r.stderr  # a failed run, as sweeps: the scorecard is still written
    res = json.loads((out / "scorecard.json").read_text())["cases"][0]["results"]["smc"]
    assert res["failures"] == {"timeout": 2} and res["cost"]["mean"] == 100.0  # the suite's failure_cost
    assert res["metrics"]["pos_err_rms_after"]["n"] == 0


def test_tuned_folder_of_best_files_adds_tuned_entries(tmp_path):
    """``--tuned results/tuned`` (a folder of NAME.best.yaml files): one NAME@tuned entry per controller,
    with that file's values; a tuned controller not asked for is refused before anything runs."""
    from auvctl.config.overlay import read_overlay
    from auvctl.studies.folders import tuned_overlays
    from auvctl.studies.suite import suite_entries

    builtins = ["neso_backstepping", "no_neso", "smc", "los_pid"]
    entries = suite_entries(builtins, tuned_overlays([], ROOT / "results/tuned"))
    assert [e.label for e in entries] == builtins + [f"{c}@tuned" for c in builtins]
    smc = next(e for e in entries if e.label == "smc@tuned")
    assert smc.controller == "smc" and list(smc.overrides) == read_overlay(ROOT / "results/tuned/smc.best.yaml").set
    (tmp_path / "tuned").mkdir()
    (tmp_path / "tuned" / "los_pid.best.yaml").write_bytes((ROOT / "results/tuned/los_pid.best.yaml").read_bytes())
    r = cli("suite", "run", "--controllers", "smc", "--tuned", str(tmp_path / "tuned"), "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "tuned values given for los_pid" in r.stderr, r.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("args, message", [
    (["--cases", "AUVT1-nope-nope-nope"], "no case 'AUVT1-nope-nope-nope' in auv-track-v1"),
    (["--controllers", "smcc"], "unknown controller 'smcc'; did you mean 'smc'?"),
    (["--controllers", "smc", "--params", str(ROOT / "results/tuned/los_pid.best.yaml")],
     "tuned values given for los_pid, which is not among the controllers"),
    (["nosuch-suite"], "no suite 'nosuch-suite'"),
])
def test_bad_input_is_one_line_and_exit_2(args, message, tmp_path):
    r = cli("suite", "run", *args, "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "x").exists()


def test_an_interrupted_run_resumes_to_the_uninterrupted_scorecard(tier, tmp_path):
    from auvctl.studies.executors import LocalExecutor
    from auvctl.studies.suite import run_suite, suite_entries

    loaded, entries = load_suite(), suite_entries(["smc", "los_pid"])
    done: list[int] = []
    kwargs = {"cases": TWO_CASES.split(","), "seeds": 2, "figures": False}
    first = run_suite(loaded, entries, tmp_path / "run", executor=LocalExecutor(1),
                      progress=lambda d, f, t, now: done.append(now), stop=lambda: bool(done) and done[-1] >= 3,
                      **kwargs)
    assert first.interrupted and first.scorecard is None and 3 <= len(first.executed) < 8
    second = run_suite(loaded, entries, tmp_path / "run", resume=True, **kwargs)
    assert not second.interrupted and second.skipped == len(first.executed)
    assert len(second.executed) == 8 - len(first.executed)
    mine, ref = (json.loads((f / "scorecard.json").read_text()) for f in (tmp_path / "run", tier))
    assert mine["cases"] == ref["cases"] and mine["overall"] == ref["overall"]


def test_list_and_show():
    r = cli("suite", "list", "--json")
    assert r.returncode == 0, r.stderr
    listed = json.loads(r.stdout)
    loaded = load_suite()
    assert [c["id"] for c in listed["cases"]] == [c.id for c in loaded.spec.cases] and listed["hash"] == loaded.hash
    steady = next(c for c in listed["cases"] if c["id"] == "AUVT1-remus-line-steadycurrent")
    assert steady["duration"] == 150.0 and steady["seeds"] == list(range(1, 11))
    r = cli("suite", "show", "AUVT1-remus-line-steadycurrent")
    assert r.returncode == 0 and r.stdout.startswith("# AUVT1-remus-line-steadycurrent: a straight line")
    assert "current.speed: uniform(0.1, 0.3)" in r.stdout and "seeds: 1, 2, 3" in r.stdout
