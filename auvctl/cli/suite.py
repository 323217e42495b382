"""``auvctl suite``: the benchmark suites: list their cases, show one, run one on controllers into a
scorecard, and gate a new scorecard on a baseline's (paired over seeds, a non-inferiority margin)."""

from __future__ import annotations

import math
import time
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from auvctl.analysis import render
from auvctl.analysis.render import Format
from auvctl.cli.console import (
    EXIT_SIM_FAILED,
    STOPPED,
    Signals,
    emit,
    fail,
    print_text,
    progress,
    tell,
)
from auvctl.cli.help import Command, Group, examples
from auvctl.cli.notices import end_gate
from auvctl.cli.options import (
    AllowPluginsOption,
    Executor,
    ExecutorOption,
    SchedulerOption,
    WorkersOption,
    choices,
    comma_list,
    executor_for,
)
from auvctl.core.errors import AuvctlError, shown

BUILT_INS = "neso_backstepping,no_neso,smc,los_pid"
SuiteArgument = Annotated[
    str, typer.Argument(metavar="SUITE", help="A shipped suite's name, or a folder holding a suite.yaml.")
]

app = typer.Typer(name="suite", cls=Group, help="Benchmark suites: cases, runs, scorecards and the CI gate.",
                  no_args_is_help=True, add_completion=False, rich_markup_mode=None, pretty_exceptions_enable=False)


class Tier(StrEnum):
    quick = "quick"
    full = "full"


class Logs(StrEnum):
    first = "first"
    all = "all"
    none = "none"


@app.command("list", cls=Command, epilog=examples("auvctl suite list", "auvctl suite list auv-track-v1 --json"))
def list_(suite: SuiteArgument = "auv-track-v1",
          json_: Annotated[bool, typer.Option("--json", help="Print the cases as JSON.")] = False) -> None:
    """List a suite's cases: ID, duration, seeds and what the envelope varies."""
    from auvctl.analysis.scorecard import cases_output
    from auvctl.studies.suite_spec import case_rows, load_suite, shipped_suites

    try:
        loaded = load_suite(suite)
        rows = case_rows(loaded)
    except AuvctlError as exc:
        fail(exc)
    emit(cases_output(loaded.spec.name, loaded.spec.version, loaded.hash, loaded.spec.quick_seeds, shipped_suites(),
                      rows), Format.json if json_ else Format.table)


@app.command("show", cls=Command, epilog=examples("auvctl suite show AUVT1-remus-lawnmower-gmcurrent"))
def show(case_id: Annotated[str, typer.Argument(metavar="ID", help="A case ID (auvctl suite list).")],
         suite: Annotated[str, typer.Option("--suite", metavar="SUITE", help="The suite.")] = "auv-track-v1",
         ) -> None:
    """Show a case: its page (what it tests, why these numbers, the sources), seeds, envelope and scenario."""
    from auvctl.studies.suite_spec import load_suite

    try:
        loaded = load_suite(suite)
        case = loaded.case(case_id)
        page = loaded.page(case_id)
        text = page.read_text(encoding="utf-8") if page.is_file() else f"# {case_id}\n\n(no page)\n"
    except AuvctlError as exc:
        fail(exc)
    envelope = "\n".join(f"  {k}: {v}" for k, v in case.envelope.items()) or "  (none: deterministic)"
    print_text(f"{text.rstrip()}\n\nseeds: {', '.join(map(str, case.seeds))}\nenvelope:\n{envelope}\n"
               f"scenario: {loaded.scenario_path(case_id)}")


@app.command("run", cls=Command, epilog=examples(
    "auvctl suite run --tier quick --controllers smc,los_pid --out runs/suite/quick",
    "auvctl suite run auv-track-v1 --params results/tuned/smc.best.yaml --controllers smc",
    "auvctl suite run --tier quick --tuned results/tuned --out runs/suite/tuned",
    "auvctl suite run --controllers my_ctrl:SPEC --allow-plugins --tier quick",
    "auvctl suite run --out runs/suite/full --resume --executor dask"))
def run(
    suite: SuiteArgument = "auv-track-v1",
    controllers: Annotated[str, typer.Option("--controllers", "-c", metavar="NAMES",
                                             help="Comma-separated controllers (plugins included).")] = BUILT_INS,
    tuned: Annotated[Path | None, typer.Option("--tuned", metavar="DIR",
                                               help="A folder of tunes (*/best.yaml, or NAME.best.yaml as in "
                                               "results/tuned): adds NAME@tuned entries.")
                     ] = None,
    params: Annotated[list[Path] | None, typer.Option("--params", metavar="FILE",
                                                      help="A tuned-values file (repeatable): adds NAME@tuned.")
                      ] = None,
    tier: Annotated[Tier, typer.Option(metavar=choices(Tier), help="quick: the first seeds of each case; full: all.")
                    ] = Tier.full,
    cases: Annotated[str | None, typer.Option("--cases", metavar="IDS", help="Only these cases (comma-separated).")
                     ] = None,
    seeds: Annotated[int | None, typer.Option("--seeds", metavar="N", min=1,
                                              help="The first N seeds of each case (instead of the tier's).")] = None,
    out_dir: Annotated[Path | None, typer.Option("--out", "-o", metavar="DIR",
                                                 help="Output folder (default: runs/suite/SUITE-TIER).")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="Continue the run in --out: only what has no manifest line."
                                         )] = False,
    logs: Annotated[Logs, typer.Option(metavar=choices(Logs), help="Which runs keep an HDF5 log (first: each "
                                       "case and entry's first seed, for the figures).")] = Logs.first,
    figures: Annotated[bool, typer.Option("--figures/--no-figures", help="Write the figures.")] = True,
    run_timeout: Annotated[float | None, typer.Option("--run-timeout", metavar="SECONDS", min=0.0,
                                                      help="Wall-clock budget per run.")] = None,
    workers: WorkersOption = None,
    executor: ExecutorOption = Executor.local,
    scheduler: SchedulerOption = None,
    allow_plugins: AllowPluginsOption = False,
) -> None:
    """Run a suite: every case x seed x controller, each finished run kept; then the scorecard and figures.

    OUT gets manifest.jsonl (a line per run), runs/*.h5, scorecard.json, scorecard.md and figures/.
    A failed run is scored (the suite's failure cost) and the suite goes on (exit 3 at the end);
    Ctrl-C stops it (exit 130), --resume continues. Gate on a baseline with auvctl suite compare.
    """
    from auvctl.studies.folders import RUNS, tuned_overlays
    from auvctl.studies.suite import run_suite, suite_entries
    from auvctl.studies.suite_spec import load_suite

    try:
        loaded = load_suite(suite)
        entries = suite_entries(comma_list(controllers), tuned_overlays(params or [], tuned))
        folder = out_dir if out_dir is not None else RUNS / "suite" / f"{loaded.spec.name}-{tier}"
    except AuvctlError as exc:
        fail(exc)
    started = time.perf_counter()
    try:
        with (executor_for(executor, scheduler, workers) as runner, Signals() as signals,
              progress("suite", "{task.description}", total=None, description="starting") as update):
            show_ = None if update is None else lambda done, failed, total, now: update(
                completed=done, total=total,
                description=render.sweep_progress(done, failed, total, now, time.perf_counter() - started))
            outcome = run_suite(loaded, entries, folder, tier.value, comma_list(cases) if cases else None, seeds,
                                runner, resume, logs.value, run_timeout, figures, show_, signals.stopped)
    except AuvctlError as exc:
        fail(exc)
    n_failed = len(outcome.failed)
    tell(f"suite {folder}: {outcome.total} runs ({outcome.skipped} done before), {len(outcome.executed)} run now "
         f"({n_failed} failed) in {outcome.wall_time:.1f} s")
    if outcome.interrupted:
        tell(("interrupted", STOPPED), "; continue with --resume")
        raise typer.Exit(signals.exit_code)
    tell(f"scorecard: {outcome.scorecard}, {folder / 'scorecard.md'}")
    if n_failed:
        raise typer.Exit(EXIT_SIM_FAILED)


def fraction(text: str, option: str) -> float:
    """``5%`` or ``0.05`` as 0.05 (>= 0, finite; a plain number above 1 is refused: did you mean N%?)."""
    s = text.strip()
    try:
        value = float(s[:-1]) / 100.0 if s.endswith("%") else float(s)
    except ValueError:
        raise AuvctlError(f"{option} '{shown(text)}': expected a percentage like 5% or a fraction like 0.05") from None
    if not math.isfinite(value) or value < 0 or (not s.endswith("%") and value > 1):
        raise AuvctlError(f"{option} '{shown(text)}': must be a finite fraction in [0, 1] or a percentage")
    return value


@app.command("compare", cls=Command, epilog=examples(
    "auvctl suite compare runs/suite/new runs/suite/baseline",
    "auvctl suite compare new/scorecard.json baseline/scorecard.json --margin 10% --abs-margin 0.05 --junit gate.xml",
    "auvctl suite compare new base --metric pos_err_rms_after --confidence 0.9 --strict"))
def compare(
    new: Annotated[Path, typer.Argument(metavar="NEW", help="The new scorecard.json, or its suite run folder.")],
    baseline: Annotated[Path, typer.Argument(metavar="BASELINE", help="The baseline's scorecard or folder.")],
    metric: Annotated[str, typer.Option("--metric", metavar="NAME",
                                        help="What is compared: cost, or one of the scorecard's metrics.")] = "cost",
    margin: Annotated[str, typer.Option("--margin", metavar="PERCENT",
                                        help="Allowed worsening relative to the baseline's mean.")] = "5%",
    abs_margin: Annotated[float, typer.Option("--abs-margin", metavar="AMOUNT", min=0.0,
                                              help="Allowed worsening in the quantity's unit (the larger applies).")
                          ] = 0.01,
    confidence: Annotated[float, typer.Option(metavar="LEVEL", help="Confidence of the one-sided bounds.")] = 0.95,
    strict: Annotated[bool, typer.Option("--strict", help="Fail an inconclusive case too (non-inferiority "
                                         "not shown).")] = False,
    junit: Annotated[Path | None, typer.Option("--junit", metavar="FILE",
                                               help="Also write JUnit XML: one test case per benchmark case.")] = None,
    fmt: Annotated[Format, typer.Option("--format", metavar=choices(Format), help="Output on stdout.")] = Format.table,
) -> None:
    """Gate NEW on BASELINE, paired over seeds: exit 1 when a case is worse beyond the margin with that confidence.

    Per case and entry: the mean of the per-seed differences new - baseline with its one-sided
    Student-t bounds; worse when the lower bound exceeds max(--abs-margin, --margin x baseline),
    non-inferior when the upper bound does not, inconclusive otherwise (fails only with --strict).
    Exit 0 when no case fails, 1 when one does, 2 when the scorecards cannot be compared.
    """
    from auvctl.analysis.gate import Margin
    from auvctl.studies.suite import gate_scorecards

    try:
        done = gate_scorecards(new, baseline, metric, Margin(fraction(margin, "--margin"), abs_margin), confidence,
                               strict, junit)
    except AuvctlError as exc:
        fail(exc)
    end_gate(done, fmt)

