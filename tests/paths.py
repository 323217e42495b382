"""The repository's paths the tests read, in one place: test files live one folder down
(``tests/<layer>/``), so none computes them from its own ``__file__``."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
DATA = ROOT / "tests" / "data"
BAD = DATA / "bad"
FAULTS = DATA / "faults"
SWEEP_DATA = DATA / "sweep"
