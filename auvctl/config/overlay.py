"""Overlays of tuned values (a tune's ``best.yaml``): the controller they are for and ``key.path=value``
overrides, applied to a scenario after switching it to that controller."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, field_validator

from auvctl.config.reading import parse_scenario
from auvctl.config.scenario import Scenario
from auvctl.config.specfile import read_spec
from auvctl.config.strict_yaml import dump
from auvctl.core.errors import LocatedError
from auvctl.core.strict import StrictModel


class Overlay(StrictModel):
    """Tuned values to apply to a scenario: the controller they are for and ``key.path=value`` overrides."""

    controller: str | None = Field(None, description="the controller the values are for (run the scenario with it)")
    set: list[str] = Field(description="key.path=value overrides")
    objective: str | None = Field(None, description="the objective they were tuned for")
    best_objective: float | None = Field(None, description="its value")
    evaluations: int | None = Field(None, ge=0, description="parameter sets evaluated")

    @field_validator("set")
    @classmethod
    def _overrides(cls, items: list[str]) -> list[str]:
        for i, item in enumerate(items):
            if "=" not in item or not item.split("=", 1)[0].strip():
                raise LocatedError(("set", i), f"'{item}' is not key.path=value")
        return items

    def to_yaml(self) -> str:
        """The overlay as the YAML of its file (floats as their exact repr)."""
        return dump(self.model_dump(mode="json"))


def read_overlay(path: str | Path) -> Overlay:
    """Read and validate an overlay file (errors at FILE:LINE:COLUMN: key.path)."""
    return read_spec(path, "a parameter overlay must be a YAML mapping with a 'set' list").validate(Overlay)


def load_overlay(path: str | Path) -> list[str]:
    """The ``key.path=value`` overrides of an overlay file (``best.yaml`` of a tune)."""
    return read_overlay(path).set


def with_params(scenario: Scenario, controller: str, overrides: list[str], base_dir: Path | None = None,
                file: str = "<tuned>", base: str | None = None) -> Scenario:
    """``scenario`` run with ``controller`` and then the ``key.path=value`` ``overrides``: how tuned
    values are applied (so ``controller.gains.X`` is the tuned controller's gain X). ``base``: its
    ``tuned_base(scenario, controller)``, where the caller keeps it (a tune applies every set to one scenario)."""
    return parse_scenario(tuned_base(scenario, controller) if base is None else base, file, overrides,
                          base_dir=base_dir)


def tuned_base(scenario: Scenario, controller: str) -> str:
    """The YAML that tuned values are applied to (``with_params``): ``scenario`` run with ``controller``."""
    return scenario.with_controller(controller).to_yaml()
