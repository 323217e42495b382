"""``auvctl plot`` and the shared figure options (issue 25 item 2): any signal of any logs with its unit,
the path view with the reference and the current's arrows, ``run --plots``, ``report TUNE --plots``."""

from __future__ import annotations

import json
import struct

import pytest

from auvctl.analysis.plots import figure_path, figure_signals, plot_logs, pyplot
from auvctl.core.errors import AuvctlError
from auvctl.io.log import write_log
from tests.conftest import invoke_cli as invoke
from tests.conftest import run_cached
from tests.paths import SCENARIOS


def png_size(path) -> tuple[int, int]:
    """Width and height from a PNG's IHDR chunk."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("logs")
    still = run_cached("paper_case1", "duration=5")
    current = run_cached("remus_current_los", "duration=20")
    return write_log(still, folder / "still.h5"), write_log(current, folder / "current.h5"), still, current


def quivers(fig) -> int:
    return sum(type(c).__name__ == "Quiver" for ax in fig.axes for c in ax.collections)


def test_path_view_draws_the_current_only_where_there_is_one(logs):
    _, _, still, current = logs
    fig = figure_path([current])
    assert quivers(fig) == 1
    assert any(t.get_text().startswith("current (max 0.2 m/s)") for t in fig.legends[0].get_texts())
    pyplot().close(fig)
    fig = figure_path([still])
    assert quivers(fig) == 0 and "reference" in [t.get_text() for t in fig.legends[0].get_texts()]
    pyplot().close(fig)


def test_signals_figure_has_one_panel_per_signal_with_its_unit(logs):
    _, _, still, _ = logs
    fig = figure_signals([still, still], ["errors/pos_err", "inputs/tau1_applied"], ["a", "b"])
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["errors/pos_err [m]", f"inputs/tau1_applied [{still.units['inputs']['tau1_applied']}]"]
    assert all(len(ax.lines) == 2 for ax in fig.axes)
    pyplot().close(fig)


def test_plot_refuses_an_unknown_format(logs, tmp_path):
    with pytest.raises(AuvctlError, match=r"a figure is \.png or \.svg"):
        plot_logs([logs[2]], [], tmp_path / "x.pdf")


def test_plot_command_writes_a_png_and_an_svg(logs, tmp_path):
    still, current, *_ = logs
    r = invoke("plot", str(still), str(current), "--out", str(tmp_path / "paths.png"))
    assert r.returncode == 0, r.stderr
    width, height = png_size(tmp_path / "paths.png")
    assert width > 500 and height > 500
    r = invoke("plot", str(still), "--signal", "errors/pos_err", "--svg")
    assert r.returncode == 0, r.stderr
    svg = still.with_suffix(".svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "<path" in svg and "pos_err" in svg


def test_plot_unknown_signal_is_a_usage_error_with_a_hint(logs, tmp_path):
    r = invoke("plot", str(logs[0]), "--signal", "pos_err", "--out", str(tmp_path / "x.png"))
    assert r.returncode == 2
    assert "unknown signal 'pos_err'; did you mean 'errors/pos_err'?" in r.stderr
    assert not (tmp_path / "x.png").exists()


def test_run_plots_writes_every_figure(tmp_path):
    r = invoke("run", str(SCENARIOS / "paper_case1.yaml"), "--set", "duration=3", "--out", str(tmp_path / "a.h5"),
               "--plots", str(tmp_path / "figs"), "--svg")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == [
        f"paper_case1_{name}.svg" for name in ("disturbances", "inputs", "tracking", "trajectory")]


def test_report_of_a_tune_folder_writes_its_convergence_figure(tmp_path):
    rows = [{"index": i, "params": {"k1": float(i)}, "objective": 5.0 - i, "penalised": False, "reasons": [],
             "runs": []} for i in range(4)]
    (tmp_path / "history.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    r = invoke("report", str(tmp_path), "--plots", str(tmp_path / "figs"))
    assert r.returncode == 0, r.stderr
    assert png_size(tmp_path / "figs" / "convergence.png")[0] > 300  # it wrote nothing before (issue 25)
