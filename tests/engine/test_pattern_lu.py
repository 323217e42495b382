"""The Rosenbrock step's LU as straight-line code per pattern (``auvctl.engine.pattern_lu``, issue 27). The
oracle: the symbolic LU's loops (``kernels.linalg.sparse_lu_factor``, ``sparse_lu_solve``, themselves held to
numpy's pivoted solve in ``test_sparsity.py``), which the compiled code must match bit for bit, pivot refusals,
NaNs and a wrong-sized matrix included; and a compiled Rosenbrock run against the pure-Python kernel's.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import auvctl
from auvctl.controllers import list_controllers
from auvctl.engine.kernels import rosenbrock as ros
from auvctl.engine.kernels.linalg import identity_minus, sparse_lu_factor, sparse_lu_solve
from auvctl.engine.loop import ClosedLoop
from auvctl.engine.pattern_lu import (
    STRAIGHT_LINE_MOST,
    compiled_lu,
    elimination_key,
    multiply_adds,
    pattern_lu,
    reference_lu,
    symbolic_entries,
)
from auvctl.engine.sparsity import elimination, pattern
from auvctl.vehicles import list_vehicles
from tests.paths import ROOT, SCENARIOS

CASE2 = SCENARIOS / "paper_case2.yaml"
PAIRS = [(c.name, v.name) for c in list_controllers() for v in list_vehicles()]


def pair_loop(controller: str, vehicle: str) -> ClosedLoop:
    return ClosedLoop(auvctl.load_scenario(CASE2, [f"controller.name={controller}", f"plant.vehicle={vehicle}"]))


def random_jacobian(P: np.ndarray, rng: np.random.Generator, scale: float) -> np.ndarray:
    """Entries on the pattern ``P`` only (as the kernel's J: 0 elsewhere), of magnitudes 10^-3 .. 10^3."""
    values = rng.normal(size=P.shape) * 10.0 ** rng.uniform(-3, 3, size=P.shape) * scale
    return np.where(P, values, 0.0)


def read_by_lu(e) -> tuple[np.ndarray, np.ndarray]:
    """The index arrays of the entries the LU on ``e`` reads or writes (``symbolic_entries``): where the two
    routes' W must agree (the loops' ``identity_minus`` writes every entry)."""
    rows, cols = zip(*symbolic_entries(elimination_key(e)), strict=True)
    return np.array(rows), np.array(cols)


def factor_both(e, J: np.ndarray, c: float, tau: float) -> tuple[bool, np.ndarray, bool, np.ndarray]:
    """The loops' factor (identity_minus, then sparse_lu_factor) and the compiled one, each into its own W."""
    n = J.shape[0]
    W_ref, W_new = np.full((n, n), 7.0), np.full((n, n), 7.0)
    identity_minus(J, c, W_ref)
    ok_ref = sparse_lu_factor(W_ref, e, tau)
    ok_new = pattern_lu(e, compiled=True).factor(J, c, W_new, tau)
    return ok_ref, W_ref, ok_new, W_new


@pytest.mark.parametrize(("controller", "vehicle"), PAIRS)
def test_the_compiled_lu_is_the_loops_bit_for_bit_for_every_built_in_pair(controller, vehicle):
    """Random J on each pair's declared pattern, h gamma from 1e-5 to 10 (W from about I to about -h gamma J):
    the compiled factor takes the same pivots, leaves the same bits in every entry the LU reads, and its solve
    gives the same bits as the loops'; where the loops refuse a pivot, so does it."""
    loop = pair_loop(controller, vehicle)
    e = loop.lu_elimination
    if len(e.order) == 0:
        pytest.skip("a dense pattern: the kernel's pivoted LU, no straight-line code")
    P = pattern(loop.spec.states, loop.spec.reads, loop.vehicle.reads)
    entries = read_by_lu(e)
    rng = np.random.default_rng(27)
    solve = pattern_lu(e, compiled=True).solve
    refused = 0
    for trial in range(40):
        J = random_jacobian(P, rng, 1.0)
        c = 10.0 ** rng.uniform(-5, 1)
        ok_ref, W_ref, ok_new, W_new = factor_both(e, J, c, ros.PIVOT_THRESHOLD)
        assert ok_new == ok_ref, (trial, c)
        refused += not ok_ref
        if not ok_ref:
            continue
        np.testing.assert_array_equal(W_new[entries], W_ref[entries])
        b = rng.normal(size=loop.n_states)
        x_ref, x_new = b.copy(), b.copy()
        sparse_lu_solve(W_ref, e, x_ref)
        solve(W_new, x_new)
        np.testing.assert_array_equal(x_new, x_ref)
    assert refused < 40


def test_a_pattern_too_large_to_unroll_runs_the_loops_compiled_bit_for_bit():
    """A random 40-state pattern (900 multiply-adds, over ``STRAIGHT_LINE_MOST``: LLVM would take seconds on it
    unrolled) compiles the loops instead, called as a kernel calls it, with the loops' bits; every built-in pair's
    pattern is unrolled."""
    import numba

    rng = np.random.default_rng(3)
    n = 40
    P = (rng.random((n, n)) < 0.1) | np.eye(n, dtype=bool)
    e = elimination(P)
    key = elimination_key(e)
    assert multiply_adds(key) > STRAIGHT_LINE_MOST
    lu = pattern_lu(e, compiled=True)

    @numba.njit
    def kernel(factor, solve, J, c, W, b):  # as ros_run takes them: first-class functions
        ok = factor(J, c, W, 1e-6)
        if ok:
            solve(W, b)
        return ok

    entries = read_by_lu(e)
    for _ in range(5):
        J, c, b = random_jacobian(P, rng, 1.0), 10.0 ** rng.uniform(-4, 0), rng.normal(size=n)
        W_ref, x_ref = np.zeros((n, n)), b.copy()
        ok_ref = reference_lu(key).factor(J, c, W_ref, 1e-6)
        if ok_ref:
            reference_lu(key).solve(W_ref, x_ref)
        W_new, x_new = np.zeros((n, n)), b.copy()
        assert kernel(lu.factor, lu.solve, J, c, W_new, x_new) == ok_ref
        np.testing.assert_array_equal(W_new[entries], W_ref[entries])
        np.testing.assert_array_equal(x_new, x_ref)
    for controller, vehicle in PAIRS:
        assert multiply_adds(elimination_key(pair_loop(controller, vehicle).lu_elimination)) <= STRAIGHT_LINE_MOST


def test_a_refused_pivot_a_nan_and_a_wrong_size_end_as_the_loops_do():
    """A zero pivot (a 2x2 block [[0, 1], [1, 0]] of a 3x3 pattern) and a NaN in J: refused as the loops refuse
    them, W left as it was (the kernel rebuilds it for its pivoted LU: ``test_sparsity.py``); a W of another size
    than the pattern's: refused, nothing written."""
    P = np.array([[True, True, False], [True, True, False], [False, False, True]])
    e = elimination(P)
    h_gamma = 0.5
    A = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 2.0]])
    J = (np.eye(3) - A) / h_gamma  # I - c J = A: its first pivot is 0
    ok_ref, W_ref, ok_new, W_new = factor_both(e, J, h_gamma, ros.PIVOT_THRESHOLD)
    assert not ok_ref and not ok_new
    assert np.all(W_new == 7.0)  # factor_both's W, untouched
    for where in [(0, 0), (1, 0), (2, 2), (0, 1)]:  # a pivot, an L and a U entry: each NaN reaches a pivot
        bad = np.eye(3) * 0.1
        bad[where] = np.nan
        ok_ref, W_ref, ok_new, W_new = factor_both(e, bad, h_gamma, ros.PIVOT_THRESHOLD)
        assert not ok_ref and not ok_new, where
        assert np.all(W_new == 7.0)
    W = np.full((4, 4), 7.0)
    assert not pattern_lu(e, compiled=True).factor(np.zeros((4, 4)), h_gamma, W, ros.PIVOT_THRESHOLD)
    assert not reference_lu(elimination_key(e)).factor(np.zeros((4, 4)), h_gamma, W, ros.PIVOT_THRESHOLD)
    assert np.all(W == 7.0)


def test_a_dense_pattern_factors_nothing_and_the_kernel_takes_its_pivoted_lu():
    e = elimination(np.ones((4, 4), dtype=bool))
    for compiled in (False, True):
        W = np.full((4, 4), 7.0)
        assert not pattern_lu(e, compiled).factor(np.eye(4), 0.1, W, ros.PIVOT_THRESHOLD)
        assert np.all(W == 7.0)
        piv = np.zeros(4, dtype=np.int64)
        assert ros.lu_matrix(np.eye(4), 0.1, W, piv, pattern_lu(e, compiled).factor) == ros.PIVOTED


def test_one_compiled_pair_of_functions_per_pattern():
    """Two patterns, two pairs of functions; the same pattern again (another Elimination of it), the same pair."""
    one = elimination(np.array([[True, True], [False, True]]))
    other = elimination(np.array([[True, False], [True, True]]))
    assert pattern_lu(one, True) is pattern_lu(elimination(np.array([[True, True], [False, True]])), True)
    assert pattern_lu(one, True).factor is not pattern_lu(other, True).factor
    assert compiled_lu.cache_info().currsize >= 2


def test_a_compiled_rosenbrock_run_is_the_pure_python_kernels_bit_for_bit():
    """Case 2's first 3 s (a trajectory join, saturation at the start): every logged sample of the compiled run
    (straight-line LU) is the reference kernel's (the loops), bit for bit, as are the step counts."""
    short = ["duration=3"]
    fast = auvctl.simulate(auvctl.load_scenario(CASE2, short))
    slow = auvctl.simulate(auvctl.load_scenario(CASE2, [*short, "integrator.compiled=false"]))
    assert fast.stats["compiled"] is True and slow.stats["compiled"] is False
    assert fast.stats["n_lu"] > 0 and fast.stats["n_lu_pivoted"] == 0
    for key in ("n_steps", "n_rhs", "n_lu"):
        assert fast.stats[key] == slow.stats[key], key
    for group, signals in slow.signals.items():
        for name, x in signals.items():
            np.testing.assert_array_equal(fast.signals[group][name], x, err_msg=f"{group}/{name}")


ONE = [[True, True, False], [True, True, False], [False, False, True]]
OTHER = [[True, False, True], [False, True, False], [True, False, True]]
FACTOR = (  # in a fresh interpreter: compile (or load) the patterns named, then factor one J on each: the LUs
    "import json, sys\n"
    "import numba\n"
    "import numpy as np\n"
    "from auvctl.engine.pattern_lu import pattern_lu\n"
    "from auvctl.engine.sparsity import elimination\n"
    "from tests.engine.test_pattern_lu import ONE, OTHER\n"
    "J = np.arange(1.0, 10.0).reshape(3, 3) / 10.0\n"
    "lus = {name: pattern_lu(elimination(np.array(ONE if name == 'one' else OTHER)), compiled=True)\n"
    "       for name in sys.argv[1:]}\n"
    "for lu in lus.values():\n"
    "    lu.factor(np.eye(3), 0.5, np.zeros((3, 3)), 1e-6)  # each compiled or loaded, in the order named\n"
    "@numba.njit\n"
    "def kernel(factor, J, W):  # as ros_run takes it: a first-class function, its address looked up per call\n"
    "    return factor(J, 0.5, W, 1e-6)\n"
    "out = {}\n"
    "for name, lu in lus.items():  # then each called again by a kernel, after all are\n"
    "    P = np.array(ONE if name == 'one' else OTHER)\n"
    "    W = np.zeros((3, 3))\n"
    "    ok = kernel(lu.factor, np.where(P, J, 0.0), W)\n"
    "    out[name] = [bool(ok), W.tolist()]\n"
    "print(json.dumps(out))\n"
)


@pytest.mark.parametrize("first", ["one", "other"])
def test_a_pattern_compiled_here_and_one_loaded_from_the_cache_run_as_their_own(tmp_path, first):
    """Two patterns of one size: the first compiled into an empty numba cache by a process of its own; a second
    process compiles the other, then loads the first; a third loads both: in each, a kernel taking them as
    first-class functions runs each one's own code. (numba names machine code after the function's name and a
    counter of the compiling process, and a kernel finds a first-class function's code by that name at each
    call: with one name for every pattern's functions, both bore one symbol and the kernel ran the pattern
    loaded last for both; so did Case 2's runs in the test suite, pivoting at every step.)"""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}

    def fresh(*names: str) -> dict:
        p = subprocess.run([sys.executable, "-c", FACTOR, *names], cwd=str(ROOT), env=env, capture_output=True,
                           text=True, timeout=600)
        assert p.returncode == 0, p.stderr[-2000:]
        return json.loads(p.stdout.splitlines()[-1])

    second = "other" if first == "one" else "one"
    fresh(first)
    J = np.arange(1.0, 10.0).reshape(3, 3) / 10.0
    for loaded in (fresh(second, first), fresh(first, second)):  # one compiled, one loaded; then both loaded
        for name, (ok, W) in loaded.items():
            P = np.array(ONE if name == "one" else OTHER)
            e = elimination(P)
            want = np.zeros((3, 3))
            assert ok == reference_lu(elimination_key(e)).factor(np.where(P, J, 0.0), 0.5, want, 1e-6)
            entries = read_by_lu(e)
            np.testing.assert_array_equal(np.array(W)[entries], want[entries], err_msg=name)
