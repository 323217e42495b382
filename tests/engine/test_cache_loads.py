"""A first call's compile and cache loads (``auvctl.engine.bind``). Cache loads without numba's registries
(``registry_free_cache_loads``): a warm compiled run imports none of numba's lowering registries and gives the
results of a compiled one, and a cached function that hashes strings into a dict and raises loads and runs as
numba's own load does. A first run on an empty cache takes its kernels from a helper process
(``start_kernel_compile``, ``compile_beside``) and is bitwise the same. The end-to-end checks run in fresh
interpreters: this process has imported whatever other tests compiled."""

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


# ---------------------------------------------------------------------------------------------
# A first run compiles its kernel in a helper process while it compiles the closed loop


COLD = (
    "import json, sys\n"
    "from numba.core import event\n"
    "import auvctl\n"
    "from tests.engine.test_cache_loads import OVERRIDES, digest\n"
    "compiled = []\n"
    "class Names(event.Listener):\n"
    "    def on_start(self, e):\n"
    "        compiled.append(e.data['dispatcher'].py_func.__qualname__)\n"
    "    def on_end(self, e):\n"
    "        pass\n"
    f"sc = auvctl.load_scenario({str(SCENARIOS / 'paper_case1.yaml')!r}, OVERRIDES)\n"
    "with event.install_listener('numba:compile', Names()):\n"
    "    d = digest(auvctl.simulate(sc))\n"
    "print(json.dumps({'digest': d, 'compiled': compiled}))\n"
)


@pytest.mark.slow
def test_a_first_run_on_an_empty_cache_takes_its_kernels_from_the_helper_bitwise(tmp_path):
    """On an empty numba cache the integrator's and the recorder's kernels are compiled by the helper process while
    this process compiles the closed loop, and the run is bitwise this process's compiled one."""
    out = fresh(COLD, env={"NUMBA_CACHE_DIR": str(tmp_path / "cache")})
    names = [n.split("__")[0] for n in out["compiled"]]
    assert "closed_loop_rhs" in names and "record_run" not in names and "ros_run" not in names
    here = digest(auvctl.simulate(auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", OVERRIDES)))
    assert out["digest"] == here


class Dispatcher:
    """A compiled function as ``is_cached`` sees it: in numba's disk cache (its index holds an entry) or not."""

    def __init__(self, cached: bool, name: str = "ros_run") -> None:
        from types import SimpleNamespace

        index = {"sig": object()} if cached else {}
        self.overloads: dict = {}
        self.__name__ = name
        self._cache = SimpleNamespace(_cache_file=SimpleNamespace(_load_index=lambda: index))


class Bound:
    """A bound kernel as ``start_kernel_compile`` and ``compile_beside`` use it."""

    def __init__(self, kernel: bool, loops: list[bool], compile_loops=None, name: str = "ros_run") -> None:
        self.kernel, self.loops = Dispatcher(kernel, name), [Dispatcher(x) for x in loops]
        self.compile_loops = compile_loops or (lambda args: None)

    def argument_types(self, args: tuple) -> tuple:
        return ("types of", self.kernel.__name__)


class Helper:
    """A helper process that ends after ``wait`` calls (or never: ``hangs``)."""

    def __init__(self, hangs: bool = False) -> None:
        self.hangs, self.killed, self.running = hangs, False, True

    def wait(self, timeout=None):
        import subprocess

        if self.hangs and not self.killed:
            raise subprocess.TimeoutExpired("helper", timeout)
        self.running = False
        return 0

    def poll(self):
        return None if self.running else 0

    def kill(self):
        self.killed = True


def test_a_helper_compiles_the_kernels_not_cached_and_none_starts_where_it_gains_nothing(monkeypatch):
    """The helper gets every kernel that is not cached (the integrator's and the recorder's); none starts where
    every kernel is cached, the closed loop only loads, or one core is all this process may use."""
    import pickle

    from auvctl.engine import bind

    sent: list = []

    class Popen:
        def __init__(self, *args, **kwargs) -> None:
            self.stdin = self

        def write(self, data: bytes) -> None:
            sent.append(pickle.loads(data))

        def close(self) -> None:
            pass

    monkeypatch.setattr(subprocess, "Popen", Popen)
    monkeypatch.setattr(bind.os, "sched_getaffinity", lambda pid: {0, 1})
    recorder = (Bound(False, [False], name="record_run"), ())
    assert isinstance(bind.start_kernel_compile(Bound(False, [False, True]), (), [recorder]), Popen)
    assert sent.pop() == [("ros_run", ("types of", "ros_run")), ("record_run", ("types of", "record_run"))]
    assert bind.start_kernel_compile(Bound(False, [False]), (), [(Bound(True, [False], name="record_run"), ())])
    assert sent.pop() == [("ros_run", ("types of", "ros_run"))]
    assert bind.start_kernel_compile(Bound(True, [False, False]), (), [(Bound(True, [False]), ())]) is None
    assert bind.start_kernel_compile(Bound(False, [True, True]), (), [recorder]) is None
    monkeypatch.setattr(bind.os, "sched_getaffinity", lambda pid: {0})  # one core: nothing to gain
    assert bind.start_kernel_compile(Bound(False, [False, True]), (), [recorder]) is None
    assert sent == []


def test_the_helper_is_waited_for_counted_as_compile_time_and_killed_if_the_closed_loop_fails():
    """The closed loop compiles here, then the helper is waited for (its wait added to the notice's seconds); a
    helper past its time or a closed loop that raises (Ctrl-C) kills it."""
    from auvctl.engine.bind import compile_beside

    class Watch:
        seconds = 1.0

    helper, watch = Helper(), Watch()
    compile_beside(helper, Bound(False, [False]), (), watch)
    assert not helper.running and not helper.killed and watch.seconds >= 1.0
    hanging = Helper(hangs=True)
    compile_beside(hanging, Bound(False, [False]), (), None)  # past its time: killed, this process compiles
    assert hanging.killed

    def broken(args):
        raise KeyboardInterrupt

    helper = Helper()
    with pytest.raises(KeyboardInterrupt):
        compile_beside(helper, Bound(False, [False], broken), (), None)
    assert helper.killed
