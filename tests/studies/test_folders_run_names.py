"""Run names from overrides (issue 25 item 6): a run with ``--set`` gets its own default log, named by a
short stable hash of its overrides, so that variants never collide; ``--force`` replaces one's own file."""

from __future__ import annotations

import hashlib
from pathlib import Path

from auvctl.studies.folders import default_log
from tests.conftest import invoke_cli
from tests.paths import SCENARIOS


def digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:8]


def test_the_suffix_is_a_hash_of_the_sorted_overrides():
    assert default_log("c") == Path("runs/c.h5")
    assert default_log("c", overrides=["duration=2"]) == Path(f"runs/c-{digest('duration=2')}.h5")
    two = default_log("c", overrides=["b.k=1", "a=2"])
    assert two == Path(f"runs/c-{digest('a=2' + chr(10) + 'b.k=1')}.h5")
    assert default_log("c", overrides=[" a = 2", "b.k=1", "b.k=1"]) == two  # order, blanks, repeats: one name
    assert default_log("c", overrides=["a=3", "b.k=1"]) != two
    assert default_log("c", True, ["a=2", "b.k=1"]) == Path(f"runs/c-tuned-{digest('a=2' + chr(10) + 'b.k=1')}.h5")


def test_variants_do_not_collide_and_force_replaces_ones_own(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    case1 = str(SCENARIOS / "paper_case1.yaml")
    base = ["run", case1, "--set", "duration=2"]
    assert invoke_cli(*base).returncode == 0
    assert invoke_cli(*base, "--set", "controller.gains.k1=5").returncode == 0  # refused before
    logs = sorted(p.name for p in (tmp_path / "runs").glob("*.h5"))
    assert len(logs) == 2 and all(name.startswith("paper_case1-") for name in logs)
    again = invoke_cli(*base)
    assert again.returncode == 2 and "--force" in again.stderr
    assert invoke_cli(*base, "--force").returncode == 0
    assert sorted(p.name for p in (tmp_path / "runs").glob("*.h5")) == logs
