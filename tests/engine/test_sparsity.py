"""The Jacobian by structure (issue 27): controllers and vehicles declare which states each right-hand side
reads (``ControllerSpec.reads``, ``VehicleSpec.reads``), the engine colours the closed loop's pattern
(Curtis-Powell-Reid, ``auvctl.engine.sparsity``) and the Rosenbrock step differences one group of columns per
evaluation (``kernels.rosenbrock.grouped_jacobian``). The oracle: the dense forward-difference Jacobian
(``kernels.rosenbrock.jacobian``), at random states of every built-in pair, saturated and on every piece.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import auvctl
from auvctl.controllers import get_controller, list_controllers, temporary
from auvctl.engine.closed_loop import N_PLANT
from auvctl.engine.kernels import rosenbrock as ros
from auvctl.engine.kernels.linalg import sparse_lu_factor, sparse_lu_solve
from auvctl.engine.loop import ClosedLoop
from auvctl.engine.pattern_lu import pattern_lu
from auvctl.engine.sparsity import colouring, elimination, jacobian_groups, lu_elimination, pattern
from auvctl.physics.lumped import PLANT_STATES
from auvctl.vehicles import list_vehicles
from tests.paths import SCENARIOS

CASE2 = SCENARIOS / "paper_case2.yaml"
PAIRS = [(c.name, v.name) for c in list_controllers() for v in list_vehicles()]


def jacobians(loop: ClosedLoop, t: float, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The grouped and the dense forward-difference Jacobians at (t, x) on piece k, and the pattern."""
    n = loop.n_states
    f0 = loop.rhs(t, x, k)
    J_dense, J_grouped = np.zeros((n, n)), np.zeros((n, n))
    fy = np.empty(n)
    ros.jacobian(loop.f, t, x.copy(), f0, k, J_dense, fy, loop.params, loop.work)
    ros.grouped_jacobian(loop.f, t, x.copy(), f0, k, J_grouped, fy, loop.params, loop.work,
                         *loop.jacobian_groups, np.empty(n), np.empty(n))
    P = pattern(loop.spec.states, loop.spec.reads, loop.vehicle.reads)
    return J_grouped, J_dense, P


def random_states(loop: ClosedLoop, rng: np.random.Generator, trials: int):
    """``trials`` (t, x, piece) of ``loop``: moderate states about its initial one, then (the second half) far ones,
    where commands saturate (eqs. 19-23) and filters and limits switch."""
    x0 = loop.initial_state()
    n_pieces = len(loop.trajectory.breakpoints) - 1
    for trial in range(trials):
        scale = 0.3 if trial < trials // 2 else 30.0
        x = x0 + rng.normal(0.0, scale, loop.n_states) * (1.0 + np.abs(x0))
        yield float(rng.uniform(0.0, loop.t_end)), x, int(rng.integers(0, max(n_pieces, 1)))


@pytest.mark.parametrize(("controller", "vehicle"), PAIRS)
def test_the_grouped_jacobian_is_the_dense_one_at_random_states_of_every_built_in_pair(controller, vehicle):
    sc = auvctl.load_scenario(CASE2, [f"controller.name={controller}", f"plant.vehicle={vehicle}",
                                      "integrator.compiled=false"])
    loop = ClosedLoop(sc)
    assert loop.spec.reads is not None and loop.vehicle.reads is not None  # every built-in declares
    groups, group_ptr, _, _ = loop.jacobian_groups
    assert len(group_ptr) - 1 <= loop.n_states
    for trial, (t, x, k) in enumerate(random_states(loop, np.random.default_rng(27), 12)):
        Jg, Jd, P = jacobians(loop, t, x, k)
        assert np.all(Jd[~P] == 0.0), (trial, np.argwhere(Jd[~P] != 0.0))  # nothing read beyond the declaration
        np.testing.assert_array_equal(Jg, Jd)  # the same differences, grouped


def test_a_pairs_groups_are_computed_once_and_are_its_colouring():
    """Every run of a study packs the same pair: its groups come from the cache, the colouring of its pattern."""
    spec, vehicle = get_controller("neso_backstepping"), list_vehicles()[0]
    first = jacobian_groups(spec.states, spec.reads, vehicle.reads)
    again = jacobian_groups(spec.states, dict(spec.reads), dict(vehicle.reads))  # equal declarations, new objects
    assert all(a is b for a, b in zip(first, again, strict=True))
    for got, want in zip(first, colouring(pattern(spec.states, spec.reads, vehicle.reads)), strict=True):
        np.testing.assert_array_equal(got, want)
    dense = jacobian_groups(spec.states, None, vehicle.reads)  # one side declares nothing: one column a group
    assert len(dense[1]) - 1 == N_PLANT + len(spec.states)


@pytest.mark.parametrize(("controller", "vehicle", "evaluations"), [
    ("neso_backstepping", "paper", 16), ("no_neso", "paper", 14), ("los_pid", "paper", 9)])
def test_the_paper_pairs_need_fewer_evaluations_than_states(controller, vehicle, evaluations):
    loop = ClosedLoop(auvctl.load_scenario(CASE2, [f"controller.name={controller}", f"plant.vehicle={vehicle}"]))
    assert len(loop.jacobian_groups[1]) - 1 == evaluations < loop.n_states


def test_the_colouring_groups_columns_that_share_no_row():
    rng = np.random.default_rng(5)
    for _ in range(50):
        P = rng.random((9, 9)) < 0.3
        groups, group_ptr, col_ptr, rows = colouring(P)
        assert sorted(groups.tolist()) == list(range(9))
        for g in range(len(group_ptr) - 1):
            cols = groups[group_ptr[g]:group_ptr[g + 1]]
            assert np.all(P[:, cols].sum(axis=1) <= 1)  # no row shared within a group
        for j in range(9):
            assert rows[col_ptr[j]:col_ptr[j + 1]].tolist() == np.flatnonzero(P[:, j]).tolist()


def test_a_plugin_that_declares_nothing_keeps_dense_differences():
    spec = dataclasses.replace(get_controller("smc"), name="smc_undeclared", reads=None)
    with temporary(spec):
        loop = ClosedLoop(auvctl.load_scenario(CASE2, ["controller.name=smc_undeclared", "integrator.compiled=false"]))
    groups, group_ptr, col_ptr, rows = loop.jacobian_groups
    n = loop.n_states
    assert groups.tolist() == list(range(n)) and group_ptr.tolist() == list(range(n + 1))
    assert len(rows) == n * n
    assert len(loop.lu_elimination.order) == 0  # and its step's LU stays the pivoted dense one


def test_a_declaration_that_misses_an_output_or_names_an_unknown_input_is_an_error():
    reads = dict(get_controller("smc").reads or {})
    vehicle = {name: PLANT_STATES for name in PLANT_STATES}
    with pytest.raises(ValueError, match="declares no reads for 'tau2'"):
        pattern((), {"tau1": reads["tau1"]}, vehicle)
    with pytest.raises(ValueError, match="unknown inputs"):
        pattern((), {**reads, "tau1": ("x", "warp")}, vehicle)
    assert pattern((), reads, vehicle).shape == (N_PLANT, N_PLANT)


# ---------------------------------------------------------------------------------------------
# The Rosenbrock step's LU on the declared pattern (``elimination``, ``kernels.linalg.sparse_lu_factor``)


def symbolic(e) -> np.ndarray:
    """The entries the symbolic LU ``e`` may read or write: its pivots, its L and U entries (fill included)."""
    n = len(e.order)
    S = np.eye(n, dtype=bool)
    for k, p in enumerate(e.order):
        S[e.l_rows[e.l_ptr[k]:e.l_ptr[k + 1]], p] = True
        S[p, e.u_cols[e.u_ptr[k]:e.u_ptr[k + 1]]] = True
    return S


def test_the_markowitz_order_eliminates_an_arrow_without_fill():
    """An arrow (a dense first row and column, and the diagonal): pivoting on its hub first fills the whole
    matrix; the Markowitz order takes the leaves first and fills nothing: L + U is the pattern."""
    n = 6
    P = np.eye(n, dtype=bool)
    P[0, :] = P[:, 0] = True
    e = elimination(P)
    assert sorted(e.order.tolist()) == list(range(n)) and 0 in e.order[-2:]  # the hub last but one leaf
    assert len(e.l_rows) + len(e.u_cols) == P.sum() - n
    np.testing.assert_array_equal(symbolic(e), P)


def test_a_pairs_symbolic_lu_is_computed_once_and_a_dense_pattern_has_none():
    spec, vehicle = get_controller("neso_backstepping"), list_vehicles()[0]
    first = lu_elimination(spec.states, spec.reads, vehicle.reads)
    assert all(a is b for a, b in zip(first, lu_elimination(spec.states, dict(spec.reads), dict(vehicle.reads)),
                                      strict=True))
    n = N_PLANT + len(spec.states)
    assert len(first.order) == n and len(first.l_rows) < n * n // 4  # Case 2's pair: 196 updates, not 4055
    assert len(elimination(np.ones((4, 4), dtype=bool)).order) == 0


@pytest.mark.parametrize(("controller", "vehicle"), PAIRS)
def test_the_sparse_lu_solves_the_rosenbrock_matrix_of_every_built_in_pair(controller, vehicle):
    """W = I - h gamma J, J the dense differenced Jacobian at random states of every built-in pair (saturated and
    on every piece), h from 1e-4 s to 10 s (the stiff observer's blocks from about I to about -h gamma J): the LU
    on the pair's symbolic pattern takes every pivot and solves W x = b to a backward error of rounding, as
    numpy's pivoted LAPACK solve does; it reads no entry outside its pattern (those are NaN here)."""
    sc = auvctl.load_scenario(CASE2, [f"controller.name={controller}", f"plant.vehicle={vehicle}",
                                      "integrator.compiled=false"])
    loop = ClosedLoop(sc)
    e = loop.lu_elimination
    S = symbolic(e)
    rng = np.random.default_rng(11)
    for trial, (t, x, k) in enumerate(random_states(loop, rng, 8)):
        _, J, P = jacobians(loop, t, x, k)
        assert not np.any(P & ~S)  # the pattern is inside the symbolic LU
        for h in (1e-4, 1e-2, 1.0, 10.0):
            W = np.eye(loop.n_states) - h * ros.GAMMA * J
            lu = np.where(S, W, np.nan)
            assert sparse_lu_factor(lu, e, ros.PIVOT_THRESHOLD), (trial, h)
            b = rng.normal(size=loop.n_states)
            got = b.copy()
            sparse_lu_solve(lu, e, got)
            backward = np.linalg.norm(W @ got - b) / (np.linalg.norm(W) * np.linalg.norm(got) + np.linalg.norm(b))
            assert backward < 1e-14, (trial, h, backward)
            want = np.linalg.solve(W, b)
            assert np.linalg.norm(got - want) <= 1e-12 * np.linalg.cond(W) * np.linalg.norm(want)


@pytest.mark.parametrize("compiled", [False, True])
def test_a_pivot_the_sparse_lu_refuses_falls_back_to_the_pivoted_one(compiled):
    """A zero pivot on the diagonal (W = [[0, 1], [1, 0]] in a block of a 3x3 pattern): ``sparse_lu_factor``
    refuses it, ``lu_matrix`` rebuilds W and takes the pivoted LU, whose solve is exact here."""
    P = np.array([[True, True, False], [True, True, False], [False, False, True]])
    e = elimination(P)
    A = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 2.0]])
    assert not sparse_lu_factor(A.copy(), e, ros.PIVOT_THRESHOLD)
    h = 0.5
    J = (np.eye(3) - A) / (h * ros.GAMMA)  # so that I - h gamma J = A
    W, piv = np.empty((3, 3)), np.zeros(3, dtype=np.int64)
    lu = pattern_lu(e, compiled)
    assert ros.lu_matrix(J, h, W, piv, lu.factor) == ros.PIVOTED
    b = np.array([1.0, 2.0, 3.0])
    ros.solve(W, piv, False, lu.solve, b)
    np.testing.assert_allclose(b, [2.0, 1.0, 1.5], rtol=0, atol=1e-15)
    assert ros.lu_matrix(np.zeros((3, 3)), h, W, piv, lu.factor) == ros.SPARSE  # W = I: every pivot 1


def test_a_run_of_case_2_takes_the_sparse_lu_at_every_factorisation():
    r = auvctl.simulate(auvctl.load_scenario(CASE2, ["duration=120"]))
    assert r.ok and r.stats["n_lu"] > 0 and r.stats["n_lu_pivoted"] == 0
