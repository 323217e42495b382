"""Central differences, the reference that a controller's or a vehicle's Jacobian by hand is checked against
(``check_controller``, ``check_vehicle``): what a plugin author's partials must match."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

STEP = 1e-6  # relative step of a central difference: its truncation error ~1e-12, its rounding ~1e-10 relative
RTOL = 1e-5  # a partial by hand within this of the differenced one, relative to 1 + |differenced|


def central_differences(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray) -> np.ndarray:
    """df/dx at x by central differences, column j with step ``STEP`` max(|x_j|, 1)."""
    columns = []
    for j in range(x.shape[0]):
        h = STEP * max(abs(float(x[j])), 1.0)
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        columns.append((f(up) - f(down)) / (2.0 * h))
    return np.column_stack(columns)


def mismatched(by_hand: np.ndarray, rows: tuple[str, ...], columns: tuple[str, ...],
               f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, limit: int = 4) -> list[str]:
    """The entries of ``by_hand`` (rows x columns, named) that differ from ``central_differences(f, x)`` by
    more than ``RTOL``, as 'd row/d column: a by hand, b differenced' (at most ``limit``)."""
    reference = central_differences(f, x)
    bad = np.argwhere(~(np.abs(by_hand - reference) <= RTOL * (1.0 + np.abs(reference))))
    return [f"d {rows[i]}/d {columns[j]}: {by_hand[i, j]:.6g} by hand, {reference[i, j]:.6g} differenced"
            for i, j in bad[:limit]]
