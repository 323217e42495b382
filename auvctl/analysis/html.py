"""A self-contained HTML report: one file that any browser opens offline (``auvctl report --html FILE``).

Everything is inline: the style, the figures as SVG from matplotlib (no image files, no CDN, no web
font), and a short script that zooms the time axis of a figure (mouse wheel over it, double click to
reset) by scaling its SVG ``viewBox``. A Content-Security-Policy meta tag forbids every network
request, so a page that would need one shows it at once. Every text that comes from a log, a
scenario or a folder name is escaped (``html.escape``); matplotlib escapes the text of its SVG.
"""

from __future__ import annotations

import html
import re
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from auvctl import __version__
from auvctl.analysis.render import Cell, Column, Output, Role, Styled, Table
from auvctl.analysis.report import Check, Verdict
from auvctl.result import HistoryRow, ManifestRow, RunRecord

CSP = "default-src 'none'; style-src 'unsafe-inline'; script-src 'unsafe-inline'; img-src data:"
STYLE = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 1.5em auto; max-width: 1200px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.8em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.6em 0; } caption { text-align: left; font-weight: bold; }
th, td { border: 1px solid #ccc; padding: 2px 8px; white-space: pre-line; vertical-align: top; }
th { background: #f3f3f3; } td.right { text-align: right; font-variant-numeric: tabular-nums; }
.good { color: #176117; } .bad { color: #b00020; font-weight: bold; } .note { color: #666; }
figure { margin: 1em 0; } figure svg { width: 100%; height: auto; border: 1px solid #eee; }
figcaption { color: #555; font-size: 0.9em; } .meta { color: #555; }
"""
# Wheel over a figure: zoom its x range about the pointer; double click: back to the whole figure. Last, the
# page's root says how many figures it made zoomable (``data-zoom-ready``): the script ran to its end.
ZOOM_SCRIPT = """
document.querySelectorAll("figure.zoom svg").forEach(function (svg) {
  var full = svg.getAttribute("viewBox").split(/\\s+/).map(Number), box = full.slice();
  svg.addEventListener("wheel", function (ev) {
    ev.preventDefault();
    var r = svg.getBoundingClientRect(), at = box[0] + box[2] * (ev.clientX - r.left) / r.width;
    var w = Math.min(full[2], Math.max(full[2] / 50, box[2] * (ev.deltaY < 0 ? 0.8 : 1.25)));
    box[0] = Math.min(full[0] + full[2] - w, Math.max(full[0], at - (at - box[0]) * w / box[2]));
    box[2] = w;
    svg.setAttribute("viewBox", box.join(" "));
  }, {passive: false});
  svg.addEventListener("dblclick", function () { box = full.slice(); svg.setAttribute("viewBox", box.join(" ")); });
});
document.documentElement.setAttribute("data-zoom-ready", document.querySelectorAll("figure.zoom svg").length);
"""
_PROLOG = re.compile(r"^.*?(?=<svg\b)", re.DOTALL)  # the XML declaration, DOCTYPE and comments before <svg


@dataclass(frozen=True)
class Figure:
    """One inline figure: its SVG text and caption; ``zoom``: its time axis may be zoomed."""

    caption: str
    svg: str
    zoom: bool = True


def inline_svg(text: str) -> str:
    """An SVG document as an element to put in HTML: its prolog (XML declaration, DOCTYPE) dropped."""
    return _PROLOG.sub("", text, count=1)


def svg_figures(write: Callable[[Path], Sequence[Path]], zoom: Callable[[Path], bool] = lambda p: True) -> list[Figure]:
    """The figures a writer (``plot_all``, ``plot_distributions``, ``plot_convergence``) saves as SVG,
    read back from a temporary folder it is given (and removed after), captioned by file name."""
    with tempfile.TemporaryDirectory(prefix="auvctl-html-") as tmp:
        return [Figure(p.stem, inline_svg(p.read_text(encoding="utf-8")), zoom(p)) for p in write(Path(tmp))]


def cell_html(cell: Cell) -> str:
    """A table cell's content, escaped; styled parts as spans of their role's class."""
    if isinstance(cell, str):
        return html.escape(cell)
    return "".join(f'<span class="{part.role}">{html.escape(part.text)}</span>' if isinstance(part, Styled)
                   else html.escape(part) for part in cell)


def table_html(table: Table) -> str:
    """A ``render.Table`` as an HTML table with its title as caption, numbers aligned right."""
    head = "".join(f"<th>{html.escape(c.name)}</th>" for c in table.columns)
    rows = "".join(
        "<tr>" + "".join(f'<td{" class=right" if col.right else ""}>{cell_html(cell)}</td>'
                         for col, cell in zip(table.columns, row, strict=True)) + "</tr>"
        for row in table.rows)
    return f"<table><caption>{html.escape(table.title)}</caption><thead><tr>{head}</tr></thead>" \
           f"<tbody>{rows}</tbody></table>"


def checks_table(checks: Sequence[Check]) -> Table:
    """The checks of ``auvctl report`` (its run, thresholds, baseline comparisons) as a table, one row each."""
    role = {Verdict.PASSED: Role.GOOD, Verdict.FAILED: Role.BAD, Verdict.SKIPPED: Role.NOTE}
    failed = sum(c.failed for c in checks)
    table = Table(f"checks: {len(checks) - failed} of {len(checks)} passed or skipped, {failed} failed",
                  [Column(name) for name in ("log", "check", "verdict", "value", "limit", "message")])
    for c in checks:
        details = c.details()
        table.rows.append([str(c.log), c.name, (Styled(str(c.verdict), role[c.verdict]),),
                           details.get("value", ""), details.get("limit", ""), c.message])
    return table


def figure_html(figure: Figure) -> str:
    """An inline figure with its caption (and the zoom hint where it zooms)."""
    hint = " (wheel: zoom the time axis; double click: reset)" if figure.zoom else ""
    return (f'<figure class="{"zoom" if figure.zoom else "still"}">{figure.svg}'
            f"<figcaption>{html.escape(figure.caption)}{hint}</figcaption></figure>")


def page(title: str, meta: Sequence[str], tables: Sequence[Table], figures: Sequence[Figure],
         notes: Sequence[str] = ()) -> str:
    """The whole report: a title, lines of provenance, the tables, notes, then the figures."""
    e = html.escape
    body = [f"<h1>{e(title)}</h1>", *(f'<p class="meta">{e(line)}</p>' for line in meta)]
    body += ["<h2>tables</h2>", *(table_html(t) for t in tables)]
    if notes:
        body += ["<ul>", *(f"<li>{e(n)}</li>" for n in notes), "</ul>"]
    if figures:
        body += ["<h2>figures</h2>", *(figure_html(f) for f in figures)]
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f'<meta http-equiv="Content-Security-Policy" content="{CSP}">'
            f"<title>{e(title)}</title><style>{STYLE}</style></head>\n<body>\n" + "\n".join(body)
            + f"\n<p class=\"meta\">auvctl {e(__version__)}</p>\n<script>{ZOOM_SCRIPT}</script>\n</body></html>\n")


def is_path_figure(path: Path) -> bool:
    """``plot_all``'s trajectory figure holds the path in the plane: not one to zoom in time."""
    return not path.stem.endswith("_trajectory")


def tables_of(output: Output) -> list[Table]:
    """The tables of a result as the one renderer made them for the console (``render.Output``)."""
    return [output.table, *output.tables]


def logs_report(output: Output, reports: Sequence[RunRecord], transient: float, checks: Sequence[Check],
                notes: Sequence[str] = ()) -> str:
    """The page of ``auvctl report LOGS --html``: the metrics side by side (``output``'s tables: a
    comparison's controllers, or any logs), the checks where any were made, and every figure of
    ``plot_all`` (logs overlaid: the path with its reference, tracking, disturbances, inputs)."""
    from auvctl.analysis.plots import plot_all

    results = [r.result for r in reports if r.result is not None]
    tables = [*tables_of(output), *([checks_table(checks)] if checks else [])]
    figures = svg_figures(lambda folder: plot_all(results, folder, "svg", transient=transient), is_path_figure)
    scenarios = ", ".join(dict.fromkeys(r.scenario for r in reports))
    controllers = ", ".join(dict.fromkeys(r.controller for r in reports))
    return page(f"auvctl report: {scenarios}", [f"{len(reports)} log(s); controllers: {controllers}; "
                                                f"transient {transient:g} s"], tables, figures, notes)


def sweep_report(output: Output, folder: Path, rows: Sequence[ManifestRow], names: Sequence[str]) -> str:
    """The page of ``auvctl report SWEEP_DIR --html``: the statistics (``output``'s tables) and each
    metric's distribution."""
    from auvctl.analysis.sweep_stats import plot_distributions

    figures = svg_figures(lambda out: plot_distributions(list(rows), out, list(names), "svg"), lambda p: False)
    return page(f"auvctl sweep report: {folder.name}", [f"{folder}: {len(rows)} run(s)"], tables_of(output),
                figures)


def tune_report(output: Output, folder: Path, rows: Sequence[HistoryRow], figures: Sequence[Figure]) -> str:
    """The page of ``auvctl report TUNE_DIR --html``: the evaluations, best first (``output``'s tables),
    and the ``figures`` the caller made (the convergence)."""
    return page(f"auvctl tune report: {folder.name}", [f"{folder}: {len(rows)} evaluation(s)"], tables_of(output),
                figures)


def write_html(path: Path, text: str) -> Path:
    """Write a report page to ``path`` atomically (its folder created), replacing a file there (as
    ``--junit FILE`` does)."""
    from auvctl.io.atomic import atomic_write_text, make_folder

    make_folder(path.parent)
    return atomic_write_text(path, text, overwrite=True)
