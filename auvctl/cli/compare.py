"""``auvctl compare``: several controllers on one scenario, their metrics side by side."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from auvctl.analysis import render
from auvctl.analysis.render import Format
from auvctl.cli.console import (
    EXIT_SIM_FAILED,
    STOPPED,
    Signals,
    emit,
    error,
    fail,
    tell,
)
from auvctl.cli.help import examples
from auvctl.cli.notices import lint, run_progress, tell_notes
from auvctl.cli.options import (
    AllowPluginsOption,
    ForceOption,
    JsonOption,
    MetricsOption,
    PlotsOption,
    ScenarioArgument,
    SetOption,
    SvgOption,
    TimeoutOption,
    TransientOption,
    comma_list,
    figure_format,
    metric_names,
    write_figures,
)
from auvctl.core.errors import AuvctlError
from auvctl.core.outcome import Status

EPILOG = examples(
    "auvctl compare scenarios/paper_case2.yaml --controllers neso_backstepping,no_neso,smc",
    "auvctl compare scenarios/paper_case1.yaml -c neso_backstepping,no_neso --baseline no_neso --json",
    "auvctl compare scenarios/paper_case2.yaml -m pos_err_rms_after,effort_T --tuned runs/tuned",
    "auvctl compare scenarios/paper_case2.yaml -c neso_backstepping,smc --out runs/cmp --plots runs/cmp/figs --svg",
)


def compare(
    scenario: ScenarioArgument,
    controllers_: Annotated[
        str | None, typer.Option("--controllers", "-c", metavar="NAMES",
                                 help="Comma-separated controller names (auvctl controllers; default: every "
                                 "built-in one).")
    ] = None,
    baseline: Annotated[
        str | None, typer.Option(metavar="NAME", help="Controller the ratios divide by (default: the first).")
    ] = None,
    out_dir: Annotated[
        Path | None,
        typer.Option("--out", "-o", metavar="DIR",
                     help="Folder for one log per controller (default: runs/NAME-compare)."),
    ] = None,
    overrides: SetOption = None,
    metrics_: MetricsOption = None,
    transient: TransientOption = 20.0,
    as_json: JsonOption = False,
    as_csv: Annotated[
        bool,
        typer.Option("--csv", help="Print only CSV on stdout (controller, status, metric, value, unit, ratio)."),
    ] = False,
    plots: PlotsOption = None,
    svg: SvgOption = False,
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
    allow_plugins: AllowPluginsOption = False,
) -> None:
    """Run several controllers on the same scenario and show their metrics side by side.

    Each controller takes its gains from the scenario's controllers.NAME section, else the values it
    shares by name with the scenario's controller, else its defaults. One log per controller is
    written (existing ones only with --force). A failed run is shown as failed and the others still
    run; the exit code is then 3. Ctrl-C or SIGTERM stops the comparison after writing the current
    run's log (exit 130 or 143).
    """
    from auvctl.config.reading import load_scenario
    from auvctl.controllers import built_in_controllers
    from auvctl.studies.compare import compare as compare_runs
    from auvctl.studies.folders import check_figures, default_compare_folder, tuned_overlays

    if as_json and as_csv:
        fail(AuvctlError("--json and --csv cannot be used together"))
    names = built_in_controllers() if controllers_ is None else comma_list(controllers_)
    notes: list[str] = []
    try:
        shown_metrics = metric_names(metrics_)
        sc = load_scenario(scenario, overrides or [], notes=notes)
    except AuvctlError as exc:
        fail(exc)
    tell_notes(notes)
    lint(sc, scenario)
    with Signals() as signals:
        try:
            folder = out_dir if out_dir is not None else default_compare_folder(sc.name)
            tuned_sets = tuned_overlays(params or [], tuned)
            if plots is not None:
                check_figures(plots, sc.name, figure_format(svg))
            comp = compare_runs(sc, names, baseline=baseline, out_dir=folder, transient=transient,
                                search_dir=scenario.resolve().parent, overwrite=force, tuned=tuned_sets,
                                timeout=timeout, stop=signals.stop, monitor=run_progress)
        except AuvctlError as exc:
            fail(exc)
    emit(render.comparison_output(comp.select(shown_metrics)),
         Format.json if as_json else Format.csv if as_csv else Format.table)
    if plots is not None:
        write_figures([r.result for r in comp.runs if r.result is not None], plots, svg, transient)
    if any(r.status is Status.INTERRUPTED for r in comp.runs):
        tell((comp.runs[-1].message, STOPPED), f"; {len(comp.runs)} of {len(names)} controller(s) run")
        raise typer.Exit(signals.exit_code)
    failed = [r for r in comp.runs if not r.ok]
    if failed:
        for r in failed:
            error(f"{r.controller} failed: {r.message}")
        raise typer.Exit(EXIT_SIM_FAILED)
