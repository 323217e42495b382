"""Named slots: the positions of named values in a packed float array, generated from the names.

``S = slots("Signals", ("r_s", "z1"), start=10)`` gives ``S.r_s == 10`` and ``S.z1 == 11``: an
``IntEnum`` whose members are the names, which numba reads as compile-time constants when it is a
module-level global, so a kernel writes ``sig[S.z1] = z1`` instead of a hand-counted offset that
must match a names tuple.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Any


def slots(kind: str, names: tuple[str, ...], start: int = 0) -> Any:
    """An IntEnum ``kind`` with one member per name, valued start, start + 1, ... in order.

    Names must be distinct and not start with '_' (ValueError otherwise). Typed ``Any``: its members
    exist only at run time."""
    if len(set(names)) != len(names) or any(n.startswith("_") for n in names):
        raise ValueError(f"slot names must be distinct and not start with '_': {names}")
    return IntEnum(kind, [(name, start + i) for i, name in enumerate(names)])
