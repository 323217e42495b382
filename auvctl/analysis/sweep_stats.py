"""Statistics of a parameter sweep: its manifest read back, per-group summaries, tables and figures.

A sweep folder holds ``manifest.jsonl``, one JSON row per finished run (see ``auvctl.studies.sweep``).
``summarize`` groups the rows by (controller, grid point), or by controller alone, and gives each
metric's mean, sample std, median, 5/95 % percentiles and a bootstrap confidence interval of the mean
over the successful runs; failed runs are only counted. numpy only; matplotlib in the plot alone.
"""

from __future__ import annotations

import csv
import math
import textwrap
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal, NamedTuple, TextIO, TypeVar, overload

import numpy as np

from auvctl.analysis.metrics import METRICS
from auvctl.analysis.report import unknown_metric
from auvctl.core.errors import AuvctlError
from auvctl.core.outcome import Status
from auvctl.core.strict_json import dumps, is_finite_number
from auvctl.io.atomic import atomic_write
from auvctl.io.jsonl import line_error, read_objects
from auvctl.io.study_folder import MANIFEST
from auvctl.result import ManifestRow

COLUMNS = (
    "controller", "point", "grid", "metric", "unit", "n", "n_failed",
    "mean", "std", "median", "p5", "p95", "ci_low", "ci_high",
)
MIN_N = 10  # successful runs below which a group's p5, p95 and bootstrap CI are flagged (few_runs, warnings)
Row = TypeVar("Row", bound=ManifestRow)  # a manifest line's model: a sweep's or a suite's
_BOOT_CHUNK = 1 << 22  # resample indices drawn at once (32 MiB of int64), whatever n_boot and n


@overload
def read_manifest(folder: str | Path) -> list[ManifestRow]: ...
@overload
def read_manifest(folder: str | Path, model: type[Row]) -> list[Row]: ...
def read_manifest(folder: str | Path, model: type[Row] = ManifestRow) -> list[Row]:  # type: ignore[assignment]
    """The lines of ``folder/manifest.jsonl`` (or of the manifest file ``folder`` itself) as ``model``s (a
    suite's: ``SuiteManifestRow``) in first-appearance order; a run id on several lines counts once, with
    its last line.

    Torn lines (a driver killed mid-write) are skipped; any other malformed line (see
    ``ManifestRow.from_row`` and ``auvctl.io.jsonl.read_objects``) is an ``AuvctlError`` at FILE:LINE.
    """
    path = Path(folder) if Path(folder).is_file() else Path(folder) / MANIFEST
    try:
        lines = read_objects(path)
    except FileNotFoundError:
        raise AuvctlError(f"{folder} has no {MANIFEST}", hint="give the output folder of auvctl sweep") from None
    rows: dict[str, Row] = {}
    for number, line in lines:
        try:
            row = model.from_row(line)
        except AuvctlError as exc:
            raise line_error(path, number, exc.message) from None
        rows[row.run_id] = row  # a repeated key keeps its first position
    return list(rows.values())


@dataclass(frozen=True)
class MetricSummary:
    """One metric over one group of runs; statistics are None where no successful run has a finite value.

    ``point`` is None (and ``grid`` empty) when the grid points of a controller are pooled.
    """

    controller: str
    point: int | None
    grid: dict[str, Any]
    metric: str
    unit: str
    n: int  # successful runs with a finite value
    n_failed: int  # failed runs in the group
    mean: float | None
    std: float | None  # sample std (ddof=1); None when n < 2
    median: float | None
    p5: float | None
    p95: float | None
    ci_low: float | None  # bootstrap percentile interval of the mean
    ci_high: float | None


class FailureCount(NamedTuple):
    """Failed runs of a group, all its runs, and how many failed for each reason."""

    n_failed: int
    n_total: int
    reasons: Counter


def _ok(row: ManifestRow) -> bool:
    return row.record.status == Status.SUCCESS


def _num(x: float) -> float | None:
    """A numpy scalar as a float, None where it overflowed to inf or is NaN."""
    x = float(x)
    return x if math.isfinite(x) else None


def _groups(rows: list[ManifestRow], by: Literal["point", "controller"]) -> dict[tuple, list[ManifestRow]]:
    if by not in ("point", "controller"):
        raise ValueError(f"unknown grouping '{by}' (use 'point' or 'controller')")
    groups: dict[tuple, list[ManifestRow]] = {}
    for row in rows:
        groups.setdefault((row.record.controller, row.at.point if by == "point" else None), []).append(row)
    for members in groups.values():  # the order runs finished in must not move the bootstrap's resamples
        members.sort(key=lambda r: (r.run_id, r.at.sample or 0))
    return groups


def _metric_names(rows: list[ManifestRow], metrics: list[str] | None) -> list[str]:
    """The metrics asked for, each checked; by default every metric of METRICS that some row has."""
    if metrics is None:
        present = {name for row in rows for name in row.record.metrics}
        return [name for name in METRICS if name in present]
    for name in metrics:
        if name not in METRICS:
            raise unknown_metric(name)
    return list(dict.fromkeys(metrics))


def _values(rows: list[ManifestRow], metric: str) -> np.ndarray:
    """The finite values of ``metric`` over the successful rows."""
    vals = (row.record.metrics.get(metric) for row in rows if _ok(row))
    return np.array([v for v in vals if is_finite_number(v)], dtype=float)


def _bootstrap_means(W: np.ndarray, n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """Means of ``n_boot`` resamples with replacement of each row of ``W`` (k, n), as a (k, n_boot) array.

    Every row is resampled with the same (n_boot, n) index matrix, drawn in chunks of bounded size and
    turned into counts per value, so that each mean is one matrix product.
    """
    n = W.shape[1]
    step = max(1, _BOOT_CHUNK // n)
    chunks = []
    for start in range(0, n_boot, step):
        m = min(step, n_boot - start)
        idx = rng.integers(0, n, size=(m, n))
        counts = np.bincount((idx + n * np.arange(m)[:, None]).ravel(), minlength=m * n).reshape(m, n)
        chunks.append(W @ counts.T.astype(float) / n)
    return np.concatenate(chunks, axis=1)


_STATS = ("mean", "std", "median", "p5", "p95", "ci_low", "ci_high")


def _stats(V: np.ndarray, confidence: float, n_boot: int, rng: np.random.Generator) -> list[dict[str, float | None]]:
    """The statistics of each row of ``V`` (k metrics' values over the same number n >= 1 of runs).

    Means are taken relative to each row's first value, so that a constant row has its mean and its
    interval exactly at that value (no rounding puts the mean a hair outside the interval).
    """
    n = V.shape[1]
    alpha = 100.0 * (1.0 - confidence) / 2.0
    shift = V[:, :1]
    W = V - shift
    mean = shift[:, 0] + W.mean(axis=1)
    ci = shift + np.percentile(_bootstrap_means(W, n_boot, rng), [alpha, 100.0 - alpha], axis=1).T
    p5, median, p95 = np.percentile(V, [5.0, 50.0, 95.0], axis=1)
    std = W.std(axis=1, ddof=1) if n >= 2 else [None] * len(V)
    return [
        {key: None if x is None else _num(x) for key, x in zip(_STATS, values, strict=True)}
        for values in zip(mean, std, median, p5, p95, ci[:, 0], ci[:, 1], strict=True)
    ]


def mean_interval(values: np.ndarray, confidence: float = 0.95, n_boot: int = 2000,
                  seed: int = 0) -> tuple[float | None, float | None, float | None]:
    """The mean of ``values`` (n >= 1 finite numbers) and its bootstrap ``confidence`` interval, as
    ``summarize`` computes them (for quantities that are not registered metrics: a suite's cost)."""
    V = np.asarray(values, dtype=float).reshape(1, -1)
    stats = _stats(V, confidence, n_boot, np.random.default_rng([seed, 0, V.shape[1]]))[0]
    return stats["mean"], stats["ci_low"], stats["ci_high"]


def summarize(
    rows: list[ManifestRow],
    metrics: list[str] | None = None,
    confidence: float = 0.95,
    n_boot: int = 2000,
    seed: int = 0,
    by: Literal["point", "controller"] = "point",
) -> list[MetricSummary]:
    """Each metric's statistics per (controller, point) group, or per controller with ``by="controller"``.

    Groups come in first-appearance order, metrics in ``metrics`` order (default: those of METRICS
    present in the rows). In a group, the metrics with the same number n of values share one resample
    index matrix (a paired bootstrap), seeded from (seed, group index, n): a metric's interval does not
    change with the other metrics summarised, and the whole is vectorised per group.
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), not {confidence}")
    if n_boot < 1:
        raise ValueError(f"n_boot must be at least 1, not {n_boot}")
    names = _metric_names(rows, metrics)
    out: list[MetricSummary] = []
    for index, ((controller, point), group) in enumerate(_groups(rows, by).items()):
        values = {name: _values(group, name) for name in names}
        stats: dict[str, dict[str, float | None]] = {}
        for n in sorted({v.size for v in values.values()}):
            same = [name for name in names if values[name].size == n]
            if n == 0:
                stats.update(dict.fromkeys(same, dict.fromkeys(_STATS)))
                continue
            rng = np.random.default_rng([seed, index, n])
            V = np.stack([values[name] for name in same])
            stats.update(zip(same, _stats(V, confidence, n_boot, rng), strict=True))
        grid = dict(group[0].at.grid) if by == "point" else {}
        n_failed = sum(not _ok(row) for row in group)
        out.extend(
            MetricSummary(
                str(controller), point, grid, name, METRICS[name].unit, values[name].size, n_failed, **stats[name],
            )
            for name in names
        )
    return out


def summary_by_controller(
    rows: list[ManifestRow], metrics: list[str] | None = None, confidence: float = 0.95, n_boot: int = 2000,
    seed: int = 0,
) -> list[MetricSummary]:
    """``summarize`` with every grid point of a controller pooled into one group."""
    return summarize(rows, metrics, confidence, n_boot, seed, by="controller")


def summary_table_rows(summaries: list[MetricSummary]) -> list[dict]:
    """Plain dicts, one per summary, with the keys of ``COLUMNS`` in that order."""
    return [{key: d[key] for key in COLUMNS} for d in map(asdict, summaries)]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, dict):
        return dumps(value, compact=True)
    return str(value)


def to_csv(summaries: list[MetricSummary], file: str | Path | TextIO) -> None:
    """Write the summaries as CSV (``COLUMNS``; grid as compact JSON, empty cells for None, floats by repr);
    a file path is written atomically (``auvctl.io.atomic``: only a regular file is replaced)."""
    if isinstance(file, (str, Path)):
        def write(tmp: str) -> None:
            with open(tmp, "w", newline="", encoding="utf-8") as fh:
                to_csv(summaries, fh)

        atomic_write(Path(file), write, overwrite=True)
        return
    writer = csv.writer(file, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in summary_table_rows(summaries):
        writer.writerow([_cell(row[key]) for key in COLUMNS])


def few_runs(summary: MetricSummary) -> bool:
    """Whether a summary rests on fewer than ``MIN_N`` values (but some): its 5 % and 95 % percentiles are
    then near its extremes and its bootstrap interval too narrow, so they are flagged, not hidden."""
    return 0 < summary.n < MIN_N


def to_json(summaries: list[MetricSummary]) -> dict:
    """JSON-able form: the metrics' units and directions, and one dict per summary (None for missing),
    each with ``few_runs`` (``few_runs``: fewer than ``min_n`` values)."""
    used = dict.fromkeys(s.metric for s in summaries)
    return {
        "metrics": {
            name: {"unit": METRICS[name].unit, "lower_is_better": METRICS[name].lower_is_better} for name in used
        },
        "min_n": MIN_N,
        "summaries": [{**row, "few_runs": few_runs(s)}
                      for row, s in zip(summary_table_rows(summaries), summaries, strict=True)],
    }


def failure_counts(rows: list[ManifestRow]) -> dict[tuple[str, int], FailureCount]:
    """Per (controller, point), in first-appearance order: failed runs, all runs and the failure reasons."""
    return {
        key: FailureCount(
            sum(not _ok(r) for r in group), len(group),
            Counter(str(r.record.reason or r.record.status) for r in group if not _ok(r)),
        )
        for key, group in _groups(rows, "point").items()
    }


def plot_distributions(rows: list[ManifestRow], out_dir: str | Path, metrics: list[str],
                       fmt: str = "png") -> list[Path]:
    """One figure per metric, ``sweep_METRIC.FMT``: a box plot per controller over all its grid points.

    The successful runs' values are jittered over the boxes, each controller in its colour and marker
    (``auvctl.analysis.plots.line_style``, told apart in greyscale); each label gives the runs shown and failed.
    """
    from auvctl.analysis.plots import FORMATS, line_style, pyplot, save

    if fmt not in FORMATS:
        raise ValueError(f"unknown figure format '{fmt}' (use one of {', '.join(FORMATS)})")
    names = _metric_names(rows, metrics)
    groups = _groups(rows, "controller")
    plt = pyplot()
    paths = []
    for name in names:
        m = METRICS[name]
        data = [_values(group, name) for group in groups.values()]
        labels = [
            f"{controller}\nn={v.size}, {sum(not _ok(r) for r in group)} failed"
            for ((controller, _), group), v in zip(groups.items(), data, strict=True)
        ]
        fig, ax = plt.subplots(figsize=(max(6.0, 1.6 * len(data) + 2.0), 5))
        ax.boxplot(data, showfliers=False, widths=0.5, medianprops={"color": "k", "lw": 1.5})
        jitter = np.random.default_rng(0)
        for i, v in enumerate(data):
            style = line_style(i, v.size)
            ax.plot(i + 1 + jitter.uniform(-0.15, 0.15, v.size), v, ls="none", marker=style["marker"], ms=4,
                    alpha=0.6, color=style["color"])
        ax.set_xticks(range(1, len(data) + 1), labels)
        direction = {True: " (lower is better)", False: " (higher is better)", None: ""}[m.lower_is_better]
        ax.set_ylabel(f"{name} [{m.unit}]")
        ax.set_title(textwrap.fill(m.definition.rstrip(".") + direction, 70), fontsize=10)
        ax.grid(alpha=0.3, axis="y")
        fig.tight_layout()
        paths.append(save(fig, Path(out_dir) / f"sweep_{name}.{fmt}"))
    return paths
