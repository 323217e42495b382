"""Options shared by several commands, and the parsing of list-valued option text."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, assert_never

import typer

from auvctl.cli.console import fail, tell
from auvctl.core.errors import AuvctlError, shown

if TYPE_CHECKING:
    from auvctl.result import SimulationResult
    from auvctl.studies.executors import DaskExecutor, LocalExecutor

SetOption = Annotated[
    list[str] | None,
    typer.Option("--set", "-s", metavar="KEY.PATH=VALUE",
                 help="Override a scenario value (repeatable), e.g. controller.gains.k1=5."),
]
TransientOption = Annotated[
    float, typer.Option(metavar="SECONDS", help="Seconds excluded from the '_after' metrics.", min=0.0)
]
ForceOption = Annotated[bool, typer.Option("--force", "-f", help="Overwrite existing logs and metrics files.")]
JsonOption = Annotated[bool, typer.Option("--json", help="Print only JSON on stdout.")]
RegistryJsonOption = Annotated[bool, typer.Option("--json", help="Print the registry as JSON.")]
MetricsOption = Annotated[
    str | None,
    typer.Option("--metrics", "-m", metavar="NAMES",
                 help="Comma-separated metric names (auvctl metrics); default: all."),
]
ControllerOption = Annotated[
    str | None,
    typer.Option("--controller", "-c", metavar="NAME",
                 help="Run with this controller (auvctl controllers), from its own defaults or the scenario's "
                 "controllers.NAME section: the scenario's gains and options for another controller are not kept."),
]
TimeoutOption = Annotated[
    float | None,
    typer.Option("--timeout", metavar="SECONDS", min=0.0,
                 help="Wall-clock budget per run (compiling included); a run over it fails (exit 3), its log kept."),
]


def allow_plugins_until_exit(ctx: typer.Context, allowed: bool) -> bool:
    """``--allow-plugins``: ``module:attribute`` references may be imported (their code run) until the
    command ends; its study workers inherit that (``auvctl.core.registry.allow_plugins``)."""
    if allowed:
        from auvctl.core.registry import allow_plugins

        ctx.with_resource(allow_plugins())
    return allowed


AllowPluginsOption = Annotated[
    bool,
    typer.Option("--allow-plugins", callback=allow_plugins_until_exit,
                 help="Import the module:attribute controllers and vehicles that the scenario or the options name "
                 "(this runs their code; also AUVCTL_ALLOW_PLUGINS=1). Installed plugins need no opt-in."),
]
PlotsOption = Annotated[
    Path | None,
    typer.Option("--plots", metavar="DIR", help="Also write the figures into this folder (made if missing)."),
]
SvgOption = Annotated[bool, typer.Option("--svg", help="Figures as SVG instead of PNG.")]


def figure_format(svg: bool) -> str:
    """The figures' format that ``--svg`` asks for: svg, else png."""
    return "svg" if svg else "png"


ScenarioArgument = Annotated[Path, typer.Argument(metavar="SCENARIO", help="Scenario YAML file.", show_default=False)]
ScenariosArgument = Annotated[
    list[Path], typer.Argument(metavar="SCENARIO", help="Scenario YAML files.", show_default=False)
]


def write_figures(results: list[SimulationResult], folder: Path, svg: bool, transient: float) -> None:
    """``--plots DIR`` (``--svg``) of a command that simulated ``results``: every figure of
    ``auvctl.analysis.plots.FIGURES``, results overlaid, then their paths on stderr (exit 2 where one
    cannot be written: a folder in a figure's place)."""
    from auvctl.analysis.plots import plot_all

    try:
        paths = plot_all(results, folder, fmt=figure_format(svg), transient=transient)
    except AuvctlError as exc:
        fail(exc)
    tell(f"figures: {', '.join(str(p) for p in paths) or 'none (no samples)'}")


def choices(kind: type[StrEnum]) -> str:
    """The metavar of an option that takes one of an enumeration's values: ``[table|json|csv]``."""
    return f"[{'|'.join(kind)}]"


def comma_list(text: str) -> list[str]:
    """``a, b,,c`` as ``['a', 'b', 'c']``: the names of a comma-separated option."""
    return [item.strip() for item in text.split(",") if item.strip()]


def metric_names(text: str | None) -> list[str]:
    """The --metrics list, each name checked (all metrics when not given)."""
    from auvctl.analysis.report import select_metrics

    return select_metrics(comma_list(text) if text else None)


def key_values(items: list[str], option: str) -> dict[str, str]:
    """``key.path=TEXT`` options as a dict; exit 2 on a malformed one."""
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip() or not text.strip():
            fail(AuvctlError(f"{option} '{shown(item)}' is not key.path=VALUES"))
        out[key.strip()] = text.strip()
    return out


class Executor(StrEnum):
    """Where the runs of a sweep or tune execute."""

    local = "local"
    dask = "dask"


WorkersOption = Annotated[
    int | None,
    typer.Option(metavar="N", help="Local worker processes, or local Dask workers (default: all cores).", min=1),
]
ExecutorOption = Annotated[
    Executor, typer.Option(metavar=choices(Executor), help="Where runs execute: local processes, or Dask.")
]
SchedulerOption = Annotated[
    str | None,
    typer.Option(metavar="ADDRESS",
                 help="With --executor dask: address of an existing scheduler, e.g. tcp://host:8786 "
                 "(default: start a local cluster)."),
]


@contextmanager
def executor_for(executor: Executor, scheduler: str | None,
                 workers: int | None) -> Iterator[LocalExecutor | DaskExecutor]:
    """The executor ``--executor``, ``--scheduler`` and ``--workers`` ask for, for the block (Dask imported
    only when asked; its client, and the local cluster it started, shut down at the block's end)."""
    from auvctl.studies.executors import DaskExecutor, LocalExecutor

    runner: LocalExecutor | DaskExecutor
    match executor:
        case Executor.local:
            runner = LocalExecutor(workers)
        case Executor.dask:
            runner = DaskExecutor(scheduler, workers)
        case _:
            assert_never(executor)
    try:
        yield runner
    finally:
        if isinstance(runner, DaskExecutor):
            runner.close()
