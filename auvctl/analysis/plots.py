"""Figures from results or logs: the counterparts of the paper's Figures 3-8, controllers overlaid.

matplotlib is imported here only, on the Agg backend, so nothing else pays for it. Each function
takes a list of results (one per controller) and writes one figure; ``plot_all`` writes them all.
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

from auvctl.result import SimulationResult

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FORMATS = ("png", "svg")


def pyplot() -> ModuleType:
    """``matplotlib.pyplot`` on the Agg backend (files only, no display), imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _label(r: SimulationResult) -> str:
    return str(r.controller.get("name", "run"))


def save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` (its folder created) at 120 dpi and close it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    pyplot().close(fig)
    return path


def plot_trajectory(results: list[SimulationResult], path: Path) -> Path:
    """Paths in the plane against the reference, and the position error over time (Figs. 3, 7)."""
    plt = pyplot()
    fig, (ax_xy, ax_e) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [1.1, 1]})
    ref = results[0]
    ax_xy.plot(ref["reference/xt"], ref["reference/yt"], "k--", lw=1.2, label="reference")
    for r in results:
        ax_xy.plot(r["plant/x"], r["plant/y"], lw=1.2, label=_label(r))
        ax_e.plot(r.time, r["errors/pos_err"], lw=1.2, label=_label(r))
    ax_xy.set(xlabel="x [m]", ylabel="y [m]", title=f"{ref.scenario_name}: trajectory")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_e.set(xlabel="t [s]", ylabel="position error [m]", title="sqrt(xe^2 + ye^2)")
    for ax in (ax_xy, ax_e):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    return save(fig, path)


def plot_tracking(results: list[SimulationResult], path: Path) -> Path:
    """gamma_e, u_e, v and r over time (Figs. 4, 8)."""
    plt = pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    for key, label, ax in zip(
        ("guidance/gamma_e", "guidance/u_e", "plant/v", "plant/r"),
        ("gamma_e [rad]", "u_e [m/s]", "v [m/s]", "r [rad/s]"),
        axes,
        strict=True,
    ):
        for r in results:
            ax.plot(r.time, r[key], lw=1.0, label=_label(r))
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"{results[0].scenario_name}: tracking errors and velocities")
    axes[0].legend()
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return save(fig, path)


def plot_disturbances(results: list[SimulationResult], path: Path) -> Path:
    """True disturbances d1, d2 and each observer's estimates (Fig. 5)."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    ref = results[0]
    for i, (ax, unit) in enumerate(zip(axes, ("N", "N m"), strict=True), start=1):
        ax.plot(ref.time, ref[f"disturbance/d{i}"], "k", lw=1.5, label=f"d{i}")
        for r in results:
            if f"d{i}_hat" in r.signals.get("controller", {}):
                ax.plot(r.time, r[f"controller/d{i}_hat"], "--", lw=1.0, label=f"d{i}^ ({_label(r)})")
        ax.set_ylabel(f"d{i} [{unit}]")
        ax.grid(alpha=0.3)
        ax.legend()
    axes[0].set_title(f"{ref.scenario_name}: disturbances and estimates")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return save(fig, path)


def plot_inputs(results: list[SimulationResult], path: Path) -> Path:
    """Surge force T and yaw moment tau_r (Fig. 6)."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for key, label, ax in zip(("plant/T", "plant/tau_r"), ("T [N]", "tau_r [N m]"), axes, strict=True):
        for r in results:
            ax.plot(r.time, r[key], lw=1.0, label=_label(r))
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"{results[0].scenario_name}: control inputs")
    axes[0].legend()
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return save(fig, path)


# Every signal the figures draw of each result (the observers' estimates only where they exist).
FIGURE_SIGNALS = ("reference/xt", "reference/yt", "plant/x", "plant/y", "errors/pos_err", "guidance/gamma_e",
                  "guidance/u_e", "plant/v", "plant/r", "disturbance/d1", "disturbance/d2", "plant/T", "plant/tau_r")

FIGURES = {
    "trajectory": plot_trajectory,
    "tracking": plot_tracking,
    "disturbances": plot_disturbances,
    "inputs": plot_inputs,
}


def plot_all(
    results: list[SimulationResult], out_dir: str | Path, fmt: str = "png", prefix: str | None = None,
) -> list[Path]:
    """Write every figure of ``FIGURES`` for ``results`` into ``out_dir`` as PREFIX_FIGURE.FMT."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown figure format '{fmt}' (use one of {', '.join(FORMATS)})")
    results = [r for r in results if len(r.time) > 0]
    if not results:
        return []
    prefix = prefix or results[0].scenario_name
    out_dir = Path(out_dir)
    return [fn(results, out_dir / f"{prefix}_{name}.{fmt}") for name, fn in FIGURES.items()]

