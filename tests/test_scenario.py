"""Scenario loading: shipped files validate, overrides apply, and every bad input gets FILE:LINE:COL: key: message."""

from __future__ import annotations

import re

import pytest
import yaml

import auvctl
from auvctl.errors import ScenarioError, ScenarioErrors
from auvctl.scenario import Scenario, parse_scenario

from conftest import BAD, ROOT, SCENARIOS

BAD_FILES = sorted(BAD.glob("*.yaml"))


def expected_fragment(path) -> str:
    first = path.read_text().splitlines()[0]
    assert first.startswith("# expect: "), f"{path.name} must start with '# expect: <fragment>'"
    return first[len("# expect: "):]


@pytest.mark.parametrize("name", ["paper_case1", "paper_case2", "paper_case2_printed"])
def test_shipped_scenarios_validate(name):
    sc = auvctl.load_scenario(SCENARIOS / f"{name}.yaml")
    assert sc.name == name
    assert sc.controller.name == "neso_backstepping"
    assert sc.t_end == {"paper_case1": 628.0}.get(name, 400.0)


def test_defaults_are_the_papers_tables():
    sc = Scenario.model_validate({"name": "d", "trajectory": {"pieces": [
        {"type": "line", "start": [0, 0], "velocity": [1, 0], "duration": 1}]}})
    assert sc.vehicle.model_dump() == dict(M1=0.25, M2=0.2, M3=0.2, Xu=20.0, Yv=45.0, Nr=30.0, a12=20.0, a13=40.0, a23=60.0)
    g = sc.controller.gains
    assert (g.kr, g.k1, g.k2, g.k3, g.k4, g.k5) == (0.7, 10.0, 0.1, 10.0, 20.0, 0.1)
    assert (g.g, g.kth, g.k11, g.k12, g.k21, g.k22) == (40.0, 100.0, 100.0, 200.0, 100.0, 400.0)
    assert (g.xi, g.wn, g.H_M, g.H_R) == (0.9, 20.0, 1000.0, 500.0)
    assert (sc.guidance.kx, sc.guidance.ky) == (0.1, 0.1)
    assert (sc.actuator.c1, sc.actuator.c2, sc.actuator.tau1_max, sc.actuator.tau2_max) == (0.2, 0.2, 10.0, 2.0)
    o = sc.controller.options
    assert (o.beta_dot_in_rs, o.implicit_d_term, o.neso1_m1_scaling) == (False, False, True)


def test_resolved_yaml_round_trips():
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml")
    again = parse_scenario(sc.to_yaml())
    assert again == sc


def test_overrides_apply_and_are_typed():
    sc = auvctl.load_scenario(
        SCENARIOS / "paper_case1.yaml",
        ["controller.gains.k1=5", "integrator.method=rk4", "trajectory.pieces.0.radius=100.0", "controller.options.beta_dot_in_rs=true"],
    )
    assert sc.controller.gains.k1 == 5.0
    assert sc.integrator.method == "rk4"
    assert sc.controller.options.beta_dot_in_rs is True


def test_switching_controller_by_override_resets_gains_to_its_defaults():
    sc = auvctl.load_scenario(
        SCENARIOS / "paper_case1.yaml", ["controller.name=no_neso", "controller.gains={}", "controller.options={}"]
    )
    assert sc.controller.name == "no_neso"
    assert not hasattr(sc.controller.gains, "k11")


def test_override_errors_name_the_override():
    with pytest.raises(ScenarioErrors) as exc:
        auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", ["controller.gains.k1=-3"])
    assert str(exc.value) == "--set: controller.gains.k1: Input should be greater than 0"
    with pytest.raises(ScenarioError, match="is not key.path=value"):
        auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", ["controller.gains.k1"])
    with pytest.raises(ScenarioError, match="no such place"):
        auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", ["name.sub=3"])


def test_bad_corpus_is_not_empty():
    assert len(BAD_FILES) >= 12


@pytest.mark.parametrize("path", BAD_FILES, ids=lambda p: p.name)
def test_bad_scenario_gives_located_message(path):
    with pytest.raises((ScenarioError, ScenarioErrors)) as exc:
        auvctl.load_scenario(path)
    message = str(exc.value)
    assert expected_fragment(path) in message
    first = message.splitlines()[0]
    assert re.match(r"^\S+\.yaml:\d+:\d+: ", first), first


def test_unknown_controller_reports_only_the_name():
    with pytest.raises(ScenarioErrors) as exc:
        auvctl.load_scenario(BAD / "unknown_controller.yaml")
    assert len(exc.value.errors) == 1


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(ScenarioError, match="nope.yaml: no such file"):
        auvctl.load_scenario(tmp_path / "nope.yaml")
    with pytest.raises(ScenarioError, match="is a directory"):
        auvctl.load_scenario(tmp_path)


def test_binary_file(tmp_path):
    path = tmp_path / "bin.yaml"
    path.write_bytes(b"\xff\xfe\x00\x01garbage")
    with pytest.raises(ScenarioError, match="not a text file"):
        auvctl.load_scenario(path)


def test_readme_yaml_examples_are_valid_scenarios():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```yaml\n(.*?)```", text, flags=re.S)
    assert blocks, "the README should show an example scenario"
    for block in blocks:
        parse_scenario(block, "README.md")


def test_docs_example_scenarios_are_valid():
    text = (ROOT / "docs" / "scenario.md").read_text()
    blocks = [b for b in re.findall(r"```yaml\n(.*?)```", text, flags=re.S) if yaml.safe_load(b) and "name" in yaml.safe_load(b)]
    assert blocks, "docs/scenario.md should show a complete example scenario"
    for block in blocks:
        parse_scenario(block, "docs/scenario.md")
