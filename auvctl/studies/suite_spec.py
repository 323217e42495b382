"""A benchmark suite: its cases (a stable ID, a scenario, seeds and a disturbance envelope), its cost,
and the runs it expands into (case x seed x entry), read from the package data (``auvctl/suites/``)
or from a folder holding a ``suite.yaml``.

For seed ``s`` each key of a case's ``envelope`` gets ``seed`` (the value ``s`` itself: a current's or a
noise's seed) or a draw, ``uniform(a, b)`` or ``normal(mean, std)``, by ``auvctl.studies.sweep.draw``
seeded ``s`` (sample 0): the draws of sample 0 of a sweep seeded ``s``. Every entry (controller) gets the
same draws for a seed: a paired comparison. A suite is frozen once released (``content_hash`` of its
files, pinned by a test); a change is a new version, in a new folder.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic import Field, field_validator, model_validator

from auvctl.analysis.metrics import METRICS
from auvctl.config.specfile import read_spec
from auvctl.core.errors import AuvctlError, ScenarioError, ScenarioErrors, shown
from auvctl.core.strict import StrictModel

if TYPE_CHECKING:
    from auvctl.config.scenario import Scenario

SUITE_FILE = "suite.yaml"
SCENARIOS = "scenarios"
CASE_PAGES = "cases"
DEFAULT_SUITE = "auv-track-v1"
CASE_ID = re.compile(r"^AUVT[0-9]+-[a-z0-9]+-[a-z0-9]+-[a-z0-9]+$")  # AUVT<version>-<vehicle>-<task>-<conditions>
SEED_VALUE = "seed"  # an envelope entry that takes the seed itself


class CostTerm(StrictModel):
    """One term of a run's cost: ``weight * metric / scale``."""

    weight: float = Field(gt=0, description="weight of the term [-]")
    scale: float = Field(gt=0, description="the metric's normalisation, in its unit: a value of `scale` costs `weight`")


class Cost(StrictModel):
    """A run's cost: the sum of its terms (dimensionless, lower is better); a failed run costs ``failure_cost``."""

    terms: dict[str, CostTerm] = Field(min_length=1, description="metric name -> weight and scale")
    failure_cost: float = Field(gt=0, description="the cost of a failed run")

    @field_validator("terms")
    @classmethod
    def _known_metrics(cls, terms: dict[str, CostTerm]) -> dict[str, CostTerm]:
        for name in terms:
            if name not in METRICS:
                raise ValueError(f"unknown metric '{name}' (auvctl metrics lists them)")
            if METRICS[name].lower_is_better is not True:
                raise ValueError(f"metric '{name}' is not lower-is-better; a cost term must be")
        return terms


class Case(StrictModel):
    """One benchmark case: its ID (its scenario is ``scenarios/ID.yaml``), seeds and envelope."""

    id: str = Field(description="AUVT<version>-<vehicle>-<task>-<conditions>")
    seeds: list[int] = Field(min_length=1, description="the seeds of the full tier, in order")
    envelope: dict[str, str] = Field(default_factory=dict,
                                     description="key.path -> seed | uniform(a, b) | normal(mean, std)")

    @field_validator("id")
    @classmethod
    def _id(cls, value: str) -> str:
        if not CASE_ID.match(value):
            raise ValueError(f"case id '{value}' is not AUVT<version>-<vehicle>-<task>-<conditions> (lower case)")
        return value

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, seeds: list[int]) -> list[int]:
        if len(set(seeds)) != len(seeds) or any(s < 0 for s in seeds):
            raise ValueError("seeds must be distinct integers >= 0")
        return seeds

    @field_validator("envelope")
    @classmethod
    def _draws(cls, envelope: dict[str, str]) -> dict[str, str]:
        from auvctl.studies.sweep import parse_draw

        for key, text in envelope.items():
            if text.strip() != SEED_VALUE and parse_draw(text, key)[0] not in ("uniform", "normal"):
                raise ValueError(f"'{text}' for '{key}' is not seed, uniform(a, b) or normal(mean, std)")
        return envelope


class Suite(StrictModel):
    """A suite: its name and version, the transient of its '_after' metrics, its quick tier, cost and cases."""

    name: str = Field(min_length=1)
    version: int = Field(ge=1)
    transient: float = Field(ge=0, description="seconds excluded from the '_after' metrics [s]")
    quick_seeds: int = Field(ge=1, description="the quick tier: the first N seeds of each case")
    cost: Cost
    cases: list[Case] = Field(min_length=1)

    @model_validator(mode="after")
    def _distinct(self) -> Suite:
        ids = [c.id for c in self.cases]
        if len(set(ids)) != len(ids):
            raise ValueError("a case id is listed twice")
        return self


@dataclass(frozen=True)
class LoadedSuite:
    """A suite read from ``folder``: its spec, and the hash of its files (``content_hash``)."""

    spec: Suite
    folder: Path
    hash: str

    def case(self, case_id: str) -> Case:
        """The case ``case_id``; an ``AuvctlError`` naming the suite's cases otherwise."""
        for case in self.spec.cases:
            if case.id == case_id:
                return case
        raise AuvctlError(f"no case '{shown(case_id)}' in {self.spec.name}",
                          hint=f"auvctl suite list {self.spec.name} lists them")

    def scenario_path(self, case_id: str) -> Path:
        """The case's scenario file."""
        return self.folder / SCENARIOS / f"{case_id}.yaml"

    def page(self, case_id: str) -> Path:
        """The case's documentation page."""
        return self.folder / CASE_PAGES / f"{case_id}.md"


def shipped_suites() -> list[str]:
    """The names of the suites in the package data (folders of ``auvctl/suites`` holding a suite.yaml), sorted."""
    root = files("auvctl.suites")
    return sorted(p.name for p in root.iterdir() if p.is_dir() and (p / SUITE_FILE).is_file())


def suite_folder(name: str | Path) -> Path:
    """The folder of suite ``name``: a shipped suite's name, else a folder holding a suite.yaml."""
    root = files("auvctl.suites")
    if isinstance(name, str) and "/" not in name and (root / name / SUITE_FILE).is_file():
        return Path(str(root / name))
    path = Path(name)
    if (path / SUITE_FILE).is_file():
        return path
    raise AuvctlError(f"no suite '{shown(str(name))}': not a shipped suite ({', '.join(shipped_suites())}) "
                      f"nor a folder holding a {SUITE_FILE}")


def content_hash(folder: Path) -> str:
    """SHA-256 over every file of the suite folder (relative path and bytes, sorted): what freezes a version."""
    h = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        h.update(path.relative_to(folder).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


def load_suite(name: str | Path = DEFAULT_SUITE) -> LoadedSuite:
    """Read and validate suite ``name`` (``suite_folder``); every case must have its scenario file."""
    folder = suite_folder(name)
    source = read_spec(folder / SUITE_FILE, "a suite must be a YAML mapping (name, version, cost, cases, ...)")
    from auvctl.config.specfile import validate_spec

    spec = validate_spec(Suite, source.data, source.file, source.marks)
    loaded = LoadedSuite(spec, folder, content_hash(folder))
    for case in spec.cases:
        if not loaded.scenario_path(case.id).is_file():
            raise AuvctlError(f"{source.file}: case {case.id} has no scenario {SCENARIOS}/{case.id}.yaml")
    return loaded


def case_rows(loaded: LoadedSuite) -> list[dict[str, Any]]:
    """Each case of a loaded suite as a row (``auvctl suite list``): id, duration [s], seeds, envelope,
    description."""
    from auvctl.config.reading import load_scenario

    rows = []
    for case in loaded.spec.cases:
        sc = load_scenario(loaded.scenario_path(case.id))
        rows.append({"id": case.id, "duration": sc.t_end, "seeds": case.seeds, "envelope": dict(case.envelope),
                     "description": " ".join(sc.description.split())})
    return rows


def tier_seeds(suite: Suite, tier: str, seeds: int | None = None) -> dict[str, list[int]]:
    """Each case's seeds in ``tier`` (``quick``: the first ``quick_seeds``; ``full``: all), or the first
    ``seeds`` when given (a custom tier)."""
    if tier not in ("quick", "full"):
        raise AuvctlError(f"unknown tier '{shown(tier)}' (quick or full)")
    n = seeds if seeds is not None else suite.quick_seeds if tier == "quick" else None
    return {case.id: case.seeds[:n] if n is not None else list(case.seeds) for case in suite.cases}


def envelope_values(case: Case, seed: int) -> dict[str, Any]:
    """The envelope's value of every key for ``seed`` (module docstring)."""
    from auvctl.studies.sweep import draw, parse_draw

    out: dict[str, Any] = {}
    for key, text in case.envelope.items():
        out[key] = seed if text.strip() == SEED_VALUE else draw(*parse_draw(text, key), seed, 0, key)
    return out


@dataclass(frozen=True)
class Entry:
    """A row of the scorecard: a ``label``, the controller it runs and the overrides it adds (tuned gains)."""

    label: str
    controller: str
    overrides: tuple[str, ...] = ()


def scenario_hash(text: str) -> str:
    """SHA-256 of a scenario's resolved YAML (every default filled in): what exactly ran."""
    return hashlib.sha256(text.encode()).hexdigest()


def case_scenario(loaded: LoadedSuite, case: Case, seed: int, entry: Entry, search_dir: Path | None = None) -> Scenario:
    """The scenario of ``case`` at ``seed`` run by ``entry`` (its controller, then its overrides); an
    invalid combination is an ``AuvctlError`` naming the case, seed and entry."""
    from auvctl.config.overlay import with_params
    from auvctl.config.reading import parse_scenario, read_scenario_text
    from auvctl.studies.sweep import yaml_text

    path = loaded.scenario_path(case.id)
    draws = [f"{k}={yaml_text(v)}" for k, v in envelope_values(case, seed).items()]
    try:
        base = parse_scenario(read_scenario_text(path), str(path), draws, base_dir=path.parent)
        sc = with_params(base, entry.controller, list(entry.overrides), search_dir or path.parent)
    except (ScenarioError, ScenarioErrors, AuvctlError) as exc:
        raise AuvctlError(f"{case.id} seed {seed} with {entry.label}: {exc}") from None
    return sc
