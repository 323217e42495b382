"""``auvctl validate``, ``controllers``, ``vehicles`` and ``metrics``: what a scenario or the registries hold."""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any

import typer

from auvctl.analysis import render
from auvctl.cli.console import EXIT_USAGE, note, print_error, print_json, print_table, print_text, session, warning
from auvctl.cli.help import examples
from auvctl.cli.options import AllowPluginsOption, RegistryJsonOption, ScenariosArgument, SetOption
from auvctl.core.errors import AuvctlError

VALIDATE_EPILOG = examples(
    "auvctl validate scenarios/paper_case2.yaml",
    "auvctl validate scenarios/*.yaml",
    "auvctl validate my.yaml --set duration=60",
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


def validate(scenarios: ScenariosArgument, overrides: SetOption = None,
             allow_plugins: AllowPluginsOption = False) -> None:
    """Check scenarios without running them; one summary line per valid file, the errors of the others.

    Exit 2 if any file is invalid (all files are checked). Nothing is imported: a module:attribute
    controller or vehicle is an error without --allow-plugins, and with it only its syntax is checked
    (a note on stderr says its module is imported when the scenario runs).
    """
    from auvctl.config.scenario import load_scenario
    from auvctl.physics.trajectory import Trajectory

    failed = False
    for scenario in scenarios:
        try:
            sc = load_scenario(scenario, overrides or [], import_plugins=False)
        except AuvctlError as exc:
            if session.debug:
                raise
            print_error(exc)
            failed = True
            continue
        for key_path, name in sc.plugin_references().items():
            checked = "parameters" if key_path == "plant.vehicle" else "gains and options"
            note(f"{scenario}: {key_path}: '{name}' is a module:attribute reference, imported only when the "
                 f"scenario runs; its {checked} are not checked here")
        traj = Trajectory(sc.trajectory)
        jumps = traj.position_jumps()
        allowed = f", {len(jumps)} position jump(s) allowed" if jumps else ""
        print_text(
            f"{scenario}: ok: '{sc.name}', {sc.t_end:g} s, {len(traj.table)} trajectory piece(s){allowed}, "
            f"controller {sc.controller.name}, plant {sc.plant.vehicle}, integrator {sc.integrator.method}"
        )
    if failed:
        raise typer.Exit(EXIT_USAGE)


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
    """List every metric with its unit, definition and whether lower is better."""
    if as_json:
        print_json(render.metric_definitions())
    else:
        print_table(render.metric_definitions_table())
