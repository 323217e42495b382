"""File names made from user-given names (controllers, ``module:attribute`` references, scenarios).

A name becomes one file-name part that stays in its folder (no ``/``, never ``.`` or ``..``), and the
names of one study are made distinct (``file_names``): two controllers whose names sanitise alike
(``pkg.mod:CTL`` and ``pkg.mod_CTL``, or ``SMC`` and ``smc`` on a case-insensitive file system) must not
share one log.
"""

from __future__ import annotations

import re
import zlib
from collections import Counter
from collections.abc import Iterable

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]")


def safe_name(name: str) -> str:
    """``name`` as one file-name part: every character but ASCII letters, digits and ``_ . -`` becomes ``_``
    (so ``pkg.mod:SPEC`` gives ``pkg.mod_SPEC`` and ``a/b`` gives ``a_b``); a part of dots only (``..``)
    or nothing becomes underscores, so that it always names a file inside its folder."""
    part = _UNSAFE.sub("_", name)
    return part.replace(".", "_") if set(part) <= {"."} and part else part or "_"

def file_names(names: Iterable[str]) -> dict[str, str]:
    """A distinct file-name part for each of ``names`` (``safe_name``), compared as a case-insensitive file
    system would: the ones that would collide get the CRC-32 of their full name appended (``a_b-1f2e3d4c``),
    the others keep their plain part. ``ValueError`` if two distinct names still collide."""
    names = list(dict.fromkeys(names))
    parts = {name: safe_name(name) or "_" for name in names}
    clashes = Counter(part.casefold() for part in parts.values())
    out = {name: part if clashes[part.casefold()] == 1 else f"{part}-{zlib.crc32(name.encode()):08x}"
           for name, part in parts.items()}
    if len({part.casefold() for part in out.values()}) != len(out):
        raise ValueError(f"names that give the same file name: {sorted(names)}")
    return out
