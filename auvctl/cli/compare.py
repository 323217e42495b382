"""``auvctl compare``: several controllers on one scenario, their metrics side by side."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape
from rich.table import Table

from auvctl.analysis.render import format_value
from auvctl.cli.console import EXIT_SIM_FAILED, Signals, err, fail, out, print_table
from auvctl.cli.options import (
    ForceOption,
    JsonOption,
    ScenarioArgument,
    SetOption,
    TimeoutOption,
    TransientOption,
    comma_list,
)
from auvctl.cli.run import simulate_with_progress
from auvctl.core.errors import AuvctlError

EPILOG = (
    "Examples:\n\n"
    "  auvctl compare scenarios/paper_case2.yaml --controllers neso_backstepping,no_neso,smc\n\n"
    "  auvctl compare scenarios/paper_case1.yaml -c neso_backstepping,no_neso --baseline no_neso --json\n\n"
    "  auvctl compare scenarios/paper_case2.yaml -c neso_backstepping,smc --out runs/cmp --plots runs/cmp/figs --svg"
)


def overlays(params: list[Path], tuned: Path | None) -> dict[str, list[str]]:
    """Tuned overrides by controller, from --params files and DIR/*/best.yaml of --tuned."""
    from auvctl.studies.tune import read_overlay

    files = list(params)
    if tuned is not None:
        found = sorted(tuned.glob("*/best.yaml"))
        if not found:
            raise AuvctlError(f"{tuned}: no */best.yaml in it",
                              hint="give the folder holding one auvctl tune --out per controller")
        files += found
    out: dict[str, list[str]] = {}
    for path in files:
        overlay = read_overlay(path)
        if overlay.controller is None:
            raise AuvctlError(f"{path}: names no controller; compare needs to know which one it tunes")
        if overlay.controller in out:
            raise AuvctlError(f"{path}: a second set of tuned values for {overlay.controller}")
        out[overlay.controller] = overlay.set
    return out


def comparison_table(comp: Any) -> Table:
    """Metrics side by side, one column per controller, with the ratio to the baseline."""
    from auvctl.analysis.metrics import METRICS

    table = Table(title=f"{comp.scenario}: controllers compared (baseline {comp.baseline}, transient "
                  f"{comp.transient:g} s)", title_justify="left")
    table.add_column("metric")
    table.add_column("unit")
    for run in comp.runs:
        table.add_column(run.controller, justify="right")
    table.add_row("status", "", *[
        "[green]success[/]" if r.ok else f"[red]failed[/] ({r.reason})" for r in comp.runs
    ])
    names = next((list(r.metrics) for r in comp.runs if r.metrics), list(METRICS))
    for name in names:
        cells = []
        for r in comp.runs:
            value = r.metrics.get(name)
            rt = r.ratios.get(name)
            cell = format_value(value)
            if r.controller != comp.baseline and rt is not None:
                cell += f" [dim](x{rt:.3g})[/]"
            cells.append(cell)
        table.add_row(name, METRICS[name].unit if name in METRICS else "", *cells)
    return table


def compare(
    scenario: ScenarioArgument,
    controllers_: Annotated[
        str, typer.Option("--controllers", "-c", help="Comma-separated controller names (auvctl controllers).")
    ] = "neso_backstepping,no_neso,smc",
    baseline: Annotated[str | None, typer.Option(help="Controller the ratios divide by (default: the first).")] = None,
    out_dir: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Folder for one log per controller (default: runs/NAME-compare)."),
    ] = None,
    overrides: SetOption = None,
    transient: TransientOption = 20.0,
    as_json: JsonOption = False,
    as_csv: Annotated[
        bool,
        typer.Option("--csv", help="Print only CSV on stdout (controller, status, metric, value, unit, ratio)."),
    ] = False,
    plots: Annotated[
        Path | None, typer.Option(help="Also write the figures (controllers overlaid) into this folder.")
    ] = None,
    svg: Annotated[bool, typer.Option("--svg", help="Figures as SVG instead of PNG.")] = False,
    force: ForceOption = False,
    timeout: TimeoutOption = None,
    params: Annotated[
        list[Path] | None,
        typer.Option("--params", metavar="TUNED.yaml", help="Tuned values for the controller it names (repeatable)."),
    ] = None,
    tuned: Annotated[
        Path | None,
        typer.Option("--tuned", metavar="DIR",
                     help="Tuned values from every DIR/*/best.yaml (one auvctl tune --out per controller)."),
    ] = None,
) -> None:
    """Run several controllers on the same scenario and show their metrics side by side.

    Each controller takes its gains from the scenario's controllers.NAME section, else the values it
    shares by name with the scenario's controller, else its defaults. One log per controller is
    written (existing ones only with --force). A failed run is shown as failed and the others still
    run; the exit code is then 3. Ctrl-C or SIGTERM stops the comparison after writing the current
    run's log (exit 130 or 143).
    """
    import csv

    from auvctl.analysis.metrics import METRICS
    from auvctl.config.scenario import load_scenario
    from auvctl.studies.compare import compare as compare_runs

    if as_json and as_csv:
        fail(AuvctlError("--json and --csv cannot be used together"))
    names = comma_list(controllers_)
    with Signals() as signals:
        try:
            sc = load_scenario(scenario, overrides or [])
            folder = out_dir if out_dir is not None else Path("runs") / f"{sc.name}-compare"
            tuned_sets = overlays(params or [], tuned)
            comp = compare_runs(sc, names, baseline=baseline, out_dir=folder, transient=transient,
                                simulate_fn=lambda s: simulate_with_progress(s, timeout, signals.stop),
                                search_dir=scenario.resolve().parent, overwrite=force, tuned=tuned_sets)
        except AuvctlError as exc:
            fail(exc)
    if as_json:
        typer.echo(json.dumps(comp.to_dict(), indent=2))
    elif as_csv:
        writer = csv.writer(sys.stdout, lineterminator="\n")
        writer.writerow(["controller", "status", "metric", "value", "unit", "ratio_to_baseline"])
        for r in comp.runs:
            for name, value in r.metrics.items():
                writer.writerow([r.controller, r.status, name, "" if value is None else repr(value),
                                 METRICS[name].unit, "" if r.ratios.get(name) is None else repr(r.ratios[name])])
            if not r.metrics:
                writer.writerow([r.controller, r.status, "", "", "", ""])
    else:
        print_table(comparison_table(comp))
        for r in comp.runs:
            where = f"log: {r.log}" if r.log else "no log"
            out.print(f"{r.controller}: {r.status}: {r.message}; {where}", highlight=False, soft_wrap=True)
    if plots is not None:
        from auvctl.analysis.plots import plot_all

        paths = plot_all([r.result for r in comp.runs if r.result is not None], plots, fmt="svg" if svg else "png")
        err.print(f"figures: {', '.join(str(p) for p in paths)}", highlight=False, soft_wrap=True)
    if any(r.status == "interrupted" for r in comp.runs):
        err.print(f"[bold yellow]{escape(comp.runs[-1].message)}[/]; {len(comp.runs)} of {len(names)} "
                  "controller(s) run", highlight=False, soft_wrap=True)
        raise typer.Exit(signals.exit_code)
    failed = [r for r in comp.runs if not r.ok]
    if failed:
        for r in failed:
            err.print(f"[bold red]{escape(r.controller)} failed:[/] {escape(r.message)}", highlight=False,
                      soft_wrap=True)
        raise typer.Exit(EXIT_SIM_FAILED)
