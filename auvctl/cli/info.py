"""``auvctl validate``, ``controllers``, ``vehicles`` and ``metrics``: what a scenario or the registries hold."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, assert_never

import typer

from auvctl.analysis import render
from auvctl.cli.console import EXIT_USAGE, note, print_error, print_json, print_table, print_text, session, warning
from auvctl.cli.help import examples
from auvctl.cli.notices import lint, tell_notes
from auvctl.cli.options import (
    ControllerOption,
    RegistryJsonOption,
    ScenariosArgument,
    SetOption,
    allow_plugins_until_exit,
)
from auvctl.core.errors import AuvctlError

if TYPE_CHECKING:
    from auvctl.config.scenario import Scenario

VALIDATE_EPILOG = examples(
    "auvctl validate scenarios/paper_case2.yaml",
    "auvctl validate scenarios/*.yaml",
    "auvctl validate my.yaml --set duration=60",
    "auvctl validate scenarios/paper_case1.yaml --controller smc",
    "auvctl validate scenarios/sweeps/paper_case2_robustness.yaml",
)
CONTROLLERS_EPILOG = examples(
    "auvctl controllers",
    "auvctl controllers --json",
)
VEHICLES_EPILOG = examples(
    "auvctl vehicles",
    "auvctl vehicles --json",
)
METRICS_EPILOG = examples(
    "auvctl metrics",
    "auvctl metrics --json",
)


ValidateAllowPluginsOption = Annotated[bool, typer.Option(
    "--allow-plugins", callback=allow_plugins_until_exit,
    help="Accept the module:attribute controllers and vehicles that the files or the options name: only their syntax "
    "is checked, nothing is imported (their module is imported when the scenario runs, with its own opt-in).")]
ExplainOption = Annotated[bool, typer.Option(
    "--explain", help="Also print the pieces a scenario's trajectory became: one line each (type, start, end, times).")]


def validate(scenarios: ScenariosArgument, controller: ControllerOption = None, overrides: SetOption = None,
             allow_plugins: ValidateAllowPluginsOption = False, explain: ExplainOption = False) -> None:
    """Check scenario, sweep and tune files without running them; one summary line per valid file, the
    errors of the others, and the scenario lint's warnings on stderr.

    A sweep file is checked with its scenario and each axis's key; a tune file with its training
    scenarios and each range (--set and --controller apply to them). Exit 2 if any file is invalid
    (all files are checked). Nothing is imported: a module:attribute controller or vehicle is an error
    without --allow-plugins, and with it only its syntax is checked (a note on stderr says its module
    is imported when the scenario runs).
    """
    from auvctl.core.registry import no_imports

    failed = False
    for path in scenarios:
        notes: list[str] = []
        try:
            with no_imports():  # whatever the file kind and the options: no module:attribute is imported
                summary = validate_file(path, overrides or [], controller, notes, explain)
        except AuvctlError as exc:
            if session.debug:
                raise
            print_error(exc)
            failed = True
            continue
        tell_notes(notes)
        print_text(summary)
    if failed:
        raise typer.Exit(EXIT_USAGE)


def validate_file(path: Path, overrides: list[str], controller: str | None, notes: list[str],
                  explain: bool = False) -> str:
    """Validate one scenario, sweep or tune file (read once; its kind from its keys) and lint its
    scenario; the summary line (with a scenario's packed pieces, ``explain``), or an ``AuvctlError``."""
    from auvctl.config.reading import node_marks, parse_scenario, read_scenario_text
    from auvctl.config.specfile import SpecSource
    from auvctl.config.strict_yaml import load
    from auvctl.studies.folders import FileKind, file_kind

    text = read_scenario_text(path)
    node, data = load(text, str(path))
    kind = file_kind(data)
    if kind is FileKind.SCENARIO:
        sc = parse_scenario(text, str(path), overrides, base_dir=path.resolve().parent, import_plugins=False,
                            controller=controller, notes=notes)
        summary = scenario_summary(path, sc)
        if explain:
            from auvctl.config.paths import explain as explain_pieces
            from auvctl.physics.trajectory import Trajectory

            summary = "\n".join([summary, *explain_pieces(Trajectory(sc.trajectory))])
        return summary
    source = SpecSource(str(path), data, node_marks(node) if node is not None else {})
    extra: dict[str, Any] = {"set": overrides} if overrides else {}
    match kind:
        case FileKind.SWEEP:
            from auvctl.studies.sweep import check_sweep, sweep_of

            if controller is not None:
                extra["controllers"] = [controller]
            sweep = sweep_of(source, extra)
            base = check_sweep(sweep, path.resolve().parent, {}, source, import_plugins=False, loaded=lint)
            points = math.prod(len(values) for values in sweep.grid.values())
            n_controllers = len(sweep.controllers) or 1
            return (f"{path}: ok: sweep of '{base.name}', {n_controllers * points * sweep.samples} runs "
                    f"({n_controllers} controller(s) x {points} grid point(s) x {sweep.samples} sample(s))")
        case FileKind.TUNE:
            from auvctl.studies.tune_spec import tune_of

            if controller is not None:
                extra["controller"] = controller
            tune = tune_of(source, path.resolve().parent, extra)
            return (f"{path}: ok: tune of {tune.controller} on {len(tune.scenarios)} scenario(s), "
                    f"{len(tune.params)} parameter(s), budget {tune.budget}")
        case _:
            assert_never(kind)


def scenario_summary(path: Path, sc: Scenario) -> str:
    """A valid scenario's line, after its notes on plugin references and its lint's warnings on stderr."""
    from auvctl.physics.trajectory import Trajectory

    for key_path, name in sc.plugin_references().items():
        checked = "parameters" if key_path == "plant.vehicle" else "gains and options"
        note(f"{path}: {key_path}: '{name}' is a module:attribute reference, imported only when the "
             f"scenario runs; its {checked} are not checked here")
    lint(sc, path)
    traj = Trajectory(sc.trajectory)
    jumps = traj.position_jumps()
    allowed = f", {len(jumps)} position jump(s) allowed" if jumps else ""
    return (f"{path}: ok: '{sc.name}', {sc.t_end:g} s, {len(traj.table)} trajectory piece(s){allowed}, "
            f"controller {sc.controller.name}, plant {sc.plant.vehicle}, integrator {sc.integrator.method}")


def print_registry(specs: list, problems: dict[str, str], as_json: bool,
                   rows: Callable[[Any], list[tuple[str, Any, str]]]) -> None:
    """A registry (controllers or vehicles): its plugins' load problems on stderr, then each spec as
    JSON or as a table of ``rows(spec)``: (parameter, default, description)."""
    for name, problem in problems.items():
        warning(f"plugin '{name}' not loaded: {problem}")
    if as_json:
        print_json([s.describe() for s in specs])
        return
    for spec in specs:
        print_table(render.registry_table(f"{spec.name} (v{spec.version}): {spec.description}", rows(spec)))


def controllers(as_json: RegistryJsonOption = False) -> None:
    """List the registered controllers with their parameters and defaults."""
    from auvctl.controllers import list_controllers, plugin_errors

    def rows(spec: Any) -> list[tuple[str, Any, str]]:
        d = spec.describe()
        return [(f"{kind}.{name}", info["default"], info["description"]) for kind in ("gains", "options")
                for name, info in d[kind].items()]

    print_registry(list_controllers(), plugin_errors(), as_json, rows)


def vehicles(as_json: RegistryJsonOption = False) -> None:
    """List the registered plant vehicles with their parameters and defaults (scenario key plant.vehicle)."""
    from auvctl.vehicles import list_vehicles, plugin_errors

    def rows(spec: Any) -> list[tuple[str, Any, str]]:
        return [(name, info["default"], info["description"]) for name, info in spec.describe()["params"].items()]

    print_registry(list_vehicles(), plugin_errors(), as_json, rows)


def metrics(
    as_json: Annotated[bool, typer.Option("--json", help="Print the metric definitions as JSON.")] = False,
) -> None:
    """List every metric with its unit, definition and whether lower is better (plugins: entry points
    auvctl.metrics)."""
    from auvctl.analysis.metrics import plugin_errors

    for name, problem in plugin_errors().items():
        warning(f"metric plugin '{name}' not loaded: {problem}")
    if as_json:
        print_json(render.metric_definitions())
    else:
        print_table(render.metric_definitions_table())
