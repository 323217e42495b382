"""Start-up of the command line: what `auvctl run` imports, and the cuts that keep a warm run short.

Each check runs in a fresh interpreter (``sys.modules`` of this test process holds whatever other tests
imported). What `auvctl run` must not import, ever: the plotting, dataset and cluster libraries;
before its kernel runs: numba and h5py; during a compiled run: the whole of scipy.linalg (numba asks
only for its BLAS wrappers, ``auvctl.engine.bind.load_blas``).
"""

from __future__ import annotations

import json
import subprocess
import sys

from auvctl.cli import COMMANDS, app, app_for
from tests.conftest import invoke_app
from tests.paths import ROOT

NEVER = ("scipy.linalg", "scipy.integrate", "matplotlib", "xarray", "h5netcdf", "dask", "distributed", "pandas")
# every module the `run` command imports before it simulates (auvctl.cli.run imports them in its body)
RUN_PATH = ("auvctl.cli", "auvctl.config.reading", "auvctl.core.strict_json", "auvctl.io.log",
            "auvctl.studies.folders", "auvctl.studies.runs", "auvctl.simulation")


def loaded_after(code: str, *args: str) -> dict:
    """Run ``code`` in a fresh interpreter (in the repository, with ``args`` as ``sys.argv[1:]``); the
    ``NEVER`` modules, numba and h5py that it left imported, and its exit code."""
    script = (
        "import json, sys\n"
        f"watch = {(*NEVER, 'numba', 'h5py')!r}\n"
        "code = 0\n"
        "try:\n"
        + "".join(f"    {line}\n" for line in code.splitlines())
        + "except SystemExit as exc:\n"
        "    code = exc.code\n"
        "print(json.dumps({'loaded': [m for m in watch if m in sys.modules], 'code': code}))\n"
    )
    p = subprocess.run([sys.executable, "-c", script, *args], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.splitlines()[-1])


def test_run_path_imports_no_heavy_library():
    """Importing the command line and everything `auvctl run` imports before simulating loads no numba,
    h5py, scipy.linalg, plotting, dataset or cluster library."""
    out = loaded_after("\n".join(f"import {module}" for module in RUN_PATH))
    assert out["loaded"] == []


def test_compiled_run_imports_no_scipy_linalg(tmp_path):
    """A whole compiled `auvctl run` (numba's cache load included) writes its log without importing
    scipy.linalg or any library it does not use."""
    log = tmp_path / "case1.h5"
    out = loaded_after("from auvctl.cli import main\nmain()", "run", str(ROOT / "scenarios" / "paper_case1.yaml"),
                       "--set", "duration=5", "--out", str(log), "--json")
    assert out["code"] == 0 and log.exists()
    assert out["loaded"] == ["numba", "h5py"]


def test_load_blas_keeps_numba_blas_and_scipy_linalg():
    """``load_blas`` loads scipy's BLAS wrappers without scipy.linalg; numba still finds BLAS, and a
    later ``import scipy.linalg`` works, with the same wrappers."""
    code = (
        "import sys\n"
        "from auvctl.engine.bind import load_blas\n"
        "load_blas()\n"
        "assert 'scipy.linalg.cython_blas' in sys.modules and 'scipy.linalg' not in sys.modules\n"
        "from numba.np import arraymath\n"
        "assert arraymath._HAVE_BLAS and 'scipy.linalg' not in sys.modules\n"
        "import numpy as np\n"
        "import scipy.linalg\n"
        "from scipy.linalg import cython_blas\n"
        "assert cython_blas is sys.modules['scipy.linalg.cython_blas']\n"
        "assert np.allclose(scipy.linalg.solve(np.diag([2.0, 4.0]), np.ones(2)), [0.5, 0.25])\n"
    )
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr


def test_app_for_builds_only_the_named_command():
    """``main`` parses with only the command the arguments name (after the top-level options), and with
    every command when they name none or an unknown one; a command's help is the same either way."""
    names = [function.__name__ for function, _ in COMMANDS]
    for args in (["run", "x.yaml"], ["--debug", "run", "x.yaml", "--json"]):
        assert [c.callback.__name__ for c in app_for(args).registered_commands] == ["run"]
    for args in ([], ["--help"], ["--version"], ["nosuch"]):
        assert app_for(args) is app
    assert [c.callback.__name__ for c in app.registered_commands] == names
    for name in names:
        alone = invoke_app(app_for([name]), name, "--help")
        full = invoke_app(app, name, "--help")
        assert alone.returncode == full.returncode == 0
        assert (alone.stdout, alone.stderr) == (full.stdout, full.stderr)


def test_cycle_collection_paused_restores_the_collector():
    """The collector is off within the block, and as it was after it with the block's heap frozen, also
    when the block raises."""
    code = (
        "import gc\n"
        "from auvctl.cli.run import cycle_collection_paused\n"
        "try:\n"
        "    with cycle_collection_paused():\n"
        "        assert not gc.isenabled() and gc.get_freeze_count() == 0\n"
        "        raise KeyError('x')\n"
        "except KeyError:\n"
        "    pass\n"
        "assert gc.isenabled() and gc.get_freeze_count() > 0\n"
        "gc.disable()\n"
        "with cycle_collection_paused():\n"
        "    assert not gc.isenabled()\n"
        "assert not gc.isenabled()\n"
    )
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr


def test_main_freezes_the_heap_at_exit():
    """``main`` leaves the heap to the operating system at exit (``gc.freeze`` from atexit), not to
    the cyclic collector."""
    code = (
        "import atexit, gc\n"
        "from auvctl.cli import main\n"
        "try:\n"
        "    main()\n"
        "except SystemExit:\n"
        "    pass\n"
        "assert gc.get_freeze_count() == 0\n"
        "atexit._run_exitfuncs()\n"
        "assert gc.get_freeze_count() > 0\n"
    )
    p = subprocess.run([sys.executable, "-c", code, "--version"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
