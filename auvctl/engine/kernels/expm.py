"""The matrix exponential by scaling and squaring with a diagonal Pade approximant, allocation-free in
numba's subset (the zero-order-hold discretisation of ``auvctl.engine.kernels.sampled``).

e^A = (e^{A/2^s})^{2^s}, with e^{A/2^s} ~ D^-1 N, the (q, q) Pade approximant N/D of the exponential,
and s the least integer with ||A/2^s||_inf <= PADE_NORM (Moler and Van Loan 2003, "Nineteen dubious
ways", method 3: with q = 6 and a norm <= 1/2 its relative error is below 3.4e-16). Each squaring
doubles the rounding error: a stiff matrix (norm 3e6: s = 23) leaves ~1e-9 relative on its slow modes.
"""

from __future__ import annotations

import math

import numpy as np

from auvctl.engine.kernels.linalg import lu_factor, lu_solve

PADE_ORDER = 6  # q: numerator and denominator degree
PADE_NORM = 0.5  # the scaled matrix's largest infinity norm


def matmul(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out = a @ b for square matrices (out distinct from a and b), without allocating."""
    n = a.shape[0]
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for c in range(n):
                acc += a[i, c] * b[c, j]
            out[i, j] = acc


def fill(a: np.ndarray, value: float) -> None:
    """Every entry of the square matrix ``a`` set to ``value``."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            a[i, j] = value


def square(a: np.ndarray, work: np.ndarray) -> None:
    """a = a @ a in place, through ``work``."""
    matmul(a, a, work)
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            a[i, j] = work[i, j]


def expm(a: np.ndarray, out: np.ndarray, power: np.ndarray, num: np.ndarray, den: np.ndarray,
         piv: np.ndarray, col: np.ndarray) -> None:
    """out = e^a for a square ``a`` (overwritten: scaled by 2^-s); ``power``, ``num``, ``den`` are work
    matrices of a's shape, ``piv`` (int64) and ``col`` work vectors of its size. A non-finite ``a``
    gives a NaN ``out`` (the caller's state check then fails the run)."""
    n = a.shape[0]
    norm = 0.0
    for i in range(n):
        row = 0.0
        for j in range(n):
            row += abs(a[i, j])
        norm = max(norm, row)
    if not math.isfinite(norm):
        fill(out, math.nan)
        return
    s = 0
    while norm > PADE_NORM:
        norm *= 0.5
        s += 1
    scale = 0.5**s
    for i in range(n):
        for j in range(n):
            a[i, j] *= scale
            power[i, j] = a[i, j]
            identity = 1.0 if i == j else 0.0
            num[i, j] = identity
            den[i, j] = identity
    c = 1.0
    sign = 1.0
    for k in range(1, PADE_ORDER + 1):  # N = sum c_k a^k, D = sum (-1)^k c_k a^k, c_k = c_k-1 (q-k+1) / (k (2q-k+1))
        c *= (PADE_ORDER - k + 1) / (k * (2.0 * PADE_ORDER - k + 1))
        sign = -sign
        if k > 1:  # power = a^k (out is free until the solve below)
            matmul(a, power, out)
            for i in range(n):
                for j in range(n):
                    power[i, j] = out[i, j]
        for i in range(n):
            for j in range(n):
                num[i, j] += c * power[i, j]
                den[i, j] += sign * c * power[i, j]
    if not lu_factor(den, piv):
        fill(out, math.nan)
        return
    for j in range(n):  # out = D^-1 N, column by column
        for i in range(n):
            col[i] = num[i, j]
        lu_solve(den, piv, col)
        for i in range(n):
            out[i, j] = col[i]
    for _ in range(s):
        square(out, power)
