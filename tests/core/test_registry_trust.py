"""What a scenario may run (issue 14, class 4): a ``module:attribute`` name is code, imported only
with the opt-in (``--allow-plugins``, ``AUVCTL_ALLOW_PLUGINS=1``, ``auvctl.allow_plugins()``), never
under ``validate``, and its prints never reach stdout. Installed entry points need no opt-in
(tests/core/test_registry.py runs one without it).

Every place a name can appear is tried with a module that leaves a marker file when it is imported:
without the opt-in the marker must never appear.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

import auvctl
from auvctl.config.overlay import with_params
from auvctl.config.reading import load_scenario
from auvctl.controllers import get_controller
from auvctl.core.errors import AuvctlError, ScenarioErrors
from auvctl.core.registry import ALLOW_PLUGINS_ENV, PluginsNotAllowedError, allow_plugins, plugins_allowed
from auvctl.studies.compare import compare
from auvctl.studies.sweep import SweepSpec, expand, read_done
from auvctl.studies.tune import run_tune
from auvctl.studies.tune_spec import TuneSpec
from auvctl.vehicles import get_vehicle
from tests.conftest import spawn_cli
from tests.paths import ROOT

MARKER = "IMPORTED"
# Imported only with the opt-in: leaves MARKER beside itself and prints on stdout (like `import this`).
MODULE = '''
import dataclasses
import pathlib

from auvctl.controllers.smc import SMC
from auvctl.vehicles.paper import PAPER

pathlib.Path(__file__).with_name("IMPORTED").write_text("imported")
print("a plugin printing on stdout when imported")
CTL = dataclasses.replace(SMC, name="trusted_ctl", description="a copy of smc for the trust tests")
BOAT = dataclasses.replace(PAPER, name="trusted_boat", description="a copy of the paper vehicle")
'''
SCENARIO = """name: trust
duration: 2.0
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
"""
CTL, BOAT = "plugin_mod:CTL", "plugin_mod:BOAT"

# Each place a scenario file can name code: (extra YAML, key path of the error).
IN_FILE = {
    "controller.name": (f"controller:\n  name: {CTL}\n", "controller.name"),
    "plant.vehicle": (f"plant:\n  vehicle: {BOAT}\n", "plant.vehicle"),
    "controllers key": (f"controllers:\n  {CTL}: {{gains: {{kT: 2.0}}}}\n", f"controllers.{CTL}.name"),
}
# Each --set override that names code.
IN_SET = {"--set controller.name": f"controller.name={CTL}", "--set plant.vehicle": f"plant.vehicle={BOAT}"}


@pytest.fixture(autouse=True)
def refused(monkeypatch):
    """Every test starts without the opt-in, whatever the environment of the test run."""
    monkeypatch.delenv(ALLOW_PLUGINS_ENV, raising=False)


@pytest.fixture
def folder(tmp_path: Path) -> Iterator[Path]:
    """A folder holding the module (not imported yet, under a name no other test uses) and a plain scenario."""
    (tmp_path / "plugin_mod.py").write_text(MODULE)
    (tmp_path / "plain.yaml").write_text(SCENARIO)
    sys.modules.pop("plugin_mod", None)
    yield tmp_path
    sys.modules.pop("plugin_mod", None)


def scenario(folder: Path, extra: str = "") -> Path:
    path = folder / "s.yaml"
    path.write_text(SCENARIO + extra)
    return path


def imported(folder: Path) -> bool:
    return (folder / MARKER).exists()


def cli(args: list[str], cwd: Path, allow_env: str | None = None) -> subprocess.CompletedProcess:
    """``auvctl ARGS`` in a real process, from ``cwd``, with the variable unset or set to ``allow_env``."""
    env = {k: v for k, v in os.environ.items() if k != ALLOW_PLUGINS_ENV}
    env["NO_COLOR"] = "1"
    if allow_env is not None:
        env[ALLOW_PLUGINS_ENV] = allow_env
    return spawn_cli(*args, env=env, cwd=cwd)


def assert_refused(message: str, name: str) -> None:
    assert f"'{name}' is a module:attribute reference" in message, message
    assert "--allow-plugins" in message and f"{ALLOW_PLUGINS_ENV}=1" in message and "nothing was imported" in message


# ---------------------------------------------------------------------------------------------
# Without the opt-in, in the library: an error, and no import


@pytest.mark.parametrize("place", IN_FILE)
def test_a_reference_in_the_file_is_a_located_error(folder, place):
    extra, key_path = IN_FILE[place]
    path = scenario(folder, extra)
    with pytest.raises(ScenarioErrors) as exc:
        load_scenario(path)
    assert f"s.yaml:{len(SCENARIO.splitlines()) + 2}:" in str(exc.value)  # the line of the name
    assert f": {key_path}: " in str(exc.value)
    assert_refused(str(exc.value), CTL if "controller" in place else BOAT)
    assert not imported(folder)


@pytest.mark.parametrize("place", IN_SET)
def test_a_reference_in_an_override_is_an_error(folder, place):
    with pytest.raises(ScenarioErrors) as exc:
        load_scenario(folder / "plain.yaml", [IN_SET[place]])
    assert str(exc.value).startswith(f"--set {IN_SET[place]}: ")  # the override, as given
    assert_refused(str(exc.value), IN_SET[place].split("=")[1])
    assert not imported(folder)


def test_the_registries_refuse_before_importing(folder):
    with pytest.raises(PluginsNotAllowedError):
        get_controller(CTL, folder)
    with pytest.raises(PluginsNotAllowedError):
        get_vehicle(BOAT, folder)
    with pytest.raises(PluginsNotAllowedError):  # even a module that is imported already
        get_controller("os:path")
    assert not imported(folder)


def test_compare_sweep_tune_and_overlays_refuse_a_reference(folder):
    sc = load_scenario(folder / "plain.yaml")
    with pytest.raises(AuvctlError, match="is a module:attribute reference"):  # compare --controllers
        compare(sc, ["smc", CTL], search_dir=folder)
    with pytest.raises(AuvctlError, match="is a module:attribute reference"):  # a sweep's controllers list
        expand(SweepSpec.model_validate({"scenario": "plain.yaml", "controllers": ["smc", CTL]}), folder)
    with pytest.raises(AuvctlError, match="is a module:attribute reference"):  # --params with a controller
        with_params(sc, CTL, ["controller.gains.kT=2.0"], folder)
    spec = TuneSpec.model_validate(dict(scenarios=["plain.yaml"], controller=CTL, params={"controller.gains.kT": "1:3"},
                                        objective="pos_err_rms", method="random", budget=1))
    with pytest.raises(AuvctlError, match="is a module:attribute reference"):
        run_tune(spec, folder, folder / "tune")
    assert not imported(folder)


def test_only_one_opens_the_door_and_a_closed_door_stays_closed_for_a_cached_reference(folder, monkeypatch):
    monkeypatch.setenv(ALLOW_PLUGINS_ENV, "yes")
    assert not plugins_allowed()
    with pytest.raises(ScenarioErrors, match=f"{ALLOW_PLUGINS_ENV} is 'yes', only 1 allows"):
        load_scenario(scenario(folder, IN_FILE["controller.name"][0]))
    assert not imported(folder)
    with allow_plugins():
        assert load_scenario(folder / "s.yaml").controller.name == CTL
    assert os.environ[ALLOW_PLUGINS_ENV] == "yes"  # restored
    assert imported(folder)
    with pytest.raises(ScenarioErrors, match="is a module:attribute reference"):  # imported, but no longer allowed
        load_scenario(folder / "s.yaml")


def test_the_refusal_the_docs_quote_is_the_one_given(tmp_path, monkeypatch):
    """docs/controllers.md (Route 1) and docs/scenario.md quote the error for the doc's p_course example."""
    controllers_doc = (ROOT / "docs" / "controllers.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- file: demo/p_course_demo.yaml -->\n```yaml\n(.*?)\n```", controllers_doc, re.S)
    assert block
    (tmp_path / "demo").mkdir()
    (tmp_path / "demo" / "p_course_demo.yaml").write_text(block.group(1) + "\n")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ScenarioErrors) as exc:
        load_scenario("demo/p_course_demo.yaml")
    message = str(exc.value)
    assert message in " ".join(controllers_doc.split())
    scenario_doc = (ROOT / "docs" / "scenario.md").read_text(encoding="utf-8")
    assert message.replace("demo/p_course_demo.yaml:16:9", "s.yaml:7:9") in scenario_doc


# ---------------------------------------------------------------------------------------------
# validate never imports; with the opt-in everything runs


def test_validating_with_the_opt_in_checks_the_syntax_and_imports_nothing(folder):
    path = scenario(folder, "".join(extra for extra, _ in IN_FILE.values()))
    with allow_plugins():
        sc = load_scenario(path, import_plugins=False)
        with pytest.raises(ScenarioErrors, match="must look like module:attribute"):
            load_scenario(folder / "plain.yaml", ["controller.name=plugin-mod:CTL"], import_plugins=False)
    assert not imported(folder)
    assert sc.controller.gains is None and sc.controllers[CTL].gains is None  # unchecked: no spec imported
    assert sc.plugin_references() == {"controller.name": CTL, "plant.vehicle": BOAT, f"controllers.{CTL}": CTL}


def test_with_the_opt_in_every_place_runs(folder):
    path = scenario(folder, "".join(extra for extra, _ in IN_FILE.values()))
    with allow_plugins():
        sc = load_scenario(path)
        assert sc.controllers[CTL].model_dump_params()["gains"]["kT"] == 2.0
        result = auvctl.simulate(sc.model_copy(update={"duration": 0.5}))
    assert result.ok, result.message
    assert result.controller["source"] == CTL
    assert imported(folder)


# ---------------------------------------------------------------------------------------------
# The command line, in real processes


@pytest.mark.parametrize(
    "command",
    [
        ["run", "s.yaml", "--out", "o.h5", "--json"],
        ["validate", "s.yaml"],
        ["batch", "plain.yaml", "--set", f"controller.name={CTL}", "--set", "controller.gains=null"],
        ["compare", "plain.yaml", "--controllers", f"smc,{CTL}", "--out", "cmp"],
        ["sweep", "study.yaml", "--out", "sw"],
        ["tune", "plain.yaml", "-c", CTL, "-p", "controller.gains.kT=1:3", "--objective", "pos_err_rms",
         "--budget", "1", "--method", "random", "--out", "tn"],
    ],
    ids=lambda c: c[0],
)
def test_cli_without_the_opt_in_exits_2_and_imports_nothing(folder, command):
    scenario(folder, IN_FILE["controller.name"][0])
    (folder / "study.yaml").write_text(f"scenario: plain.yaml\ncontrollers: [smc, {CTL}]\n")
    r = cli(command, folder)
    assert r.returncode == 2, r.stderr
    assert_refused(" ".join(r.stderr.split()), CTL)
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert not imported(folder)


@pytest.mark.parametrize("how", ["flag", "env"])
def test_cli_validate_with_the_opt_in_imports_nothing_and_says_so(folder, how):
    path = scenario(folder, "".join(extra for extra, _ in IN_FILE.values()))
    r = cli(["validate", path.name, *(["--allow-plugins"] if how == "flag" else [])], folder,
            allow_env="1" if how == "env" else None)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("s.yaml: ok: 'trust'")
    notes = " ".join(r.stderr.split())
    for key_path, name in (("controller.name", CTL), ("plant.vehicle", BOAT), (f"controllers.{CTL}", CTL)):
        assert f"note: s.yaml: {key_path}: '{name}' is a module:attribute reference, imported only when" in notes
    assert "not checked here" in notes
    assert not imported(folder)


@pytest.mark.parametrize("how", ["flag", "env"])
def test_cli_run_with_the_opt_in_works_and_a_printing_import_leaves_json_stdout_valid(folder, how):
    scenario(folder, IN_FILE["controller.name"][0] + IN_FILE["plant.vehicle"][0])
    r = cli(["run", "s.yaml", "--out", "o.h5", "--json", *(["--allow-plugins"] if how == "flag" else [])], folder,
            allow_env="1" if how == "env" else None)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)  # the module's print went to stderr
    assert summary["status"] == "success" and summary["controller"] == CTL
    assert "a plugin printing on stdout when imported" in r.stderr
    assert imported(folder)


def test_cli_sweep_workers_inherit_the_opt_in(folder):
    (folder / "study.yaml").write_text(f"scenario: plain.yaml\ncontrollers: [{CTL}]\ngrid:\n  duration: [0.5, 1.0]\n"
                                       "logs: false\n")
    r = cli(["sweep", "study.yaml", "--out", "sw", "--workers", "2", "--allow-plugins"], folder)
    assert r.returncode == 0, r.stderr
    rows = read_done(folder / "sw")
    assert len(rows) == 2 and all(row.record.ok for row in rows.values()), rows
    assert imported(folder)
