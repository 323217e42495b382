"""Spec files in the scenario's format (sweeps, tunes, tuned-value overlays): read like a scenario
file, loaded as strict YAML, validated by a pydantic model, every error at FILE:LINE:COLUMN: key.path.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from auvctl.config.errors import validation_errors
from auvctl.config.reading import node_marks, read_scenario_text
from auvctl.config.strict_yaml import load
from auvctl.core.errors import ScenarioError

Model = TypeVar("Model", bound=BaseModel)


@dataclass(frozen=True)
class SpecSource:
    """A spec file's mapping, the name its errors give and the (line, column) of each key path."""

    file: str
    data: dict[str, Any]
    marks: dict[tuple, tuple[int, int]]

    def validate(self, model: type[Model], extra: dict[str, Any] | None = None, merged: tuple[str, ...] = (),
                 appended: tuple[str, ...] = ()) -> Model:
        """``model`` of this mapping with the command line's ``extra`` entries merged in (see ``merge``)."""
        return validate_spec(model, merge(self.data, extra or {}, merged, appended), self.file, self.marks)


def read_spec(path: str | Path, not_a_mapping: str) -> SpecSource:
    """Read the YAML file ``path`` (at most ``MAX_SCENARIO_BYTES``, UTF-8) strictly, with its key
    positions; a file that is not a mapping is a ``ScenarioError`` with the message ``not_a_mapping``."""
    path = Path(path)
    node, data = load(read_scenario_text(path), str(path))
    if not isinstance(data, dict):
        raise ScenarioError(str(path), not_a_mapping, line=1, column=1)
    return SpecSource(str(path), data, node_marks(node) if node is not None else {})


def top_level_keys(path: str | Path) -> set[str]:
    """The keys of the YAML mapping in ``path`` (empty if it is not a mapping): what kind of file it is."""
    _, data = load(read_scenario_text(Path(path)), str(path))
    return set(data) if isinstance(data, dict) else set()


def merge(data: dict[str, Any], extra: dict[str, Any], merged: tuple[str, ...],
          appended: tuple[str, ...]) -> dict[str, Any]:
    """``data`` with ``extra`` entries: the mappings under ``merged`` keys updated, the lists under
    ``appended`` keys extended, every other entry replaced."""
    out = dict(data)
    for key, value in extra.items():
        if key in merged and isinstance(out.get(key), dict):
            out[key] = {**out[key], **value}
        elif key in appended and isinstance(out.get(key), list):
            out[key] = [*out[key], *value]
        else:
            out[key] = value
    return out


def validate_spec(model: type[Model], data: dict[str, Any], file: str,
                  marks: dict[tuple, tuple[int, int]] | None = None) -> Model:
    """``model.model_validate(data)``; a failure is a ``ScenarioErrors`` located in ``file`` by ``marks``."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise validation_errors(exc, file, marks or {}, {}, data, model) from None
