"""Metrics from existing logs, and the checks CI scripts gate on: thresholds and baseline regressions.

``report_logs`` reads logs and computes the metrics with the same functions as ``auvctl run``;
``parse_threshold`` / ``check_thresholds`` implement ``--fail-if "pos_err_max>5"``;
``load_baseline`` / ``check_regressions`` implement ``--baseline metrics.json --max-regression 5%
--abs-tolerance 0.001``, where "worse" follows each metric's ``lower_is_better``; ``gate`` makes every
check of each log (its run, its thresholds, its baseline comparisons), each a ``Check`` that passed,
failed or was skipped (``auvctl.analysis.junit`` writes them as JUnit XML). A non-finite value (NaN,
+-inf) on either side of a check (the log's metric, the baseline's value) fails it: it can be neither
passed nor compared.
"""

from __future__ import annotations

import glob
import json
import math
import operator
import re
from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

from auvctl import __version__
from auvctl.analysis.metrics import DEFAULT_TRANSIENT, METRICS, compute_metrics
from auvctl.core.errors import AuvctlError, LogError, did_you_mean
from auvctl.core.strict_json import (
    NONFINITE,
    JsonRefused,
    is_finite_number,
    loads,
    quoted,
    status_of,
)
from auvctl.result import RunRecord

OPERATORS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}
_THRESHOLD = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=|<|>)\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*$")


def report_row(record: RunRecord, names: list[str] | None = None) -> dict:
    """A log's JSON row in ``auvctl report``: its record's row (``RunRecord.to_row``) with the metrics
    ``names`` (default all), each non-finite one's status in ``metrics_status``."""
    return (record if names is None else record.select(names)).to_row()


@dataclass(frozen=True)
class Threshold:
    """``metric op limit``: the check fails when the value satisfies the comparison."""

    metric: str
    op: str
    limit: float

    def __str__(self) -> str:
        return f"{self.metric}{self.op}{self.limit:g}"


class Verdict(StrEnum):
    """What a check found."""

    PASSED = "passed"
    FAILED = "failed"
    SKIPPED = "skipped"  # nothing to compare (the metric is not in the baseline, or undefined there)


class CheckKind(StrEnum):
    """What a check is about: a log's run, a --fail-if threshold, a comparison with the baseline."""

    RUN = "run"
    THRESHOLD = "threshold"
    BASELINE = "baseline"


@dataclass(frozen=True)
class Check:
    """One check of one log: its ``name`` (``run``, ``pos_err_max>5``, ``pos_err_max vs baseline``), the
    ``metric`` it reads, the log's ``value``, the ``limit`` it was held to (a threshold's, or the worst value
    the baseline allows) and the ``baseline`` value; ``message`` (empty when passed) is the line CI prints."""

    log: Path | None
    kind: CheckKind
    name: str
    metric: str
    verdict: Verdict
    message: str = ""
    value: float | None = None
    limit: float | None = None
    baseline: float | None = None

    @property
    def failed(self) -> bool:
        return self.verdict is Verdict.FAILED

    def details(self) -> dict[str, str]:
        """The value, limit and baseline that are known, each with the metric's unit ("value": "3.09 m")."""
        unit = METRICS[self.metric].unit if self.metric in METRICS else "1"
        numbers = {"value": self.value, "limit": self.limit, "baseline": self.baseline}
        return {key: quantity(number, unit) for key, number in numbers.items() if number is not None}

    def __str__(self) -> str:
        return f"{self.log}: {self.message}"


def failures(checks: list[Check]) -> list[Check]:
    """The checks that failed, in order."""
    return [c for c in checks if c.failed]


def unknown_metric(name: str) -> AuvctlError:
    """An error naming the closest metric (auvctl metrics lists them all)."""
    hint = did_you_mean(name, list(METRICS)) or " (auvctl metrics lists them)"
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
        except KeyError as exc:  # SimulationResult's: "unknown signal 'errors/pos_err'; did you mean ..."
            raise LogError(f"{path}: not a complete auvctl log: {exc.args[0]}") from None
        reports.append(RunRecord.from_result(result, metrics, run_id=str(path), log=path, keep_result=True,
                                              transient=transient))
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
        raise AuvctlError(f"--fail-if '{text}': {unknown_metric(name).message}")
    if not math.isfinite(limit):
        raise AuvctlError(f"--fail-if '{text}': the limit must be a finite number")
    return Threshold(name, op, limit)


def quantity(value: float, unit: str) -> str:
    """A value with its unit ("1", dimensionless, left out), to 6 significant digits."""
    return f"{value:.6g}" if unit == "1" else f"{value:.6g} {unit}"


def run_checks(reports: list[RunRecord]) -> list[Check]:
    """One check per log: its run succeeded (a failed run's metrics cover a partial run)."""
    return [Check(r.log, CheckKind.RUN, "run", "status", Verdict.PASSED) if r.ok else
            Check(r.log, CheckKind.RUN, "run", "status", Verdict.FAILED,
                  f"the run failed ({r.message}); its metrics cover a partial run") for r in reports]


def check_thresholds(reports: list[RunRecord], thresholds: list[Threshold]) -> list[Check]:
    """One check per (log, threshold): it fails when the comparison holds, and when the value is
    undefined or non-finite (a check that cannot be made never passes)."""
    out = []
    for r in reports:
        for t in thresholds:
            value = r.metrics[t.metric]
            unit = METRICS[t.metric].unit
            verdict, message = Verdict.FAILED, ""
            if value is None:
                message = f"{t.metric} is undefined for this log, so '{t}' cannot hold"
            elif not math.isfinite(value):
                message = (f"{t.metric} is {status_of(value)} for this log, so '{t}' cannot be checked "
                           "(a non-finite value fails every check)")
            elif OPERATORS[t.op](value, t.limit):
                message = f"{t.metric} = {quantity(value, unit)}: fails '{t}' (limit {quantity(t.limit, unit)})"
            else:
                verdict = Verdict.PASSED
            out.append(Check(r.log, CheckKind.THRESHOLD, str(t), t.metric, verdict, message, value, t.limit))
    return out


def parse_regression(text: str) -> float:
    """``"5%"`` -> 0.05; a plain number is a fraction (``"0.05"``), at most 1: a bare ``5`` is refused
    (did you mean 5%?) rather than read as 500 %. Must be >= 0."""
    s = text.strip()
    percent = s.endswith("%")
    try:
        value = float(s[:-1]) / 100.0 if percent else float(s)
    except ValueError:
        raise AuvctlError(f"--max-regression '{text}': expected a percentage like 5% or a fraction like 0.05") from None
    if not math.isfinite(value) or value < 0:
        raise AuvctlError(f"--max-regression '{text}': must be a finite amount >= 0")
    if not percent and value > 1:
        raise AuvctlError(f"--max-regression '{text}': a plain number is a fraction of the baseline value "
                          f"(0.05 is 5 %), so {s} would allow {100 * value:g} %; did you mean {s}%?")
    return value


def parse_abs_tolerance(texts: list[str]) -> dict[str, float]:
    """``--abs-tolerance`` values: ``AMOUNT`` for every compared metric, ``METRIC=AMOUNT`` for one (it
    takes precedence), each in the metric's unit, finite and >= 0. Returns {metric: amount}."""
    directed = [name for name, m in METRICS.items() if m.lower_is_better is not None]
    every: float | None = None
    own: dict[str, float] = {}
    for text in texts:
        name, _, amount = text.rpartition("=")
        name = name.strip()
        try:
            value = float(amount)
        except ValueError:
            raise AuvctlError(f"--abs-tolerance '{text}': expected AMOUNT or METRIC=AMOUNT in the metric's unit, "
                              "e.g. 0.001 or pos_err_final=0.001 (a relative amount is --max-regression's)") from None
        if not math.isfinite(value) or value < 0:
            raise AuvctlError(f"--abs-tolerance '{text}': must be a finite amount >= 0")
        if not name:
            if every is not None:
                raise AuvctlError(f"--abs-tolerance '{text}': a tolerance for every metric is given twice")
            every = value
            continue
        if name not in METRICS:
            raise AuvctlError(f"--abs-tolerance '{text}': {unknown_metric(name).message}")
        if METRICS[name].lower_is_better is None:
            raise AuvctlError(f"--abs-tolerance '{text}': {name} has no better direction, so it is never compared")
        if name in own:
            raise AuvctlError(f"--abs-tolerance '{text}': {name} is given twice")
        own[name] = value
    return {**(dict.fromkeys(directed, every) if every is not None else {}), **own}


Baseline = dict[tuple[str | None, str | None], dict[str, float | None]]


def load_baseline(path: Path) -> Baseline:
    """Baseline metrics from a ``NAME.metrics.json`` (written by run) or a ``report --format json`` file.

    Returns {(scenario, controller): metrics}; a file with one set of metrics is the baseline of every
    log. A metric is a number or null; a null one that ``metrics_status`` names, and a NaN or
    Infinity token, is non-finite (its checks fail). Anything else (text, booleans, deep nesting) is
    an ``AuvctlError`` naming the file and the entry.
    """
    _, entries, listed = _baseline_entries(path)
    expected = "expected the metrics JSON of 'auvctl run' or of 'auvctl report --format json'"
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


def _baseline_entries(path: Path) -> tuple[object, list, bool]:
    """A baseline file's JSON, its entries (one per log) and whether they were listed under ``logs``."""
    from auvctl.core.files import read_input  # the one reader of input files: refuses FIFOs and devices

    if not Path(path).exists():
        raise AuvctlError(f"{path}: no such baseline file")
    try:
        data = loads(read_input(path, 100_000_000, "baseline file").decode("utf-8"), nonfinite=True)
    except FileNotFoundError:
        raise AuvctlError(f"{path}: no such baseline file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, JsonRefused) as exc:
        raise AuvctlError(f"{path}: not a metrics JSON file ({exc})") from None
    listed = isinstance(data, dict) and "logs" in data
    entries = data["logs"] if isinstance(data, dict) and listed else [data]
    if not isinstance(entries, list) or not entries:
        raise AuvctlError(f"{path}: expected the metrics JSON of 'auvctl run' or of 'auvctl report --format json'")
    return data, entries, listed


def _baseline_metrics(entry: dict, where: str) -> dict[str, float | None]:
    """An entry's metrics: numbers, null, or non-finite (a NaN/Infinity token, or null with a status)."""
    metrics = entry["metrics"]
    for name, value in metrics.items():
        if name not in METRICS:  # a misspelt entry would be no check at all: refused, never skipped (issue 23)
            raise AuvctlError(f"{where} metrics: {unknown_metric(name).message}")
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
    abs_tolerance: Mapping[str, float] | None = None,
) -> tuple[list[Check], list[str]]:
    """One check per (log, metric with a direction): it fails when the metric is worse than its baseline
    value by more than ``max_regression`` (a fraction of the baseline value) and by more than its
    ``abs_tolerance`` (in the metric's unit; 0 for a metric not named): either bound suffices to pass.

    A log the baseline has no entry for fails (one check), and so does a non-finite value on either
    side; a metric the baseline lacks, or that is undefined there, is skipped. Returns
    (checks, notes on the metrics the baseline lacks).
    """
    names = [n for n in select_metrics(metrics) if METRICS[n].lower_is_better is not None]
    tolerances = abs_tolerance or {}
    checks, notes = [], []
    for r in reports:
        base = next(iter(baseline.values())) if len(baseline) == 1 else baseline.get((r.scenario, r.controller))
        if base is None:
            checks.append(Check(
                r.log, CheckKind.BASELINE, "baseline entry", "baseline", Verdict.FAILED,
                f"the baseline has no entry for scenario '{r.scenario}' with controller '{r.controller}'"))
            continue
        missing = [n for n in names if n not in base]
        if missing:
            notes.append(f"{r.log}: not in the baseline, not compared: {', '.join(missing)}")
        for name in names:
            checks.append(compare_to_baseline(r.log, name, r.metrics[name], base.get(name), name in base,
                                              max_regression, tolerances.get(name, 0.0)))
    return checks, notes


def compare_to_baseline(log: Path | None, name: str, value: float | None, ref: float | None, listed: bool,
                        max_regression: float, abs_tolerance: float) -> Check:
    """The check of metric ``name`` of one log against its baseline value ``ref`` (``listed``: the
    baseline has the metric): worse than ``ref`` by more than both ``max_regression * |ref|`` and
    ``abs_tolerance`` fails."""
    label = f"{name} vs baseline"

    def check(verdict: Verdict, message: str = "", limit: float | None = None) -> Check:
        return Check(log, CheckKind.BASELINE, label, name, verdict, message, value, limit, ref)

    if not listed:
        return check(Verdict.SKIPPED, f"{name} is not in the baseline, so it is not compared")
    bad = [f"{status_of(v)} {where}" for v, where in ((value, "here"), (ref, "in the baseline"))
           if status_of(v) is not None]
    if bad:
        return check(Verdict.FAILED, f"{name} is {' and '.join(bad)}, so it cannot be compared "
                     "(a non-finite value fails every check)")
    if ref is None:
        return check(Verdict.SKIPPED, f"{name} is undefined in the baseline, so it is not compared")
    if value is None:
        return check(Verdict.FAILED, f"{name} is undefined here but {ref:.6g} in the baseline")
    lower = METRICS[name].lower_is_better
    margin = max(max_regression * abs(ref), abs_tolerance)
    allowed = ref + margin if lower else ref - margin
    if not (value > allowed if lower else value < allowed):
        return check(Verdict.PASSED, limit=allowed)
    change = (value - ref) / abs(ref) if ref != 0 else math.inf
    unit = METRICS[name].unit
    also = f" or {quantity(abs_tolerance, unit)}" if abs_tolerance else ""
    return check(Verdict.FAILED, f"{name} = {quantity(value, unit)}, baseline {quantity(ref, unit)}: "
                 f"{100 * change:+.1f} % ({'higher' if lower else 'lower'} is worse; "
                 f"allowed {100 * max_regression:g} %{also})", allowed)


def gate(reports: list[RunRecord], thresholds: list[Threshold], baseline: Baseline | None = None,
         max_regression: float = 0.0, metrics: list[str] | None = None,
         abs_tolerance: Mapping[str, float] | None = None) -> tuple[list[Check], list[str]]:
    """Every check of ``auvctl report``, log by log: its run, each threshold, and (with a ``baseline``)
    each comparison (``check_regressions``). Returns (checks, notes on the metrics the baseline lacks)."""
    checks: list[Check] = []
    notes: list[str] = []
    for r in reports:
        checks += run_checks([r]) + check_thresholds([r], thresholds)
        if baseline is not None:
            compared, lacking = check_regressions([r], baseline, max_regression, metrics, abs_tolerance)
            checks += compared
            notes += lacking
    return checks, notes


# Baselines with provenance (issue 25): what a baseline entry records besides its metrics, and the
# check that a log is compared only with a baseline made from the same scenario, controller and transient.
MISMATCHES = ("scenario", "controller", "transient")  # what --allow-mismatch may name


@dataclass(frozen=True)
class Provenance:
    """What made a baseline entry: its scenario's name and hash, controller, transient [s] and auvctl
    version; None where the file does not say (a baseline from an older auvctl has no hash or version)."""

    scenario: str | None
    scenario_hash: str | None
    controller: str | None
    transient: float | None
    version: str | None


def load_provenance(path: Path) -> dict[tuple[str | None, str | None], Provenance]:
    """The provenance of each entry of a baseline file, keyed as ``load_baseline`` keys its metrics; a
    ``report --format json`` file's transient is the file's, a run's metrics JSON's its own."""
    data, entries, listed = _baseline_entries(path)
    top = data.get("transient") if listed and isinstance(data, dict) else None
    out = {}
    for entry in entries:
        if not isinstance(entry, dict):
            continue  # load_baseline refuses it
        transient = entry.get("transient")
        transient = top if transient is None else transient  # a report row's is the file's when it has none
        hashed = entry.get("scenario_hash")
        version = entry.get("auvctl_version", data.get("auvctl_version") if isinstance(data, dict) else None)
        out[(entry.get("scenario"), entry.get("controller"))] = Provenance(
            entry.get("scenario"), hashed if isinstance(hashed, str) else None, entry.get("controller"),
            float(transient) if transient is not None and is_finite_number(transient) else None,
            version if isinstance(version, str) else None)
    return out


def parse_allow_mismatch(text: str | None) -> set[str]:
    """``--allow-mismatch scenario,transient``: which provenance differences a baseline check accepts."""
    names = {name.strip() for name in (text or "").split(",") if name.strip()}
    for name in names:
        if name not in MISMATCHES:
            raise AuvctlError(f"--allow-mismatch '{name}': not one of {', '.join(MISMATCHES)}"
                              f"{did_you_mean(name, list(MISMATCHES))}")
    return names


def check_provenance(reports: list[RunRecord], provenance: dict[tuple[str | None, str | None], Provenance],
                     transient: float, allowed: set[str], source: Path) -> list[str]:
    """Refuse (``AuvctlError``, one line saying what differs) a log whose scenario (name or content
    hash), controller or transient differs from its baseline entry's, but for what ``allowed`` names.
    What an entry does not record (an older baseline: no hash, no transient) cannot be compared:
    returns notes saying so, once per file, and which auvctl version made it where that differs."""
    notes: set[str] = set()
    for r in reports:
        entry = next(iter(provenance.values())) if len(provenance) == 1 else provenance.get((r.scenario, r.controller))
        if entry is None:
            continue  # check_regressions fails it: the baseline has no entry for it
        mine = r.scenario_hash
        differs = []
        if "scenario" not in allowed:
            if entry.scenario is not None and entry.scenario != r.scenario:
                differs.append(f"scenario '{r.scenario}' vs '{entry.scenario}'")
            elif entry.scenario_hash is not None and mine is not None and entry.scenario_hash != mine:
                differs.append(f"scenario '{r.scenario}' content (hash {mine} vs {entry.scenario_hash})")
        if "controller" not in allowed and entry.controller is not None and entry.controller != r.controller:
            differs.append(f"controller '{r.controller}' vs '{entry.controller}'")
        if "transient" not in allowed and entry.transient is not None and entry.transient != transient:
            differs.append(f"transient {transient:g} s vs {entry.transient:g} s")
        if differs:
            kinds = ",".join(k for k in MISMATCHES if any(d.startswith(k) for d in differs))
            raise AuvctlError(f"{r.log}: not comparable with the baseline {source}: {'; '.join(differs)} "
                              f"(log vs baseline)", hint=f"remake the baseline, or --allow-mismatch {kinds}")
        missing = [what for what, value in (("scenario hash", entry.scenario_hash), ("transient", entry.transient))
                   if value is None]
        if missing:
            notes.add(f"{source}: records no {' and no '.join(missing)} (made by an older auvctl?), so "
                      "those are not checked; remake it to check them")
        if entry.version is not None and entry.version != __version__:
            notes.add(f"{source}: made by auvctl {entry.version}, this is {__version__}")
    return sorted(notes)


def transient_notes(reports: list[RunRecord], transient: float) -> list[str]:
    """A note for each log whose run is not longer than ``transient`` [s]: its ``_after`` metrics are
    undefined ('-' in tables, null in JSON) for that reason, not for a missing signal."""
    notes = []
    for r in reports:
        if r.result is not None and len(r.result.time) and float(r.result.time[-1]) <= transient:
            notes.append(f"{r.log}: the run ({float(r.result.time[-1]):g} s) is not longer than the transient "
                         f"({transient:g} s), so its _after metrics are undefined ('-'); a shorter --transient "
                         "defines them")
    return notes


@dataclass(frozen=True)
class CheckedLogs:
    """``auvctl report LOG...``'s work (``check_logs``): each log's record, the checks made of them with
    the settings they were made with, and notes (on the baseline's provenance, runs not longer than the
    transient, the metrics a baseline lacks)."""

    reports: list[RunRecord]
    thresholds: list[Threshold]
    max_regression: float
    abs_tolerance: dict[str, float]
    checks: list[Check]
    notes: list[str]

    @property
    def violations(self) -> list[Check]:
        """The checks that failed, in order."""
        return failures(self.checks)


def check_logs(logs: list[str], names: list[str], transient: float, fail_if: list[str], baseline: Path | None,
               max_regression: str | None, abs_tolerance: list[str], junit: Path | None, figures: bool = False,
               selected: bool = False, allow_mismatch: str | None = None) -> CheckedLogs:
    """Read the logs ``logs`` (files, folders, globs) and make every check asked for: the ``fail_if``
    thresholds, the comparisons with ``baseline`` within ``max_regression`` ("5%") and ``abs_tolerance``
    (restricted to ``names`` when ``selected``), and each run's success when any check, or a JUnit file
    ``junit``, is asked for. Every option is checked, and ``junit``'s place, before any log is read: an
    ``AuvctlError`` naming the option. A log whose scenario, controller or transient differs from its
    baseline entry's is an ``AuvctlError`` (``check_provenance``) unless ``allow_mismatch`` names it; the
    notes also say what an older baseline could not be checked for, and which runs are not longer than
    ``transient``."""
    from auvctl.io.atomic import check_target

    if baseline is None and (max_regression is not None or abs_tolerance):
        raise AuvctlError("--max-regression and --abs-tolerance compare with a baseline", hint="add --baseline FILE")
    thresholds = [parse_threshold(t) for t in fail_if]
    tolerance = parse_regression(max_regression or "0%")
    absolute = parse_abs_tolerance(abs_tolerance)
    if junit is not None:
        try:
            check_target(junit, overwrite=True)
        except AuvctlError as exc:
            raise AuvctlError(exc.message, hint="choose another --junit FILE") from None
    allowed = parse_allow_mismatch(allow_mismatch)
    if baseline is None and allowed:
        raise AuvctlError("--allow-mismatch compares with a baseline", hint="add --baseline FILE")
    base = load_baseline(baseline) if baseline is not None else None
    reports = report_logs(find_logs(logs), transient=transient, figures=figures)
    provenance_notes = [] if baseline is None else check_provenance(
        reports, load_provenance(baseline), transient, allowed, baseline)
    checks, notes = ([], []) if not (thresholds or base is not None or junit is not None) else gate(
        reports, thresholds, base, tolerance, names if selected else None, absolute)
    notes = provenance_notes + transient_notes(reports, transient) + notes
    return CheckedLogs(reports, thresholds, tolerance, absolute, checks, notes)
