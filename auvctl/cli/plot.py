"""``auvctl plot``: any signals of one or more logs over time, or their paths in the plane, as one figure."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from auvctl.cli.console import fail, tell
from auvctl.cli.help import examples
from auvctl.cli.options import SvgOption, figure_format
from auvctl.core.errors import AuvctlError

EPILOG = examples(
    "auvctl plot runs/paper_case1.h5",
    "auvctl plot runs/paper_case1.h5 --signal errors/pos_err --signal inputs/tau1_applied --out runs/case1.svg",
    "auvctl plot runs/paper_case2-compare/ --signal plant/u --signal guidance/gamma_e",
)


def plot(
    logs: Annotated[
        list[str], typer.Argument(metavar="LOG", help="HDF5 logs, folders of logs, or glob patterns (overlaid).",
                                  show_default=False)
    ],
    signals: Annotated[
        list[str] | None,
        typer.Option("--signal", metavar="GROUP/NAME",
                     help="A signal to draw over time, e.g. errors/pos_err (repeatable; one panel each). "
                     "Without it: the paths in the plane with the reference (and the current's arrows)."),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", metavar="FILE",
                     help="Figure to write, .png or .svg, its folder created (default: beside the first log, "
                     "LOG.png; replaced if there)."),
    ] = None,
    svg: SvgOption = False,
) -> None:
    """Plot signals of existing logs over time (units on each axis), or their paths against the reference."""
    from auvctl.analysis.plots import plot_logs
    from auvctl.analysis.report import find_logs
    from auvctl.io.log import read_log

    try:
        paths = find_logs(logs)
        results = [read_log(p) for p in paths]
        controllers = [str(r.controller.get("name", "run")) for r in results]
        labels = controllers if len(set(controllers)) == len(controllers) else [p.stem for p in paths]
        target = out if out is not None else paths[0].with_suffix(f".{figure_format(svg)}")
        written = plot_logs(results, signals or [], target, labels)
    except AuvctlError as exc:
        fail(exc)
    tell(f"figure: {written}")

