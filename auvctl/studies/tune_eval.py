"""The objective of parameter sets as differential evolution's ``workers`` map (``Evaluator``): each call runs
the new sets on every training scenario as one stream of runs (``auvctl.studies.batch.simulate_stream``) and
appends their ``HistoryRow`` lines, set by set, in order, as they finish; a failed run, an undefined metric or
a violated constraint penalises a set (see ``auvctl.studies.tune``). ``term_values`` splits a set's objective
into its terms."""


from __future__ import annotations

from collections.abc import Callable
from contextlib import closing
from pathlib import Path
from typing import Any

from auvctl.config.scenario import Scenario
from auvctl.core.errors import ScenarioError, ScenarioErrors
from auvctl.core.outcome import Reason, Status
from auvctl.io.jsonl import append_lines, end_torn_line
from auvctl.result import HistoryRow, HistoryRun, RunRecord, finite_metrics
from auvctl.studies.executors import Executor
from auvctl.studies.objective import (
    ObjectiveUndefined,
    objective_terms,
    parse_constraint,
    parse_objective,
    shortfall,
)
from auvctl.studies.tune_spec import Training, TuneSpec, overrides_for


class TuneStopped(Exception):
    """Raised out of the optimiser's objective when ``stop()`` asks to end the run."""


class Evaluator:
    """The objective of parameter sets, as DE's ``workers`` map: each call is one batch of runs.

    Sets found in the cache (this run's and the history's evaluations) are not simulated again;
    each new one is appended to the history as soon as its runs, and those of the sets before it, have finished.
    """

    def __init__(self, spec: TuneSpec, training: list[Training], history_path: Path, rows: list[HistoryRow],
                 workers: int | None, progress: Callable[[int, int, float | None], None] | None,
                 stop: Callable[[], bool] | None, executor: Executor | None = None) -> None:
        self.spec, self.training, self.path, self.rows = spec, training, history_path, rows
        self.workers, self.progress, self.stop, self.executor = workers, progress, stop, executor
        self.ranges = spec.ranges
        self.objective = parse_objective(spec.objective)
        self.constraints = [parse_constraint(c) for c in spec.constraints]
        self.cache = {tuple(float(row.params[k]) for k in spec.params): row for row in rows}
        self.best = best_row(rows) if rows else None
        self.simulated = 0
        end_torn_line(history_path)

    def values(self, u) -> tuple[float, ...]:
        """A point of the unit hypercube as parameter values."""
        return tuple(r.value(float(x)) for r, x in zip(self.ranges, u, strict=True))

    def one(self, u) -> float:
        """The objective of one point: DE's ``func``, which the map (``__call__``) batches instead."""
        return self.batch([u])[0]

    def __call__(self, func: Callable, points) -> list[float]:
        """DE's ``workers`` map: ``func`` over ``points`` as one batch."""
        return self.batch(points)

    def batch(self, points) -> list[float]:
        """Objectives of ``points`` (unit-hypercube vectors); the new sets run as one batch."""
        keys = [self.values(u) for u in points]
        new = [k for k in dict.fromkeys(keys) if k not in self.cache]
        if new:
            if self.stop is not None and self.stop():
                raise TuneStopped
            self._run(new)
        return [self.cache[k].objective for k in keys]

    def _run(self, keys: list[tuple[float, ...]]) -> None:
        """Simulate the sets ``keys`` on every training scenario as one stream of runs (``simulate_stream``: a
        run that kills its worker fails alone), appending each set's history line as soon as its runs and those
        of every set before it have finished: the history keeps the sets' order, and only the last set to finish
        waits for all of them. ``BatchStopped`` when ``stop()`` ended the stream (the sets written are kept)."""
        from auvctl.studies.batch import BatchStopped, simulate_stream

        slots: list[list[RunRecord | int]] = []
        scenarios: list[Scenario] = []
        folders: list[Path] = []
        for key in keys:
            overrides = overrides_for(self.spec, key)
            slot: list[RunRecord | int] = []
            for t in self.training:
                try:
                    scenarios.append(t.with_values(self.spec.controller, overrides))
                    folders.append(t.base_dir)
                    slot.append(len(scenarios) - 1)
                except (ScenarioError, ScenarioErrors) as exc:
                    slot.append(RunRecord.failed(Reason.INVALID_SCENARIO, "; ".join(str(exc).splitlines()),
                                                 scenario=t.scenario.name, controller=self.spec.controller))
            slots.append(slot)
        finished: dict[int, RunRecord] = {}
        written = self._write(keys, slots, finished, 0)  # sets without a run (every scenario invalid) at once
        stream = simulate_stream(scenarios, workers=self.workers, transient=self.spec.transient, stop=self.stop,
                                 executor=self.executor, folders=folders)
        with closing(stream):  # a failed history write ends the runs in progress before it is reported
            for i, record in stream:
                finished[i] = record
                written = self._write(keys, slots, finished, written)
        if written < len(keys):
            raise BatchStopped

    def _write(self, keys: list[tuple[float, ...]], slots: list[list[RunRecord | int]], finished: dict[int, RunRecord],
               written: int) -> int:
        """Append the history lines of the sets from number ``written`` on whose runs (``slots``: a record, or the
        index of a run in ``finished``) have all finished, up to the first that has not; returns how many sets are
        written now."""
        lines: list[dict] = []
        ready: list[tuple[float, ...]] = []
        while written + len(ready) < len(keys):
            slot = slots[written + len(ready)]
            if any(isinstance(s, int) and s not in finished for s in slot):
                break
            runs = [finished[s] if isinstance(s, int) else s for s in slot]
            lines.append(self._row(keys[written + len(ready)], runs, len(self.rows) + len(lines)))
            ready.append(keys[written + len(ready)])
        if not lines:
            return written
        append_lines(self.path, lines)  # the lines that became ready together, in one write and one fsync
        self.simulated += len(lines)
        for key, line in zip(ready, lines, strict=True):
            row = HistoryRow.from_row(line)  # as read back from the file: a resumed tune holds the same rows
            self.rows.append(row)
            self.cache[key] = row
            if self.best is None or row.objective < self.best.objective:
                self.best = row
            if self.progress is not None:
                self.progress(len(self.rows), self.spec.budget, self.best.objective)
        return written + len(lines)

    def _row(self, key: tuple[float, ...], records: list[RunRecord], index: int) -> dict:
        """The history line of set number ``index``: per training scenario its run's record (run id: the
        scenario's label) with its objective value and violations, the (penalised) objective and why."""
        runs: list[HistoryRun] = []
        reasons: list[str] = []
        values: list[float] = []
        amounts = 0.0
        for t, record in zip(self.training, records, strict=True):
            metrics = finite_metrics(record.metrics)
            value: float | None = None
            violations: list[dict[str, Any]] = []
            if not record.ok:
                reasons.append(f"{t.label}: the run failed ({record.reason or ''}: {record.message})")
            else:
                try:
                    value = self.objective.evaluate(metrics)
                    values.append(value)
                except ObjectiveUndefined as exc:
                    reasons.append(f"{t.label}: {exc}")
                for c in self.constraints:
                    missed = shortfall(c, metrics.get(c.metric))
                    if missed is not None:
                        got = metrics.get(c.metric)
                        violations.append({"constraint": str(c), "value": got, "amount": missed})
                        amounts += missed
                        shown = "undefined" if got is None else f"{got:.6g}"
                        reasons.append(f"{t.label}: {c.metric} = {shown} violates the constraint {c}")
            runs.append(HistoryRun(record=record.replace(run_id=t.label), value=value, violations=violations))
        penalised = bool(reasons)
        objective = (self.spec.penalty * (1 + len(reasons)) + amounts) if penalised else sum(values) / len(values)
        return HistoryRow(index=index, params=dict(zip(self.spec.params, key, strict=True)), objective=objective,
                          penalised=penalised, reasons=reasons, runs=runs).to_row()


def term_values(spec: TuneSpec, row: HistoryRow) -> list[tuple[str, float | None]]:
    """Each top-level term of the objective (``objective_terms``) for one evaluation: its mean over the
    evaluation's successful runs, as the objective is their mean (None where a run leaves it undefined),
    so that the terms of an unpenalised set add up to its objective."""
    out: list[tuple[str, float | None]] = []
    metrics = [finite_metrics(run.record.metrics) for run in row.runs if run.record.status == Status.SUCCESS]
    for term in objective_terms(parse_objective(spec.objective)):
        try:
            values = [term.evaluate(m) for m in metrics]
        except ObjectiveUndefined:
            values = []
        out.append((term.text, sum(values) / len(values) if values else None))
    return out


def best_row(rows: list[HistoryRow]) -> HistoryRow:
    """The evaluation with the lowest objective (the earliest of equals)."""
    return min(rows, key=lambda row: row.objective)
