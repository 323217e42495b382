"""Metrics as plugins: the ``auvctl.metrics`` entry-point group, with the decorator and conformance of
the built-ins; a plugin metric appears in ``auvctl metrics``, ``run``, ``report`` and ``compare``."""

from __future__ import annotations

import json
import os
from functools import partial
from pathlib import Path

import numpy as np
import pytest

from auvctl.analysis.metrics import METRICS, Metric, check_metric, compute_metrics, metric, temporary
from auvctl.io.log import read_log
from auvctl.result import SimulationResult
from tests.conftest import invoke_cli, spawn_cli
from tests.paths import ROOT


@metric("m", lower_is_better=None)
def x_final_demo(r: SimulationResult, transient: float) -> float | None:
    """The vehicle's x position at the last sample."""
    x = r["plant/x"]
    return float(x[-1]) if x.size else None


def short_scenario(tmp_path: Path) -> Path:
    path = tmp_path / "short.yaml"
    path.write_text((ROOT / "scenarios/paper_case2.yaml").read_text().replace("duration: 400.0", "duration: 20.0"))
    return path


def test_built_ins_conform():
    t = np.array([0.0, 1.0])
    result = SimulationResult(t, {"errors": {"pos_err": np.ones(2)}}, {}, "s", "", {}, "success")
    for name in ("pos_err_max", "pos_err_final", "cross_track_rms"):
        check_metric(METRICS[name], result)
    assert all(m.definition.endswith(".") for m in METRICS.values())


def test_the_decorator_refuses_what_a_table_cannot_show():
    with pytest.raises(ValueError, match="not an identifier"):
        Metric("cross-track", "m", True, x_final_demo.fn)
    with pytest.raises(ValueError, match="the unit must be a non-empty string"):
        metric("")(x_final_demo.fn)
    with pytest.raises(ValueError, match="lower_is_better must be"):
        Metric("x", "m", "yes", x_final_demo.fn)  # type: ignore[arg-type]
    result = SimulationResult(np.array([0.0]), {"plant": {"x": np.array([2.0])}}, {}, "s", "", {}, "success")
    def far(r: SimulationResult, transient: float) -> float | None:
        """Text, not a number."""
        return "far"  # type: ignore[return-value]

    with pytest.raises(ValueError, match="gave str 'far', not a float or None"):
        check_metric(metric("m")(far), result)
    with pytest.raises(ValueError, match="must end with '.'"):
        check_metric(Metric("undocumented", "m", True, lambda r, t: 1.0), result)
    check_metric(x_final_demo, result)


def test_a_temporary_metric_appears_everywhere_and_goes_away(tmp_path):
    scenario = short_scenario(tmp_path)
    with temporary(x_final_demo):
        listed = invoke_cli("metrics", "--json")
        assert listed.returncode == 0, listed.stderr
        names = [d["name"] for d in json.loads(listed.stdout)]
        assert names[-1] == "x_final_demo" and names[:len(names) - 1] == [n for n in METRICS if n != "x_final_demo"]
        assert "x_final_demo" in invoke_cli("metrics").stdout

        log = tmp_path / "s.h5"
        run = invoke_cli("run", str(scenario), "--out", str(log), "--json")
        assert run.returncode == 0, run.stderr
        # the plugin's value is the logged x at the end
        assert json.loads(run.stdout)["metrics"]["x_final_demo"] == read_log(log)["plant/x"][-1]
        assert "x_final_demo" in invoke_cli("run", str(scenario), "--out", str(log), "--force").stdout

        report = invoke_cli("report", str(log))
        assert report.returncode == 0, report.stderr
        assert "x_final_demo" in report.stdout

        compare = invoke_cli("compare", str(scenario), "--controllers", "neso_backstepping,smc",
                             "--out", str(tmp_path / "cmp"))
        assert compare.returncode == 0, compare.stderr
        assert "x_final_demo" in compare.stdout
    assert "x_final_demo" not in METRICS
    assert "x_final_demo" not in compute_metrics(SimulationResult(np.empty(0), {}, {}, "s", "", {}, "success"))


PLUGIN = '''
from auvctl.analysis.metrics import metric


@metric("m", lower_is_better=None)
def x_final_site(r, transient):
    """The vehicle's x position at the last sample."""
    return float(r["plant/x"][-1])


NOT_A_METRIC = 3
'''


def _fake_distribution(root: Path, name: str, entry: str) -> None:
    """An installed-looking distribution on sys.path that declares an auvctl.metrics entry point."""
    dist = root / f"{name}-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[auvctl.metrics]\n{entry}\n")


def test_an_entry_point_metric_is_listed_and_computed_and_a_broken_one_reported(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    (site / "site_metrics.py").write_text(PLUGIN)
    _fake_distribution(site, "site_metrics", "x_final_site = site_metrics:x_final_site")
    _fake_distribution(site, "bad_metrics", "not_a_metric = site_metrics:NOT_A_METRIC")
    env = {**os.environ, "PYTHONPATH": str(site), "NO_COLOR": "1"}

    auvctl = partial(spawn_cli, env=env, cwd=tmp_path)

    listed = auvctl("metrics", "--json")
    assert listed.returncode == 0, listed.stderr
    names = [d["name"] for d in json.loads(listed.stdout)]
    assert "x_final_site" in names and "not_a_metric" not in names
    human = auvctl("metrics")
    assert "x_final_site" in human.stdout
    assert "metric plugin 'not_a_metric' not loaded: entry point not_a_metric = site_metrics:NOT_A_METRIC: " \
           "TypeError: site_metrics:NOT_A_METRIC is a int, not a Metric" in human.stderr
    run = auvctl("run", str(short_scenario(tmp_path)), "--out", str(tmp_path / "s.h5"), "--json")
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["metrics"]["x_final_site"] == read_log(tmp_path / "s.h5")["plant/x"][-1]
