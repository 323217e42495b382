"""A suite scorecard's figures (matplotlib, Agg, object API): per case the paths of every entry over the
reference (from the logs kept, the first seed's) and the cost with its interval per entry."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from auvctl.analysis.plots import TRUE_STYLE, pyplot, save


def figure_paths(case: Mapping[str, Any], logs: Mapping[str, Path]) -> Any:
    """One case's paths: the reference (grey) and each entry's ``plant/x``, ``plant/y`` from its log."""
    from auvctl.io.log import read_log

    fig, ax = pyplot().subplots(figsize=(8.8, 5.2), layout="constrained")
    reference = False
    for label, path in logs.items():
        result = read_log(path)
        if not result.time.size:
            continue
        if not reference:
            ax.plot(result["reference/xt"], result["reference/yt"], label="reference", **TRUE_STYLE)
            reference = True
        ax.plot(result["plant/x"], result["plant/y"], lw=1.2, label=f"{label} ({result.status})")
    ax.set(xlabel="x [m]", ylabel="y [m]", title=f"{case['id']}: paths, seed {case['seeds'][0]}")
    ax.set_aspect("equal", adjustable="datalim")  # true shapes; a long thin path keeps a readable height
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0))  # outside: no path hidden
    return fig


def figure_cost(case: Mapping[str, Any]) -> Any:
    """One case's cost per entry: the mean over the seeds with its bootstrap interval."""
    results = case["results"]
    labels = sorted(results, key=lambda k: (results[k]["cost"]["mean"] is None, results[k]["cost"]["mean"] or 0.0))
    fig, ax = pyplot().subplots(figsize=(6.4, 0.5 * len(labels) + 1.6), layout="constrained")
    for i, label in enumerate(labels):
        c = results[label]["cost"]
        if c["mean"] is None:
            continue
        ax.errorbar([c["mean"]], [i], xerr=[[c["mean"] - c["ci_low"]], [c["ci_high"] - c["mean"]]], fmt="o",
                    capsize=4, color="C0")
    ax.set_yticks(range(len(labels)), labels)
    ax.invert_yaxis()
    ax.set(xlabel="cost [-] (mean, 95 % bootstrap CI)", title=f"{case['id']}: cost, n = {len(case['seeds'])} seeds")
    ax.grid(True, axis="x", alpha=0.3)
    return fig


def plot_suite(card: Mapping[str, Any], logs: Mapping[tuple[str, str], Path], out_dir: Path) -> list[Path]:
    """Write every case's ``ID-paths.png`` (where logs were kept) and ``ID-cost.png`` into ``out_dir``."""
    written = []
    for case in card["cases"]:
        mine = {label: path for (case_id, label), path in logs.items() if case_id == case["id"]}
        if mine:
            written.append(save(figure_paths(case, mine), out_dir / f"{case['id']}-paths.png"))
        written.append(save(figure_cost(case), out_dir / f"{case['id']}-cost.png"))
    return written
