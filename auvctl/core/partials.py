"""Central differences, the reference that a controller's or a vehicle's Jacobian by hand is checked against
(``check_controller``, ``check_vehicle``): what a plugin author's partials must match, and its declared reads
must cover."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

STEP = 1e-6  # relative step of the first central difference: truncation ~1e-12, rounding ~1e-10 relative
RETRY_STEPS = (1e-4, 1e-8, 1e-3, 1e-5, 1e-7)  # for the entries it disagrees on, Richardson-extrapolated: a stiff
# term (an observer's tanh of slope 4000) curves within the first step, a cancelling one rounds below it
RTOL = 1e-5  # a partial by hand within this of a differenced one, relative to 1 + |differenced|


def central_differences(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, rel: float = STEP,
                        columns: list[int] | None = None) -> np.ndarray:
    """df/dx at x by central differences, column j with step ``rel`` max(|x_j|, 1) (only ``columns``, where
    given; the others NaN)."""
    out: np.ndarray | None = None
    for j in range(x.shape[0]) if columns is None else columns:
        h = rel * max(abs(float(x[j])), 1.0)
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        d = (f(up) - f(down)) / (2.0 * h)
        if out is None:
            out = np.full((d.shape[0], x.shape[0]), np.nan)
        out[:, j] = d
    assert out is not None, "no column to difference"
    return out


def mismatched(by_hand: np.ndarray, rows: tuple[str, ...], columns: tuple[str, ...],
               f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, limit: int = 4,
               first: np.ndarray | None = None) -> list[str]:
    """The entries of ``by_hand`` (rows x columns, named) that differ by more than ``RTOL`` from central
    differences of ``f`` at x at every step tried (``STEP``, then ``RETRY_STEPS`` extrapolated for the entries
    still off), as 'd row/d column: a by hand, b differenced' (at most ``limit``). ``first``: the differences at
    ``STEP``, where the caller has them."""
    def off(reference: np.ndarray) -> np.ndarray:
        return ~(np.abs(by_hand - reference) <= RTOL * (1.0 + np.abs(reference)))

    first = central_differences(f, x) if first is None else first
    bad = off(first)
    for rel in RETRY_STEPS:
        if not bad.any():
            break
        cols = sorted({int(j) for j in np.argwhere(bad)[:, 1]})
        coarse, fine = central_differences(f, x, rel, cols), central_differences(f, x, rel / 2.0, cols)
        bad &= off((4.0 * fine - coarse) / 3.0)  # Richardson: O(h^4)
    return [f"d {rows[i]}/d {columns[j]}: {by_hand[i, j]:.6g} by hand, {first[i, j]:.6g} differenced"
            for i, j in np.argwhere(bad)[:limit]]


def undeclared(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, rows: tuple[str, ...], columns: tuple[str, ...],
               reads: Mapping[str, tuple[str, ...]], by_hand: np.ndarray | None = None, limit: int = 4,
               differenced: np.ndarray | None = None) -> list[str]:
    """The partials of ``f`` at x (rows x columns, named) that its declaration ``reads`` (output -> the inputs it
    reads) leaves out and that are not zero: by central differences (an input an output does not read leaves it
    bitwise the same, so its difference is exactly 0) and, where given, in the Jacobian ``by_hand``; as 'd row/d
    column = value (how)' (at most ``limit``). The engine differences and factorises the closed loop's Jacobian on
    the declared pattern (``auvctl.engine.sparsity``): a read left out is lost there. ``differenced``: the central
    differences at ``STEP``, where the caller has them."""
    differenced = central_differences(f, x) if differenced is None else differenced
    found = []
    for i, row in enumerate(rows):
        read = set(reads.get(row, ()))
        for j, column in enumerate(columns):
            for how, d in (("differenced", differenced), ("by hand", by_hand)):
                if column not in read and d is not None and d[i, j] != 0.0:
                    found.append(f"d {row}/d {column} = {d[i, j]:.6g} ({how})")
                    break
    return found[:limit]
