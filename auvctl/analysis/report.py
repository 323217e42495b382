"""Metrics from existing logs, and the checks CI scripts gate on: thresholds and baseline regressions.

``report_logs`` reads logs and computes the metrics with the same functions as ``auvctl run``;
``parse_threshold`` / ``check_thresholds`` implement ``--fail-if "pos_err_max>5"``;
``load_baseline`` / ``check_regressions`` implement ``--baseline metrics.json --max-regression 5%``,
where "worse" follows each metric's ``lower_is_better``. A non-finite value (NaN, +-inf) on either
side of a check (the log's metric, the baseline's value) fails it: it can be neither passed nor compared.
"""

from __future__ import annotations

import difflib
import glob
import json
import math
import operator
import re
from dataclasses import dataclass
from pathlib import Path

from auvctl.analysis.metrics import DEFAULT_TRANSIENT, METRICS, compute_metrics
from auvctl.core.errors import AuvctlError, LogError
from auvctl.core.strict_json import (
    NONFINITE,
    JsonRefused,
    is_finite_number,
    loads,
    nonfinite_status,
    quoted,
    status_of,
)
from auvctl.result import RunRecord

OPERATORS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}
_THRESHOLD = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=|<|>)\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*$")


def report_row(record: RunRecord, names: list[str] | None = None) -> dict:
    """A log's JSON row in ``auvctl report``: its path, provenance, status, message and metrics
    (``names``, default all), each non-finite one's status in ``metrics_status``."""
    metrics = record.metrics if names is None else {k: record.metrics[k] for k in names}
    return {"log": str(record.log), "scenario": record.scenario, "controller": record.controller,
            "status": record.status, "message": record.message, "metrics": metrics,
            "metrics_status": nonfinite_status(metrics)}


@dataclass(frozen=True)
class Threshold:
    """``metric op limit``: the check fails when the value satisfies the comparison."""

    metric: str
    op: str
    limit: float

    def __str__(self) -> str:
        return f"{self.metric}{self.op}{self.limit:g}"


@dataclass(frozen=True)
class Violation:
    """One failed check, as the line CI prints (``log``: the checked record's log)."""

    log: Path | None
    metric: str
    value: float | None
    message: str

    def __str__(self) -> str:
        return f"{self.log}: {self.message}"


def unknown_metric(name: str) -> AuvctlError:
    """An error naming the closest metric (auvctl metrics lists them all)."""
    close = difflib.get_close_matches(name, list(METRICS), n=1)
    hint = f"; did you mean '{close[0]}'?" if close else " (auvctl metrics lists them)"
    return AuvctlError(f"unknown metric '{name}'{hint}")


def select_metrics(names: list[str] | None) -> list[str]:
    """The metric names asked for (all when None), each checked against METRICS."""
    if not names:
        return list(METRICS)
    for name in names:
        if name not in METRICS:
            raise unknown_metric(name)
    return list(dict.fromkeys(names))


def find_logs(paths: list[str]) -> list[Path]:
    """Expand files, directories (their ``*.h5``, sorted) and glob patterns into log paths, in order."""
    found: list[Path] = []
    for text in paths:
        p = Path(text)
        if p.is_dir():
            matches = sorted(p.glob("*.h5"))
            if not matches:
                raise AuvctlError(f"{p}: no .h5 logs in this folder")
        elif p.exists():
            matches = [p]
        elif glob.has_magic(text):
            matches = [Path(m) for m in sorted(glob.glob(text))]
            if not matches:
                raise AuvctlError(f"{text}: no file matches")
        else:
            raise LogError(f"{p}: no such file")
        found.extend(m for m in matches if m not in found)
    if not found:
        raise AuvctlError("no logs given")
    return found


def report_logs(paths: list[Path], transient: float = DEFAULT_TRANSIENT, figures: bool = False) -> list[RunRecord]:
    """Read each log and compute every metric (``compute_metrics``, as ``auvctl run`` does); each
    record's run id and log are the log's path, and it keeps the result (for figures). A signal that
    the metrics (or, with ``figures``, the figures: ``FIGURE_SIGNALS``) need and the log lacks is a
    ``LogError`` naming the log and the dataset."""
    from auvctl.analysis.plots import FIGURE_SIGNALS
    from auvctl.io.log import read_log

    reports = []
    for path in paths:
        result = read_log(path)
        try:
            metrics = compute_metrics(result, transient=transient)
            for name in FIGURE_SIGNALS if figures else ():
                result[name]
        except KeyError as exc:  # SimulationResult's: "no signal 'errors/pos_err'; groups: ..."
            raise LogError(f"{path}: not a complete auvctl log: {exc.args[0]}") from None
        reports.append(RunRecord.from_result(result, metrics, run_id=str(path), log=path, keep_result=True))
    return reports


def parse_threshold(text: str) -> Threshold:
    """Parse ``"pos_err_max>5"`` (operators < <= > >=; a metric of ``METRICS``; a finite number)."""
    m = _THRESHOLD.match(text)
    if not m:
        raise AuvctlError(
            f"--fail-if '{text}': expected METRIC OP NUMBER with OP one of < <= > >=, e.g. 'pos_err_max>5'"
        )
    name, op, limit = m.group(1), m.group(2), float(m.group(3))
    if name not in METRICS:
        raise unknown_metric(name)
    if not math.isfinite(limit):
        raise AuvctlError(f"--fail-if '{text}': the limit must be a finite number")
    return Threshold(name, op, limit)


def _q(value: float, unit: str) -> str:
    """A value with its unit ("1", dimensionless, left out)."""
    return f"{value:.6g}" if unit == "1" else f"{value:.6g} {unit}"


def _failed_run(r: RunRecord) -> Violation | None:
    if r.ok:
        return None
    return Violation(r.log, "status", None, f"the run failed ({r.message}); its metrics cover a partial run")


def check_thresholds(reports: list[RunRecord], thresholds: list[Threshold]) -> list[Violation]:
    """Every (log, threshold) pair that fails; a failed run, an undefined or a non-finite value fails too."""
    out = []
    for r in reports:
        failed = _failed_run(r)
        if failed and thresholds:
            out.append(failed)
        for t in thresholds:
            value = r.metrics[t.metric]
            unit = METRICS[t.metric].unit
            if value is None:
                out.append(Violation(r.log, t.metric, None,
                                     f"{t.metric} is undefined for this log, so '{t}' cannot hold"))
            elif not math.isfinite(value):
                out.append(Violation(r.log, t.metric, value, f"{t.metric} is {status_of(value)} for this log, so "
                                     f"'{t}' cannot be checked (a non-finite value fails every check)"))
            elif OPERATORS[t.op](value, t.limit):
                out.append(Violation(r.log, t.metric, value,
                                     f"{t.metric} = {_q(value, unit)}: fails '{t}' (limit {_q(t.limit, unit)})"))
    return out


def parse_regression(text: str) -> float:
    """``"5%"`` -> 0.05; a plain number is a fraction (``"0.05"``). Must be >= 0."""
    s = text.strip()
    try:
        value = float(s[:-1]) / 100.0 if s.endswith("%") else float(s)
    except ValueError:
        raise AuvctlError(f"--max-regression '{text}': expected a percentage like 5% or a fraction like 0.05") from None
    if not math.isfinite(value) or value < 0:
        raise AuvctlError(f"--max-regression '{text}': must be a finite amount >= 0")
    return value


Baseline = dict[tuple[str | None, str | None], dict[str, float | None]]


def load_baseline(path: Path) -> Baseline:
    """Baseline metrics from a ``NAME.metrics.json`` (written by run) or a ``report --format json`` file.

    Returns {(scenario, controller): metrics}; a file with one set of metrics is the baseline of every
    log. A metric is a number or null; a null one that ``metrics_status`` names, and a NaN or
    Infinity token, is non-finite (its checks fail). Anything else (text, booleans, deep nesting) is
    an ``AuvctlError`` naming the file and the entry.
    """
    from auvctl.config.scenario import read_input  # the one reader of input files: refuses FIFOs and devices

    if not Path(path).exists():
        raise AuvctlError(f"{path}: no such baseline file")
    try:
        data = loads(read_input(path, 100_000_000, "baseline file").decode("utf-8"), nonfinite=True)
    except FileNotFoundError:
        raise AuvctlError(f"{path}: no such baseline file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, JsonRefused) as exc:
        raise AuvctlError(f"{path}: not a metrics JSON file ({exc})") from None
    listed = isinstance(data, dict) and "logs" in data
    entries = data["logs"] if listed else [data]
    expected = "expected the metrics JSON of 'auvctl run' or of 'auvctl report --format json'"
    if not isinstance(entries, list) or not entries:
        raise AuvctlError(f"{path}: {expected}")
    baseline: Baseline = {}
    for i, entry in enumerate(entries):
        where = f"{path}: logs[{i}]" if listed else f"{path}:"
        if not isinstance(entry, dict) or not isinstance(entry.get("metrics"), dict):
            raise AuvctlError(f"{where} has no metrics object; {expected}")
        for key in ("scenario", "controller"):
            if not isinstance(entry.get(key), (str, type(None))):
                raise AuvctlError(f"{where} {key} must be a string, not {quoted(entry[key])}")
        baseline[(entry.get("scenario"), entry.get("controller"))] = _baseline_metrics(entry, where)
    return baseline


def _baseline_metrics(entry: dict, where: str) -> dict[str, float | None]:
    """An entry's metrics: numbers, null, or non-finite (a NaN/Infinity token, or null with a status)."""
    metrics = entry["metrics"]
    for name, value in metrics.items():
        if value is not None and not (isinstance(value, float) or is_finite_number(value)):
            raise AuvctlError(f"{where} metrics.{name} must be a number or null, not {quoted(value)}")
    status = entry.get("metrics_status", {})
    if not isinstance(status, dict) or not all(
        metrics.get(name, 0) is None and value in NONFINITE for name, value in status.items()
    ):
        raise AuvctlError(f"{where} metrics_status must map null metrics to one of {', '.join(NONFINITE)}, "
                          f"not {quoted(status)}")
    return {**metrics, **{name: NONFINITE[value] for name, value in status.items()}}


def check_regressions(
    reports: list[RunRecord], baseline: Baseline, max_regression: float, metrics: list[str] | None = None,
) -> tuple[list[Violation], list[str]]:
    """Metrics worse than the baseline by more than ``max_regression`` (a fraction of the baseline value).

    Only metrics with a direction are compared; a log the baseline has no entry for fails, and so
    does a non-finite value on either side. Returns
    (violations, notes on the metrics the baseline lacks).
    """
    names = [n for n in select_metrics(metrics) if METRICS[n].lower_is_better is not None]
    violations, notes = [], []
    for r in reports:
        failed = _failed_run(r)
        if failed:
            violations.append(failed)
        base = next(iter(baseline.values())) if len(baseline) == 1 else baseline.get((r.scenario, r.controller))
        if base is None:
            violations.append(Violation(
                r.log, "baseline", None,
                f"the baseline has no entry for scenario '{r.scenario}' with controller '{r.controller}'"))
            continue
        missing = [n for n in names if n not in base]
        if missing:
            notes.append(f"{r.log}: not in the baseline, not compared: {', '.join(missing)}")
        for name in names:
            value, ref = r.metrics[name], base.get(name)
            bad = [f"{status_of(v)} {where}" for v, where in ((value, "here"), (ref, "in the baseline"))
                   if status_of(v) is not None]
            if bad:
                violations.append(Violation(r.log, name, value, f"{name} is {' and '.join(bad)}, so it cannot be "
                                            "compared (a non-finite value fails every check)"))
                continue
            if value is None or ref is None:
                if value is None and ref is not None:
                    violations.append(Violation(r.log, name, None,
                                                f"{name} is undefined here but {ref:.6g} in the baseline"))
                continue
            lower = METRICS[name].lower_is_better
            allowed = ref + max_regression * abs(ref) if lower else ref - max_regression * abs(ref)
            worse = value > allowed if lower else value < allowed
            if worse:
                change = (value - ref) / abs(ref) if ref != 0 else math.inf
                unit = METRICS[name].unit
                violations.append(Violation(
                    r.log, name, value,
                    f"{name} = {_q(value, unit)}, baseline {_q(ref, unit)}: {100 * change:+.1f} % "
                    f"({'higher' if lower else 'lower'} is worse; allowed {100 * max_regression:g} %)",
                ))
    return violations, notes
