"""``auvctl.core.partials``: the differences a Jacobian by hand is held to. A stiff term that curves within the
first step must not be called wrong (the registry would refuse the spec), a wrong partial must be, by name."""

from __future__ import annotations

import math

import numpy as np

from auvctl.core.partials import STEP, central_differences, mismatched

SLOPE = 1e6  # tanh(SLOPE x) at x = 0.5 / SLOPE: it curves within the first step (STEP = 1e-6)


def f(z: np.ndarray) -> np.ndarray:
    return np.array([math.tanh(SLOPE * z[0]) + z[1] ** 2, 3.0 * z[1]])


def exact(z: np.ndarray) -> np.ndarray:
    return np.array([[SLOPE * (1.0 - math.tanh(SLOPE * z[0]) ** 2), 2.0 * z[1]], [0.0, 3.0]])


X = np.array([0.5 / SLOPE, 2.0])


def test_the_first_step_alone_would_call_the_stiff_partial_wrong():
    first = central_differences(f, X)
    assert STEP == 1e-6 and abs(first[0, 0] - exact(X)[0, 0]) > 1e-3 * exact(X)[0, 0]


def test_a_right_jacobian_passes_and_a_wrong_entry_is_named_with_both_values():
    assert mismatched(exact(X), ("a", "b"), ("p", "q"), f, X) == []
    wrong = exact(X)
    wrong[0, 1] = 5.0  # d a/d q is 4
    assert mismatched(wrong, ("a", "b"), ("p", "q"), f, X) == ["d a/d q: 5 by hand, 4 differenced"]
