"""``auvctl report --html FILE`` (issue 25 item 3): one self-contained file, checked in a real browser.

The page is opened in headless Chromium (Debian's ``chromium``; ``.ci/run`` installs it): its DOM after
the page's script ran (``--dump-dom``) must hold the tables and every figure drawn as SVG paths, its
console no script error and no refused network request, and its screenshot must be a non-blank PNG of
the window's size. Without Chromium the browser tests skip, except in CI (``CI=true``), where they fail.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import struct
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

import auvctl
from auvctl.analysis.html import inline_svg, table_html
from auvctl.analysis.render import Column, Role, Styled, Table
from auvctl.studies.compare import compare
from tests.conftest import invoke_cli
from tests.paths import SCENARIOS

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
WINDOW = (1280, 2000)
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--enable-logging=stderr", "--v=0", "--virtual-time-budget=5000"]


def needs_chromium() -> None:
    """Skip without Chromium, but not in CI: there the browser test must run."""
    if CHROMIUM is None:
        if os.environ.get("CI") == "true":
            pytest.fail("CI=true but no chromium on PATH: .ci/run installs it (apt-get install chromium)")
        pytest.skip("chromium is not installed (apt-get install chromium); CI runs this test")


def chromium(page: Path, profile: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args, page.resolve().as_uri()],
                          capture_output=True, text=True, timeout=180)


class Dom(HTMLParser):
    """What the test reads of a page: its tables, and for each figure the SVG elements drawn in it."""

    def __init__(self) -> None:
        super().__init__()
        self.tables = 0
        self.figures: list[dict[str, int]] = []
        self.root: dict[str, str | None] = {}
        self.external: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "html":
            self.root = dict(attrs)
        elif tag == "table":
            self.tables += 1
        elif tag == "figure":
            self.figures.append({})
        elif self.figures and tag in ("svg", "path", "text", "use"):
            self.figures[-1][tag] = self.figures[-1].get(tag, 0) + 1
        for name, value in attrs:
            if name in ("src", "href") and value and re.match(r"(?i)(https?:)?//", value):
                self.external.append(value)


def parsed(text: str) -> Dom:
    dom = Dom()
    dom.feed(text)
    return dom


@pytest.fixture(scope="module")
def comparison(tmp_path_factory) -> Path:
    """A comparison's page: two controllers on 30 s of Case 1, with a threshold check."""
    folder = tmp_path_factory.mktemp("cmp")
    sc = auvctl.load_scenario(SCENARIOS / "paper_case1.yaml", ["duration=30"])
    compare(sc, ["neso_backstepping", "smc"], out_dir=folder / "logs")
    page = folder / "report.html"
    r = invoke_cli("report", str(folder / "logs"), "--fail-if", "pos_err_max>100", "--html", str(page))
    assert r.returncode == 0, r.stderr
    return page


def test_page_is_self_contained(comparison):
    text = comparison.read_text()
    dom = parsed(text)
    assert dom.tables == 2  # the metrics side by side, the checks
    assert len(dom.figures) == 4 and all(f.get("svg") == 1 and f.get("path", 0) > 10 for f in dom.figures)
    assert dom.external == [] and "<link" not in text and "<img" not in text
    assert "default-src 'none'" in text  # the browser refuses any request the page would make
    assert "neso_backstepping" in text and "pos_err_max&gt;100" in text and "passed" in text
    assert "<?xml" not in text and "<!DOCTYPE svg" not in text  # SVG prologs dropped


def test_cells_are_escaped():
    table = Table("<b>t</b>", [Column("a&b"), Column("n", right=True)],
                  [["<script>x</script>", (Styled("bad <", Role.BAD),)]])
    out = table_html(table)
    assert "<script>" not in out and "&lt;script&gt;" in out and "a&amp;b" in out and "&lt;b&gt;t" in out
    assert '<span class="bad">bad &lt;</span>' in out and "<td class=right>" in out


def test_inline_svg_drops_the_prolog():
    assert inline_svg('<?xml version="1.0"?>\n<!DOCTYPE svg PUBLIC "x">\n<svg a="1"></svg>') == '<svg a="1"></svg>'


def test_tune_and_sweep_pages(tmp_path):
    tune = tmp_path / "tune"
    tune.mkdir()
    rows = [{"index": i, "params": {"k1": float(i)}, "objective": 5.0 - i, "penalised": False, "reasons": [],
             "runs": []} for i in range(3)]
    (tune / "history.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    r = invoke_cli("report", str(tune), "--html", str(tmp_path / "tune.html"))
    assert r.returncode == 0, r.stderr
    dom = parsed((tmp_path / "tune.html").read_text())
    assert dom.tables == 1 and len(dom.figures) == 1 and dom.figures[0].get("path", 0) > 3

    sweep = tmp_path / "sweep"
    sweep.mkdir()
    runs = [{"run_id": f"{c}/p000/s{s:04d}", "controller": c, "point": 0, "sample": s, "grid": {}, "random": {},
             "status": "success", "reason": "", "message": "completed", "log": None,
             "metrics": {"pos_err_max": 1.0 + s + (c == "smc"), "pos_err_rms_after": 0.5, "pos_err_final": 0.1,
                         "sat_frac_tau_r": 0.0}} for c in ("neso_backstepping", "smc") for s in range(6)]
    (sweep / "manifest.jsonl").write_text("".join(json.dumps(row) + "\n" for row in runs))
    r = invoke_cli("report", str(sweep), "--html", str(tmp_path / "sweep.html"))
    assert r.returncode == 0, r.stderr
    dom = parsed((tmp_path / "sweep.html").read_text())
    assert dom.tables == 1 and len(dom.figures) == 4 and all(f.get("path", 0) > 3 for f in dom.figures)


def test_html_to_a_folder_is_a_usage_error_before_any_work(comparison, tmp_path):
    r = invoke_cli("report", str(comparison.parent / "logs"), "--html", str(tmp_path))
    assert r.returncode == 2 and "folder" in r.stderr


def png_pixels(path: Path) -> np.ndarray:
    from matplotlib.image import imread

    return imread(path)


def test_browser_renders_every_figure_without_errors(comparison, tmp_path):
    needs_chromium()
    dumped = chromium(comparison, tmp_path / "profile-dom", "--dump-dom")
    assert dumped.returncode == 0, dumped.stderr[-2000:]
    dom = parsed(dumped.stdout)
    assert dom.tables == 2
    assert len(dom.figures) == 4 and all(f.get("svg") == 1 and f.get("path", 0) > 10 for f in dom.figures)
    assert dom.root.get("data-zoom-ready") == "3"  # the script ran to its end: three time-series figures zoom
    console = [line for line in dumped.stderr.splitlines() if "CONSOLE" in line or "Uncaught" in line
               or "Refused to" in line]
    assert console == []

    shot = tmp_path / "report.png"
    taken = chromium(comparison, tmp_path / "profile-shot", f"--screenshot={shot}",
                     f"--window-size={WINDOW[0]},{WINDOW[1]}")
    assert taken.returncode == 0 and shot.is_file(), taken.stderr[-2000:]
    head = shot.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", head[16:24]) == WINDOW
    pixels = png_pixels(shot)[..., :3]
    ink = (pixels.min(axis=2) < 0.9).mean()  # the share of pixels that are not near white
    assert 0.02 < ink < 0.6, ink  # text, tables and lines drawn; not a blank (nor a black) page
    colour = (pixels.max(axis=2) - pixels.min(axis=2) > 0.3).mean()
    assert colour > 0.001  # the controllers' coloured lines are drawn (the tables alone are grey)
