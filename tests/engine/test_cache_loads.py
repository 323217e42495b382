"""numba's cache loads without its registries (``auvctl.engine.bind.registry_free_cache_loads``): a warm compiled
run imports none of numba's lowering registries and gives the results of a compiled one, and a cached function
that hashes strings into a dict and raises loads and runs as numba's own load does.
Each check runs in fresh interpreters: this process has imported whatever other tests compiled."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import auvctl
from tests.paths import ROOT, SCENARIOS

pytest.importorskip("numba")
REGISTRIES = ("numba.np.linalg", "numba.np.npyimpl", "numba.typed.typeddict", "numba.np.polynomial.polynomial_core")
OVERRIDES = ["duration=5"]


def digest(result: auvctl.SimulationResult) -> str:
    """The bytes of every signal of ``result``, hashed: equal only where the runs are bitwise the same."""
    import hashlib

    h = hashlib.sha256(np.ascontiguousarray(result.time).tobytes())
    for group in result.signals.values():
        for data in group.values():
            h.update(np.ascontiguousarray(data).tobytes())
    return h.hexdigest()


def fresh(code: str, env: dict | None = None, cwd: str = str(ROOT)) -> dict:
    """The JSON that ``code`` prints last, run in a fresh interpreter."""
    p = subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=600,
                       env={**os.environ, **(env or {})})
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout.splitlines()[-1])


RUN = (
    "import json, sys\n"
    "import auvctl\n"
    "from tests.engine.test_cache_loads import OVERRIDES, REGISTRIES, digest\n"
    f"sc = auvctl.load_scenario({str(SCENARIOS / 'paper_case1.yaml')!r}, OVERRIDES)\n"
    "d = digest(auvctl.simulate(sc))\n"
    "print(json.dumps({'digest': d, 'registries': [m for m in REGISTRIES if m in sys.modules]}))\n"
)


def test_a_warm_compiled_run_imports_no_registry_and_is_bitwise_a_compiled_one():
    """The second of two fresh processes loads every kernel and the closed loop from numba's cache (the first
    may compile them, which imports the registries): it imports none of them, and its signals are bitwise
    those of the first and of this process's compiled run."""
    first = fresh(RUN)
    second = fresh(RUN)
    assert second["registries"] == []
    here = digest(auvctl.simulate(auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", OVERRIDES)))
    assert first["digest"] == second["digest"] == here


PLUGIN = '''
import numpy as np
from numba import njit


@njit(cache=True)
def work(n, a):
    d = {}
    for i in range(n):
        d[str(i)] = i
    s = 0
    for k in d:
        s += hash(k) % 7
    if n > 100:
        raise ValueError("too many", n)
    return s + len(d) + a.sum()
'''

CALL = (
    "import json, sys\n"
    "import numpy as np\n"
    "from contextlib import nullcontext\n"
    "from auvctl.engine.bind import registry_free_cache_loads\n"
    "import plugin_mod\n"
    "a = np.array([[2.0, 1.0], [1.0, 3.0]])\n"
    "with (registry_free_cache_loads() if sys.argv[-1] == 'light' else nullcontext()):\n"
    "    value = plugin_mod.work(10, a)\n"
    "    try:\n"
    "        plugin_mod.work(101, a)\n"
    "        raised = None\n"
    "    except ValueError as exc:\n"
    "        raised = str(exc)\n"
    "print(json.dumps({'value': value, 'raised': raised, 'cached': bool(plugin_mod.work.stats.cache_hits),\n"
    "                  'polynomial': 'numba.np.polynomial.polynomial_core' in sys.modules}))\n"
)


def test_a_cached_plugin_that_hashes_and_raises_loads_as_numbas_own_load_does(tmp_path):
    """A cached function of plain numba (strings hashed into a dict: the hash secret's symbols; an exception
    with a value) gives, loaded without the registries, what it gives compiled and loaded numba's way (the
    hash of a str is the process's: PYTHONHASHSEED fixes it)."""
    (tmp_path / "plugin_mod.py").write_text(PLUGIN)
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONHASHSEED": "0",
           "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}

    def call(how: str) -> dict:
        return fresh(CALL.replace("sys.argv[-1]", repr(how)), env=env, cwd=str(tmp_path))

    compiled = call("numba")
    own_load, light = call("numba"), call("light")
    assert not compiled["cached"] and own_load["cached"] and light["cached"]
    assert own_load["polynomial"] and not light["polynomial"]  # a registry that it does not use
    for out in (own_load, light):
        assert (out["value"], out["raised"]) == (compiled["value"], compiled["raised"])
    assert compiled["raised"] == "('too many', 101)"
