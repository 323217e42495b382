"""File names made from user-given names (controllers, ``module:attribute`` references, scenarios)."""

from __future__ import annotations

import re

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]")


def safe_name(name: str) -> str:
    """``name`` as one file-name part: every character but ASCII letters, digits and ``_ . -`` becomes ``_``
    (so ``pkg.mod:SPEC`` gives ``pkg.mod_SPEC`` and ``a/b`` gives ``a_b``)."""
    return _UNSAFE.sub("_", name)
