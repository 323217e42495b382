"""Figures from results or logs: the counterparts of the paper's Figures 3-8, controllers overlaid.

matplotlib is imported here only, on the Agg backend, so nothing else pays for it. Each ``figure_*``
builder takes a list of results (one per controller) and returns a Figure; ``plot_all`` saves them all.
Controllers differ by colour, dash pattern and marker (readable in greyscale); true values (the
reference path, the disturbances) are a wide grey band under them; labels are mathtext; the time
plots repeat their last column over the start-up transient; one legend sits below the axes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from auvctl.analysis.metrics import DEFAULT_TRANSIENT
from auvctl.config.reading import parse_scenario
from auvctl.config.scenario import Scenario
from auvctl.core.errors import AuvctlError
from auvctl.result import HistoryRow, SimulationResult
from auvctl.vehicles.paper import PAPER

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

FORMATS = ("png", "svg")
LINE_STYLES = ("-", "--", "-.", ":")
MARKERS = ("o", "s", "^", "D", "v", "P")
MARKS_PER_LINE = 12  # markers along each controller's line, so that overlapping lines stay apart
TRUE_STYLE: dict[str, Any] = {"color": "0.65", "lw": 3.5, "solid_capstyle": "butt", "zorder": 1}
LIMIT_STYLE: dict[str, Any] = {"color": "k", "lw": 1.0, "ls": (0, (8, 4)), "zorder": 1.5}
ZOOM_WIDTH = 0.4  # width of the start-up column relative to a full one
LOG_AXIS_DECADES = 1.0  # a tune's objectives spanning this many decades or more are drawn on a log axis
LABELLED_MINOR_DECADES = 2.0  # ... whose 2x and 5x ticks are labelled too where they span fewer


def pyplot() -> ModuleType:
    """``matplotlib.pyplot`` on the Agg backend (files only, no display), imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` (its folder created) at 120 dpi, atomically (only a regular file is
    replaced: ``auvctl.io.atomic``), and close it; the format is the file's suffix."""
    from auvctl.io.atomic import atomic_write, make_folder

    try:
        make_folder(path.parent)
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, format=path.suffix.lstrip(".")), overwrite=True)
    finally:
        pyplot().close(fig)
    return path


def figure_paths(out_dir: str | Path, prefix: str, fmt: str) -> list[Path]:
    """Where ``plot_all`` writes its figures: ``out_dir/PREFIX_FIGURE.FMT`` for each of ``FIGURES``."""
    return [Path(out_dir) / f"{prefix}_{name}.{fmt}" for name in FIGURES]


def line_style(i: int, n_samples: int) -> dict[str, Any]:
    """matplotlib keywords of the ``i``-th controller's line over ``n_samples`` points: its colour,
    dash pattern and marker, the markers staggered between controllers so that they do not coincide."""
    step = max(1, n_samples // MARKS_PER_LINE)
    return {"color": f"C{i % 10}", "ls": LINE_STYLES[i % len(LINE_STYLES)], "marker": MARKERS[i % len(MARKERS)],
            "markevery": ((i * step // len(LINE_STYLES)) % step, step), "ms": 5, "lw": 1.3, "zorder": 2}


def scenario_of(result: SimulationResult) -> Scenario:
    """The resolved scenario a result (or log) stores, validated without importing any plugin."""
    return parse_scenario(result.scenario_yaml, f"{result.scenario_name} (the run's scenario)", import_plugins=False)


def model_is_plant(scenario: Scenario) -> bool:
    """True when the controller's nominal model (eq. 2) is exactly the plant: the paper's vehicle,
    without mismatch, with no other model given. Then the lumped disturbances are the true ones."""
    return (scenario.plant.vehicle == PAPER.name and scenario.plant.mismatch.none
            and scenario.model in (None, scenario.vehicle))


def observer_target(result: SimulationResult, i: int) -> tuple[np.ndarray, str]:
    """What an observer's estimate of d_i should follow, and its label: d_i itself when the model is
    the plant, otherwise the lumped disturbance that the model needs to explain the plant's motion
    (``auvctl.physics.lumped.lumped_disturbance``)."""
    if model_is_plant(scenario_of(result)):
        return result[f"disturbance/d{i}"], "disturbance $d_i$"
    return result[f"disturbance/d{i}_lumped"], "lumped disturbance $d_i$ (eq. 2)"


@dataclass(frozen=True)
class Curve:
    """One line of a panel: samples ``y`` at times ``t`` [s]; ``index`` is the controller's position
    (its style), None for a true value (drawn as the grey band)."""

    t: np.ndarray
    y: np.ndarray
    label: str
    index: int | None


@dataclass(frozen=True)
class Panel:
    """One time plot: its curves, its y label and symmetric limits +-L drawn as horizontal lines."""

    ylabel: str
    curves: list[Curve]
    limits: tuple[float, ...] = ()
    limit_label: str = ""
    empty: str = ""  # said in the panel when it has no curves
    log: bool = False  # a logarithmic y axis (magnitudes that converge over decades)


def draw(ax: Axes, panel: Panel, until: float | None = None) -> None:
    """Draw ``panel`` on ``ax``, only t <= ``until`` where given (the start-up zoom)."""
    for c in panel.curves:
        keep = slice(None) if until is None else c.t <= until
        t, y = c.t[keep], c.y[keep]
        style = TRUE_STYLE if c.index is None else line_style(c.index, len(t))
        ax.plot(t, y, label=c.label, **style)
    for k, limit in enumerate(panel.limits):
        label = panel.limit_label if k == 0 else None
        ax.axhline(limit, label=label, **LIMIT_STYLE)
        ax.axhline(-limit, **LIMIT_STYLE)
    if not panel.curves:
        ax.text(0.5, 0.5, panel.empty, transform=ax.transAxes, ha="center", va="center", color="0.4")
    if panel.log:
        ax.set_yscale("log", nonpositive="mask")
    if until is not None:
        ax.set_xlim(0.0, until)
    ax.set_ylabel(panel.ylabel)
    ax.grid(alpha=0.3)


def zoomed(results: list[SimulationResult], transient: float) -> bool:
    """True when a start-up zoom over [0, transient] shows less than the whole run."""
    return 0.0 < transient < max(float(r.time[-1]) for r in results)


def figure_legend(fig: Figure) -> None:
    """One legend for the whole figure, below the axes: every label drawn, once, in drawing order."""
    entries: dict[str, Any] = {}
    for ax in fig.axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
    fig.legend(list(entries.values()), list(entries), loc="outside lower center", ncols=min(len(entries), 6),
               frameon=False)


def rows_figure(title: str, rows: list[list[Panel]], transient: float | None, width: float, height: float) -> Figure:
    """A figure of time plots, one row per signal, with the last column repeated over [0, transient]
    (None: no zoom)."""
    plt = pyplot()
    n_full = len(rows[0])
    ratios = [1.0] * n_full + ([ZOOM_WIDTH] if transient is not None else [])
    fig, axes = plt.subplots(len(rows), len(ratios), figsize=(width, height), sharex="col", squeeze=False,
                             layout="constrained", gridspec_kw={"width_ratios": ratios})
    for row, ax_row in zip(rows, axes, strict=True):
        for panel, ax in zip(row, ax_row[:n_full], strict=True):
            draw(ax, panel)
        if transient is not None:
            draw(ax_row[-1], row[-1], until=transient)
            ax_row[-1].set_ylabel("")
    if transient is not None:
        axes[0, -1].set_title(f"start-up: $0 \\leq t \\leq {transient:g}$ s", fontsize=10)
    for ax in axes[-1]:
        ax.set_xlabel("$t$ [s]")
    fig.suptitle(title)
    figure_legend(fig)
    return fig


def _label(r: SimulationResult) -> str:
    return str(r.controller.get("name", "run"))


def _unit(r: SimulationResult, key: str) -> str:
    group, _, name = key.partition("/")
    return r.units.get(group, {}).get(name, "?")


def _signal_panel(results: list[SimulationResult], key: str, symbol: str, **extra: Any) -> Panel:
    """Every result's ``key`` over time, labelled ``symbol [unit]``."""
    curves = [Curve(r.time, r[key], _label(r), i) for i, r in enumerate(results)]
    return Panel(f"{symbol} [{_unit(results[0], key)}]", curves, **extra)


def figure_trajectory(results: list[SimulationResult], transient: float = DEFAULT_TRANSIENT) -> Figure:
    """Paths in the plane against the reference, with the start marked, and the position error over
    time with its start-up (Figs. 3, 7)."""
    plt = pyplot()
    zoom = zoomed(results, transient)
    mosaic = [["xy", "err"], ["xy", "zoom"]] if zoom else [["xy", "err"]]
    fig, axd = plt.subplot_mosaic(mosaic, figsize=(12, 6.5), layout="constrained", width_ratios=[1.15, 1])
    ref = results[0]
    ax = axd["xy"]
    ax.plot(ref["reference/xt"], ref["reference/yt"], label="reference", **TRUE_STYLE)
    for i, r in enumerate(results):
        ax.plot(r["plant/x"], r["plant/y"], label=_label(r), **line_style(i, len(r.time)))
    starts = np.array([(r["plant/x"][0], r["plant/y"][0]) for r in results])
    ax.plot(starts[:, 0], starts[:, 1], ls="none", marker="o", ms=10, mfc="none", mec="k", mew=1.8, zorder=5,
            label="start")
    draw_current(ax, ref)
    ax.set(xlabel="$x$ [m]", ylabel="$y$ [m]")
    ax.set_title("path in the plane", fontsize=10)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    err = _signal_panel(results, "errors/pos_err", r"$\sqrt{x_e^2+y_e^2}$")
    draw(axd["err"], err)
    axd["err"].set_title("position error", fontsize=10)
    if zoom:
        draw(axd["zoom"], err, until=transient)
        axd["zoom"].set_title(f"start-up: $0 \\leq t \\leq {transient:g}$ s", fontsize=10)
    (axd["zoom"] if zoom else axd["err"]).set_xlabel("$t$ [s]")
    fig.suptitle(f"{ref.scenario_name}: trajectory")
    figure_legend(fig)
    return fig


def figure_tracking(results: list[SimulationResult], transient: float = DEFAULT_TRANSIENT) -> Figure:
    """Course error gamma_e, surge error u_e, sway v and yaw rate r over time (Figs. 4, 8)."""
    rows = [[_signal_panel(results, key, symbol)] for key, symbol in (
        ("guidance/gamma_e", r"$\gamma_e$"), ("guidance/u_e", "$u_e$"), ("plant/v", "$v$"), ("plant/r", "$r$"))]
    return rows_figure(f"{results[0].scenario_name}: tracking errors and velocities", rows,
                       transient if zoomed(results, transient) else None, 12, 10)


def figure_disturbances(results: list[SimulationResult], transient: float = DEFAULT_TRANSIENT) -> Figure:
    """The disturbances d1, d2 with each observer's estimates, beside the estimation errors (Fig. 5).

    Each estimate is compared with what it should follow (``observer_target``): d_i, or the lumped
    disturbance where the controller's model is not the plant.
    """
    rows = []
    for i in (1, 2):
        unit = _unit(results[0], f"disturbance/d{i}")
        target, target_label = observer_target(results[0], i)
        estimates, errors = [Curve(results[0].time, target, target_label, None)], []
        for k, r in enumerate(results):
            if f"d{i}_hat" in r.signals.get("controller", {}):
                d_hat = r[f"controller/d{i}_hat"]
                estimates.append(Curve(r.time, d_hat, _label(r), k))
                errors.append(Curve(r.time, np.abs(observer_target(r, i)[0] - d_hat), _label(r), k))
        rows.append([Panel(f"$d_{i}$, $\\hat d_{i}$ [{unit}]", estimates),
                     Panel(f"$|d_{i} - \\hat d_{i}|$ [{unit}]", errors, empty="no controller estimates it", log=True)])
    fig = rows_figure(f"{results[0].scenario_name}: disturbances, estimates and estimation errors", rows,
                      transient if zoomed(results, transient) else None, 14, 6.5)
    fig.axes[0].set_title("true and estimated", fontsize=10)
    fig.axes[1].set_title("estimation error", fontsize=10)
    return fig


def figure_inputs(results: list[SimulationResult], transient: float = DEFAULT_TRANSIENT) -> Figure:
    """The applied commands sat(tau1), sat(tau2) (eq. 19) against their limits, and the actuator
    outputs T and tau_r (eq. 29) (Fig. 6)."""
    actuators = [scenario_of(r).actuator for r in results]
    tau1_max = tuple(dict.fromkeys(a.tau1_max for a in actuators))
    tau2_max = tuple(dict.fromkeys(a.tau2_max for a in actuators))
    rows = [
        [_signal_panel(results, "inputs/tau1_applied", r"sat$(\tau_1)$", limits=tau1_max,
                       limit_label=r"limits $\pm\tau_{i,\max}$")],
        [_signal_panel(results, "inputs/tau2_applied", r"sat$(\tau_2)$", limits=tau2_max,
                       limit_label=r"limits $\pm\tau_{i,\max}$")],
        [_signal_panel(results, "plant/T", "$T$")],
        [_signal_panel(results, "plant/tau_r", r"$\tau_r$")],
    ]
    return rows_figure(f"{results[0].scenario_name}: commands and control inputs", rows,
                       transient if zoomed(results, transient) else None, 12, 10)


# Every signal the figures draw of each result (the observers' estimates only where they exist).
FIGURE_SIGNALS = ("reference/xt", "reference/yt", "plant/x", "plant/y", "errors/pos_err", "guidance/gamma_e",
                  "guidance/u_e", "plant/v", "plant/r", "disturbance/d1", "disturbance/d2", "disturbance/d1_lumped",
                  "disturbance/d2_lumped", "inputs/tau1_applied", "inputs/tau2_applied", "plant/T", "plant/tau_r")

FIGURES = {
    "trajectory": figure_trajectory,
    "tracking": figure_tracking,
    "disturbances": figure_disturbances,
    "inputs": figure_inputs,
}


def plot_all(
    results: list[SimulationResult], out_dir: str | Path, fmt: str = "png", prefix: str | None = None,
    transient: float = DEFAULT_TRANSIENT,
) -> list[Path]:
    """Write every figure of ``FIGURES`` for ``results`` into ``out_dir`` as PREFIX_FIGURE.FMT, the
    time plots zoomed on [0, ``transient``] [s] as well."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown figure format '{fmt}' (use one of {', '.join(FORMATS)})")
    results = [r for r in results if len(r.time) > 0]
    if not results:
        return []
    paths = figure_paths(out_dir, prefix or results[0].scenario_name, fmt)
    return [save(build(results, transient), path) for path, build in zip(paths, FIGURES.values(), strict=True)]


CURRENT_ARROWS = 12  # arrows of the current along a path
CURRENT_STYLE: dict[str, Any] = {"color": "tab:cyan", "alpha": 0.9, "width": 0.004, "zorder": 4}


def draw_current(ax: Axes, result: SimulationResult) -> bool:
    """The ocean current as arrows along ``result``'s path (``CURRENT_ARROWS`` of them, evenly in time,
    scaled by the largest speed), labelled with that speed; nothing when the run had no current (or
    logged none). Returns whether it drew."""
    env = result.signals.get("environment", {})
    if "current_x" not in env or "current_y" not in env or len(result.time) == 0:
        return False
    vx, vy = env["current_x"], env["current_y"]
    speed = np.hypot(vx, vy)
    top = float(np.max(speed, initial=0.0)) if np.all(np.isfinite(speed)) else 0.0
    if top == 0.0:
        return False
    at = np.unique(np.linspace(0, len(result.time) - 1, CURRENT_ARROWS).astype(int))
    ax.quiver(result["plant/x"][at], result["plant/y"][at], vx[at], vy[at], angles="xy", pivot="tail",
              label=f"current (max {top:.3g} {_unit(result, 'environment/current_x')})", **CURRENT_STYLE)
    return True


def figure_path(results: list[SimulationResult], labels: list[str] | None = None) -> Figure:
    """Paths in the plane (one per result, labelled ``labels`` or by controller) over the first
    result's reference, the start marked and the current's arrows where there is a current."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 7), layout="constrained")
    names = labels or [_label(r) for r in results]
    ref = results[0]
    ax.plot(ref["reference/xt"], ref["reference/yt"], label="reference", **TRUE_STYLE)
    for i, (r, name) in enumerate(zip(results, names, strict=True)):
        ax.plot(r["plant/x"], r["plant/y"], label=name, **line_style(i, len(r.time)))
        ax.plot(r["plant/x"][:1], r["plant/y"][:1], ls="none", marker="o", ms=10, mfc="none", mec="k", mew=1.8,
                zorder=5, label="start")
    draw_current(ax, ref)
    ax.set(xlabel="$x$ [m]", ylabel="$y$ [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    fig.suptitle(f"{ref.scenario_name}: path in the plane")
    figure_legend(fig)
    return fig


def figure_signals(results: list[SimulationResult], keys: list[str], labels: list[str] | None = None) -> Figure:
    """Any signals ('group/name') over time, one panel each labelled with its unit, every result
    overlaid (labelled ``labels`` or by controller). An unknown name is an ``UnknownSignalError`` (with
    the closest one) before anything is drawn."""
    names = labels or [_label(r) for r in results]
    for r in results:
        for key in keys:
            r[key]  # raises with a did-you-mean
    rows = [[Panel(f"{key} [{_unit(results[0], key)}]",
                   [Curve(r.time, r[key], name, i) for i, (r, name) in enumerate(zip(results, names, strict=True))])]
            for key in keys]
    return rows_figure(f"{results[0].scenario_name}: {', '.join(keys)}", rows, None, 11, 1.0 + 2.2 * len(keys))


def plot_logs(results: list[SimulationResult], keys: list[str], path: Path, labels: list[str] | None = None) -> Path:
    """``auvctl plot``: the signals ``keys`` over time (``figure_signals``), or the path view
    (``figure_path``) when none are named, saved to ``path`` (its format its suffix: ``FORMATS``)."""
    fmt = path.suffix.lstrip(".")
    if fmt not in FORMATS:
        raise AuvctlError(f"{path}: a figure is .{' or .'.join(FORMATS)}, not '{path.suffix or 'no suffix'}'")
    kept = [(r, name) for r, name in zip(results, labels or [_label(r) for r in results], strict=True) if len(r.time)]
    if not kept:
        raise AuvctlError("no samples to plot: every run failed before its first sample")
    shown, names = [r for r, _ in kept], [name for _, name in kept]
    fig = figure_signals(shown, keys, names) if keys else figure_path(shown, names)
    return save(fig, path)


def objective_label(objective: str) -> str:
    """The y label of an objective: a metric with its unit (``pos_err_rms [m]``), or the expression with the
    unit of each metric it names (``... (effort_T [N^2 s], pos_err_rms_after [m])``)."""
    import re

    from auvctl.analysis.metrics import METRICS

    text = objective.strip()
    if text in METRICS:
        return f"{text} [{METRICS[text].unit}]"
    named = sorted({name for name in re.findall(r"[A-Za-z_]\w*", text) if name in METRICS})
    units = ", ".join(f"{name} [{METRICS[name].unit}]" for name in named)
    return f"{text}\n({units})" if units else text


def figure_convergence(history_rows: Sequence[HistoryRow], objective: str = "objective") -> Figure:
    """Each evaluation's objective (penalised ones marked) and the best so far against its index. Objectives
    > 0 spanning a decade or more are on a log axis labelled in plain numbers (``0.05``, not ``5x10^-2``) at
    decades, and at 2 and 5 times them too where it spans under two; else a linear axis without an offset.
    Evaluations are whole numbers."""
    from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

    plt = pyplot()
    index = np.array([row.index for row in history_rows], dtype=int)
    values = np.array([row.objective for row in history_rows], dtype=float)
    penalised = np.array([row.penalised for row in history_rows], dtype=bool)
    fig, ax = plt.subplots(figsize=(9, 5))
    ax.plot(index[~penalised], values[~penalised], "o", ms=4, alpha=0.6, label="evaluation")
    if penalised.any():
        ax.plot(index[penalised], values[penalised], "x", color="tab:red", ms=5, label="penalised")
    ax.step(index, np.minimum.accumulate(values), where="post", color="k", lw=1.5, label="best so far")
    decades = float(np.log10(values.max() / values.min())) if values.size and (values > 0).all() else 0.0
    if decades >= LOG_AXIS_DECADES:
        ax.set_yscale("log")
        plain = FuncFormatter(lambda v, _: f"{v:.6g}")
        ax.yaxis.set_major_locator(LogLocator(base=10))
        ax.yaxis.set_major_formatter(plain)
        ax.yaxis.set_minor_locator(LogLocator(base=10, subs=(2.0, 5.0)))
        ax.yaxis.set_minor_formatter(plain if decades < LABELLED_MINOR_DECADES else NullFormatter())
    else:
        ax.ticklabel_format(axis="y", style="plain", useOffset=False)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set(xlabel="evaluation (parameter set)", ylabel=objective_label(objective), title="tuning convergence")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return fig


def plot_convergence(history_rows: Sequence[HistoryRow], path: str | Path, objective: str = "objective") -> Path:
    """Save ``figure_convergence`` of a tune's history to ``path`` (png or svg by its suffix)."""
    return save(figure_convergence(history_rows, objective), Path(path))
