"""Scenario loading: shipped files validate, overrides apply, the YAML dialect, strict types.

The corpus of invalid scenarios (FILE:LINE:COLUMN: key.path: message) is in test_scenario_errors.py.
"""

from __future__ import annotations

import json
import math
import re

import pytest
import yaml
from pydantic import ValidationError

import auvctl
from auvctl.config.reading import parse_scenario
from auvctl.config.scenario import IntegratorSpec, Scenario
from auvctl.config.strict_yaml import StrictLoader
from auvctl.config.strict_yaml import load as load_yaml
from auvctl.core.errors import ScenarioError, ScenarioErrors
from auvctl.physics.lumped import VehicleParams
from auvctl.physics.trajectory import TrajectorySpec
from tests.paths import ROOT, SCENARIOS


@pytest.mark.parametrize("name", ["paper_case1", "paper_case2", "paper_case2_printed"])
def test_shipped_scenarios_validate(name):
    sc = auvctl.load_scenario(SCENARIOS / f"{name}.yaml")
    assert sc.name == name
    assert sc.controller.name == "neso_backstepping"
    assert sc.t_end == {"paper_case1": 628.0}.get(name, 400.0)


def test_defaults_are_the_papers_tables():
    sc = Scenario.model_validate({"name": "d", "trajectory": {"pieces": [
        {"type": "line", "start": [0, 0], "velocity": [1, 0], "duration": 1}]}})
    assert sc.vehicle.model_dump() == dict(
        M1=0.25, M2=0.2, M3=0.2, Xu=20.0, Yv=45.0, Nr=30.0, a12=20.0, a13=40.0, a23=60.0,
    )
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
        ["controller.gains.k1=5", "integrator.method=rk4", "trajectory.pieces.0.radius=100.0",
         "controller.options.beta_dot_in_rs=true"],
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


def test_a_text_parsed_again_does_not_see_the_overrides_of_an_earlier_parse():
    """The composed tree of a text is kept for its next parse (a tune parses one text per parameter set):
    overrides written into one parse's data, a switched controller, never reach the next one."""
    text = (SCENARIOS / "paper_case1.yaml").read_text()
    plain = parse_scenario(text, "a.yaml")
    tuned = parse_scenario(text, "a.yaml", ["controller.gains.k1=5", "trajectory.pieces.0.radius=100.0"])
    switched = parse_scenario(text, "a.yaml", ["controller.name=no_neso", "controller.gains={}",
                                               "controller.options={}"])
    again = parse_scenario(text, "a.yaml")
    assert tuned.controller.gains.k1 == 5.0 and switched.controller.name == "no_neso"
    assert again == plain and again.controller.gains.k1 == plain.controller.gains.k1 != 5.0
    bad = text.replace("k1: 10", "k1: -10", 1)
    for _ in range(2):  # composed once, its error located from the kept marks the second time
        with pytest.raises(ScenarioErrors, match=r"^a.yaml:69:9: controller.gains.k1"):
            parse_scenario(bad, "a.yaml")


def test_override_errors_name_the_override():
    with pytest.raises(ScenarioErrors) as exc:
        auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", ["controller.gains.k1=-3"])
    assert str(exc.value) == "--set controller.gains.k1=-3: controller.gains.k1: Input should be greater than 0"
    with pytest.raises(ScenarioError, match="is not key.path=value"):
        auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", ["controller.gains.k1"])
    with pytest.raises(ScenarioError, match="no such place"):
        auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", ["name.sub=3"])


def test_readme_yaml_examples_are_valid_scenarios():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```yaml\n(.*?)```", text, flags=re.S)
    assert blocks, "the README should show an example scenario"
    for block in blocks:
        parse_scenario(block, "README.md")


def test_docs_example_scenarios_are_valid():
    text = (ROOT / "docs" / "scenario.md").read_text()
    blocks = [b for b in re.findall(r"```yaml\n(.*?)```", text, flags=re.S)
              if yaml.safe_load(b) and "name" in yaml.safe_load(b)]
    assert blocks, "docs/scenario.md should show a complete example scenario"
    for block in blocks:
        parse_scenario(block, "docs/scenario.md")


# --- the YAML dialect (auvctl.config.strict_yaml) -------------------------------------------------------

LINE = "trajectory:\n  pieces:\n    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}\n"


@pytest.mark.parametrize(("text", "value"), [
    ("1e-6", 1e-6), ("1E3", 1000.0), ("-2.5e+3", -2500.0), (".5", 0.5), ("5.", 5.0), ("+1.5", 1.5),
    ("010", 10), ("-007", -7), ("0o17", 15), ("0x1F", 31), ("+12", 12),
    ("1:30", "1:30"), ("0b101", "0b101"), ("0o19", "0o19"), ("1_000", "1_000"), ("2001-12-14", "2001-12-14"),
    ("yes", "yes"), ("no", "no"), ("on", "on"), ("off", "off"), ("y", "y"), ("n", "n"), ("Yes", "Yes"),
    ("true", True), ("True", True), ("TRUE", True), ("false", False), ("False", False), ("FALSE", False),
    ("tRUE", "tRUE"), ("null", None), ("Null", None), ("NULL", None), ("~", None), ("", None), ("nULL", "nULL"),
    ("'010'", "010"), ("!!str 1e3", "1e3"), ("!!float 1", 1.0), ("!!int 0x10", 16),
])
def test_scalars_follow_the_yaml_1_2_core_schema(text, value):
    data = load_yaml(f"v: {text}\n")[1]["v"]
    assert data == value and type(data) is type(value)


def test_inf_and_nan_are_floats():
    data = load_yaml("a: .inf\nb: -.Inf\nc: .NaN\n")[1]
    assert data["a"] == math.inf and data["b"] == -math.inf and math.isnan(data["c"])


def test_pyyaml_own_loader_is_left_alone():
    assert yaml.safe_load("a: yes\nb: 010\nc: 1e-6\n") == {"a": True, "b": 8, "c": "1e-6"}
    assert "tag:yaml.org,2002:timestamp" in yaml.SafeLoader.yaml_constructors


def test_strict_loader_works_on_its_own():
    assert yaml.load("a: [1e-6, yes, 010]\n", Loader=StrictLoader) == {"a": [1e-6, "yes", 10]}
    for text in ("!!python/object/apply:os.system ['true']\n", "a: 1\na: 2\n", "a: !!binary aGk=\n", "a: &x [*x]\n"):
        with pytest.raises(yaml.YAMLError):
            yaml.load(text, Loader=StrictLoader)


def test_normal_anchors_and_aliases_work_and_are_not_shared():
    text = "name: alias\n" + LINE + "disturbances:\n  surge: [&c {type: constant, value: 0.5}]\n  yaw: [*c]\n"
    sc = parse_scenario(text, overrides=["disturbances.yaw.0.value=0.25"])
    assert sc.disturbances.surge[0].value == 0.5 and sc.disturbances.yaw[0].value == 0.25


def test_billion_laughs_fails_fast():
    """Refused by counting nodes before expanding them (no wall-clock bound: speed is for benchmarks)."""
    laughs = "".join(f"l{i}: &l{i} [{', '.join([f'*l{i - 1}' if i else 'lol'] * 10)}]\n" for i in range(9))
    assert len(laughs) < 600  # 10^9 nodes once expanded
    with pytest.raises(ScenarioError, match="aliases expand to more than 10000 nodes"):
        parse_scenario("name: lol\n" + LINE + laughs, "lol.yaml")


def test_duplicate_keys_name_both_lines():
    text = "name: dup\nvehicle:\n  M1: 0.25\n  Xu: 20.0\n  Yv: 45.0\n  Xu: 25.0\n" + LINE
    with pytest.raises(ScenarioError) as exc:
        parse_scenario("# a comment\n" + text, "dup.yaml")
    assert str(exc.value) == "dup.yaml:7:3: vehicle.Xu: duplicate key 'Xu' (first at line 5)"


def test_python_tags_never_run(tmp_path):
    marker = tmp_path / "ran"
    text = f"name: x\ndescription: !!python/object/apply:os.system ['touch {marker}']\n" + LINE
    with pytest.raises(ScenarioError,
                       match=r"x.yaml:2:14: description: the tag !!python/object/apply:os.system is not allowed"):
        parse_scenario(text, "x.yaml")
    assert not marker.exists()


def test_numbers_written_the_yaml_1_2_way_validate():
    sc = parse_scenario("name: n\n" + LINE + "integrator: {rtol: 1e-5, atol: 1E-9}\nvehicle: {Xu: 010, Nr: 0x1E}\n")
    assert (sc.integrator.rtol, sc.integrator.atol, sc.vehicle.Xu, sc.vehicle.Nr) == (1e-5, 1e-9, 10.0, 30.0)


@pytest.mark.parametrize(("value", "message"), [
    ("'1e-6'", "Input should be a valid number, not a string (hint: a quoted number is text; remove the quotes)"),
    ("1:30", "Input should be a valid number, not a string (hint: YAML 1.2 reads 1:30 as text"),
    ("true", "Input should be a valid number, not a boolean"),
    ("1" * 400, "number too large"),
    ("1" * 5000, "number too long (5000 characters)"),
    ("1e400", "Input should be a finite number"),
])
def test_number_fields_take_only_numbers(value, message):
    with pytest.raises((ScenarioError, ScenarioErrors)) as exc:
        parse_scenario("name: n\n" + LINE + f"vehicle: {{Xu: {value}}}\n", "n.yaml")
    assert str(exc.value).startswith(f"n.yaml:5:15: vehicle.Xu: {message}")


@pytest.mark.parametrize("value", ["yes", "on", "'true'", "1", "0"])
def test_boolean_fields_take_only_true_and_false(value):
    with pytest.raises(ScenarioErrors,
                       match=r"trajectory.allow_jumps: Input should be a valid boolean, `true` or `false`"):
        parse_scenario("name: b\n" + LINE.replace("  pieces:", f"  allow_jumps: {value}\n  pieces:"))


def test_models_are_strict_from_python_too():
    with pytest.raises(ValidationError):
        VehicleParams(Xu="20")
    with pytest.raises(ValidationError):
        IntegratorSpec(compiled="yes")
    assert VehicleParams(Xu=20).Xu == 20.0  # ints are numbers
    spec = TrajectorySpec.model_validate(
        {"pieces": [{"type": "line", "start": [0, 0], "velocity": [1, 0], "duration": 1}]})
    assert spec.pieces[0].start == (0.0, 0.0)  # a list is accepted for an (x, y) pair


def test_overrides_use_the_same_dialect():
    sc = auvctl.load_scenario(SCENARIOS / "paper_case1.yaml",
                              ["integrator.rtol=1e-5", "vehicle.Xu=010", "description=yes"])
    assert (sc.integrator.rtol, sc.vehicle.Xu, sc.description) == (1e-5, 10.0, "yes")
    with pytest.raises(ScenarioErrors,
                       match="--set integrator.compiled=on: integrator.compiled: Input should be a valid boolean"):
        auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", ["integrator.compiled=on"])
    with pytest.raises(ScenarioError, match="--set description=!!python/name:os.system: description: the tag "
                                            "!!python/name:os.system is not allowed"):
        auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", ["description=!!python/name:os.system"])
    sc = auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", ["description=a: b: c"])  # not YAML: taken as text
    assert sc.description == "a: b: c"


@pytest.mark.parametrize("text", ["0o17", "1e3", "010", "yes", "1:30", "null", "~", ".inf", "0x1F", "true"])
def test_to_yaml_quotes_text_that_would_load_as_something_else(text):
    sc = parse_scenario(f"name: q\ndescription: '{text}'\n" + LINE)
    assert sc.description == text
    assert parse_scenario(sc.to_yaml()) == sc


def test_resolved_yaml_keeps_every_gain_and_option():
    """The YAML in every log is the resolved scenario: non-default gains and options of the
    controller and of the controllers section must survive it (they were dumped as {} once)."""
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", [
        "controller.gains.k1=7.5", "controller.options.implicit_d_term=true", "controllers.smc.gains.kT=3.5",
    ])
    text = sc.to_yaml()
    assert "k1: 7.5" in text and "implicit_d_term: true" in text and "kT: 3.5" in text
    assert parse_scenario(text) == sc


def test_a_scenarios_values_validate_back_to_it():
    """What a study's run sends its worker (``scenario_values``: JSON) validates back to the same scenario, with
    the same YAML, as its YAML parsed would: every shipped scenario and suite case, overridden and not."""
    from auvctl.config.reading import load_scenario, scenario_from_values, scenario_values

    files = sorted(SCENARIOS.glob("*.yaml")) + sorted((ROOT / "auvctl" / "suites").glob("*/scenarios/*.yaml"))
    assert len(files) >= 15
    for file in files:
        for overrides in ([], ["initial_state.x=-2.5", "integrator.rtol=1e-4", "controller.name=smc"]):
            sc = load_scenario(file, overrides)
            back = scenario_from_values(scenario_values(sc), file.parent)
            assert back == sc == parse_scenario(sc.to_yaml(), base_dir=file.parent), (file, overrides)
            assert back.to_yaml() == sc.to_yaml()
    values = json.loads(scenario_values(sc))
    with pytest.raises(ValidationError, match="duration"):  # validated again, not trusted
        scenario_from_values(json.dumps({**values, "duration": -1.0}))
