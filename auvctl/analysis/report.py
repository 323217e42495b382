"""Metrics from existing logs, and the checks CI scripts gate on: thresholds and baseline regressions.

``report_logs`` reads logs and computes the metrics with the same functions as ``auvctl run``;
``parse_threshold`` / ``check_thresholds`` implement ``--fail-if "pos_err_max>5"``;
``load_baseline`` / ``check_regressions`` implement ``--baseline metrics.json --max-regression 5%``,
where "worse" follows each metric's ``lower_is_better``.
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
from auvctl.result import RunRecord

OPERATORS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}
_THRESHOLD = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=|<|>)\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*$")


def report_row(record: RunRecord) -> dict:
    """A log's JSON row in ``auvctl report``: its path, provenance, status, message and metrics."""
    return {"log": str(record.log), "scenario": record.scenario, "controller": record.controller,
            "status": record.status, "message": record.message, "metrics": record.metrics}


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


def report_logs(paths: list[Path], transient: float = DEFAULT_TRANSIENT) -> list[RunRecord]:
    """Read each log and compute every metric (``compute_metrics``, as ``auvctl run`` does); each
    record's run id and log are the log's path, and it keeps the result (for figures)."""
    from auvctl.io.log import read_log

    reports = []
    for path in paths:
        result = read_log(path)
        reports.append(RunRecord.from_result(result, compute_metrics(result, transient=transient), run_id=str(path),
                                             log=path, keep_result=True))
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
    """Every (log, threshold) pair that fails; a failed run or an undefined value fails too."""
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


def load_baseline(path: Path) -> dict:
    """Baseline metrics from a ``NAME.metrics.json`` (written by run) or a ``report --format json`` file.

    Returns {(scenario, controller): metrics}; a file with one set of metrics is the baseline of every log.
    """
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise AuvctlError(f"{path}: no such baseline file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise AuvctlError(f"{path}: not a metrics JSON file ({exc})") from None
    entries = data.get("logs") if isinstance(data, dict) and "logs" in data else [data]
    if not isinstance(entries, list) or not entries or not all(
        isinstance(e, dict) and isinstance(e.get("metrics"), dict) for e in entries
    ):
        raise AuvctlError(f"{path}: expected the metrics JSON of 'auvctl run' or of 'auvctl report --format json'")
    return {(e.get("scenario"), e.get("controller")): e["metrics"] for e in entries}


def check_regressions(
    reports: list[RunRecord], baseline: dict, max_regression: float, metrics: list[str] | None = None,
) -> tuple[list[Violation], list[str]]:
    """Metrics worse than the baseline by more than ``max_regression`` (a fraction of the baseline value).

    Only metrics with a direction are compared; a log the baseline has no entry for fails. Returns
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
