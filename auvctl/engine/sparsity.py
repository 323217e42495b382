"""Which states each right-hand side of the closed loop reads, by construction from the controller's and the
vehicle's declarations (``ControllerSpec.reads``, ``VehicleSpec.reads``), and its Curtis-Powell-Reid colouring:
columns of the Jacobian that share no row are differenced together (Curtis, Powell & Reid 1974), so the
Rosenbrock step's finite-difference Jacobian (``kernels.rosenbrock.jacobian``) costs one evaluation per
group of columns, not one per state. A pair where either side declares nothing is dense: one group per column,
every row, the arithmetic of plain forward differences. The same pattern gives the step's LU its structure
(``elimination``: a symbolic factorisation in a Markowitz order, for ``kernels.linalg.sparse_lu_factor``).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping

import numpy as np

from auvctl.engine.closed_loop import DISTURBANCE_READS, N_PLANT
from auvctl.engine.kernels.linalg import Elimination
from auvctl.physics.lumped import PLANT_STATES

Groups = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # colouring's (groups, group_ptr, col_ptr, rows)
COMMANDS = ("tau1", "tau2")  # what a controller writes into cmd and a plant reads
DISTURBANCES = ("d1", "d2")  # what the closed loop's disturbance terms give the plant


def pattern(controller_states: tuple[str, ...], controller_reads: Mapping[str, tuple[str, ...]] | None,
            plant_reads: Mapping[str, tuple[str, ...]] | None) -> np.ndarray:
    """P[i, j]: does d(state i)/dt read state j (plant states, then the controller's)? All True where either
    declaration is missing. Raises ValueError for a declaration that misses an output or names an unknown input."""
    states = PLANT_STATES + controller_states
    n = len(states)
    if controller_reads is None or plant_reads is None:
        return np.ones((n, n), dtype=bool)
    column = {name: j for j, name in enumerate(states)}

    def columns(reads: Mapping[str, tuple[str, ...]], output: str, inputs: set[str], who: str) -> set[int]:
        if output not in reads:
            raise ValueError(f"{who} declares no reads for {output!r}")
        unknown = sorted(set(reads[output]) - inputs)
        if unknown:
            raise ValueError(f"{who}: {output!r} reads unknown inputs {unknown}; known: {sorted(inputs)}")
        return {column[name] for name in reads[output] if name in column}

    controller_inputs = set(states)
    command_cols = {c: columns(controller_reads, c, controller_inputs, "the controller") for c in COMMANDS}
    disturbance_cols = {column[name] for name in DISTURBANCE_READS}
    P = np.zeros((n, n), dtype=bool)
    plant_inputs = set(PLANT_STATES) | set(COMMANDS) | set(DISTURBANCES)
    for i, name in enumerate(PLANT_STATES):
        cols = columns(plant_reads, name, plant_inputs, "the vehicle")
        for c in COMMANDS:
            if c in plant_reads[name]:
                cols |= command_cols[c]
        if set(DISTURBANCES) & set(plant_reads[name]):
            cols |= disturbance_cols
        P[i, sorted(cols)] = True
    for i, name in enumerate(controller_states):
        P[N_PLANT + i, sorted(columns(controller_reads, name, controller_inputs, "the controller"))] = True
    return P


def greedy_groups(P: np.ndarray, order: list[int]) -> list[list[int]]:
    """Columns of ``P`` in ``order``, each into the first group none of whose columns shares a row with it."""
    members: list[list[int]] = []
    used: list[np.ndarray] = []  # the rows each group touches
    for j in order:
        for g, rows in enumerate(used):
            if not np.any(rows & P[:, j]):
                members[g].append(j)
                rows |= P[:, j]
                break
        else:
            members.append([j])
            used.append(P[:, j].copy())
    return members


def colouring(P: np.ndarray) -> Groups:
    """A Curtis-Powell-Reid grouping of the columns of ``P`` (no two columns of a group share a row: greedy,
    largest column first; 32 shuffled orders found no fewer groups on the built-in pairs) and the pattern in compressed
    columns, as the kernel takes them: (groups, group_ptr, col_ptr, rows): the columns of group g are
    groups[group_ptr[g]:group_ptr[g + 1]], the rows of column j rows[col_ptr[j]:col_ptr[j + 1]]. A dense
    pattern gives one group per column, in order."""
    n = P.shape[1]
    members = sorted(sorted(m) for m in greedy_groups(P, sorted(range(n), key=lambda j: (-int(P[:, j].sum()), j))))
    groups = np.array([j for m in members for j in m], dtype=np.int64)
    group_ptr = np.cumsum([0] + [len(m) for m in members]).astype(np.int64)
    col_ptr = np.concatenate([[0], np.cumsum(P.sum(axis=0))]).astype(np.int64)
    rows = np.concatenate([np.flatnonzero(P[:, j]) for j in range(n)]).astype(np.int64)
    return groups, group_ptr, col_ptr, rows


def elimination(P: np.ndarray) -> Elimination:
    """The symbolic LU of I - h gamma J for a Jacobian of pattern ``P`` (the Rosenbrock step's matrix), pivots on
    the diagonal in a Markowitz order: each next pivot the one whose elimination multiplies least, (rows below)
    x (columns right), in the pattern as filled so far (ties: fewer of both, then the lower index). Case 2's pair:
    196 multiply-adds and 163 entries a solve, against 4055 and 529 dense. A dense pattern (a pair that declares
    nothing) gives no structure: the kernel keeps its pivoted dense LU there."""
    n = P.shape[0]
    if P.all():
        return Elimination(*(np.zeros(m, dtype=np.uint64) for m in (0, 1, 0, 1, 0)))
    filled = P | np.eye(n, dtype=bool)
    left = np.ones(n, dtype=bool)
    order: list[int] = []
    l_rows: list[np.ndarray] = []
    u_cols: list[np.ndarray] = []
    for _ in range(n):
        below = (filled & left[:, None]).sum(axis=0) - 1  # per candidate pivot p: rows i != p still to eliminate
        right = (filled & left[None, :]).sum(axis=1) - 1
        p = min(np.flatnonzero(left), key=lambda j: (below[j] * right[j], below[j] + right[j], j))
        left[p] = False
        rows = np.flatnonzero(filled[:, p] & left)
        cols = np.flatnonzero(filled[p, :] & left)
        filled[np.ix_(rows, cols)] = True  # the fill of eliminating below p
        order.append(int(p))
        l_rows.append(rows)
        u_cols.append(cols)

    def ptr(parts: list[np.ndarray]) -> np.ndarray:
        return np.cumsum([0] + [len(x) for x in parts])

    # unsigned: numba indexes with them without its negative-index wraparound (~35 % of a solve's time)
    return Elimination(*(np.asarray(a, dtype=np.uint64) for a in (order, ptr(l_rows), np.concatenate(l_rows),
                                                                   ptr(u_cols), np.concatenate(u_cols))))


def frozen(reads: Mapping[str, tuple[str, ...]] | None) -> tuple | None:
    """A declaration as sorted (output, inputs) pairs: hashable, for the caches below."""
    return None if reads is None else tuple(sorted((k, tuple(v)) for k, v in reads.items()))


def jacobian_groups(controller_states: tuple[str, ...], controller_reads: Mapping[str, tuple[str, ...]] | None,
                    plant_reads: Mapping[str, tuple[str, ...]] | None) -> Groups:
    """``colouring(pattern(...))`` of a pair's declarations, computed once per declarations (every run of a study
    packs the same pair again: 0.5 ms a run). The arrays are shared by those runs: read them, never write them."""
    return grouped(tuple(controller_states), frozen(controller_reads), frozen(plant_reads))


def lu_elimination(controller_states: tuple[str, ...], controller_reads: Mapping[str, tuple[str, ...]] | None,
                   plant_reads: Mapping[str, tuple[str, ...]] | None) -> Elimination:
    """``elimination(pattern(...))`` of a pair's declarations, computed once per declarations and shared by the
    runs that pack that pair (read it, never write it)."""
    return eliminated(tuple(controller_states), frozen(controller_reads), frozen(plant_reads))


def declared(controller_states: tuple[str, ...], controller_reads: tuple | None, plant_reads: tuple | None
             ) -> np.ndarray:
    """``pattern`` of ``frozen`` declarations."""
    return pattern(controller_states, None if controller_reads is None else dict(controller_reads),
                   None if plant_reads is None else dict(plant_reads))


@functools.lru_cache(maxsize=64)
def grouped(controller_states: tuple[str, ...], controller_reads: tuple | None, plant_reads: tuple | None) -> Groups:
    """``jacobian_groups`` of ``frozen`` declarations, cached."""
    return colouring(declared(controller_states, controller_reads, plant_reads))


@functools.lru_cache(maxsize=64)
def eliminated(controller_states: tuple[str, ...], controller_reads: tuple | None, plant_reads: tuple | None
               ) -> Elimination:
    """``lu_elimination`` of ``frozen`` declarations, cached."""
    return elimination(declared(controller_states, controller_reads, plant_reads))
