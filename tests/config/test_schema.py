"""The editors' JSON Schemas (schemas/*.json, written by ``auvctl schema``): generated from the models,
never drifting from them, every shipped file valid against its schema and naming it on its first
line, and a typo'd key an error there as it is in auvctl."""

from __future__ import annotations

import copy
import dataclasses
import json
import os
from pathlib import Path
from typing import Any

import pytest
from jsonschema import Draft202012Validator, ValidationError

from auvctl.analysis.metrics import METRICS, metric, run_schema
from auvctl.analysis.metrics import temporary as temporary_metric
from auvctl.config.reading import parse_scenario
from auvctl.config.schema import DIALECT, scenario_schema
from auvctl.config.strict_yaml import dump, load
from auvctl.controllers import temporary
from auvctl.controllers.smc import SMC
from auvctl.core.errors import ScenarioErrors
from auvctl.core.outcome import Reason
from auvctl.result import RunRecord
from tests.conftest import invoke_cli
from tests.paths import BAD, ROOT, SCENARIOS

SCHEMAS = ROOT / "schemas"
KINDS = ("scenario", "sweep", "tune")  # the files' schemas; "run" is a run's JSON row (schemas/run.json)
GENERATED = (*KINDS, "run")
MODELINE = "# yaml-language-server: $schema="


def shipped() -> dict[Path, str]:
    """Every shipped scenario, sweep and tune file, with its kind (the tuner's best.yaml overlays are no such file)."""
    files = {path: "scenario" for path in [*SCENARIOS.glob("*.yaml"), ROOT / "results/tuned/train_case2_b.yaml"]}
    files.update({path: "sweep" for path in (SCENARIOS / "sweeps").glob("*.yaml")})
    files.update({path: "tune" for path in (ROOT / "results/tuned").glob("*.tune.yaml")})
    return dict(sorted(files.items()))


def validator(kind: str) -> Draft202012Validator:
    return Draft202012Validator(json.loads((SCHEMAS / f"{kind}.json").read_text()))


def data_of(path: Path) -> Any:
    """A YAML file read by auvctl's own loader (YAML 1.2, as auvctl reads it)."""
    return load(path.read_text(encoding="utf-8"), str(path))[1]


def schema_errors(kind: str, data: Any) -> list[str]:
    """The schema's messages on ``data``, those of the branches of anyOf and oneOf included."""

    def messages(error: ValidationError) -> list[str]:
        return [error.message, *(m for branch in error.context or () for m in messages(branch))]

    return [m for error in validator(kind).iter_errors(data) for m in messages(error)]


def auvctl_errors(data: dict) -> list[str]:
    """auvctl's own verdict on scenario data (its located messages, none when valid)."""
    try:
        parse_scenario(dump(data), "case.yaml")
    except ScenarioErrors as exc:
        return [e.message for e in exc.errors]
    return []


def test_the_shipped_files_are_all_found():
    kinds = list(shipped().values())
    assert kinds.count("scenario") >= 7 and kinds.count("sweep") >= 1 and kinds.count("tune") >= 3


@pytest.mark.parametrize("kind", GENERATED)
def test_committed_schema_is_what_auvctl_schema_writes(kind, tmp_path):
    r = invoke_cli("schema", "--kind", kind)
    assert r.returncode == 0, r.stderr
    committed = (SCHEMAS / f"{kind}.json").read_text()
    assert r.stdout == committed, f"schemas/{kind}.json is stale: auvctl schema --kind {kind} --out schemas/{kind}.json"
    out = tmp_path / "deep" / f"{kind}.json"
    out.parent.mkdir()
    out.write_text("old")
    r = invoke_cli("schema", "--kind", kind, "--out", str(out))
    assert r.returncode == 0 and r.stdout == "" and f"wrote {out}" in r.stderr, r.stderr
    assert out.read_text() == committed  # replaced
    made = tmp_path / "new" / "sub" / f"{kind}.json"  # a missing folder is made, as by every command's --out
    assert invoke_cli("schema", "--kind", kind, "--out", str(made)).returncode == 0
    assert made.read_text() == committed


@pytest.mark.parametrize("kind", GENERATED)
def test_schemas_are_draft_2020_12(kind):
    schema = json.loads((SCHEMAS / f"{kind}.json").read_text())
    assert schema["$schema"] == DIALECT
    Draft202012Validator.check_schema(schema)


MAPPINGS = ("properties", "patternProperties", "$defs")  # name -> schema, not schemas themselves


def walk(node: Any, path: tuple = ()) -> Any:
    """(path, schema) for every schema inside ``node``, leaving out the conditions of if/then."""
    if isinstance(node, list):
        for i, value in enumerate(node):
            yield from walk(value, (*path, i))
    elif isinstance(node, dict):
        yield path, node
        for key, value in node.items():
            if key in MAPPINGS:
                for name, schema in value.items():
                    yield from walk(schema, (*path, key, name))
            elif key != "if":
                yield from walk(value, (*path, key))


@pytest.mark.parametrize("kind", KINDS)
def test_every_object_forbids_other_keys_and_every_key_is_described(kind):
    schema = json.loads((SCHEMAS / f"{kind}.json").read_text())
    objects = 0
    for path, node in walk(schema):
        if "properties" in node and path[-1:] != ("then",):  # a then-branch narrows its object's keys
            objects += 1
            assert node.get("additionalProperties") is False, path
        for name, prop in node.get("properties", {}).items():
            assert "description" in prop or "$ref" in prop or "const" in prop, (*path, name)
    assert objects >= {"scenario": 25, "sweep": 1, "tune": 1}[kind]


def test_descriptions_carry_units():
    defs = json.loads((SCHEMAS / "scenario.json").read_text())["$defs"]
    assert "[N/s]" in defs["ActuatorParams"]["properties"]["tau1_max"]["description"]
    assert "[s]" in defs["IntegratorSpec"]["properties"]["step"]["description"]
    assert "[1/s]" in defs["SmcGains"]["properties"]["lam1"]["description"]
    assert "[m/s]" in defs["Line"]["properties"]["velocity"]["description"]
    sweep = json.loads((SCHEMAS / "sweep.json").read_text())
    assert "[s]" in sweep["properties"]["run_timeout"]["description"]


@pytest.mark.parametrize("path", list(shipped()), ids=lambda p: str(p.relative_to(ROOT)))
def test_shipped_file_names_its_schema_and_validates(path):
    kind = shipped()[path]
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith(MODELINE), f"{path}: the first line must be {MODELINE}..."
    target = first.removeprefix(MODELINE)
    assert not os.path.isabs(target)
    assert (path.parent / target).resolve() == SCHEMAS / f"{kind}.json"
    assert schema_errors(kind, data_of(path)) == []


def paper_case2() -> dict:
    return data_of(SCENARIOS / "paper_case2.yaml")


def changed(data: dict, dotted: str, value: Any) -> dict:
    """A copy of ``data`` with ``a.b.0.c`` set to ``value``."""
    out = copy.deepcopy(data)
    *parents, last = dotted.split(".")
    target: Any = out
    for key in parents:
        target = target[int(key)] if isinstance(target, list) else target.setdefault(key, {})
    target[int(last) if isinstance(target, list) else last] = value
    return out


TYPOS = {  # a misspelt key at each depth, in each kind of file
    "top level": ("durationn", 10.0),
    "section": ("integrator.rtoll", 1e-6),
    "gain": ("controller.gains.k1x", 1.0),
    "piece": ("trajectory.pieces.0.raduis", 5.0),
    "disturbance term": ("disturbances.surge.0.amplitud", 1.0),
    "other controller": ("controllers.smc.gains.lamb1", 1.0),
}


@pytest.mark.parametrize("case", list(TYPOS))
def test_a_typo_is_an_unknown_key_in_the_schema_and_in_auvctl(case):
    dotted, value = TYPOS[case]
    data = changed(paper_case2(), dotted, value)
    key = dotted.rsplit(".", 1)[-1]
    assert any(f"'{key}' was unexpected" in m for m in schema_errors("scenario", data)), schema_errors("scenario", data)
    assert any(f"{dotted}: unknown key" in m for m in auvctl_errors(data)), auvctl_errors(data)


@pytest.mark.parametrize(("kind", "path", "key"), [
    ("sweep", SCENARIOS / "sweeps/paper_case2_robustness.yaml", "sampels"),
    ("tune", ROOT / "results/tuned/smc.tune.yaml", "budgte"),
])
def test_a_typo_in_a_sweep_or_tune_file(kind, path, key):
    data = {**data_of(path), key: 3}
    assert any(f"'{key}' was unexpected" in m for m in schema_errors(kind, data))


GAINS = {  # (controller section, valid for auvctl and the schema)
    "neso gains, name left out": ({"gains": {"k1": 5.0}}, True),
    "smc with its gains": ({"name": "smc", "gains": {"lam1": 2.0}}, True),
    "smc with a neso gain": ({"name": "smc", "gains": {"k1": 5.0}}, False),
    "no_neso with a neso-only gain": ({"name": "no_neso", "gains": {"k11": 100.0}}, False),
    "smc with an option it lacks": ({"name": "smc", "options": {"beta_dot_in_rs": True}}, False),
    "smc with null gains": ({"name": "smc", "gains": None}, True),
    "smc with a negative gain": ({"name": "smc", "gains": {"eta1": -1.0}}, False),
    "unknown name": ({"name": "smcc"}, False),
}


@pytest.mark.parametrize("case", list(GAINS))
def test_gains_and_options_follow_the_controller_name(case):
    section, valid = GAINS[case]
    data = {**paper_case2(), "controller": section, "controllers": {}}
    assert (schema_errors("scenario", data) == []) is valid
    assert (auvctl_errors(data) == []) is valid


def test_controllers_section_keys_are_controller_names():
    base = paper_case2()
    assert schema_errors("scenario", changed(base, "controllers.smc", {"gains": {"lam1": 2.0}})) == []
    assert schema_errors("scenario", changed(base, "controllers.smc", None)) == []
    assert schema_errors("scenario", changed(base, "controllers.smc", {"gains": {"k1": 2.0}}))
    assert schema_errors("scenario", changed(base, "controllers.smcc", {}))
    assert schema_errors("scenario", changed(base, "controllers.mymod:SPEC", {"gains": {"anything": 1}})) == []


def test_a_reference_leaves_its_gains_to_its_own_spec():
    data = {**paper_case2(), "controller": {"name": "my_controllers:SPEC", "gains": {"anything": 1.0}}}
    assert schema_errors("scenario", data) == []
    assert schema_errors("scenario", {**data, "controller": {"name": "../evil:SPEC"}})


def test_vehicle_parameters_follow_plant_vehicle():
    remus = data_of(SCENARIOS / "remus_case1.yaml")
    assert schema_errors("scenario", changed(remus, "plant.params", {"m": 31.0})) == []
    assert schema_errors("scenario", changed(remus, "plant.params", {"mass": 31.0}))
    paper = paper_case2()
    assert schema_errors("scenario", changed(paper, "plant.params", {"M1": 0.3}))  # its parameters are vehicle:
    assert schema_errors("scenario", changed(paper, "vehicle.M1", 0.3)) == []
    assert schema_errors("scenario", changed(paper, "vehicle.M11", 0.3))


# The bad scenarios of tests/data/bad whose fault a JSON Schema can state (the others are beyond it:
# finite numbers, YAML syntax, sizes, cross-key rules): the schema refuses them as auvctl does.
SCHEMA_REFUSES = [
    "typo_key", "limits_unknown_key", "unknown_piece", "unknown_integrator", "unknown_controller",
    "gain_of_other_controller", "no_neso_gain_of_neso", "smc_option", "controllers_unknown_name",
    "controllers_section_bad_gain", "velocity_three", "bezier_control_short", "arc_missing_radius",
    "disturbance_unknown_type", "disturbance_missing_type", "disturbance_bad_coupling", "missing_trajectory",
    "quoted_number", "yes_boolean", "on_boolean", "int_boolean", "sexagesimal", "binary_number", "section_null",
    "negative_gain", "smc_negative_gain", "negative_duration", "bad_name", "name_is_number", "reference_bad_syntax",
]


@pytest.mark.parametrize("name", SCHEMA_REFUSES)
def test_bad_scenarios_that_a_schema_can_state_are_refused(name):
    assert schema_errors("scenario", data_of(BAD / f"{name}.yaml"))


def test_a_registered_controller_gets_its_gains_in_the_generated_schema():
    with temporary(dataclasses.replace(SMC, name="smc_copy")):
        check = Draft202012Validator(scenario_schema())
    base = paper_case2()
    assert not list(check.iter_errors({**base, "controller": {"name": "smc_copy", "gains": {"lam1": 2.0}}}))
    assert list(check.iter_errors({**base, "controller": {"name": "smc_copy", "gains": {"k1": 2.0}}}))
    assert "smc_copy" not in (SCHEMAS / "scenario.json").read_text()  # the committed one: built-ins only


def run_row_errors(row: Any) -> list[str]:
    """The committed run schema's messages on ``row``."""
    return [e.message for e in validator("run").iter_errors(row)]


def test_every_metric_is_named_in_the_run_schema_with_its_unit_and_direction():
    named = json.loads((SCHEMAS / "run.json").read_text())["properties"]["metrics"]["properties"]
    assert list(named) == list(METRICS)  # every built-in, in definition order
    assert {"cross_track_rms", "cross_track_max", "cross_track_mean_after", "cross_track_final",
            "along_track_rms", "along_track_final"} <= set(named)
    assert named["cross_track_max"]["description"].endswith("[m]; lower is better")
    assert named["pos_err_max_time"]["description"].endswith("[s]; no direction")
    assert named["sat_frac_T"]["description"].endswith("[1]; lower is better")


def test_a_registered_metric_is_named_in_the_generated_run_schema():
    @metric("m/s", lower_is_better=False)
    def surge_margin(r, transient):
        """Margin of surge speed."""
        return 1.0

    with temporary_metric(surge_margin):
        named = run_schema()["properties"]["metrics"]["properties"]
    assert named["surge_margin"]["description"] == "Margin of surge speed. [m/s]; higher is better"
    assert "surge_margin" not in (SCHEMAS / "run.json").read_text()  # the committed one: built-ins only


def test_the_run_schema_has_exactly_the_keys_of_a_row():
    record = RunRecord.failed(Reason.TIMEOUT, "too slow", run_id="a", scenario="s", controller="c")
    schema = json.loads((SCHEMAS / "run.json").read_text())
    assert set(record.to_row()) == set(schema["properties"])
    assert set(record.to_row(timings=False)) == set(schema["required"])  # a reproducible row is complete
    assert run_row_errors(record.to_row()) == run_row_errors(record.to_row(timings=False)) == []


def test_a_real_run_row_and_its_metrics_file_validate_against_the_run_schema(tmp_path):
    log = tmp_path / "case1.h5"
    r = invoke_cli("run", str(SCENARIOS / "paper_case1.yaml"), "--set", "duration=5", "--json",
                   "--out", str(log))
    assert r.returncode == 0, r.stderr
    row = json.loads(r.stdout)
    assert row["metrics"]["cross_track_rms"] is not None  # the cross-track metrics are in a run's row
    assert run_row_errors(row) == []
    assert run_row_errors(json.loads((tmp_path / "case1.metrics.json").read_text())) == []
    # and the schema is no rubber stamp: a mistyped metric, a wrong status, a stray key are each refused
    assert run_row_errors({**row, "metrics": {**row["metrics"], "cross_track_rms": "1.0"}})
    assert run_row_errors({**row, "status": "ok"})
    assert run_row_errors({**row, "metircs": {}})
    assert run_row_errors({**row, "metrics": {**row["metrics"], "plugin_metric": 2.0}}) == []  # a plugin's
    assert run_row_errors({**row, "metrics": {**row["metrics"], "plugin_metric": "x"}})
