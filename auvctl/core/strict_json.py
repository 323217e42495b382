"""Strict JSON: the one way auvctl writes and reads JSON (outputs, metrics files, manifests, histories,
baselines, log attributes).

Writing (``dumps``): standard JSON only (``allow_nan=False``). A non-finite float (NaN, +-inf, which
Python's json would write as the non-JSON tokens ``NaN``/``Infinity``) is written as ``null``; where
such a value carries meaning (a metric), the writer puts its status beside it: ``nonfinite_status``
gives ``{"pos_err_max": "nan"}`` (one of ``NONFINITE``), and ``with_status`` a metrics field with
its ``metrics_status``. A ``null`` metric without a status is undefined (the metric does not apply).

Reading (``loads``): refuses, as ``JsonRefused``, what is not plain JSON or what no auvctl file
holds: the ``NaN``/``Infinity`` tokens and numbers that overflow to infinity (unless ``nonfinite``),
integers longer than ``MAX_INT_DIGITS`` digits and nesting deeper than ``MAX_DEPTH``. A syntax error
stays a ``json.JSONDecodeError`` (a torn line of a JSON lines file is one).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

MAX_DEPTH = 64  # nested arrays and objects; auvctl's own files nest 5 deep at most
MAX_INT_DIGITS = 1000  # Python refuses to parse more than 4300 digits, with a ValueError like a syntax error
NONFINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}  # a status and the value it stands for


class JsonRefused(ValueError):
    """Text that parses as JSON but holds what strict JSON refuses (its message says what)."""


def _plain(value: Any, null: bool) -> Any:
    """``value`` with numpy scalars and arrays as Python values and (``null``) non-finite floats as None."""
    if isinstance(value, dict):
        return {k: _plain(v, null) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, null) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), null)
    if isinstance(value, (np.bool_, np.integer, np.floating)):
        value = value.item()
    if null and isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps(data: Any, indent: int | None = None, compact: bool = False, refuse_nonfinite: bool = False) -> str:
    """``data`` as standard JSON, non-finite floats as null (``refuse_nonfinite``: a ``ValueError``
    instead, for rows that must never hold one); ``compact``: no spaces after the separators."""
    separators = (",", ":") if compact else None
    return json.dumps(_plain(data, not refuse_nonfinite), indent=indent, separators=separators, allow_nan=False)


def is_finite_number(value: Any) -> bool:
    """A finite int or float, not a bool (an integer too large for a float is not one)."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def status_of(value: Any) -> str | None:
    """The ``NONFINITE`` status of a non-finite number, None for anything else."""
    if isinstance(value, (float, np.floating)) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return None


def nonfinite_status(values: Mapping[str, Any]) -> dict[str, str]:
    """The status of each non-finite value of ``values`` by name (the others are left out)."""
    return {name: status for name, value in values.items() if (status := status_of(value)) is not None}


def with_status(metrics: Mapping[str, Any]) -> dict[str, Any]:
    """``{"metrics": ..., "metrics_status": ...}``: the metrics (non-finite ones null once written) and
    the status of each non-finite one."""
    return {"metrics": dict(metrics), "metrics_status": nonfinite_status(metrics)}


def quoted(value: Any, limit: int = 80) -> str:
    """A value read from a JSON file, as a message quotes it: its repr (text and numbers told apart,
    control characters escaped), cut to ``limit`` characters (a row may be huge)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _refuse_constant(token: str) -> float:
    raise JsonRefused(f"{token} is not a JSON number (auvctl writes a non-finite value as null)")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise JsonRefused(f"the number {text[:40]} overflows to infinity")
    return value


def _int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise JsonRefused(f"an integer of {len(text)} digits (at most {MAX_INT_DIGITS})")
    return int(text)


def depth(value: Any) -> int:
    """How deep arrays and objects nest in ``value`` (0 for a scalar), walked without recursion."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, level = stack.pop()
        children = item.values() if isinstance(item, dict) else item if isinstance(item, list) else None
        if children is not None:
            deepest = max(deepest, level)
            stack.extend((child, level + 1) for child in children)
    return deepest


def loads(text: str, nonfinite: bool = False) -> Any:
    """Parse strict JSON (see the module's docstring); ``nonfinite`` accepts NaN, Infinity and overflows."""
    hooks: dict[str, Any] = {"parse_int": _int}
    if not nonfinite:
        hooks.update(parse_constant=_refuse_constant, parse_float=_finite_float)
    try:
        value = json.loads(text, **hooks)
    except RecursionError:
        raise JsonRefused(f"nested deeper than {MAX_DEPTH} levels") from None
    if depth(value) > MAX_DEPTH:
        raise JsonRefused(f"nested deeper than {MAX_DEPTH} levels")
    return value
