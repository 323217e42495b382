"""Shared fixtures: the repository's paths and cached simulations of the shipped scenarios."""

from __future__ import annotations

from pathlib import Path

import pytest

import auvctl

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
BAD = Path(__file__).resolve().parent / "data" / "bad"

_cache: dict = {}


def run_cached(name: str, *overrides: str):
    """Simulate a shipped scenario once per test session (with overrides)."""
    key = (name, overrides)
    if key not in _cache:
        _cache[key] = auvctl.simulate(auvctl.load_scenario(SCENARIOS / f"{name}.yaml", list(overrides)))
    return _cache[key]


@pytest.fixture
def short_scenario_file(tmp_path: Path) -> Path:
    """Case 2 cut to its first 60 s (two joins), as a file."""
    text = (SCENARIOS / "paper_case2.yaml").read_text().replace("duration: 400.0", "duration: 60.0")
    path = tmp_path / "short.yaml"
    path.write_text(text)
    return path
