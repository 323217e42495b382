"""Baselines with provenance (issue 25 item 4): ``report --baseline`` refuses (exit 2, one line saying what
differs) a log whose scenario (name or content), controller or transient differs from its baseline entry,
unless ``--allow-mismatch`` names it; an older baseline without a hash or transient is compared by what it has."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from auvctl.analysis.report import parse_allow_mismatch
from auvctl.core.errors import AuvctlError
from auvctl.result import scenario_hash
from tests.conftest import invoke_cli as invoke
from tests.paths import SCENARIOS


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Case 1 twice (the second with a changed start: same name, other content), Case 2, and smc on Case 1."""
    folder = tmp_path_factory.mktemp("prov")
    made = {}
    for name, file, extra in (("c1", "paper_case1", []), ("c1_moved", "paper_case1", ["--set", "initial_state.x=1"]),
                              ("c2", "paper_case2", []), ("c1_smc", "paper_case1", ["--controller", "smc"])):
        r = invoke("run", SCENARIOS / f"{file}.yaml", "--set", "duration=25", *extra, "--out", folder / f"{name}.h5")
        assert r.returncode == 0, r.stderr
        made[name] = folder / f"{name}.h5"
    return made


def baseline(log):
    return log.with_name(log.stem + ".metrics.json")


def test_run_records_the_provenance(runs):
    entry = json.loads(baseline(runs["c1"]).read_text())
    assert entry["scenario"] == "paper_case1" and entry["controller"] == "neso_backstepping"
    assert entry["transient"] == 20.0 and entry["auvctl_version"]
    assert len(entry["scenario_hash"]) == 12 and entry["scenario_hash"] != json.loads(
        baseline(runs["c1_moved"]).read_text())["scenario_hash"]


def test_the_same_run_passes(runs):
    r = invoke("report", runs["c1"], "--baseline", baseline(runs["c1"]))
    assert r.returncode == 0 and "all checks passed" in r.stderr


@pytest.mark.parametrize(("log", "base", "transient", "says", "allow"), [
    ("c1", "c2", "20", "scenario 'paper_case1' vs 'paper_case2'", "scenario"),
    ("c1_moved", "c1", "20", "scenario 'paper_case1' content (hash", "scenario"),
    ("c1_smc", "c1", "20", "controller 'smc' vs 'neso_backstepping'", "controller"),
    ("c1", "c1", "60", "transient 60 s vs 20 s", "transient"),
])
def test_a_mismatch_is_refused_in_one_line(runs, log, base, transient, says, allow):
    r = invoke("report", runs[log], "--baseline", baseline(runs[base]), "--transient", transient)
    assert r.returncode == 2, r.stderr
    lines = [line for line in r.stderr.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and says in lines[0] and f"--allow-mismatch {allow}" in lines[0]
    allowed = invoke("report", runs[log], "--baseline", baseline(runs[base]), "--transient", transient,
                     "--allow-mismatch", allow)
    assert allowed.returncode in (0, 1) and "not comparable" not in allowed.stderr  # compared (passed or not)
    assert "check(s)" in allowed.stderr or "all checks passed" in allowed.stderr


def test_a_report_json_baseline_has_provenance_per_entry(runs, tmp_path):
    r = invoke("report", runs["c1"], runs["c2"], "--format", "json")
    assert r.returncode == 0
    data = json.loads(r.stdout)
    assert all(len(entry["scenario_hash"]) == 12 for entry in data["logs"])
    (tmp_path / "base.json").write_text(r.stdout)
    assert invoke("report", runs["c1"], runs["c2"], "--baseline", tmp_path / "base.json").returncode == 0
    r = invoke("report", runs["c1"], "--baseline", tmp_path / "base.json", "--transient", "30")
    assert r.returncode == 2 and "transient 30 s vs 20 s" in r.stderr


def test_an_old_baseline_is_compared_by_what_it_records(runs, tmp_path):
    entry = json.loads(baseline(runs["c1"]).read_text())
    for key in ("scenario_hash", "auvctl_version", "transient"):
        del entry[key]
    old = tmp_path / "old.metrics.json"
    old.write_text(json.dumps(entry))
    r = invoke("report", runs["c1_moved"], "--baseline", old, "--transient", "10")
    assert r.returncode in (0, 1) and "not comparable" not in r.stderr  # neither content nor transient compared ...
    assert "records no scenario hash and no transient" in r.stderr  # ... and it says so
    r = invoke("report", runs["c2"], "--baseline", old)
    assert r.returncode == 2 and "scenario 'paper_case2' vs 'paper_case1'" in r.stderr  # names still are


def test_scenario_hash_ignores_the_controller_and_key_order():
    a = "name: x\ncontroller:\n  name: smc\nduration: 5.0\n"
    b = "duration: 5.0\nname: x\ncontroller:\n  name: neso_backstepping\n"
    assert scenario_hash(a) == scenario_hash(b) != scenario_hash("name: x\nduration: 6.0\n")


def test_allow_mismatch_names_are_checked():
    assert parse_allow_mismatch("scenario, transient") == {"scenario", "transient"}
    with pytest.raises(AuvctlError, match="did you mean 'transient'"):
        parse_allow_mismatch("transent")


def test_scenario_hash_is_the_values_that_differ_from_their_defaults():
    """A key written at its default (as a later auvctl's resolved scenario writes every new key) leaves the hash
    as it was; the same key at another value changes it: a baseline is not broken by a release adding a key."""
    from auvctl.config.reading import load_scenario

    plain = load_scenario(Path("scenarios/paper_case1.yaml"), []).to_yaml()
    spelt = load_scenario(Path("scenarios/paper_case1.yaml"), ["integrator.controller_atol=null",
                                                               "trajectory.allow_kinks=false"]).to_yaml()
    other = load_scenario(Path("scenarios/paper_case1.yaml"), ["integrator.controller_atol=1e-4"]).to_yaml()
    assert scenario_hash(plain) == scenario_hash(spelt) != scenario_hash(other)
    resolved_minus_new_key = "".join(line for line in plain.splitlines(True) if "controller_atol:" not in line)
    assert resolved_minus_new_key != plain and scenario_hash(resolved_minus_new_key) == scenario_hash(plain)


def test_model_hash_is_the_hash_of_the_scenarios_yaml():
    """A study's run hashes the scenario it ran from the model (``model_hash``), not its YAML parsed back: the
    same hash for every shipped scenario and suite case, with overrides and another controller, as a log read
    back gets from its stored YAML (else a baseline made from a sweep's rows would not match its logs)."""
    from auvctl.config.reading import load_scenario
    from auvctl.result import model_hash

    suites = SCENARIOS.parent / "auvctl" / "suites"
    files = sorted(SCENARIOS.glob("*.yaml")) + sorted(suites.glob("*/scenarios/*.yaml"))
    assert len(files) >= 15
    for file in files:
        for overrides in ([], ["initial_state.x=-2.5", "integrator.rtol=1e-4", "logging.compression=gzip"]):
            sc = load_scenario(file, overrides)
            assert model_hash(sc) == scenario_hash(sc.to_yaml()), (file, overrides)
        smc = load_scenario(file, ["duration=5"], controller="smc")
        assert model_hash(smc) == scenario_hash(smc.to_yaml()), file
    changed = load_scenario(SCENARIOS / "paper_case1.yaml", ["initial_state.x=1"])
    assert model_hash(changed) != model_hash(load_scenario(SCENARIOS / "paper_case1.yaml", []))
