"""A benchmark suite's scorecard from its runs' rows: per case and entry each metric's mean with a
bootstrap interval, the cost (mean and interval), the rank and the failures by reason; overall, the
mean cost and mean rank over the cases. Also its Markdown rendering.

A run's cost is sum_i weight_i * metric_i / scale_i (dimensionless, lower is better); a failed run,
or one with an undefined cost metric, costs ``failure_cost``. Metric means are over the successful
runs' finite values (``n`` says how many); the cost's over every run. Ranks: 1 for the lowest mean
cost, ties share the lower rank.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from auvctl.analysis.render import Column, Format, Output, Table, csv_text, format_value, json_text, markdown_table
from auvctl.analysis.sweep_stats import mean_interval
from auvctl.core.outcome import Status
from auvctl.result import SuiteManifestRow, finite_metrics

SCORECARD_FORMAT = 1  # the layout of scorecard.json; a reader refuses other layouts


@dataclass(frozen=True)
class CostModel:
    """A run's cost: ``terms`` maps a metric to its (weight, scale); a failed run costs ``failure_cost``."""

    terms: Mapping[str, tuple[float, float]]
    failure_cost: float

    def of(self, ok: bool, metrics: Mapping[str, float | None]) -> float:
        """The cost of one run (module docstring)."""
        if not ok:
            return self.failure_cost
        total = 0.0
        for name, (weight, scale) in self.terms.items():
            value = metrics.get(name)
            if value is None or not math.isfinite(value):
                return self.failure_cost
            total += weight * value / scale
        return total


def interval(values: Sequence[float], confidence: float, n_boot: int, seed: int) -> dict[str, Any]:
    """The mean, its bootstrap interval and n of ``values`` (all None when there are none)."""
    if not values:
        return {"mean": None, "ci_low": None, "ci_high": None, "n": 0}
    mean, low, high = mean_interval(np.array(values, dtype=float), confidence, n_boot, seed)
    return {"mean": mean, "ci_low": low, "ci_high": high, "n": len(values)}


def ranks(costs: Mapping[str, float | None]) -> dict[str, int | None]:
    """Rank 1 for the lowest cost (ties share the lower rank); None for an undefined cost."""
    defined = sorted(c for c in costs.values() if c is not None)
    return {k: None if c is None else 1 + defined.index(c) for k, c in costs.items()}


def case_results(rows: Sequence[SuiteManifestRow], labels: Sequence[str], seeds: Sequence[int],
                 metrics: Sequence[str], cost: CostModel, confidence: float = 0.95, n_boot: int = 2000,
                 ) -> dict[str, dict[str, Any]]:
    """One case's results per entry label, from the manifest rows of its runs."""
    out: dict[str, dict[str, Any]] = {}
    for index, label in enumerate(labels):
        mine = {row.seed: row.record for row in rows if row.entry == label}
        per_seed: dict[str, dict[str, Any]] = {}
        for seed in seeds:
            record = mine.get(seed)
            if record is None:
                continue
            values = {m: finite_metrics(record.metrics).get(m) for m in metrics}
            per_seed[str(seed)] = {"status": str(record.status), "reason": str(record.reason or ""),
                                   "cost": cost.of(record.ok, record.metrics), "metrics": values}
        good = [s for s in per_seed.values() if s["status"] == Status.SUCCESS]
        stats = {m: interval([s["metrics"][m] for s in good if s["metrics"][m] is not None
                              and math.isfinite(s["metrics"][m])], confidence, n_boot, index) for m in metrics}
        failures = Counter(s["reason"] or "failed" for s in per_seed.values() if s["status"] != Status.SUCCESS)
        out[label] = {
            "n": len(per_seed), "missing": [s for s in seeds if str(s) not in per_seed],
            "cost": interval([s["cost"] for s in per_seed.values()], confidence, n_boot, index),
            "metrics": stats, "failures": dict(sorted(failures.items())), "per_seed": per_seed,
        }
    for label, rank in ranks({k: v["cost"]["mean"] for k, v in out.items()}).items():
        out[label]["rank"] = rank
    return out


def overall(cases: Sequence[Mapping[str, Any]], labels: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Per entry: the mean over the cases of its mean cost and of its rank, and its rank by that mean cost."""
    out: dict[str, dict[str, Any]] = {}
    for label in labels:
        costs = [c["results"][label]["cost"]["mean"] for c in cases]
        rks = [c["results"][label]["rank"] for c in cases]
        defined = all(x is not None for x in costs)
        out[label] = {"mean_cost": float(np.mean(costs)) if defined and costs else None,
                      "mean_rank": float(np.mean(rks)) if all(r is not None for r in rks) and rks else None,
                      "failed_runs": sum(sum(c["results"][label]["failures"].values()) for c in cases)}
    for label, rank in ranks({k: v["mean_cost"] for k, v in out.items()}).items():
        out[label]["rank"] = rank
    return out


def ci_text(stat: Mapping[str, Any]) -> str:
    """``mean [low, high]`` of an interval, or '-'."""
    if stat["mean"] is None:
        return "-"
    return f"{format_value(stat['mean'])} [{format_value(stat['ci_low'])}, {format_value(stat['ci_high'])}]"


def scorecard_markdown(card: Mapping[str, Any]) -> str:
    """The scorecard as Markdown: the provenance, the leaderboard (overall), then one table per case."""
    suite, labels = card["suite"], [e["label"] for e in card["entries"]]
    lines = [f"# Scorecard: {suite['name']} (version {suite['version']}, tier {card['tier']})", "",
             f"auvctl {card['auvctl']['version']}, source {card['auvctl']['source_hash'][:12]}, "
             f"suite hash {suite['hash'][:12]}; {card['machine']['platform']}, {card['machine']['cpus']} CPUs; "
             f"cost: " + " + ".join(f"{w:g} {m}/{s:g}" for m, (w, s) in card["cost"]["terms"].items())
             + f" (a failed run: {card['cost']['failure_cost']:g}); mean [bootstrap "
             f"{100 * card['confidence']:g} % CI] over the seeds.", "", "## Leaderboard", ""]
    board = sorted(labels, key=lambda k: (card["overall"][k]["rank"] or math.inf, k))
    lines.append(markdown_table(
        ["rank", "entry", "mean cost", "mean rank", "failed runs"],
        [[str(card["overall"][k]["rank"] or "-"), k, format_value(card["overall"][k]["mean_cost"]),
          format_value(card["overall"][k]["mean_rank"]), str(card["overall"][k]["failed_runs"])] for k in board]))
    metrics = card["metrics"]
    for case in card["cases"]:
        lines += ["", f"## {case['id']}", "", f"seeds {', '.join(map(str, case['seeds']))}; scenario "
                  f"{case['scenario_hash'][:12]}", ""]
        rows = []
        for k in sorted(labels, key=lambda k: (case["results"][k]["rank"] or math.inf, k)):
            res = case["results"][k]
            fails = ", ".join(f"{r} {n}" for r, n in res["failures"].items()) or "-"
            rows.append([str(res["rank"] or "-"), k, ci_text(res["cost"]),
                         *(ci_text(res["metrics"][m]) for m in metrics), fails])
        lines.append(markdown_table(["rank", "entry", "cost", *metrics, "failures"], rows))
    return "\n".join(lines) + "\n"


def scorecard_output(card: Mapping[str, Any], source: str) -> Output:
    """``auvctl report SUITE_RUN`` (``source``: the folder or scorecard given): each case's cost per entry
    with its interval, rank and failures, then the overall standing; JSON (the scorecard), CSV (every
    digit) and Markdown (``scorecard_markdown``)."""
    suite, labels = card["suite"], [e["label"] for e in card["entries"]]
    table = Table(f"scorecard {source}: {suite['name']} version {suite['version']}, tier {card['tier']}; cost mean "
                  f"[bootstrap {100 * card['confidence']:g} % CI] over the seeds",
                  [Column("case"), Column("entry"), Column("rank", True), Column("cost", True),
                   Column("n", True), Column("failures")])
    header = ["case", "entry", "rank", "cost", "ci_low", "ci_high", "n", "failed_runs"]
    rows: list[list[Any]] = []
    for case in card["cases"]:
        for k in sorted(labels, key=lambda k: (case["results"][k]["rank"] or math.inf, k)):
            res = case["results"][k]
            fails = ", ".join(f"{r} {n}" for r, n in res["failures"].items()) or "-"
            table.rows.append([case["id"], k, str(res["rank"] or "-"), ci_text(res["cost"]), str(res["n"]), fails])
            rows.append([case["id"], k, res["rank"], res["cost"]["mean"], res["cost"]["ci_low"],
                         res["cost"]["ci_high"], res["n"], sum(res["failures"].values())])
    for k in sorted(labels, key=lambda k: (card["overall"][k]["rank"] or math.inf, k)):
        res = card["overall"][k]
        table.rows.append(["overall (mean cost)", k, str(res["rank"] or "-"), format_value(res["mean_cost"]),
                           str(len(card["cases"])), str(res["failed_runs"])])
        rows.append(["overall", k, res["rank"], res["mean_cost"], None, None, len(card["cases"]), res["failed_runs"]])
    return Output(table, {
        Format.json: lambda: json_text(card),
        Format.csv: lambda: csv_text([header, *[["" if v is None else repr(v) if isinstance(v, float) else v
                                                 for v in row] for row in rows]]),
        Format.markdown: lambda: scorecard_markdown(card),
    })


def cases_output(name: str, version: int | str, suite_hash: str, quick_seeds: int, shipped: Sequence[str],
                 rows: Sequence[Mapping[str, Any]]) -> Output:
    """``auvctl suite list``: a suite's cases (``auvctl.studies.suite_spec.case_rows``) as a table, JSON
    (with the suite's name, version, hash and the shipped suites), CSV and Markdown."""
    title = (f"{name} (version {version}, hash {suite_hash[:12]}): {len(rows)} cases; quick tier: the first "
             f"{quick_seeds} seeds")
    header = ["case", "duration [s]", "seeds", "envelope", "description"]
    lines = [[r["id"], format_value(r["duration"]), str(len(r["seeds"])), ", ".join(r["envelope"]) or "-",
              r["description"]] for r in rows]
    table = Table(title, [Column(h, right=h in ("duration [s]", "seeds")) for h in header], list(lines))
    data = {"suite": name, "version": version, "hash": suite_hash, "shipped": list(shipped), "cases": list(rows)}
    return Output(table, {Format.json: lambda: json_text(data), Format.csv: lambda: csv_text([header, *lines]),
                          Format.markdown: lambda: f"{title}\n\n{markdown_table(header, lines)}"})
