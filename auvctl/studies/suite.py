"""Running a benchmark suite: every case x seed x entry on the study machinery (an ``Executor``, the
sweep's run function, a fsynced JSON-lines manifest, resumable), then its scorecard and figures.

The output folder: ``suite-run.yaml`` (what was asked: the suite, its version and hash, the tier's
seeds, the entries; a resume must ask the same), ``manifest.jsonl`` (one line per finished run: its
case, entry, seed, draws and ``RunRecord`` row), ``runs/*.h5`` (the logs: by default the first seed's
of each case and entry, for the figures; ``logs="all"`` or ``"none"``), ``scorecard.json``,
``scorecard.md`` and ``figures/`` (per case, the paths over the reference and the cost with its
interval per entry). ``resume=True`` runs only what has no manifest line.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from auvctl import __version__
from auvctl.core.errors import AuvctlError, shown
from auvctl.core.outcome import Status
from auvctl.core.strict_json import dumps
from auvctl.io.names import file_names
from auvctl.io.study_folder import MANIFEST, SCORECARD, SUITE_SPEC, SWEEP_RUNS, content_hash, study_locked
from auvctl.result import RunRecord, SuiteManifestRow
from auvctl.studies.suite_spec import Entry, LoadedSuite, case_scenario, scenario_hash, tier_seeds
from auvctl.studies.sweep import SweepOutcome

if TYPE_CHECKING:
    from auvctl.analysis.gate import GateReport, Margin
    from auvctl.config.scenario import LogCompression
    from auvctl.studies.executors import Executor

SCORECARD_MD = "scorecard.md"
FIGURES = "figures"
EXTRA_METRICS = ("pos_err_max", "pos_err_final", "cross_track_rms", "sat_frac_T")  # shown beside the cost's terms
TUNED_SUFFIX = "@tuned"
Logs = Literal["first", "all", "none"]


def suite_entries(controllers: Sequence[str], tuned: dict[str, list[str]] | None = None) -> list[Entry]:
    """One entry per controller at the scenarios' (shipped) gains, and ``NAME@tuned`` for each controller
    with tuned overrides (``auvctl.studies.folders.tuned_overlays``)."""
    tuned = tuned or {}
    if not controllers:
        raise AuvctlError("no controllers to run", hint="e.g. --controllers neso_backstepping,smc")
    if len(set(controllers)) != len(controllers):
        raise AuvctlError("a controller is listed twice")
    unknown = sorted(set(tuned) - set(controllers))
    if unknown:
        raise AuvctlError(f"tuned values given for {', '.join(unknown)}, which is not among the controllers")
    entries = [Entry(name, name) for name in controllers]
    entries += [Entry(f"{name}{TUNED_SUFFIX}", name, tuple(tuned[name])) for name in controllers if name in tuned]
    return entries


@dataclass
class SuiteRun:
    """One run of a suite: its id, case, entry, seed, the envelope's draws, resolved scenario and log."""

    run_id: str
    case: str
    entry: Entry
    seed: int
    draws: dict[str, Any]
    scenario: str
    scenario_yaml: str = field(repr=False)
    log: str | None
    compression: LogCompression
    values: str = field(repr=False)  # its scenario as its worker gets it (``scenario_values``)

    def manifest_row(self, record: RunRecord) -> SuiteManifestRow:
        """Its manifest line: its coordinates, then ``record`` without the integrator's statistics, as a
        sweep's line (its log keeps them; a sampled run's ``largest_stable_step`` may be inf, which a JSON
        line refuses)."""
        return SuiteManifestRow(run_id=self.run_id, case=self.case, entry=self.entry.label, seed=self.seed,
                                draws=self.draws, record=record.replace(integrator=None))


def expand(loaded: LoadedSuite, entries: Sequence[Entry], seeds: dict[str, list[int]],
           logs: Logs = "first") -> list[SuiteRun]:
    """Every run, validated (an invalid one is an ``AuvctlError`` naming it), case by case, entry, seed."""
    from auvctl.config.reading import scenario_values
    from auvctl.studies.suite_spec import envelope_values

    runs = []
    parts = file_names(e.label for e in entries)  # distinct log names, even for labels that sanitise alike
    for case_id, case_seeds in seeds.items():
        case = loaded.case(case_id)
        for entry in entries:
            for i, seed in enumerate(case_seeds):
                sc = case_scenario(loaded, case, seed, entry)
                keep = logs == "all" or (logs == "first" and i == 0)
                log = f"{SWEEP_RUNS}/{case_id}__{parts[entry.label]}__s{seed}.h5" if keep else None
                runs.append(SuiteRun(f"{case_id}/{entry.label}/s{seed}", case_id, entry, seed,
                                     envelope_values(case, seed), sc.name, sc.to_yaml(), log, sc.logging.compression,
                                     values=scenario_values(sc)))
    return runs


def run_spec(loaded: LoadedSuite, entries: Sequence[Entry], seeds: dict[str, list[int]], tier: str,
             logs: Logs, run_timeout: float | None) -> dict[str, Any]:
    """What a suite run asks for (its ``suite-run.yaml``): a resume must ask exactly the same."""
    return {"suite": loaded.spec.name, "version": loaded.spec.version, "hash": loaded.hash, "tier": tier,
            "seeds": seeds, "logs": logs, "run_timeout": run_timeout,
            "entries": [{"label": e.label, "controller": e.controller, "overrides": list(e.overrides)}
                        for e in entries]}


def package_hash() -> str:
    """SHA-256 over the auvctl package's Python sources (relative path and bytes, sorted): the code that ran."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def machine() -> dict[str, Any]:
    """Where the suite ran: platform, Python, CPU count."""
    return {"platform": platform.platform(), "python": sys.version.split()[0], "cpus": os.cpu_count() or 1,
            "processor": platform.machine()}


@dataclass
class SuiteOutcome(SweepOutcome):
    """What ``run_suite`` did: a sweep's outcome (runs executed now, failed among them, skipped), and where
    the scorecard went (None when interrupted before every run had finished)."""

    scorecard: Path | None = None


@study_locked
def run_suite(
    loaded: LoadedSuite, entries: Sequence[Entry], folder: str | Path, tier: str = "full",
    cases: Sequence[str] | None = None, seeds: int | None = None, executor: Executor | None = None,
    resume: bool = False, logs: Logs = "first", run_timeout: float | None = None, figures: bool = True,
    progress: Callable[[int, int, int, int], None] | None = None, stop: Callable[[], bool] | None = None,
) -> SuiteOutcome:
    """Run every case (``cases``: a subset, in the suite's order) x seed of ``tier`` (``seeds``: the first N
    instead) x entry not yet in ``folder``'s manifest on ``executor`` (default: local processes), each
    kept as it finishes; then write the scorecard (JSON, Markdown) and the figures. ``progress(done,
    failed, total, executed_now)`` after each run; ``stop()`` True ends it early (``interrupted``)."""
    from auvctl.config.reading import parse_scenario
    from auvctl.config.strict_yaml import dump
    from auvctl.io.atomic import check_folder, check_target
    from auvctl.io.study_folder import prepare_study_folder
    from auvctl.studies.batch import warm_up
    from auvctl.studies.executors import LocalExecutor
    from auvctl.studies.runs import kept_record
    from auvctl.studies.sweep import drive, read_done

    folder = Path(folder)
    start = time.perf_counter()
    chosen = tier_seeds(loaded.spec, tier, seeds)
    if cases:
        for case_id in cases:
            loaded.case(case_id)
        chosen = {k: v for k, v in chosen.items() if k in set(cases)}
    runs = expand(loaded, entries, chosen, logs)
    spec = run_spec(loaded, entries, chosen, tier if seeds is None else f"first {seeds} seeds", logs, run_timeout)
    resolved = content_hash("\n".join(r.scenario_yaml for r in runs))  # what a resume must find unchanged
    prepare_study_folder(folder, SUITE_SPEC, dump(spec), resume, "suite run", MANIFEST, (SWEEP_RUNS,),
                         sources={"the runs' resolved scenarios": resolved})
    done = read_done(folder)
    todo = [r for r in runs if r.run_id not in done]
    if any(r.log is not None for r in todo):
        check_folder(folder / SWEEP_RUNS, folder / SWEEP_RUNS / "*.h5")
        for r in todo:
            if r.log is not None:
                check_target(folder / r.log, overwrite=True)
    out = SuiteOutcome(folder, len(runs), skipped=len(runs) - len(todo))
    failed_before = sum(1 for r in runs if r.run_id in done and done[r.run_id].record.status != Status.SUCCESS)
    by_id = {r.run_id: r for r in todo}
    executor = executor or LocalExecutor()
    base_dir = {r.case: str(loaded.scenario_path(r.case).parent) for r in runs}
    if todo and isinstance(executor, LocalExecutor):  # compile once here; forked workers inherit it
        firsts = {(r.entry.controller, r.case): r for r in todo}.values()
        warm_up([parse_scenario(r.scenario_yaml, "<suite run>", base_dir=Path(base_dir[r.case])) for r in firsts])
    in_worker = executor.shares_files

    def task(run: SuiteRun) -> tuple:
        log = None if run.log is None else (folder / run.log).absolute()
        return (run.run_id, run.values, run.scenario_yaml, base_dir[run.case], run_timeout, loaded.spec.transient,
                str(log) if in_worker and log else None, not in_worker and log is not None, executor.writes_behind)

    def keep(run_id: str, record: RunRecord) -> SuiteManifestRow:
        run = by_id[run_id]
        return run.manifest_row(kept_record(record, run_id, run.scenario, run.scenario_yaml, run.entry.controller,
                                            folder, run.log, loaded.spec.transient, run.compression,
                                            in_worker and record.run_id == run_id, label=run.entry.label))

    drive(executor, [(r.run_id, task(r)) for r in todo], run_timeout, stop, keep, folder / MANIFEST, out,
          failed_before, progress)
    if not out.interrupted:
        out.scorecard = write_scorecard(folder, loaded, entries, chosen, spec["tier"], runs, figures)
    out.wall_time = time.perf_counter() - start
    return out


def build_scorecard(loaded: LoadedSuite, entries: Sequence[Entry], seeds: dict[str, list[int]], tier: str,
                    rows: Sequence[SuiteManifestRow], confidence: float = 0.95) -> dict[str, Any]:
    """The scorecard of a suite run from its manifest rows (``auvctl.analysis.scorecard``)."""
    from auvctl.analysis.scorecard import SCORECARD_FORMAT, CostModel, case_results, overall
    from auvctl.config.reading import parse_scenario, read_scenario_text
    from auvctl.engine.bind import KERNEL_LOOPS, source_hash

    spec = loaded.spec
    cost = CostModel({k: (t.weight, t.scale) for k, t in spec.cost.terms.items()}, spec.cost.failure_cost)
    metrics = list(dict.fromkeys([*spec.cost.terms, *EXTRA_METRICS]))
    labels = [e.label for e in entries]
    cases = []
    for case_id, case_seeds in seeds.items():
        path = loaded.scenario_path(case_id)
        text = parse_scenario(read_scenario_text(path), str(path), base_dir=path.parent).to_yaml()
        mine = [row for row in rows if row.case == case_id]
        cases.append({"id": case_id, "scenario_hash": scenario_hash(text), "seeds": case_seeds,
                      "envelope": dict(loaded.case(case_id).envelope),
                      "results": case_results(mine, labels, case_seeds, metrics, cost, confidence)})
    return {
        "format": SCORECARD_FORMAT,
        "suite": {"name": spec.name, "version": spec.version, "hash": loaded.hash},
        "tier": tier, "confidence": confidence, "transient": spec.transient,
        "auvctl": {"version": __version__, "source_hash": package_hash(),
                   "kernels_hash": source_hash(list(KERNEL_LOOPS), {})},
        "machine": machine(),
        "cost": {"terms": {k: [t.weight, t.scale] for k, t in spec.cost.terms.items()},
                 "failure_cost": spec.cost.failure_cost},
        "metrics": metrics,
        "entries": [{"label": e.label, "controller": e.controller, "overrides": list(e.overrides)} for e in entries],
        "cases": cases, "overall": overall(cases, labels),
    }


def write_scorecard(folder: Path, loaded: LoadedSuite, entries: Sequence[Entry], seeds: dict[str, list[int]],
                    tier: str, runs: Sequence[SuiteRun], figures: bool) -> Path:
    """Write ``scorecard.json``, ``scorecard.md`` and (``figures``) the figures from the manifest; the JSON's path."""
    from auvctl.analysis.scorecard import scorecard_markdown
    from auvctl.analysis.sweep_stats import read_manifest
    from auvctl.io.atomic import atomic_write_text

    wanted = {r.run_id for r in runs}
    rows = [row for row in read_manifest(folder, SuiteManifestRow) if row.run_id in wanted]
    card = build_scorecard(loaded, entries, seeds, tier, rows)
    path = atomic_write_text(folder / SCORECARD, dumps(card, indent=1) + "\n", overwrite=True)
    atomic_write_text(folder / SCORECARD_MD, scorecard_markdown(card), overwrite=True)
    if figures:
        from auvctl.analysis.suite_plots import plot_suite

        logs = {(row.case, row.entry): folder / row.record.log for row in rows if row.record.log is not None}
        plot_suite(card, logs, folder / FIGURES)
    return path


def read_scorecard(path: str | Path) -> dict[str, Any]:
    """A scorecard: ``path`` is its JSON file or a suite run's folder holding one; an ``AuvctlError`` otherwise."""
    from auvctl.analysis.scorecard import SCORECARD_FORMAT
    from auvctl.core.files import regular_input
    from auvctl.core.strict_json import loads

    path = Path(path)
    file = path / SCORECARD if path.is_dir() else path
    if (problem := regular_input(file, "scorecard")) is not None:  # the one input check: a FIFO would block
        raise AuvctlError(f"{file}: {problem}")
    try:
        card = loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise AuvctlError(f"{path}: no {SCORECARD}",
                          hint="give a scorecard.json or the --out folder of a finished auvctl suite run") from None
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise AuvctlError(f"{file}: not a readable scorecard ({exc})") from None
    if not isinstance(card, dict) or card.get("format") != SCORECARD_FORMAT or "cases" not in card:
        raise AuvctlError(f"{file}: not a scorecard of format {SCORECARD_FORMAT}")
    return card


def gate_scorecards(new: str | Path, baseline: str | Path, quantity: str = "cost", margin: Margin | None = None,
                    confidence: float = 0.95, strict: bool = False, junit: Path | None = None) -> GateReport:
    """Gate the scorecard ``new`` on ``baseline`` (each a scorecard.json or a suite run's folder;
    ``auvctl.analysis.gate``), writing the findings as JUnit XML to ``junit`` when given (its place checked
    before anything is read); an ``AuvctlError`` (exit 2) on bad input."""
    from auvctl.analysis.gate import GateReport, Margin, gate, gate_junit, unpaired
    from auvctl.io.atomic import atomic_write_text, check_target, make_folder

    margin = margin or Margin()
    if junit is not None:
        try:
            check_target(junit, overwrite=True)
        except AuvctlError as exc:
            raise AuvctlError(exc.message, hint="choose another --junit FILE") from None
    new_card, base_card = read_scorecard(new), read_scorecard(baseline)
    findings = gate(new_card, base_card, quantity, margin, confidence)
    report = GateReport(str(new), str(baseline), quantity, margin, confidence, strict, findings,
                        unpaired(new_card, base_card))
    if junit is not None:
        make_folder(junit.parent)
        atomic_write_text(junit, gate_junit(findings, strict, report.properties()), overwrite=True)
        report = dataclasses.replace(report, junit=junit)
    return report


def report_gate(new: str | Path, baseline: Path, max_regression: str | None, abs_tolerance: Sequence[str],
                quantity: str | None, junit: Path | None) -> GateReport:
    """``auvctl report NEW --baseline BASELINE`` on suite runs: the gate (``gate_scorecards``) with
    ``--max-regression`` as its relative margin and ``--abs-tolerance`` (one AMOUNT, in the quantity's
    unit) as its absolute one, each the gate's default when not given; ``quantity``: one metric
    (``--metrics``) or None for the cost."""
    from auvctl.analysis.gate import COST, Margin
    from auvctl.analysis.report import parse_regression

    default = Margin()
    if len(abs_tolerance) > 1 or any("=" in t for t in abs_tolerance):
        raise AuvctlError("on suite runs --abs-tolerance is one AMOUNT: the gate's absolute margin, in the "
                          "compared quantity's unit", hint="e.g. --abs-tolerance 0.01")
    absolute = default.absolute
    if abs_tolerance:
        try:
            absolute = float(abs_tolerance[0])
        except ValueError:
            raise AuvctlError(f"--abs-tolerance '{shown(abs_tolerance[0])}': expected an AMOUNT like 0.01") from None
        if not math.isfinite(absolute) or absolute < 0:
            raise AuvctlError(f"--abs-tolerance '{shown(abs_tolerance[0])}': must be a finite amount >= 0")
    relative = default.relative if max_regression is None else parse_regression(max_regression)
    return gate_scorecards(new, baseline, quantity or COST, Margin(relative, absolute), junit=junit)
