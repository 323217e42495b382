"""The controller registry: built-ins, conformance, did-you-mean, module:attribute references and entry points."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import auvctl
from auvctl.controllers import (
    UnknownControllerError,
    allow_plugins,
    check_controller,
    controller_source,
    get_controller,
    list_controllers,
    plugin_errors,
    register,
    temporary,
)
from auvctl.controllers.check import ControllerCheckError
from auvctl.controllers.smc import SMC
from auvctl.core.errors import ScenarioErrors
from auvctl.core.registry import NonConformingError
from auvctl.vehicles import UnknownVehicleError, get_vehicle, list_vehicles
from auvctl.vehicles import temporary as temporary_vehicles
from auvctl.vehicles.paper import PAPER
from tests.conftest import spawn_cli
from tests.paths import SCENARIOS

BUILT_INS = ("neso_backstepping", "no_neso", "smc")

PLUGIN = '''
import dataclasses
from auvctl.controllers.smc import SMC

SPEC = dataclasses.replace(SMC, name="{name}", description="a throwaway test controller", version="0.0.1")
NOT_A_SPEC = 42
'''

SCENARIO = """
name: plugin_run
duration: 5.0
trajectory:
  pieces:
    - {{type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}}
controller:
  name: "{ref}"
"""


def test_built_ins_are_registered_and_conform():
    names = [s.name for s in list_controllers()]
    for name in BUILT_INS:
        assert name in names
        spec = get_controller(name)
        check_controller(spec)
        assert controller_source(name) == "built-in"
        d = spec.describe()
        assert d["name"] == name and d["version"] and d["gains"]


def test_vehicles_bind_the_registry_operations_as_controllers_do():
    """Both kinds' modules bind ``Registry.operations()`` under their names: the same operations, one binding."""
    import auvctl.controllers as controllers
    import auvctl.vehicles as vehicles

    for module, kind in ((controllers, "controller"), (vehicles, "vehicle")):
        ops = module.REGISTRY.operations()
        names = ["register", "temporary", f"get_{kind}", f"check_{kind}_reference", f"{kind}_source",
                 f"list_{kind}s", f"built_in_{kind}s", "plugin_errors"]
        assert [getattr(module, name) for name in names] == list(ops)
    assert vehicles.built_in_vehicles() == ["paper", "remus100"] and vehicles.vehicle_source("paper") == "built-in"


def test_unknown_name_suggests():
    with pytest.raises(UnknownControllerError, match=r"unknown controller 'smcc'; did you mean 'smc'\?"):
        get_controller("smcc")
    with pytest.raises(UnknownControllerError, match="registered: .*neso_backstepping"):
        get_controller("zzz")


def test_register_refuses_to_shadow():
    with pytest.raises(ValueError, match="already registered"):
        register(SMC)
    with pytest.raises(TypeError):
        register("smc")  # type: ignore[arg-type]


def _controller_state() -> tuple[list[str], dict[str, str], dict[str, str]]:
    """What a user of the registry can see: the names, where each came from, the plugin errors."""
    names = [s.name for s in list_controllers()]
    return names, {n: controller_source(n) for n in names}, plugin_errors()


def test_temporary_registers_inside_the_block_only():
    before = _controller_state()
    extra = dataclasses.replace(SMC, name="scoped_a"), dataclasses.replace(SMC, name="scoped_b")
    with temporary(*extra):
        assert get_controller("scoped_a") is extra[0] and get_controller("scoped_b") is extra[1]
        assert controller_source("scoped_a") == "registered temporarily"
    assert _controller_state() == before
    with pytest.raises(UnknownControllerError, match="unknown controller 'scoped_a'"):
        get_controller("scoped_a")


def test_temporary_restores_on_error_and_undoes_a_replaced_built_in():
    before = _controller_state()
    impostor = dataclasses.replace(SMC, description="not the built-in")
    with pytest.raises(RuntimeError, match="inside the block"), temporary(impostor, replace=True):
        assert get_controller("smc") is impostor
        raise RuntimeError("inside the block")
    assert get_controller("smc") is SMC and controller_source("smc") == "built-in"
    assert _controller_state() == before


def test_temporary_refuses_to_shadow_and_keeps_nothing_of_a_refused_call():
    before = _controller_state()
    with pytest.raises(ValueError, match="already registered"), temporary(dataclasses.replace(SMC, name="first"), SMC):
        pass
    assert _controller_state() == before


def test_temporary_forgets_a_reference_resolved_inside_the_block(tmp_path):
    (tmp_path / "scoped_ref_mod.py").write_text(PLUGIN.format(name="scoped_ref"))
    with allow_plugins():
        with temporary():
            assert get_controller("scoped_ref_mod:SPEC", tmp_path).name == "scoped_ref"
            assert controller_source("scoped_ref_mod:SPEC") == "scoped_ref_mod:SPEC"
        del sys.modules["scoped_ref_mod"]  # only the registry's cache could still find it now
        with pytest.raises(UnknownControllerError, match="cannot import module 'scoped_ref_mod'"):
            get_controller("scoped_ref_mod:SPEC")


def test_a_registered_name_cannot_look_like_a_reference():
    with pytest.raises(ValueError, match="cannot contain ':'"):
        register(dataclasses.replace(SMC, name="smc:copy"))


def test_temporary_vehicles():
    names = [v.name for v in list_vehicles()]
    copy = dataclasses.replace(PAPER, name="paper_scoped")
    with temporary_vehicles(copy):
        assert get_vehicle("paper_scoped") is copy
    assert [v.name for v in list_vehicles()] == names
    with pytest.raises(UnknownVehicleError, match="unknown vehicle 'paper_scoped'"):
        get_vehicle("paper_scoped")


def test_check_controller_catches_broken_specs():
    def lazy_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
        cmd[0] = cmd[1] = 0.0  # writes no signals

    with pytest.raises(ControllerCheckError, match="did not write finite signals"):
        check_controller(dataclasses.replace(SMC, name="lazy", rhs=lazy_rhs))
    with pytest.raises(ControllerCheckError, match="signals and signal_units differ"):
        check_controller(dataclasses.replace(SMC, name="short", signal_units=SMC.signal_units[:-1]))
    with pytest.raises(ControllerCheckError, match="initial_state returned shape"):
        check_controller(dataclasses.replace(SMC, name="wrong_init", initial_state=lambda *a: np.zeros(3)))
    with pytest.raises(ControllerCheckError, match=r"collide in the log: \['s1'\]"):
        check_controller(dataclasses.replace(SMC, name="clash", states=("s1",), state_units=("m/s",)))


def test_a_controllers_entry_cannot_name_another_controller(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(ref="neso_backstepping") + "controllers:\n  smc: {name: no_neso}\n")
    with pytest.raises(ScenarioErrors, match="the entry for 'smc' names another controller"):
        auvctl.load_scenario(path)


def test_compare_finds_a_reference_named_only_on_the_command_line(tmp_path):
    """--controllers may name a module:attribute reference the scenario does not: it is looked for beside it."""
    (tmp_path / "cli_only_ctl.py").write_text(PLUGIN.format(name="cli_only"))
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(ref="neso_backstepping"))
    r = _run(["compare", str(path), "-c", "neso_backstepping,cli_only_ctl:SPEC", "--out", str(tmp_path / "o"),
              "--json", "--allow-plugins"],
             tmp_path / "nowhere", Path("/"))
    assert r.returncode == 0, r.stderr
    assert [run["status"] for run in json.loads(r.stdout)["runs"]] == ["success", "success"]


def test_module_attribute_reference_next_to_the_scenario(tmp_path):
    (tmp_path / "local_ctl_mod.py").write_text(PLUGIN.format(name="local_ctl"))
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(ref="local_ctl_mod:SPEC"))
    with allow_plugins():
        sc = auvctl.load_scenario(path)
        result = auvctl.simulate(sc)
    assert result.ok
    assert result.controller["name"] == "local_ctl"
    assert result.controller["source"] == "local_ctl_mod:SPEC"
    assert result.controller["spec"]["version"] == "0.0.1"


@pytest.mark.parametrize(
    ("ref", "fragment"),
    [
        ("local_ctl_mod2:MISSING", "has no attribute 'MISSING'"),
        ("local_ctl_mod2:NOT_A_SPEC", "is a int, not a ControllerSpec"),
        ("local_ctl_mod2:", "must look like module:attribute"),
    ],
)
def test_module_attribute_reference_errors_are_located(tmp_path, ref, fragment):
    (tmp_path / "local_ctl_mod2.py").write_text(PLUGIN.format(name="local_ctl2"))
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(ref=ref))
    with allow_plugins(), pytest.raises(ScenarioErrors) as exc:
        auvctl.load_scenario(path)
    message = str(exc.value)
    assert f"s.yaml:8:9: controller.name: unknown controller '{ref}'" in message
    assert fragment in message


def _fake_distribution(root: Path, name: str, target: str) -> None:
    """An installed-looking distribution on sys.path that declares an auvctl.controllers entry point."""
    dist = root / f"{name}-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[auvctl.controllers]\n{target}\n")


def _run(args, env_path: Path, cwd: Path) -> subprocess.CompletedProcess:
    return spawn_cli(*args, env={**os.environ, "PYTHONPATH": str(env_path), "NO_COLOR": "1"}, cwd=cwd)


def test_entry_point_plugin_is_found_listed_and_compared(tmp_path):
    plugins = tmp_path / "site"
    plugins.mkdir()
    (plugins / "throwaway_ctl.py").write_text(PLUGIN.format(name="throwaway"))
    _fake_distribution(plugins, "throwaway_ctl", "throwaway = throwaway_ctl:SPEC")
    _fake_distribution(plugins, "broken_ctl", "broken = no_such_module_abc:SPEC")
    _fake_distribution(plugins, "shadow_ctl", "smc = throwaway_ctl:SPEC")

    listed = _run(["controllers", "--json"], plugins, tmp_path)
    assert listed.returncode == 0, listed.stderr
    names = {s["name"] for s in json.loads(listed.stdout)}
    assert {"throwaway", *BUILT_INS} <= names and "broken" not in names

    human = _run(["controllers"], plugins, tmp_path)
    assert human.returncode == 0 and "throwaway" in human.stdout
    assert "broken" in human.stderr and "No module named 'no_such_module_abc'" in human.stderr
    assert "entry point smc = throwaway_ctl:SPEC: ignored, the name is taken (built-in)" in human.stderr

    scenario = tmp_path / "short.yaml"
    scenario.write_text((SCENARIOS / "paper_case2.yaml").read_text().replace("duration: 400.0", "duration: 20.0"))
    cmp = _run(["compare", str(scenario), "--controllers", "neso_backstepping,throwaway", "--out", str(tmp_path / "o"),
                "--json"], plugins, tmp_path)
    assert cmp.returncode == 0, cmp.stderr
    runs = {r["controller"]: r for r in json.loads(cmp.stdout)["runs"]}
    assert runs["throwaway"]["status"] == "success"
    assert Path(runs["throwaway"]["log"]).exists()

    broken = _run(["validate", str(scenario), "--set", "controller.name=broken"], plugins, tmp_path)
    assert broken.returncode == 2
    assert "unknown controller 'broken'" in broken.stderr and "failed to load" in broken.stderr


def _lazy_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    """Commands and derivatives, no signals: fails check_controller."""
    LAZY_CALLS.append(t)
    cmd[0] = cmd[1] = 0.0
    dxc[:] = 0.0


LAZY_CALLS: list[float] = []


def test_lookup_runs_the_conformance_check_once_per_spec():
    """gymnasium's way: the first lookup checks the spec; the verdict is kept, so the rhs runs once (the check's
    first run, which fails) however often it is looked up, and a conforming copy under the same name passes."""
    lazy = dataclasses.replace(SMC, name="lookup_lazy", rhs=_lazy_rhs)
    LAZY_CALLS.clear()
    with temporary(lazy):
        for _ in range(3):
            with pytest.raises(NonConformingError) as exc:
                get_controller("lookup_lazy")
            assert str(exc.value) == ("controller 'lookup_lazy' (registered temporarily) fails its conformance check: "
                                      f"rhs did not write finite signals {list(SMC.signals)}")
    assert len(LAZY_CALLS) == 1
    fine = dataclasses.replace(SMC, name="lookup_lazy")
    with temporary(fine):
        assert get_controller("lookup_lazy") is fine


def test_a_non_conforming_vehicle_is_refused_at_lookup():
    def backwards(xp, tau1, tau2, d1, d2, vp, ap, dxp):
        PAPER.rhs(xp, tau1, tau2, d1, d2, vp, ap, dxp)
        dxp[2] = -dxp[2]  # psi' = -r: not the kinematics of eq. (1)

    with temporary_vehicles(dataclasses.replace(PAPER, name="backwards", rhs=backwards)):
        with pytest.raises(NonConformingError, match=r"vehicle 'backwards' \(registered temporarily\) fails its "
                                                     r"conformance check: x', y', psi' are .* not the kinematics"):
            get_vehicle("backwards")


def test_a_non_conforming_controller_is_a_located_error_before_the_run(tmp_path, auvctl_cli):
    """auvctl run: exit 2, one line at the scenario's controller.name, nothing simulated and no log written."""
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(ref="cli_lazy"))
    LAZY_CALLS.clear()
    with temporary(dataclasses.replace(SMC, name="cli_lazy", rhs=_lazy_rhs)):
        r = auvctl_cli("run", str(path), "--out", str(tmp_path / "run.h5"))
    assert r.returncode == 2, r.stderr
    lines = [line for line in r.stderr.splitlines() if "fails its conformance check" in line]
    assert len(lines) == 1 and "s.yaml:8:9: controller.name: controller 'cli_lazy'" in lines[0]
    assert "did not write finite signals" in lines[0] and "Traceback" not in r.stderr
    assert len(LAZY_CALLS) == 1 and not (tmp_path / "run.h5").exists()


def test_a_non_conforming_reference_is_refused_at_lookup(tmp_path):
    (tmp_path / "bad_ref_mod.py").write_text(PLUGIN.format(name="bad_ref") + (
        "def _rhs(*args):\n    raise RuntimeError('not written yet')\n\n"
        "BROKEN = dataclasses.replace(SPEC, rhs=_rhs)\n"))
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(ref="bad_ref_mod:BROKEN"))
    with allow_plugins(), temporary(), pytest.raises(ScenarioErrors) as exc:
        auvctl.load_scenario(path)
    assert ("s.yaml:8:9: controller.name: controller 'bad_ref_mod:BROKEN' (bad_ref_mod:BROKEN) fails its "
            "conformance check: RuntimeError: not written yet") in str(exc.value)


def _python_only_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    """The SMC law behind a Python dict lookup: conforming, outside numba's subset."""
    {"law": SMC.rhs}["law"](t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig)


def test_a_controller_outside_numbas_subset_runs_with_a_warning_from_the_cli(tmp_path, auvctl_cli):
    """It conforms (the lookup check runs no numba), runs uncompiled, and the CLI says so on stderr."""
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(ref="cli_python_only").replace("duration: 5.0", "duration: 2.0"))
    with temporary(dataclasses.replace(SMC, name="cli_python_only", rhs=_python_only_rhs)):
        r = auvctl_cli("run", str(path), "--out", str(tmp_path / "run.h5"), "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["status"] == "success"
    assert ("warning: controller 'cli_python_only' is not in numba's subset; running it uncompiled ("
            in r.stderr)


def test_a_study_tells_a_controller_outside_numbas_subset_too(tmp_path, auvctl_cli):
    """auvctl batch (its runs compile in the driver first): the same warning, once."""
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(ref="batch_python_only").replace("duration: 5.0", "duration: 1.0"))
    with temporary(dataclasses.replace(SMC, name="batch_python_only", rhs=_python_only_rhs)):
        r = auvctl_cli("batch", str(path), str(path), "--workers", "1", "--json")
    assert r.returncode == 0, r.stderr
    told = "warning: controller 'batch_python_only' is not in numba's subset; running it uncompiled"
    assert r.stderr.count(told) == 1
