"""``auvctl batch``: many scenarios across the cores, their metrics side by side (no logs)."""

from __future__ import annotations

from typing import Annotated

import typer

from auvctl.analysis import render
from auvctl.analysis.render import Format
from auvctl.cli.console import COUNT, EXIT_SIM_FAILED, emit, error, fail, progress
from auvctl.cli.help import examples
from auvctl.cli.notices import uncompiled_warnings
from auvctl.cli.options import (
    AllowPluginsOption,
    JsonOption,
    MetricsOption,
    ScenariosArgument,
    SetOption,
    TransientOption,
    metric_names,
)
from auvctl.core.errors import AuvctlError

EPILOG = examples(
    "auvctl batch scenarios/paper_case1.yaml scenarios/paper_case2.yaml",
    "auvctl batch scenarios/*.yaml --workers 2 --json",
    "auvctl batch scenarios/paper_case2.yaml --set controller.name=smc --set controller.gains=null",
)


def batch(
    scenarios: ScenariosArgument,
    overrides: SetOption = None,
    workers: Annotated[
        int | None, typer.Option(metavar="N", help="Worker processes (default: all cores).", min=1)
    ] = None,
    metrics_: MetricsOption = None,
    transient: TransientOption = 20.0,
    as_json: JsonOption = False,
    allow_plugins: AllowPluginsOption = False,
) -> None:
    """Simulate many scenarios at once across the cores; print their metrics side by side (no logs).

    The --set overrides apply to every scenario. Exit 3 if any run failed (the others still run).
    """
    from auvctl.config.reading import load_scenario
    from auvctl.studies.batch import simulate_many

    try:
        names = metric_names(metrics_)
        loaded = [load_scenario(path, overrides or []) for path in scenarios]
    except AuvctlError as exc:
        fail(exc)
    # a signal stops it at once
    with uncompiled_warnings(), progress("simulating", COUNT, total=len(loaded), description="runs") as update:
        show = None if update is None else lambda done, total: update(completed=done)
        runs = simulate_many(loaded, workers, transient, show)
    rows = [r.replace(run_id=str(path)) for path, r in zip(scenarios, runs, strict=True)]
    emit(render.batch_output(rows, names, transient), Format.json if as_json else Format.table)
    failed = [r for r in runs if not r.ok]
    for r in failed:
        error(f"{r.scenario} failed: {r.message}")
    if failed:
        raise typer.Exit(EXIT_SIM_FAILED)
