"""Meta-tests that keep the house honest: no private name crosses a module boundary, imports run one
way (the import-linter contract of pyproject.toml), and every registered controller and vehicle
passes its conformance check.

(That ``auvctl --help`` and the light commands load none of numba, scipy, h5py and matplotlib is
checked in a subprocess by tests/engine/test_engine.py::test_start_up_imports_no_heavy_library.)
"""

from __future__ import annotations

import ast
import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auvctl.controllers import check_controller, list_controllers
from auvctl.vehicles import check_vehicle, list_vehicles
from auvctl.vehicles.check import VehicleCheckError
from auvctl.vehicles.paper import PAPER, plant_rhs
from tests.paths import ROOT

PACKAGE = ROOT / "auvctl"


def module_name(path: Path) -> str:
    """``auvctl/engine/loop.py`` -> ``auvctl.engine.loop``; a package's ``__init__.py`` -> the package."""
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def is_module(name: str) -> bool:
    """True when ``name`` is a module or package of auvctl (a file or folder under auvctl/)."""
    path = PACKAGE.parent.joinpath(*name.split("."))
    return name.split(".")[0] == "auvctl" and (path.with_suffix(".py").is_file() or (path / "__init__.py").is_file())


def is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _resolve(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    """The absolute module a ``from ... import`` reads (relative imports resolved against ``module``)."""
    if node.level == 0:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, node.module] if node.module else base)


def _dotted(node: ast.expr) -> list[str] | None:
    """``a.b.c`` as ["a", "b", "c"]; None for anything but names and attributes."""
    if isinstance(node, ast.Name):
        return [node.id]
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return None if head is None else [*head, node.attr]
    return None


def private_uses(source: str, module: str, is_package: bool = False) -> list[str]:
    """Private names of *other* auvctl modules that ``source`` (the module ``module``) imports or
    reads as an attribute of an imported module, as ``line: what`` strings; imports inside
    functions count too."""
    tree = ast.parse(source)
    bound: dict[str, str] = {}  # local name -> the auvctl module it is bound to
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "auvctl":
                    if alias.asname:
                        bound[alias.asname] = alias.name
                    else:
                        bound["auvctl"] = "auvctl"
        elif isinstance(node, ast.ImportFrom):
            source_module = _resolve(node, module, is_package)
            if source_module.split(".")[0] != "auvctl":
                continue
            for alias in node.names:
                if is_private(alias.name) and source_module != module:
                    found.append(f"{node.lineno}: from {source_module} import {alias.name}")
                if is_module(f"{source_module}.{alias.name}"):
                    bound[alias.asname or alias.name] = f"{source_module}.{alias.name}"
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and is_private(node.attr):
            chain = _dotted(node.value)
            if chain and chain[0] in bound:
                owner = ".".join([bound[chain[0]], *chain[1:]])
                if is_module(owner) and owner != module:
                    found.append(f"{node.lineno}: {'.'.join(chain)}.{node.attr} (of {owner})")
    return found


# --- (a) no private name imported across modules ---------------------------------------------


@pytest.mark.parametrize(
    ("source", "module", "expected"),
    [
        ("from auvctl.studies.sweep import _append\n", "auvctl.studies.tune",
         ["1: from auvctl.studies.sweep import _append"]),
        ("from .sweep import _append, run\n", "auvctl.studies.tune", ["1: from auvctl.studies.sweep import _append"]),
        ("from . import _helpers\n", "auvctl.studies.tune", ["1: from auvctl.studies import _helpers"]),
        ("def f():\n    from auvctl.io.log import _atomic_write\n", "auvctl.cli",
         ["2: from auvctl.io.log import _atomic_write"]),
        ("from auvctl.engine import drivers as d\nd._kernel\n", "auvctl.simulation",
         ["2: d._kernel (of auvctl.engine.drivers)"]),
        ("import auvctl.engine.drivers\nauvctl.engine.drivers._kernel\n", "auvctl.simulation",
         ["2: auvctl.engine.drivers._kernel (of auvctl.engine.drivers)"]),
        ("import auvctl.engine.drivers as d\nd._kernel()\n", "auvctl.simulation",
         ["2: d._kernel (of auvctl.engine.drivers)"]),
        # allowed: public names, dunders, a module's own private names, private attributes of objects
        ("from auvctl.studies.sweep import run, __doc__\nfrom auvctl import __version__\n", "auvctl.studies.tune", []),
        ("from .base import _own\n", "auvctl.vehicles.base", []),
        ("from auvctl.vehicles import get_vehicle\nget_vehicle('paper')._cache\nself._x\n", "auvctl.engine.loop", []),
        ("import numpy as np\nfrom numpy import _core\n", "auvctl.engine.loop", []),
    ],
)
def test_the_private_name_scanner(source, module, expected):
    """The scanner used below finds what it should and nothing else."""
    assert private_uses(source, module) == expected


def test_no_module_uses_another_modules_private_names():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        uses = private_uses(path.read_text(encoding="utf-8"), module_name(path), path.name == "__init__.py")
        found += [f"{path.relative_to(ROOT)}:{use}" for use in uses]
    assert not found, "private names used across modules (make them public where they belong):\n" + "\n".join(found)


# --- (b) imports run one way --------------------------------------------------------------------


def test_the_import_contract_is_kept():
    """The layers of pyproject.toml's [tool.importlinter]: a new upward import (even a lazy one) fails here."""
    tool = Path(sys.executable).parent / "lint-imports"
    if not tool.exists():
        pytest.skip(f"lint-imports is not installed next to {sys.executable} (pip install -e '.[test]')")
    r = subprocess.run([str(tool), "--no-cache"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0 and " 0 broken" in r.stdout, r.stdout + r.stderr


# --- (d) every registered controller and vehicle conforms ---------------------------------------


@pytest.mark.parametrize("spec", list_controllers(), ids=lambda s: s.name)
def test_every_registered_controller_passes_check_controller(spec):
    check_controller(spec)


@pytest.mark.parametrize("spec", list_vehicles(), ids=lambda s: s.name)
def test_every_registered_vehicle_passes_check_vehicle(spec):
    check_vehicle(spec)


def _no_yaw_kinematics(xp, tau1, tau2, d1, d2, vp, ap, dxp):
    plant_rhs(xp, tau1, tau2, d1, d2, vp, ap, dxp)
    dxp[2] = 0.0


def _leaves_tau_r(xp, tau1, tau2, d1, d2, vp, ap, dxp):
    plant_rhs(xp, tau1, tau2, d1, d2, vp, ap, dxp)
    dxp[7] = np.nan


@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        ({"rhs": _no_yaw_kinematics}, r"not the kinematics of eq. \(1\)"),
        ({"rhs": _leaves_tau_r}, r"did not write finite derivatives of \['tau_r'\]"),
        ({"name": "a:b"}, "needs a plain name"),
        ({"version": ""}, "needs a version string"),
        ({"nominal": lambda p: p.to_array()}, "nominal must return VehicleParams"),
        ({"apply_mismatch": lambda p, m: p.model_copy(update={"Xu": 2 * p.Xu})}, "no mismatch must leave"),
    ],
)
def test_check_vehicle_catches_broken_specs(change, fragment):
    with pytest.raises(VehicleCheckError, match=fragment):
        check_vehicle(dataclasses.replace(PAPER, **change))
