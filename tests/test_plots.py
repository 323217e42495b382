"""Figures: produced from results and from logs, non-empty, PNG and SVG."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from conftest import SCENARIOS

import auvctl
from auvctl.analysis.plots import FIGURES, plot_all
from auvctl.io.log import read_log, write_log


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    sc = auvctl.load_scenario(SCENARIOS / "paper_case2.yaml", ["duration=15"])
    out = tmp_path_factory.mktemp("logs")
    logs = [write_log(auvctl.simulate(sc.with_controller(c)), out / f"{c}.h5") for c in ("neso_backstepping", "smc")]
    return [read_log(p) for p in logs]


# Pixel size at 120 dpi of each figure, and which controllers draw a line in it (the line colours of
# matplotlib's default cycle, in the order the logs are given; only neso_backstepping has estimates).
PNG = {"trajectory": ((600, 1440), ("C0", "C1")), "tracking": ((1200, 1200), ("C0", "C1")),
       "disturbances": ((720, 1200), ("C0",)), "inputs": ((720, 1200), ("C0", "C1"))}
CYCLE = {"C0": (0x1F, 0x77, 0xB4), "C1": (0xFF, 0x7F, 0x0E)}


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
            # observed: 990-2700 pixels of a drawn line's colour, 0 of an absent one; the swatches of
            # two legends with nothing drawn give 142
            assert (n > 300) == (colour in drawn), f"{p.name}: {n} pixels of {colour}"


def test_svg_figures_overlay_every_controller(results, tmp_path):
    paths = plot_all(results, tmp_path, fmt="svg", prefix="cmp")
    for p in paths:
        text = p.read_text()
        ET.fromstring(text)  # well-formed
    trajectory = (tmp_path / "cmp_trajectory.svg").read_text()
    assert "neso_backstepping" in trajectory and "smc" in trajectory and "reference" in trajectory
    assert "d1^ (neso_backstepping)" in (tmp_path / "cmp_disturbances.svg").read_text()


def test_unknown_format(results, tmp_path):
    with pytest.raises(ValueError, match="unknown figure format"):
        plot_all(results, tmp_path, fmt="gif")


def test_matplotlib_is_not_imported_without_plotting():
    code = (
        "import sys, auvctl; from typer.testing import CliRunner; from auvctl.cli import app; "
        f"r = CliRunner().invoke(app, ['validate', r'{SCENARIOS / 'paper_case1.yaml'}']); "
        "assert r.exit_code == 0; print('matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "False", out.stderr
