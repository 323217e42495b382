"""The labelled result of a simulation: time, named signals with units in groups, provenance and status."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

GROUPS = ("plant", "measured", "inputs", "reference", "guidance", "errors", "disturbance", "environment", "controller")


@dataclass
class SimulationResult:
    """Samples of every logged signal at ``time`` [s], grouped as in the HDF5 log.

    ``signals[group][name]`` is an array over time and ``units[group][name]`` its unit;
    ``result["plant/x"]`` is a shortcut. ``status`` is "success", "failed" or "interrupted" (with ``reason``,
    ``message`` and ``failure_time``); ``stats`` holds the integrator's statistics.
    """

    time: np.ndarray
    signals: dict[str, dict[str, np.ndarray]]
    units: dict[str, dict[str, str]]
    scenario_name: str
    scenario_yaml: str
    controller: dict
    status: str
    reason: str = ""
    message: str = ""
    failure_time: float | None = None
    stats: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the run finished successfully."""
        return self.status == "success"

    def __getitem__(self, key: str) -> np.ndarray:
        group, _, name = key.partition("/")
        try:
            return self.signals[group][name]
        except KeyError:
            raise KeyError(f"no signal '{key}'; groups: {', '.join(self.signals)}") from None

    def names(self) -> list[str]:
        """All signals as 'group/name'."""
        return [f"{g}/{n}" for g, sigs in self.signals.items() for n in sigs]

    def to_dict(self) -> dict:
        """Plain-Python form: 'group/name' -> list, plus time and provenance."""
        return {
            "time": self.time.tolist(),
            "signals": {k: self[k].tolist() for k in self.names()},
            "units": {f"{g}/{n}": u for g, us in self.units.items() for n, u in us.items()},
            "scenario_name": self.scenario_name,
            "controller": self.controller,
            "status": self.status,
            "reason": self.reason,
            "message": self.message,
            "failure_time": self.failure_time,
            "stats": self.stats,
        }
