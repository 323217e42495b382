"""Figures: produced from results and from logs, non-empty, PNG and SVG."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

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


def test_png_figures_from_logs(results, tmp_path):
    paths = plot_all(results, tmp_path)
    assert [p.name for p in paths] == [f"paper_case2_{n}.png" for n in FIGURES]
    for p in paths:
        data = p.read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) > 20_000, p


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
