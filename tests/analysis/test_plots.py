"""Figures: produced from results and from logs, PNG and SVG; what each draws (panels, mathtext
labels, a style per controller, saturation limits from the log's scenario, estimation errors, the
start-up zoom, the start marker, a legend off the axes)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import auvctl
from auvctl.analysis.plots import (
    FIGURES,
    figure_disturbances,
    figure_inputs,
    figure_trajectory,
    model_is_plant,
    observer_target,
    plot_all,
    pyplot,
)
from auvctl.io.log import read_log, write_log
from tests.paths import ROOT, SCENARIOS

CONTROLLERS = ("neso_backstepping", "smc")
DURATION = 30.0  # [s] longer than the default start-up zoom (20 s)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", [f"duration={DURATION:g}"])
    out = tmp_path_factory.mktemp("logs")
    logs = [write_log(auvctl.simulate(sc.with_controller(c)), out / f"{c}.h5") for c in CONTROLLERS]
    return [read_log(p) for p in logs]


@pytest.fixture
def close_figures():
    """Close every figure a test built (pyplot keeps them otherwise)."""
    yield
    pyplot().close("all")


def with_scenario(result, *overrides: str, file: str = "paper_case2.yaml"):
    """``result`` as if its log stored another scenario (the signals unchanged)."""
    sc = auvctl.load_scenario(SCENARIOS / file, [f"duration={DURATION:g}", *overrides])
    return dataclasses.replace(result, scenario_yaml=sc.to_yaml())


# Pixel size at 120 dpi of each figure, and which controllers draw a line in it (the line colours of
# matplotlib's default cycle, in the order the logs are given; only neso_backstepping has estimates).
PNG = {"trajectory": ((780, 1440), ("C0", "C1")), "tracking": ((1200, 1440), ("C0", "C1")),
       "disturbances": ((780, 1680), ("C0",)), "inputs": ((1200, 1440), ("C0", "C1"))}
CYCLE = {"C0": (0x1F, 0x77, 0xB4), "C1": (0xFF, 0x7F, 0x0E)}
# Axes in each figure, with and without the start-up zoom (a column, or the trajectory's second error panel).
PANELS = {"trajectory": (3, 2), "tracking": (8, 4), "disturbances": (6, 4), "inputs": (8, 4)}


def test_png_figures_from_logs(results, tmp_path):
    import matplotlib.image

    paths = plot_all(results, tmp_path)
    assert [p.name for p in paths] == [f"paper_case2_{n}.png" for n in FIGURES]
    for name, p in zip(FIGURES, paths, strict=True):
        assert p.read_bytes().startswith(b"\x89PNG"), p
        img = matplotlib.image.imread(p)[..., :3]
        size, drawn = PNG[name]
        assert img.shape[:2] == size, p
        for colour, rgb in CYCLE.items():
            n = int(np.sum(np.all(np.abs(img - np.array(rgb) / 255) < 0.02, axis=-1)))
            # observed: 3500-11800 pixels of a drawn line's colour, 0 of an absent one
            assert (n > 1000) == (colour in drawn), f"{p.name}: {n} pixels of {colour}"


def test_svg_figures_overlay_every_controller(results, tmp_path):
    paths = plot_all(results, tmp_path, fmt="svg", prefix="cmp")
    for p in paths:
        ET.fromstring(p.read_text())  # well-formed
    trajectory = (tmp_path / "cmp_trajectory.svg").read_text()
    assert all(name in trajectory for name in (*CONTROLLERS, "reference", "start"))
    assert r"$|d_1 - \hat d_1|$ [N]" in (tmp_path / "cmp_disturbances.svg").read_text()


def test_unknown_format(results, tmp_path):
    with pytest.raises(ValueError, match="unknown figure format"):
        plot_all(results, tmp_path, fmt="gif")


@pytest.mark.parametrize("name", FIGURES)
def test_panels_labels_styles_and_legend(results, name, close_figures):
    zoomed, plain = FIGURES[name](results), FIGURES[name](results, transient=2 * DURATION)
    assert (len(zoomed.axes), len(plain.axes)) == PANELS[name]
    for fig in (zoomed, plain):
        labels = [label for ax in fig.axes for label in (ax.get_xlabel(), ax.get_ylabel()) if label]
        assert labels and all("$" in label for label in labels), labels  # mathtext, not "sqrt(xe^2 ...)"
        # one legend, for the whole figure, outside every axes (it covers no curve)
        assert all(ax.get_legend() is None for ax in fig.axes) and len(fig.legends) == 1
        fig.canvas.draw()
        legend = fig.legends[0].get_window_extent()
        assert not any(legend.overlaps(ax.get_window_extent()) for ax in fig.axes)
        # each controller its own colour, dash pattern and marker (told apart in greyscale too)
        styles: dict[str, set] = {}
        for ax in fig.axes:
            for line in ax.get_lines():
                if line.get_label() in CONTROLLERS:
                    styles.setdefault(line.get_label(), set()).add(
                        (line.get_color(), line.get_linestyle(), line.get_marker()))
        assert all(len(s) == 1 for s in styles.values()), styles
        drawn = [next(iter(s)) for s in styles.values()]
        expected = 1 if name == "disturbances" else len(CONTROLLERS)  # only the NESO estimates d
        assert len(styles) == expected and all(len({d[k] for d in drawn}) == expected for k in range(3)), drawn
    assert zoomed.axes[-1].get_xlim() == (0.0, 20.0)
    assert all(line.get_xdata().max() <= 20.0 for line in zoomed.axes[-1].get_lines() if len(line.get_xdata()) > 2)


def _limits(ax) -> list[float]:
    """The y values of the horizontal lines across the whole axes (``axhline``)."""
    return sorted(float(line.get_ydata()[0]) for line in ax.get_lines()
                  if tuple(line.get_xdata()) == (0, 1) and line.get_ydata()[0] == line.get_ydata()[1])


def test_inputs_draw_the_saturation_limits_of_the_logged_scenario(results, close_figures):
    fig = figure_inputs(results)
    tau1, tau2 = fig.axes[0], fig.axes[2]  # rows of (full, zoom): sat(tau1), sat(tau2), T, tau_r
    assert r"\tau_1" in tau1.get_ylabel() and r"\tau_2" in tau2.get_ylabel()
    assert _limits(tau1) == [-10.0, 10.0] and _limits(tau2) == [-2.0, 2.0]  # Table 3: |tau1| <= 10, |tau2| <= 2
    assert _limits(fig.axes[1]) == [-10.0, 10.0] and _limits(fig.axes[4]) == []  # the zoom too; T has none
    # the limits are the log's scenario's, not defaults: another actuator section moves them
    moved = [with_scenario(r, "actuator.tau1_max=7.5", "actuator.tau2_max=1.25") for r in results]
    fig = figure_inputs(moved)
    assert _limits(fig.axes[0]) == [-7.5, 7.5] and _limits(fig.axes[2]) == [-1.25, 1.25]
    # runs with different limits draw each
    fig = figure_inputs([results[0], moved[1]])
    assert _limits(fig.axes[0]) == [-10.0, -7.5, 7.5, 10.0]
    # the commands drawn are the applied (saturated) ones, within the limits
    neso = next(line for line in tau1.get_lines() if line.get_label() == "neso_backstepping")
    assert np.array_equal(neso.get_ydata(), results[0]["inputs/tau1_applied"])
    assert np.abs(neso.get_ydata()).max() <= 10.0


def test_estimation_errors_beside_the_disturbances(results, close_figures):
    neso, smc = results
    fig = figure_disturbances(results)
    estimates, errors = fig.axes[0], fig.axes[1]
    assert errors.get_yscale() == "log" and errors.get_ylabel() == r"$|d_1 - \hat d_1|$ [N]"
    (line,) = [ln for ln in errors.get_lines() if ln.get_label() == "neso_backstepping"]
    assert np.array_equal(line.get_ydata(), np.abs(neso["disturbance/d1"] - neso["controller/d1_hat"]))
    assert np.array_equal(estimates.get_lines()[0].get_ydata(), neso["disturbance/d1"])  # the true d1, first
    # a controller without an observer: the error panels say so
    fig = figure_disturbances([smc])
    assert not fig.axes[1].get_lines() and fig.axes[1].texts[0].get_text() == "no controller estimates it"


def test_observer_target_is_the_lumped_disturbance_unless_the_model_is_the_plant(results):
    neso = results[0]
    target, label = observer_target(neso, 1)
    assert target is neso["disturbance/d1"] and label == "disturbance $d_i$"
    remus = with_scenario(neso, file="remus_case1.yaml")
    mismatched = with_scenario(neso, "plant.mismatch.mass=0.2")
    other_model = with_scenario(neso, "model.M1=0.3")
    for r in (remus, mismatched, other_model):
        target, label = observer_target(r, 2)
        assert target is r["disturbance/d2_lumped"] and "lumped" in label
    assert not model_is_plant(auvctl.load_scenario(SCENARIOS / "remus_case1.yaml"))
    assert model_is_plant(auvctl.load_scenario(SCENARIOS / "paper_case1.yaml"))


def test_trajectory_marks_the_start(results, close_figures):
    ax_xy = figure_trajectory(results).axes[0]
    (start,) = [line for line in ax_xy.get_lines() if line.get_label() == "start"]
    assert list(start.get_xdata()) == [r["plant/x"][0] for r in results]
    assert list(start.get_ydata()) == [r["plant/y"][0] for r in results]
    assert ax_xy.get_aspect() == 1.0  # equal axes: the path's true shape


def test_matplotlib_is_not_imported_without_plotting():
    code = (
        "import sys, auvctl; from tests.conftest import invoke_cli; "
        f"r = invoke_cli('validate', r'{SCENARIOS / 'paper_case1.yaml'}'); "
        "assert r.returncode == 0; print('matplotlib' in sys.modules)"
    )  # the shared runner, imported from the repository's root (its tests package)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.stdout.strip() == "False", out.stderr
