"""The angle-valued keys of a scenario (declared ``auvctl.physics.units.Angle``), found from the models:
the degrees lint and the hints of errors about angles read them."""

from __future__ import annotations

from pydantic import BaseModel

from auvctl.physics.units import FULL_TURN, is_angle


def angle_values(model: BaseModel, path: str = "") -> list[tuple[str, float]]:
    """Every angle-valued key of ``model`` and the models, lists and mappings inside it: (key path, value [rad])."""
    found: list[tuple[str, float]] = []
    for name, field in type(model).model_fields.items():
        value, key = getattr(model, name), f"{path}{name}"
        if is_angle(field) and isinstance(value, float):
            found.append((key, value))
        items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
        for sub, item in ((key, value), *((f"{key}.{i}", v) for i, v in items)):
            if isinstance(item, BaseModel):
                found += angle_values(item, f"{sub}.")
    return found


def turns_hint(model: BaseModel) -> str:
    """``; its phase = -90 rad is more than a full turn: ...`` for the first angle of ``model`` beyond a full
    turn (likely degrees), or ''."""
    for path, value in angle_values(model):
        if abs(value) > FULL_TURN:
            return (f"; its {path} = {value:g} rad is more than a full turn: a plain number is radians, "
                    f"for degrees write '{value:g} deg'")
    return ""
