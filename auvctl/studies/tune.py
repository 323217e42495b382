"""Gain tuning: search a box of scenario values for the lowest objective over training scenarios.

A tune file names training scenarios, a controller, parameter ranges (``key.path: "low:high"`` or
``"low:high:log"``), an objective (an arithmetic expression over metric names), constraints and an
evaluation budget. The objective of a parameter set is the mean over the training scenarios of the
expression on each run's metrics. A failed run, an undefined metric or a violated constraint does
not drop the set: its objective becomes ``penalty * (1 + failures + violations) + sum of the
violation amounts``, so the optimiser still ranks it (worse than every clean set) and the history
says why.

Objectives and constraints are parsed by ``auvctl.studies.objective``. Constraints are
*requirements*: ``sat_frac_tau_r<=0.05`` must hold, and is violated (by ``|value - limit|``) when it
does not.

The optimiser is ``scipy.optimize.differential_evolution``: well kept, derivative-free, bounded,
tolerant of the noise and jumps of an objective built from simulations (saturation, penalised
failures), reproducible from its seed, and able to evaluate a whole population at once through its
``workers`` map-like callable, which here runs every population member on every training scenario
as one stream of runs (``auvctl.studies.batch.simulate_stream``), on the executor given (warm local processes by
default, or Dask, as sweeps). scipy is already a dependency. It searches the unit
hypercube, mapped to each range linearly or logarithmically; the values are applied to each
training scenario after switching it to ``controller`` (``auvctl.config.overlay.with_params``), so
``controller.gains.X`` is that controller's gain. ``method: random`` evaluates
``budget`` uniform points of ``numpy.random.default_rng(seed)`` instead.

Budget: DE evaluates its population S = max(5, popsize * N) once at the start and once per
generation, S * (maxiter + 1) sets in all. ``de_plan`` takes popsize = budget // (10 N), clamped to
1..15 (scipy's default), aiming at about ten generations, and maxiter = budget // S - 1; so at
most ``budget`` sets are evaluated (up to S - 1 fewer). With tol = atol = 0 DE stops early only
when every member of the population has the same objective. A budget below 2 * max(5, N) leaves
no generation to evolve and is an error that suggests ``method: random``.

Output folder (names in ``auvctl.io.study_folder``): ``tune.yaml`` (the resolved spec),
``history.jsonl`` (one line per evaluated set, a batch's lines appended and fsynced together when it
finishes: its values, objective, why it was penalised, and per training scenario the run's
``RunRecord`` row with its objective value and violated constraints) and ``best.yaml`` (the best set as an overlay of
``key.path=value`` overrides, written atomically). Resuming re-runs the optimiser from the same
seed with every set in the history as a cache keyed by the exact parameter values, so nothing
done is simulated again and the result is that of an uninterrupted run.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from auvctl.config.overlay import Overlay
from auvctl.core.errors import AuvctlError, shown
from auvctl.core.outcome import Status
from auvctl.io.atomic import atomic_write_text
from auvctl.io.jsonl import line_error, read_objects
from auvctl.io.study_folder import (
    BEST,
    CONVERGENCE,
    HISTORY,
    TUNE_SPEC,
    content_hash,
    prepare_study_folder,
    study_locked,
)
from auvctl.result import HistoryRow
from auvctl.studies.executors import Executor, LocalExecutor
from auvctl.studies.tune_eval import Evaluator, TuneStopped, best_row, term_values
from auvctl.studies.tune_spec import (
    Training,
    TunePlan,
    TuneSpec,
    de_plan,
    on_bounds,
    overrides_for,
    resolve_path,
    training_scenarios,
)

if TYPE_CHECKING:
    from auvctl.analysis.render import Output


@dataclass
class TuneResult:
    """What ``run_tune`` found: the best set and its objective, every evaluation, and what ran now."""

    folder: Path
    best_params: dict[str, float]
    best_objective: float | None
    evaluations: int
    simulated: int
    history: list[HistoryRow]
    interrupted: bool = False

    @property
    def every_set_failed(self) -> bool:
        """True when every evaluated set had a run that failed: the best set is a penalised one."""
        return bool(self.history) and all(any(run.record.status != Status.SUCCESS for run in row.runs)
                                          for row in self.history)

    @property
    def found_nothing(self) -> bool:
        """True when every evaluated set was penalised (a failed run, an objective undefined for a run, a
        violated constraint): the "best" would be a penalty, so there is none (no best.yaml)."""
        return bool(self.history) and all(row.penalised for row in self.history)


def read_history(folder: str | Path) -> list[HistoryRow]:
    """The rows of ``folder/history.jsonl`` in order, as their models (older lines too: version 0, before
    ``schema``, reads the same); a parameter set on several lines counts once,
    with its last line's row (at its first line's place). Torn lines (a driver killed mid-write)
    are skipped; any other malformed line is an ``AuvctlError`` at FILE:LINE. Empty when there is
    no history."""
    path = Path(folder) / HISTORY
    try:
        lines = read_objects(path)
    except FileNotFoundError:
        return []
    rows: dict[tuple, HistoryRow] = {}
    for number, line in lines:
        try:
            row = HistoryRow.from_row(line)
            first = next(iter(rows.values()), row)
            if list(row.params) != list(first.params):
                raise AuvctlError(f"a history row's params must be {', '.join(map(shown, first.params))}, as on "
                                  f"the first row, not {', '.join(map(shown, row.params)) or 'none'}")
        except AuvctlError as exc:
            raise line_error(path, number, exc.message) from None
        rows[tuple(row.params.values())] = row
    return list(rows.values())


def tuned_objective(folder: str | Path) -> str:
    """The objective a tune folder minimised (its ``best.yaml``'s), for its figure's axis; ``objective`` where
    the folder has no best set yet or it names none (an ``AuvctlError`` at FILE:LINE: a malformed best.yaml)."""
    from auvctl.config.overlay import read_overlay

    path = Path(folder) / BEST
    objective = read_overlay(path).objective if path.is_file() else None
    return objective or "objective"


def spec_yaml(spec: TuneSpec, base_dir: Path, folder: Path | None) -> str:
    """The resolved spec a tune folder keeps: its scenarios relative to ``folder`` (the folder and its
    scenarios can move together; no machine path is stored), or absolute where ``folder`` is None (the form
    of tune folders written before, still resumed)."""
    from auvctl.config.strict_yaml import dump

    paths = [resolve_path(base_dir, s).resolve() for s in spec.scenarios]
    scenarios = [str(p) if folder is None else Path(os.path.relpath(p, folder.resolve())).as_posix() for p in paths]
    return dump({**spec.model_dump(mode="json"), "scenarios": scenarios})


def tune_sources(spec: TuneSpec, base_dir: Path, training: list[Training]) -> dict[str, str]:
    """What a tune's resume must find unchanged: each training scenario file's bytes and resolved scenario,
    labelled by the name the tune gives it (relative where the tune's files are), so that a study moved with
    its scenarios still resumes."""
    out = {}
    for name, t in zip(spec.scenarios, training, strict=True):
        out[f"scenario file {name}"] = content_hash(resolve_path(base_dir, name))
        out[f"resolved scenario {name}"] = content_hash(t.scenario.to_yaml())
    return out


RUNS_PER_WORKER = 16  # the random method's window: its runs stream through the workers; only its end waits for all


def _chunk(workers: int | None, n_scenarios: int) -> int:
    """Sets per window of the random method: about ``RUNS_PER_WORKER`` runs per worker (its scenarios are made
    before it starts; the history gets each set as it finishes, ``Evaluator._run``)."""
    return max(1, -(-RUNS_PER_WORKER * max(1, workers or os.cpu_count() or 1) // n_scenarios))


@study_locked
def run_tune(
    spec: TuneSpec, base_dir: Path, out_dir: str | Path, workers: int | None = None, resume: bool = False,
    progress: Callable[[int, int, float | None], None] | None = None, stop: Callable[[], bool] | None = None,
    executor: Executor | None = None,
) -> TuneResult:
    """Tune ``spec`` into ``out_dir`` on ``executor`` (default: ``workers`` local processes, all cores
    by default), persisting each evaluation; ``resume`` continues the tune there.
    ``progress(evaluated, budget, best_objective)`` is called after each evaluation; ``stop()``
    returning True before a batch ends the run early (``interrupted``; the history keeps what
    finished). Writes ``best.yaml`` when anything was evaluated."""
    from scipy.optimize import differential_evolution

    from auvctl.studies.batch import BatchStopped

    folder = Path(out_dir)
    training = training_scenarios(spec, base_dir)
    resolved = spec_yaml(spec, base_dir, folder)
    if resume and (folder / TUNE_SPEC).is_file():  # an older folder's absolute paths: the same tune, resumed
        absolute = spec_yaml(spec, base_dir, None)
        resolved = absolute if (folder / TUNE_SPEC).read_text(encoding="utf-8") == absolute else resolved
    prepare_study_folder(folder, TUNE_SPEC, resolved, resume, "tune", HISTORY,
                         files=(BEST, CONVERGENCE), sources=tune_sources(spec, base_dir, training))
    rows = read_history(folder)
    if rows and set(rows[0].params) != set(spec.params):
        raise AuvctlError(f"{folder / HISTORY}: its rows tune {', '.join(rows[0].params)}, not the spec's "
                          f"{', '.join(spec.params)}")
    executor = executor or LocalExecutor(workers)
    evaluator = Evaluator(spec, training, folder / HISTORY, rows, workers, progress, stop, executor)
    if progress is not None:
        progress(len(rows), spec.budget, None if evaluator.best is None else evaluator.best.objective)
    n = len(spec.params)
    interrupted = False
    try:
        with executor.kept_warm():  # one set of workers for every batch, kept warm between them
            if spec.method == "de":
                plan = de_plan(spec.budget, n)
                differential_evolution(
                    evaluator.one, [(0.0, 1.0)] * n, strategy="best1bin", maxiter=plan.maxiter, popsize=plan.popsize,
                    tol=0.0, atol=0.0, init="latinhypercube", polish=False, updating="deferred", workers=evaluator,
                    seed=spec.seed,
                )
            elif spec.method == "random":
                points = np.random.default_rng(spec.seed).random((spec.budget, n))
                size = _chunk(workers, len(training))
                for start in range(0, spec.budget, size):
                    evaluator.batch(points[start:start + size])
            else:
                raise ValueError(f"unknown tuning method '{spec.method}' (de or random)")
    except (TuneStopped, BatchStopped):  # before a batch, or during one (its unwritten sets: --resume reruns them)
        interrupted = True
    result = TuneResult(folder, {}, None, len(rows), evaluator.simulated, rows, interrupted)
    if evaluator.best is not None and not evaluator.best.penalised:  # a penalty is never the "best" (issue 23)
        best = evaluator.best
        result.best_params, result.best_objective = dict(best.params), best.objective
        write_best(folder / BEST, spec, best, len(rows))
    return result


def tune_figures(plan: TunePlan, result: TuneResult) -> Path | None:
    """Write the tune's convergence figure into its folder, and its ``--plots`` copy where asked for (the
    copy's path, else None); none without evaluations."""
    from auvctl.analysis.plots import plot_convergence

    if not result.history:
        return None
    plot_convergence(result.history, plan.folder / CONVERGENCE, plan.spec.objective)
    return None if plan.figure is None else plot_convergence(result.history, plan.figure, plan.spec.objective)


def tune_output(plan: TunePlan, result: TuneResult) -> Output:
    """What ``auvctl tune`` shows of ``result``: the best values, the best set's objective term by term,
    and a warning for each best value on a bound of its range."""
    from auvctl.analysis.render import tuned_output

    spec = plan.spec
    terms = term_values(spec, best_row(result.history)) if result.history else []
    return tuned_output(spec.controller, spec.objective, spec.params, result.best_params, result.best_objective,
                        result.evaluations, result.simulated, plan.folder, terms, on_bounds(spec, result.best_params))


def write_best(path: Path, spec: TuneSpec, row: HistoryRow, evaluations: int) -> Path:
    """Write the overlay of ``row``'s values atomically (exact float reprs)."""
    overlay = Overlay(controller=spec.controller, set=overrides_for(spec, [row.params[k] for k in spec.params]),
                      objective=spec.objective, best_objective=row.objective, evaluations=evaluations)
    return atomic_write_text(path, overlay.to_yaml(), overwrite=True)
