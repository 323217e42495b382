"""Allocation-free vector updates and a small dense LU, in numba's subset (the kernels' helpers)."""

from __future__ import annotations

import math

import numpy as np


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


def copy_into(out: np.ndarray, x: np.ndarray) -> None:
    """out[:] = x, element by element: numba compiles a slice assignment with its shape checks and
    broadcasting, about a quarter of a kernel's cold compile."""
    for i in range(x.shape[0]):
        out[i] = x[i]
