"""auvctl: simulate underactuated AUVs tracking trajectories under disturbances and input saturation.

The library API (loaded on first use, so that ``import auvctl`` stays light)::

    import auvctl
    scenario = auvctl.load_scenario("scenarios/paper_case1.yaml")
    result = auvctl.simulate(scenario)
    auvctl.write_log(result, "case1.h5")
    metrics = auvctl.compute_metrics(auvctl.read_log("case1.h5"))
    frame = result.to_xarray()  # or result.to_dataframe(); auvctl.read_sweep(folder), auvctl.read_tune(folder)
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_API = {
    "load_scenario": "auvctl.config.reading",
    "parse_scenario": "auvctl.config.reading",
    "Scenario": "auvctl.config.scenario",
    "simulate": "auvctl.simulation",
    "ClosedLoop": "auvctl.engine.loop",
    "SimulationResult": "auvctl.result",
    "write_log": "auvctl.io.log",
    "read_log": "auvctl.io.log",
    "compute_metrics": "auvctl.analysis.metrics",
    "METRICS": "auvctl.analysis.metrics",
    "get_controller": "auvctl.controllers",
    "list_controllers": "auvctl.controllers",
    "register": "auvctl.controllers",
    "allow_plugins": "auvctl.core.registry",
    "read_sweep": "auvctl.studies.frames",
    "read_tune": "auvctl.studies.frames",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str) -> Any:
    if name in _API:
        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'auvctl' has no attribute '{name}'")
