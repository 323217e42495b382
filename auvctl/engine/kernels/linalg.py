"""Allocation-free vector updates and a small dense LU, in numba's subset (the kernels' helpers)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

LUFactor = Callable[[np.ndarray, float, np.ndarray, float], bool]  # factor(J, c, W, tau): auvctl.engine.pattern_lu
LUSolve = Callable[[np.ndarray, np.ndarray], None]  # solve(W, b) with that factor


def axpy(out: np.ndarray, x: np.ndarray, a: float, v: np.ndarray) -> None:
    """out = x + a v, element by element."""
    for i in range(x.shape[0]):
        out[i] = x[i] + a * v[i]


def combine(
    out: np.ndarray, x: np.ndarray, a1: float, v1: np.ndarray, a2: float, v2: np.ndarray, a3: float, v3: np.ndarray,
    a4: float, v4: np.ndarray,
) -> None:
    """out = x + a1 v1 + a2 v2 + a3 v3 + a4 v4, element by element (no temporaries when compiled)."""
    for i in range(x.shape[0]):
        out[i] = x[i] + a1 * v1[i] + a2 * v2[i] + a3 * v3[i] + a4 * v4[i]


def all_finite(x: np.ndarray) -> bool:
    """Whether every element of x is finite: ``np.all(np.isfinite(x))`` without its temporary array, which
    compiled costs an allocation per step."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


def identity_minus(J: np.ndarray, c: float, W: np.ndarray) -> None:
    """W = I - c J, every entry."""
    n = J.shape[0]
    for i in range(n):
        for j in range(n):
            W[i, j] = -c * J[i, j]
        W[i, i] += 1.0


def lu_factor(a: np.ndarray, piv: np.ndarray) -> bool:
    """In-place LU with partial pivoting (a = P L U); False if a pivot is zero."""
    n = a.shape[0]
    for j in range(n):
        best = j
        for i in range(j + 1, n):
            if abs(a[i, j]) > abs(a[best, j]):
                best = i
        piv[j] = best
        if a[best, j] == 0.0:
            return False
        if best != j:
            for c in range(n):
                tmp = a[j, c]
                a[j, c] = a[best, c]
                a[best, c] = tmp
        inv = 1.0 / a[j, j]
        for i in range(j + 1, n):
            a[i, j] *= inv
            lij = a[i, j]
            if lij != 0.0:
                for c in range(j + 1, n):
                    a[i, c] -= lij * a[j, c]
    return True


def lu_solve(lu: np.ndarray, piv: np.ndarray, b: np.ndarray) -> None:
    """Solve (P L U) x = b in place of b."""
    n = lu.shape[0]
    for j in range(n):
        p = piv[j]
        if p != j:
            tmp = b[j]
            b[j] = b[p]
            b[p] = tmp
    for i in range(n):
        acc = b[i]
        for c in range(i):
            acc -= lu[i, c] * b[c]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for c in range(i + 1, n):
            acc -= lu[i, c] * b[c]
        b[i] = acc / lu[i, i]


class Elimination(NamedTuple):
    """The symbolic LU of a matrix with a known pattern (``auvctl.engine.sparsity.elimination``): its pivots, all
    on the diagonal, in ``order``; the k-th eliminates rows ``l_rows[l_ptr[k]:l_ptr[k + 1]]`` (the entries below
    it, fill included) with its row's entries ``u_cols[u_ptr[k]:u_ptr[k + 1]]`` (right of it, in the order, fill
    included). An empty ``order``: no structure (a dense pattern), for ``lu_factor``'s pivoted LU."""

    order: np.ndarray
    l_ptr: np.ndarray
    l_rows: np.ndarray
    u_ptr: np.ndarray
    u_cols: np.ndarray


def sparse_lu_factor(a: np.ndarray, e: Elimination, tau: float) -> bool:
    """In-place LU of ``a`` on its symbolic pattern ``e``, pivots on the diagonal (no row exchanges: the order
    was chosen for little fill); the entries outside the pattern are not read, the filled ones must start at 0.
    False where a pivot is zero, not finite, or below ``tau`` times the largest entry it eliminates (then ``a``
    is spent: rebuild it for ``lu_factor``'s pivoted LU)."""
    for k in range(e.order.shape[0]):
        p = e.order[k]
        pivot = a[p, p]
        big = 0.0
        for m in range(e.l_ptr[k], e.l_ptr[k + 1]):
            big = max(big, abs(a[e.l_rows[m], p]))
        if not (abs(pivot) > tau * big and math.isfinite(pivot)):
            return False
        inv = 1.0 / pivot
        for m in range(e.l_ptr[k], e.l_ptr[k + 1]):
            i = e.l_rows[m]
            lip = a[i, p] * inv
            a[i, p] = lip
            for q in range(e.u_ptr[k], e.u_ptr[k + 1]):
                j = e.u_cols[q]
                a[i, j] -= lip * a[p, j]
    return True


def sparse_lu_solve(lu: np.ndarray, e: Elimination, b: np.ndarray) -> None:
    """Solve (L U) x = b in place of b, with ``lu`` from ``sparse_lu_factor``: L by columns in the pivots'
    order, then U by rows in reverse."""
    n = e.order.shape[0]
    for k in range(n):
        p = e.order[k]
        bp = b[p]
        for m in range(e.l_ptr[k], e.l_ptr[k + 1]):
            i = e.l_rows[m]
            b[i] -= lu[i, p] * bp
    for k in range(n - 1, -1, -1):
        p = e.order[k]
        acc = b[p]
        for q in range(e.u_ptr[k], e.u_ptr[k + 1]):
            j = e.u_cols[q]
            acc -= lu[p, j] * b[j]
        b[p] = acc / lu[p, p]


def copy_into(out: np.ndarray, x: np.ndarray) -> None:
    """out[:] = x, element by element: numba compiles a slice assignment with its shape checks and
    broadcasting, about a quarter of a kernel's cold compile."""
    for i in range(x.shape[0]):
        out[i] = x[i]
