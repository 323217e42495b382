"""Rendering of metrics, comparisons and reports as plain rows and strings (tables, CSV, Markdown, JSON).

The command line prints what these return; nothing here prints or styles.
"""

from __future__ import annotations

import math


def format_value(value: float | None) -> str:
    """A metric value for a table: 4-5 significant digits, scientific outside [1e-3, 1e5), '-' when missing."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if value == 0 or 1e-3 <= abs(value) < 1e5:
        return f"{value:.4g}" if abs(value) < 1 else f"{value:.5g}"
    return f"{value:.3e}"
