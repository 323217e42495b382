"""The statistical gate of a benchmark suite: a new scorecard against a baseline's, paired over seeds.

Per case and entry, the per-seed differences d_s = new_s - baseline_s of the cost (or of a metric;
lower is better) give a mean d and its one-sided Student-t bounds at ``confidence`` c:
low = d - t_c(n-1) s/sqrt(n), high = d + t_c(n-1) s/sqrt(n) (s the sample std of the d_s; with one
seed, low = high = d: a deterministic case). The allowed worsening (the margin) is
delta = max(absolute, relative * |baseline mean|). The verdict:

* ``worse``: low > delta, worse beyond the margin with confidence c (the gate fails);
* ``non-inferior``: high <= delta, shown not worse beyond the margin with confidence c;
* ``inconclusive``: neither (more seeds would tell); fails the gate only when ``strict``.

A metric run failed in the new scorecard but not in the baseline is ``worse`` outright (a new failure);
with the cost a failed run already costs the suite's ``failure_cost``. The two scorecards must be of
the same suite version, cases and seeds: anything else is a ``GateError`` (bad input, exit 2).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from auvctl.analysis.metrics import METRICS
from auvctl.analysis.render import (
    Cell,
    Column,
    Format,
    Output,
    Table,
    csv_text,
    format_value,
    json_text,
    markdown_table,
)
from auvctl.core.errors import AuvctlError
from auvctl.core.outcome import Status

COST = "cost"


class GateError(AuvctlError):
    """Scorecards that cannot be compared (another suite or version, other cases or seeds, no entries in common)."""


class GateVerdict(StrEnum):
    """What the gate found for one case and entry."""

    WORSE = "worse"
    NON_INFERIOR = "non-inferior"
    INCONCLUSIVE = "inconclusive"


@dataclass(frozen=True)
class Margin:
    """The allowed worsening: ``relative`` to the baseline's mean (0.05: 5 %) or ``absolute`` (in the
    quantity's unit), whichever is larger."""

    relative: float = 0.05
    absolute: float = 0.01

    def of(self, baseline: float) -> float:
        """delta = max(absolute, relative * |baseline|)."""
        return max(self.absolute, self.relative * abs(baseline))


@dataclass(frozen=True)
class CaseGate:
    """The gate's finding on one case and entry: means, the mean difference with its bounds, the margin."""

    case: str
    entry: str
    quantity: str
    n: int
    baseline: float | None
    new: float | None
    diff: float | None
    low: float | None
    high: float | None
    margin: float | None
    verdict: GateVerdict
    note: str = ""

    def fails(self, strict: bool) -> bool:
        """True when this finding fails the gate."""
        return self.verdict is GateVerdict.WORSE or (strict and self.verdict is GateVerdict.INCONCLUSIVE)


def paired_bounds(diffs: Sequence[float], confidence: float) -> tuple[float, float, float]:
    """The mean of ``diffs`` and its one-sided Student-t bounds at ``confidence`` (module docstring)."""
    from scipy.stats import t

    d = np.asarray(diffs, dtype=float)
    mean = float(d.mean())
    if d.size < 2:
        return mean, mean, mean
    half = float(t.ppf(confidence, d.size - 1) * d.std(ddof=1) / math.sqrt(d.size))
    return mean, mean - half, mean + half


def pairing(new: Mapping[str, Any], base: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The (new label, baseline label) pairs compared: the labels in both; or, when each has one entry, those two."""
    new_labels = [e["label"] for e in new["entries"]]
    base_labels = [e["label"] for e in base["entries"]]
    common = [label for label in new_labels if label in base_labels]
    if common:
        return [(label, label) for label in common]
    if len(new_labels) == 1 and len(base_labels) == 1:
        return [(new_labels[0], base_labels[0])]
    raise GateError(f"no entry in common: new has {', '.join(new_labels)}; baseline has {', '.join(base_labels)}")


def unpaired(new: Mapping[str, Any], base: Mapping[str, Any]) -> list[str]:
    """The entries ``pairing`` leaves out, as 'new: LABEL' and 'baseline: LABEL' (a note, not an error)."""
    pairs = pairing(new, base)
    left = [f"new: {e['label']}" for e in new["entries"] if e["label"] not in {a for a, _ in pairs}]
    return left + [f"baseline: {e['label']}" for e in base["entries"] if e["label"] not in {b for _, b in pairs}]


def check_comparable(new: Mapping[str, Any], base: Mapping[str, Any], quantity: str) -> None:
    """A ``GateError`` (one line) unless both scorecards ran the same suite version, cases and seeds."""
    for key in ("name", "version"):
        if new["suite"][key] != base["suite"][key]:
            raise GateError(f"suite {key} differs: new {new['suite'][key]}, baseline {base['suite'][key]}")
    new_cases = {c["id"]: c["seeds"] for c in new["cases"]}
    base_cases = {c["id"]: c["seeds"] for c in base["cases"]}
    if set(new_cases) != set(base_cases):
        only = sorted(set(new_cases) ^ set(base_cases))
        raise GateError(f"the scorecards have different cases ({', '.join(only)} in one only)")
    for case_id, seeds in new_cases.items():
        if seeds != base_cases[case_id]:
            raise GateError(f"{case_id}: seeds differ (new {seeds}, baseline {base_cases[case_id]}); "
                            "run both on the same tier")
    if quantity != COST:
        if quantity not in METRICS:
            raise GateError(f"unknown metric '{quantity}' (cost or one of the scorecard's metrics)")
        if METRICS[quantity].lower_is_better is not True:
            raise GateError(f"metric '{quantity}' is not lower-is-better; the gate needs one that is")
        for card in (new, base):
            if quantity not in card["metrics"]:
                raise GateError(f"metric '{quantity}' is not in a scorecard (it has {', '.join(card['metrics'])})")


def value_of(seed_result: Mapping[str, Any], quantity: str) -> float | None:
    """One seed's cost or metric (None for a failed run's metric)."""
    if quantity == COST:
        return float(seed_result["cost"])
    if seed_result["status"] != Status.SUCCESS:
        return None
    value = seed_result["metrics"].get(quantity)
    return None if value is None or not math.isfinite(value) else float(value)


def gate_case(case_id: str, label: str, new: Mapping[str, Any], base: Mapping[str, Any], seeds: Sequence[int],
              quantity: str, margin: Margin, confidence: float) -> CaseGate:
    """The finding on one case and entry (``new``, ``base``: its per-seed results)."""
    pairs, new_failures = [], []
    for seed in map(str, seeds):
        if seed not in new or seed not in base:
            raise GateError(f"{case_id} {label}: seed {seed} has no run in a scorecard (an interrupted suite run?)")
        a, b = value_of(new[seed], quantity), value_of(base[seed], quantity)
        if a is None and b is not None:
            new_failures.append(seed)
        elif a is not None and b is not None:
            pairs.append((a, b))
    if new_failures:
        return CaseGate(case_id, label, quantity, len(pairs), None, None, None, None, None, None, GateVerdict.WORSE,
                        f"failed at seed {', '.join(new_failures)} where the baseline succeeded")
    if not pairs:
        return CaseGate(case_id, label, quantity, 0, None, None, None, None, None, None, GateVerdict.INCONCLUSIVE,
                        "no seed with both runs defined")
    new_v, base_v = (np.array(x) for x in zip(*pairs, strict=True))
    diff, low, high = paired_bounds(new_v - base_v, confidence)
    delta = margin.of(float(base_v.mean()))
    verdict = (GateVerdict.WORSE if low > delta else GateVerdict.NON_INFERIOR if high <= delta
               else GateVerdict.INCONCLUSIVE)
    return CaseGate(case_id, label, quantity, len(pairs), float(base_v.mean()), float(new_v.mean()), diff, low, high,
                    delta, verdict)


def gate(new: Mapping[str, Any], base: Mapping[str, Any], quantity: str = COST, margin: Margin | None = None,
         confidence: float = 0.95) -> list[CaseGate]:
    """Every case's finding for every paired entry (module docstring); a ``GateError`` on bad input."""
    if not 0.5 <= confidence < 1.0:
        raise GateError(f"confidence must be in [0.5, 1), not {confidence}")
    margin = margin or Margin()
    if margin.relative < 0 or margin.absolute < 0:
        raise GateError("margins must be >= 0")
    check_comparable(new, base, quantity)
    base_cases = {c["id"]: c for c in base["cases"]}
    out = []
    for case in new["cases"]:
        for new_label, base_label in pairing(new, base):
            label = new_label if new_label == base_label else f"{new_label} vs {base_label}"
            out.append(gate_case(case["id"], label, case["results"][new_label]["per_seed"],
                                 base_cases[case["id"]]["results"][base_label]["per_seed"], case["seeds"],
                                 quantity, margin, confidence))
    return out


def gate_table(findings: Sequence[CaseGate], margin: Margin, confidence: float, strict: bool) -> Table:
    """The findings as a table: each case's means, the difference with its bounds, the margin and verdict."""
    title = (f"suite compare: new - baseline per case, one-sided {100 * confidence:g} % t bounds over the paired "
             f"seeds; margin max({margin.absolute:g}, {100 * margin.relative:g} % of the baseline)"
             + ("; inconclusive fails (--strict)" if strict else ""))
    cols = [Column("case"), Column("entry"), Column("quantity"), Column("n", True), Column("baseline", True),
            Column("new", True), Column("diff [low, high]", True), Column("margin", True), Column("verdict")]
    rows: list[Sequence[Cell]] = []
    for f in findings:
        bounds = "-" if f.diff is None else f"{format_value(f.diff)} [{format_value(f.low)}, {format_value(f.high)}]"
        verdict = f"{f.verdict}" + (f" ({f.note})" if f.note else "")
        rows.append([f.case, f.entry, f.quantity, str(f.n), format_value(f.baseline), format_value(f.new), bounds,
                     format_value(f.margin), verdict])
    return Table(title, cols, rows)


def gate_junit(findings: Sequence[CaseGate], strict: bool, properties: Mapping[str, str]) -> str:
    """JUnit XML of the findings: one test case per benchmark case (and entry), failed when it fails the gate."""
    from auvctl.analysis.junit import junit_xml
    from auvctl.analysis.report import Check, CheckKind, Verdict

    checks = []
    for f in findings:
        failed = f.fails(strict)
        detail = (f": {f.note}" if f.note else f" by {format_value(f.diff)} [{format_value(f.low)}, "
                  f"{format_value(f.high)}], margin {format_value(f.margin)}")
        message = f"{f.case} {f.entry}: {f.quantity} {f.verdict}{detail}" if failed else ""
        checks.append(Check(Path(f.case), CheckKind.BASELINE, f"{f.entry}: {f.quantity} vs baseline",
                            f.quantity, Verdict.FAILED if failed else Verdict.PASSED, message, f.new,
                            None if f.baseline is None or f.margin is None else f.baseline + f.margin, f.baseline))
    return junit_xml(checks, properties, suite="auvctl suite compare")


@dataclass(frozen=True)
class GateReport:
    """A gate of ``new`` on ``baseline`` (scorecards or suite run folders): how it was asked, its findings,
    the entries left unpaired, and the JUnit file written (if any)."""

    new: str
    baseline: str
    quantity: str
    margin: Margin
    confidence: float
    strict: bool
    findings: list[CaseGate]
    unpaired: list[str] = field(default_factory=list)
    junit: Path | None = None

    @property
    def failing(self) -> list[CaseGate]:
        """The findings that fail the gate."""
        return [f for f in self.findings if f.fails(self.strict)]

    def to_dict(self) -> dict[str, Any]:
        """The gate as JSON data: the inputs, the margin, and each finding with its verdict."""
        return {"new": self.new, "baseline": self.baseline, "quantity": self.quantity, "confidence": self.confidence,
                "margin": {"relative": self.margin.relative, "absolute": self.margin.absolute}, "strict": self.strict,
                "findings": [{**f.__dict__, "verdict": str(f.verdict), "fails": f.fails(self.strict)}
                             for f in self.findings]}

    def properties(self) -> dict[str, str]:
        """The settings of the gate, as the JUnit suite's properties."""
        return {"new": self.new, "baseline": self.baseline, "quantity": self.quantity,
                "confidence": f"{self.confidence:g}", "margin": f"{100 * self.margin.relative:g}%",
                "abs_margin": f"{self.margin.absolute:g}", "strict": str(self.strict)}


def gate_verdict(report: GateReport) -> list[str]:
    """The lines a gate ends with: one per failing case (why), then the count failed or 'gate passed'."""
    lines = []
    for f in report.failing:
        lines.append(f"FAIL {f.case} {f.entry}: {f.quantity} {f.verdict}"
                     + (f" ({f.note})" if f.note else f", diff {format_value(f.diff)} > margin "
                        f"{format_value(f.margin)}" if f.verdict == GateVerdict.WORSE else ""))
    if report.failing:
        return [*lines, f"{len(report.failing)} of {len(report.findings)} case(s) failed the gate"]
    return [f"gate passed: {len(report.findings)} case(s), none worse beyond the margin"]


def gate_output(report: GateReport) -> Output:
    """``auvctl suite compare`` (and ``report NEW --baseline BASE`` on suite runs): the findings as a table,
    JSON (``GateReport.to_dict``), CSV (every digit) and Markdown."""
    table = gate_table(report.findings, report.margin, report.confidence, report.strict)
    csv_header = ["case", "entry", "quantity", "n", "baseline", "new", "diff", "low", "high", "margin", "verdict",
                  "fails", "note"]
    csv_rows = [[f.case, f.entry, f.quantity, f.n, *("" if v is None else repr(v) for v in
                                                     (f.baseline, f.new, f.diff, f.low, f.high, f.margin)),
                 str(f.verdict), f.fails(report.strict), f.note] for f in report.findings]
    return Output(table, {
        Format.json: lambda: json_text(report.to_dict()),
        Format.csv: lambda: csv_text([csv_header, *csv_rows]),
        Format.markdown: lambda: f"{table.title}\n\n" + markdown_table([c.name for c in table.columns],
                                                                       [[str(c) for c in row] for row in table.rows]),
    })
