"""Parameter sweeps and Monte Carlo studies: one scenario under a grid of values and random draws,
for several controllers, run on local processes or a Dask cluster, every finished run kept.

A sweep expands into runs ``controller x grid point x sample``. Grid axes form a Cartesian product;
random axes are drawn from ``seed`` per sample and per axis (``numpy.random.default_rng([seed,
sample, crc32(axis)])``), so sample ``s`` has the same draws at every grid point and for every
controller (a paired comparison), and adding an axis does not change the others' draws.

The output folder (``run_sweep``; names in ``auvctl.io.study_folder``): ``sweep.yaml`` (the resolved
sweep), ``runs/*.h5`` (one log per run, atomic) and ``manifest.jsonl`` (one line per finished run: its
coordinates and its ``RunRecord`` row, appended and fsynced by the driver after its log). The logs are
written by the workers when they share the driver's file system (``Executor.shares_files``: local
processes, a local Dask cluster), in parallel and without sending the signals back; else by the
driver, from the results sent back. A run that raises, kills its worker or exceeds the run timeout
gets a ``failed`` line with its reason and a log (of no samples when it failed before its first; the
driver writes it when the worker could not); a run whose log cannot be written fails (reason
``log_write``) and the sweep goes on. ``resume=True`` runs only the runs without a line (a log
without one is rewritten).
"""

from __future__ import annotations

import itertools
import math
import re
import time
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from pydantic import Field, field_validator, model_validator

from auvctl.analysis.metrics import DEFAULT_TRANSIENT
from auvctl.config.specfile import SpecSource, read_spec, top_level_keys, validate_spec
from auvctl.core.bounds import draw_problem, runs_problem
from auvctl.core.errors import AuvctlError, ScenarioError, ScenarioErrors, shown
from auvctl.core.outcome import Status
from auvctl.core.strict import StrictModel
from auvctl.core.strict_json import dumps
from auvctl.io.atomic import check_folder, check_target
from auvctl.io.jsonl import append_line, end_torn_line
from auvctl.io.names import file_names
from auvctl.io.study_folder import MANIFEST, SWEEP_RUNS, SWEEP_SPEC, content_hash, study_locked
from auvctl.result import ManifestRow, RunRecord, SweepCoordinates
from auvctl.studies.executors import Executor, LocalExecutor, reading
from auvctl.studies.runs import RunRequest, StagedRun, kept_record, stage

if TYPE_CHECKING:
    from auvctl.config.scenario import LogCompression, Scenario

_MERGED = ("grid", "random")  # command-line entries added to the sweep file's axes
_APPENDED = ("set",)  # and to its overrides
_DRAW = re.compile(r"^\s*(uniform|normal|choice)\s*\((.*)\)\s*$")


class SweepSpec(StrictModel):
    """A sweep: the scenario, the controllers, the axes, the sample count and seed, and limits."""

    scenario: str = Field(description="scenario YAML file (relative paths: from the sweep file's folder)")
    controllers: list[str] = Field(default_factory=list, min_length=0,
                                   description="controllers to run (default: the scenario's own)")
    grid: dict[str, list[Any]] = Field(default_factory=dict, description="key.path -> values; a Cartesian product")
    random: dict[str, str] = Field(default_factory=dict,
                                   description="key.path -> uniform(a, b) | normal(mean, std) | choice(v1, v2, ...)")
    samples: int = Field(1, ge=1, le=1_000_000, description="random draws per grid point and controller")
    seed: int = Field(0, ge=0, description="seed of the random draws")
    set: list[str] = Field(default_factory=list, description="key.path=value overrides applied to every run")
    transient: float = Field(DEFAULT_TRANSIENT, ge=0, description="seconds excluded from the '_after' metrics [s]")
    run_timeout: float | None = Field(None, gt=0, description="wall-clock budget per run [s]; null: none")
    logs: bool = Field(True, description="keep one HDF5 log per run (false: the manifest's metrics only)")

    @field_validator("grid")
    @classmethod
    def _grid_values(cls, grid: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for key, values in grid.items():
            if not values:
                raise ValueError(f"grid axis '{key}' has no values")
        return grid

    @field_validator("random")
    @classmethod
    def _draws(cls, random: dict[str, str]) -> dict[str, str]:
        for key, text in random.items():
            parse_draw(text, key)
        return random

    @field_validator("controllers")
    @classmethod
    def _distinct(cls, names: list[str]) -> list[str]:
        if len(set(names)) != len(names):
            raise ValueError("a controller is listed twice")
        return names

    @model_validator(mode="after")
    def _size(self) -> SweepSpec:
        """The number of runs, bounded from the counts before anything is expanded (``auvctl.core.bounds``)."""
        factors = [(max(1, len(self.controllers)), "controllers"),
                   *((len(v), f"{k} values") for k, v in self.grid.items()), (self.samples, "samples")]
        if (problem := runs_problem(factors)) is not None:
            raise ValueError(problem)
        return self


def parse_draw(text: str, key: str = "") -> tuple[str, list[Any]]:
    """``uniform(a, b)``, ``normal(mean, std)`` or ``choice(v1, ...)`` as (kind, arguments)."""
    from auvctl.config.strict_yaml import load_value

    m = _DRAW.match(text)
    if not m:
        raise ValueError(f"'{text}' for '{key}' is not uniform(a, b), normal(mean, std) or choice(v1, v2, ...)")
    kind, body = m.group(1), m.group(2)
    args = [load_value(part.strip(), key_path=key) for part in body.split(",")] if body.strip() else []
    if kind in ("uniform", "normal"):
        if len(args) != 2 or not all(isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a)
                                     for a in args):
            raise ValueError(f"{kind}() for '{key}' takes two finite numbers, got '{body}'")
        if kind == "uniform" and not args[0] < args[1]:
            raise ValueError(f"uniform(a, b) for '{key}' needs a < b, got '{body}'")
        if kind == "normal" and not args[1] > 0:
            raise ValueError(f"normal(mean, std) for '{key}' needs std > 0, got '{body}'")
        if (problem := draw_problem(kind, args)) is not None:  # bounded before drawing (issue 23)
            raise ValueError(f"{kind}() for '{key}': {problem}")
    elif kind == "choice" and not args:
        raise ValueError(f"choice() for '{key}' needs at least one value")
    return kind, args


def draw(kind: str, args: list[Any], seed: int, sample: int, key: str) -> Any:
    """The value of random axis ``key`` for ``sample``: its own stream, from (seed, sample, axis)."""
    rng = np.random.default_rng([seed, sample, zlib.crc32(key.encode())])
    if kind == "uniform":
        return float(rng.uniform(args[0], args[1]))
    if kind == "normal":
        return float(rng.normal(args[0], args[1]))
    if kind == "choice":
        return args[int(rng.integers(len(args)))]
    raise ValueError(f"unknown draw '{kind}' for '{key}' (uniform, normal or choice)")


def yaml_text(value: Any) -> str:
    """A value as the YAML text of a ``--set`` override (numbers exactly: repr of floats)."""
    if isinstance(value, float):
        return repr(value)
    return dumps(value, refuse_nonfinite=True)  # a non-finite value in a list: a ValueError, never null


@dataclass
class SweepRun:
    """One run of a sweep: its id, coordinates, resolved values and the scenario (its name and YAML)."""

    run_id: str
    controller: str
    scenario: str
    point: int
    sample: int
    grid: dict[str, Any]
    random: dict[str, Any]
    scenario_yaml: str = field(repr=False)
    log: str | None
    compression: LogCompression  # its scenario's logging.compression: how its log is stored
    values: str = field(repr=False)  # its scenario as its worker gets it (``scenario_values``: JSON, no YAML parse)

    def manifest_row(self, record: RunRecord) -> ManifestRow:
        """Its manifest line: its id and coordinates, then ``record`` without the integrator's statistics
        (its log keeps them: a line says how the run ended, the same in every executor)."""
        at = SweepCoordinates(point=self.point, sample=self.sample, grid=self.grid, random=self.random)
        record = record.replace(controller=self.controller, integrator=None)
        return ManifestRow(run_id=self.run_id, at=at, record=record)


def expand(spec: SweepSpec, base_dir: Path) -> list[SweepRun]:
    """Every run of ``spec``, validated (a value that makes an invalid scenario is a ``ScenarioError``
    naming the run), in the order controller, grid point, sample."""
    from auvctl.config.reading import parse_scenario, read_scenario_text, scenario_values
    from auvctl.controllers import get_controller

    path = (base_dir / spec.scenario) if not Path(spec.scenario).is_absolute() else Path(spec.scenario)
    text = read_scenario_text(path)
    scenario_dir = path.resolve().parent
    base = parse_scenario(text, str(path), spec.set, base_dir=scenario_dir)
    controllers = spec.controllers or [base.controller.name]
    for name in controllers:  # a module:attribute reference is looked for beside the scenario first, as compare does
        get_controller(name, scenario_dir)
    keys = list(spec.grid)
    points = [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*(spec.grid[k] for k in keys))]
    draws = {k: parse_draw(v, k) for k, v in spec.random.items()}
    samples = [{k: draw(kind, args, spec.seed, s, k) for k, (kind, args) in draws.items()} for s in range(spec.samples)]
    runs = []
    parts = file_names(controllers)  # distinct log names, even for names that sanitise alike
    for name in controllers:
        for p, point in enumerate(points):
            for s, values in enumerate(samples):
                run_id = f"{name}/p{p:03d}/s{s:04d}"
                overrides = [*spec.set, *(f"{k}={yaml_text(v)}" for k, v in {**point, **values}.items())]
                try:
                    sc = parse_scenario(text, str(path), overrides, base_dir=scenario_dir).with_controller(name)
                except (ScenarioError, ScenarioErrors) as exc:
                    raise AuvctlError(f"run {run_id}: {exc}") from None
                log = f"{SWEEP_RUNS}/{parts[name]}__p{p:03d}__s{s:04d}.h5" if spec.logs else None
                runs.append(SweepRun(run_id, name, sc.name, p, s, point, values, sc.to_yaml(), log,
                                     sc.logging.compression, values=scenario_values(sc)))
    return runs


def check_sweep(spec: SweepSpec, base_dir: Path, options: Mapping[str, str], source: SpecSource | None = None,
                import_plugins: bool = True, loaded: Callable[[Scenario, Path], None] | None = None) -> Scenario:
    """The sweep's scenario (its ``set`` applied; ``loaded(scenario, file)`` is called once it loads: the
    command line's lint), once each axis's key is
    checked to be a place in it that takes every grid value (a random axis: its first draw): an error
    names the option that gave the axis (``options``: by key, e.g. ``--grid``), else the sweep file's
    line (``source``), rather than a run and a scenario line.
    ``import_plugins``: see ``auvctl.config.reading.parse_scenario`` (validate imports nothing)."""
    from auvctl.config.reading import load_scenario, parse_scenario

    path = Path(spec.scenario) if Path(spec.scenario).is_absolute() else base_dir / spec.scenario
    base = load_scenario(path, spec.set, import_plugins=import_plugins)
    if loaded is not None:
        loaded(base, path)
    text = base.to_yaml()
    axes = {**{k: (values, ",".join(map(yaml_text, values))) for k, values in spec.grid.items()},
            **{k: ([draw(*parse_draw(d, k), spec.seed, 0, k)], d) for k, d in spec.random.items()}}
    for key, (values, given) in axes.items():
        section = "grid" if key in spec.grid else "random"
        label = f"{options[key]} {shown(f'{key}={given}')}" if key in options else f"{section}.{shown(key)}"
        if key not in options and source is not None:
            line, column = source.marks.get(("<key>", section, key), source.marks.get((section,), (1, 1)))
            label = f"{source.file}:{line}:{column}: {label}"
        for value in values:
            parse_scenario(text, str(path), [f"{key}={yaml_text(value)}"], base_dir=path.resolve().parent,
                           import_plugins=import_plugins, override_labels=[label])
    return base


@dataclass(frozen=True)
class SweepRequest:
    """What ``auvctl sweep`` asks for: the sweep file (or a scenario file swept by the options alone), the
    entries its options add (axes as KEY -> text: a grid's values comma-separated, a random axis's draw)
    and the output folder (None: ``runs/sweeps/NAME``)."""

    source: Path
    grid: dict[str, str] = field(default_factory=dict)
    random: dict[str, str] = field(default_factory=dict)
    samples: int | None = None
    seed: int | None = None
    controllers: list[str] | None = None
    set: list[str] = field(default_factory=list)
    run_timeout: float | None = None
    transient: float | None = None
    logs: bool | None = None
    out: Path | None = None

    def extra(self) -> dict[str, Any]:
        """The sweep entries the options give (a grid's values read as YAML scalars)."""
        from auvctl.config.strict_yaml import load_value

        extra: dict[str, Any] = {}
        if self.grid:
            extra["grid"] = {k: [load_value(v.strip(), key_path=k) for v in text.split(",")]
                             for k, text in self.grid.items()}
        if self.random:
            extra["random"] = dict(self.random)
        scalars = {"samples": self.samples, "seed": self.seed, "run_timeout": self.run_timeout,
                   "transient": self.transient, "logs": self.logs, "controllers": self.controllers}
        extra.update({k: v for k, v in scalars.items() if v is not None})
        if self.set:
            extra["set"] = list(self.set)
        return extra


@dataclass(frozen=True)
class SweepPlan:
    """A checked sweep: its spec, the folder its relative paths start from, its output folder and what
    the user should hear about it before it runs."""

    spec: SweepSpec
    base_dir: Path
    folder: Path
    warnings: list[str]


def plan_sweep(request: SweepRequest, loaded: Callable[[Scenario, Path], None] | None = None) -> SweepPlan:
    """The sweep ``request`` asks for, checked (``check_sweep``: an axis's error names its option) before
    anything runs; ``loaded(scenario, file)`` once its scenario loads (the command line's lint)."""
    from auvctl.studies.folders import FileKind, default_sweep_folder, file_kind

    extra = request.extra()
    read = read_spec(request.source, "a sweep must be a YAML mapping (scenario, controllers, grid, ...)")
    sweep_file = file_kind(read.data) is FileKind.SWEEP
    if sweep_file:
        spec, base_dir = sweep_of(read, extra), request.source.resolve().parent
    else:
        spec, base_dir = sweep_from_scenario(request.source, extra), Path.cwd()
    options = {**dict.fromkeys(request.grid, "--grid"), **dict.fromkeys(request.random, "--random")}
    check_sweep(spec, base_dir, options, read if sweep_file else None, loaded=loaded)
    warnings = [f"random axes ({', '.join(spec.random)}) with 1 sample: one draw per grid point and controller; "
                "--samples N draws N"] if spec.random and spec.samples == 1 else []
    folder = request.out if request.out is not None else default_sweep_folder(request.source)
    return SweepPlan(spec, base_dir, folder, warnings)


# ---------------------------------------------------------------------------------------------
# One run, in a worker


def run_one(run_id: str, values: str, scenario_yaml: str, base_dir: str, run_timeout: float | None,
            transient: float, log: str | None, keep_result: bool, log_behind: bool = False) -> RunRecord | StagedRun:
    """Simulate one run (in a worker process) of the scenario ``values`` (``scenario_values``, its references
    imported from ``base_dir``; ``scenario_yaml``: its ``to_yaml``, made by the driver, which the result keeps
    rather than making it again) into its record, which names the run (``run_id``; a record
    that names none is the executor's: the run raised out of here, its worker died or it was killed).
    With ``log`` (an absolute path) the worker writes the run's log there (``with_log``: atomically; a
    failed write fails the run); ``keep_result``: the record keeps the result (its signals), for the
    driver to log; ``log_behind`` (its executor ``writes_behind``): the log's write is left to the worker's
    thread, beside its next run (``auvctl.studies.runs.stage``: a ``StagedRun``)."""
    from auvctl.config.reading import scenario_from_values

    sc = scenario_from_values(values, base_dir=Path(base_dir))
    return stage(RunRequest(sc, run_id=run_id, log=None if log is None else Path(log), transient=transient,
                            timeout=run_timeout, keep_result=keep_result, scenario_yaml=scenario_yaml,
                            log_behind=log_behind))


# ---------------------------------------------------------------------------------------------
# The driver


def read_done(folder: Path) -> dict[str, ManifestRow]:
    """The manifest's lines by run id; empty when there is no manifest yet."""
    from auvctl.analysis.sweep_stats import read_manifest

    if not (folder / MANIFEST).exists():
        return {}
    return {row.run_id: row for row in read_manifest(folder)}


@dataclass
class SweepOutcome:
    """What a call of ``run_sweep`` did: runs executed now, failed among them, skipped (done before)."""

    folder: Path
    total: int
    executed: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    skipped: int = 0
    interrupted: bool = False
    wall_time: float = 0.0


@study_locked
def run_sweep(
    spec: SweepSpec, base_dir: Path, folder: str | Path, executor: Executor | None = None, resume: bool = False,
    progress: Callable[[int, int, int, int], None] | None = None, stop: Callable[[], bool] | None = None,
) -> SweepOutcome:
    """Run every run of ``spec`` not yet in ``folder``'s manifest on ``executor`` (default: local
    processes), persisting each as it finishes. ``progress(done, failed, total, executed_now)`` is
    called after each; ``stop()`` returning True ends the sweep early (``interrupted``)."""
    from auvctl.config.reading import parse_scenario
    from auvctl.config.strict_yaml import dump
    from auvctl.io.study_folder import prepare_study_folder
    from auvctl.studies.batch import warm_up

    folder = Path(folder)
    start = time.perf_counter()
    runs = expand(spec, base_dir)
    spec_yaml = dump({**spec.model_dump(mode="json"), "scenario": str((base_dir / spec.scenario).resolve())})
    prepare_study_folder(folder, SWEEP_SPEC, spec_yaml, resume, "sweep", MANIFEST, (SWEEP_RUNS,),
                         sources=sweep_sources(spec, base_dir, runs))
    done = read_done(folder)
    todo = [r for r in runs if r.run_id not in done]
    if any(r.log is not None for r in todo):  # each log's place, checked before anything runs
        check_folder(folder / SWEEP_RUNS, folder / SWEEP_RUNS / "*.h5")
        for r in todo:
            if r.log is not None:
                check_target(folder / r.log, overwrite=True)
    out = SweepOutcome(folder, len(runs), skipped=len(runs) - len(todo))
    failed_before = sum(1 for r in runs if r.run_id in done and done[r.run_id].record.status == Status.FAILED)
    by_id = {r.run_id: r for r in todo}
    scenario_dir = str((base_dir / spec.scenario).resolve().parent)
    executor = executor or LocalExecutor()
    if todo and isinstance(executor, LocalExecutor):  # compile once here; forked workers inherit it
        warm_up([parse_scenario(r.scenario_yaml, "<sweep run>", base_dir=Path(scenario_dir))
                 for r in {r.controller: r for r in todo}.values()])
    in_worker = executor.shares_files  # each worker writes its runs' logs, in parallel; else the results travel here

    def task(run: SweepRun) -> tuple:
        log = None if run.log is None else (folder / run.log).absolute()
        return (run.run_id, run.values, run.scenario_yaml, scenario_dir, spec.run_timeout, spec.transient,
                str(log) if in_worker and log else None, not in_worker and log is not None, executor.writes_behind)

    def keep(run_id: str, record: RunRecord) -> ManifestRow:
        run = by_id[run_id]
        logged = in_worker and record.run_id == run_id  # its worker wrote its log (or failed to: log_write)
        return run.manifest_row(kept_record(record, run_id, run.scenario, run.scenario_yaml, run.controller, folder,
                                            run.log, spec.transient, run.compression, logged))

    drive(executor, [(r.run_id, task(r)) for r in todo], spec.run_timeout, stop, keep, folder / MANIFEST, out,
          failed_before, progress)
    out.wall_time = time.perf_counter() - start
    return out


def drive(executor: Executor, tasks: list[tuple[str, tuple]], run_timeout: float | None,
          stop: Callable[[], bool] | None, keep: Callable[[str, RunRecord], ManifestRow], manifest: Path,
          out: SweepOutcome, failed_before: int, progress: Callable[[int, int, int, int], None] | None) -> None:
    """The study drivers' one loop (sweep, suite): ``tasks`` of ``run_one`` on ``executor``, each record as it
    arrives made what the study keeps by ``keep`` (its manifest row, holding the record), the row appended to
    ``manifest`` (a torn last line ended first) and counted in ``out``; ``progress(done, failed, total,
    executed_now)`` after each; ``out.interrupted`` when ``stop`` ended it before every task had run."""
    if progress is not None:
        progress(out.skipped, failed_before, out.total, 0)
    end_torn_line(manifest)
    with reading(executor.run(run_one, tasks, run_timeout, stop)) as runs:  # a failed write ends the runs in progress
        for run_id, record in runs:
            row = keep(run_id, record)
            append_line(manifest, row.to_row())
            out.executed.append(run_id)
            if not row.record.ok:
                out.failed.append(run_id)
            if progress is not None:
                progress(out.skipped + len(out.executed), failed_before + len(out.failed), out.total,
                         len(out.executed))
    out.interrupted = len(out.executed) < len(tasks)


def sweep_sources(spec: SweepSpec, base_dir: Path, runs: list[SweepRun]) -> dict[str, str]:
    """What a sweep's resume must find unchanged: its scenario file's bytes, and every run's resolved
    scenario (which also sees the files and plugins the scenario names)."""
    path = (base_dir / spec.scenario).resolve()
    return {f"scenario file {path}": content_hash(path),
            "the runs' resolved scenarios": content_hash("\n".join(r.scenario_yaml for r in runs))}


def load_sweep(path: str | Path, extra: dict | None = None) -> tuple[SweepSpec, Path]:
    """Read a sweep YAML file (validated like scenarios); ``extra`` entries (from the command line)
    are merged in: grid and random axes added, set appended, the rest replaced. Returns the spec and its folder."""
    source = read_spec(path, "a sweep must be a YAML mapping (scenario, controllers, grid, ...)")
    return sweep_of(source, extra), Path(path).resolve().parent


def sweep_of(source: SpecSource, extra: dict | None = None) -> SweepSpec:
    """The sweep of a file already read (``read_spec``), with ``extra`` entries merged in as ``load_sweep`` does."""
    return source.validate(SweepSpec, extra, merged=_MERGED, appended=_APPENDED)


def sweep_from_scenario(scenario: str | Path, extra: dict) -> SweepSpec:
    """A sweep of the scenario file ``scenario`` described by command-line ``extra`` entries alone."""
    return validate_spec(SweepSpec, {"scenario": str(Path(scenario).resolve()), **extra}, "<command line>")


def is_sweep_file(path: str | Path) -> bool:
    """True when the YAML file at ``path`` is a sweep (a mapping with ``scenario`` and no ``trajectory``)."""
    keys = top_level_keys(path)
    return "scenario" in keys and "trajectory" not in keys
