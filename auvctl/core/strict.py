"""The base of every scenario model: strict types, so that text is never read as a number or a switch.

Pydantic's default (lax) mode turns the string ``"1e-6"`` into a float and ``"yes"`` or ``1`` into
``True``. Scenario files are read as YAML 1.2 (``auvctl.config.strict_yaml``), where ``yes`` and a quoted
``"1e-6"`` are text; lax mode would quietly undo that. ``strict=True`` makes number fields accept
only ints and floats and boolean fields only ``true``/``false``, at any depth (nested models still
validate from mappings). Strict mode also wants a real ``tuple`` for a tuple field, which a YAML
sequence or a JSON array never is, so lists given for tuple fields are converted first.
"""

from __future__ import annotations

import types
from functools import cache
from typing import Any, Union, get_args, get_origin

import numpy as np
from pydantic import BaseModel, ConfigDict, model_validator


def _is_tuple_type(annotation: Any) -> bool:
    """``tuple[...]``, possibly as one arm of a union (``tuple[float, float] | None``)."""
    origin = get_origin(annotation)
    if origin is tuple or annotation is tuple:
        return True
    if origin is Union or origin is types.UnionType:
        return any(_is_tuple_type(arg) for arg in get_args(annotation))
    return False


@cache
def _tuple_fields(cls: type[BaseModel]) -> frozenset[str]:
    return frozenset(name for name, f in cls.model_fields.items() if _is_tuple_type(f.annotation))


class StrictModel(BaseModel):
    """Strict, immutable, no unknown keys, finite numbers only; lists are accepted for tuple fields."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _sequences_for_tuples(cls, data: Any) -> Any:
        names = _tuple_fields(cls)
        if names and isinstance(data, dict) and any(isinstance(data.get(n), list) for n in names):
            return {k: tuple(v) if k in names and isinstance(v, list) else v for k, v in data.items()}
        return data

    def to_array(self) -> np.ndarray:
        """Every field as float64, in declaration order (booleans as 0/1): the packed form the engine reads."""
        return np.array([float(getattr(self, k)) for k in type(self).model_fields], dtype=np.float64)
