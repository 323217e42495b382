"""What the commands tell on stderr while they work: the scenario lint's warnings, what loading a
scenario changed, numba's compile notices and a run's progress bar (printed by ``auvctl.cli.console``)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from auvctl.cli.console import EXIT_CHECK_FAILED, emit, note, progress, tell, warning

if TYPE_CHECKING:
    from auvctl.analysis.gate import GateReport
    from auvctl.analysis.render import Format
    from auvctl.config.scenario import Scenario
    from auvctl.engine.bind import CompileEvent


def tell_compile(event: CompileEvent) -> None:
    """The line on stderr when numba starts compiling a controller on a plant, and the one when it is done; a
    warning when the pair is outside numba's subset and runs uncompiled."""
    part = "" if event.part == "integrator" else f" ({event.part})"
    if event.uncompiled is not None:
        warning(event.uncompiled)
    elif event.seconds is None:
        tell(f"compiling {event.controller} on {event.plant}{part} (once; cached) ...")
    else:
        tell(f"... {'failed after' if event.failed else 'done in'} {event.seconds:.1f} s")


def tell_notes(notes: list[str]) -> None:
    """What loading the scenario changed beyond what was asked (a switched controller's gains left out)."""
    for text in notes:
        note(text)


def lint(scenario: Scenario, source: Path) -> None:
    """The scenario lint's warnings on stderr (``auvctl.config.lint``): settings that cannot work as meant."""
    from auvctl.config.lint import lint_scenario

    for finding in lint_scenario(scenario):
        warning(f"{source}: {finding}")


@contextmanager
def run_progress(scenario: Scenario) -> Iterator[Callable[[float], None] | None]:
    """A run's monitor (``auvctl.studies.runs.RunRequest.monitor``): a progress bar of simulated time on
    stderr (when the console animates), and a line when numba compiles (whether or not stderr is a terminal)."""
    from auvctl.engine.bind import compile_notices

    with compile_notices(tell_compile), progress(
            "{task.description}", "t = {task.completed:.0f} / {task.total:.0f} s",
            total=scenario.t_end, description=f"simulating {scenario.name} / {scenario.controller.name}") as update:
        yield None if update is None else (lambda t: update(completed=t))


def end_gate(done: GateReport, fmt: Format) -> None:
    """How ``suite compare`` and ``report NEW --baseline BASE`` (suite runs) end: the gate's findings on
    stdout as ``fmt``; on stderr the entries left unpaired, the JUnit file and the verdict; exit 1 when a
    case fails the gate."""
    from auvctl.analysis.gate import gate_output, gate_verdict

    if done.unpaired:
        note(f"not compared (no entry of that label in the other scorecard): {', '.join(done.unpaired)}")
    emit(gate_output(done), fmt)
    if done.junit is not None:
        tell(f"junit: {done.junit}")
    for line in gate_verdict(done):
        tell(line)
    if done.failing:
        raise typer.Exit(EXIT_CHECK_FAILED)


@contextmanager
def uncompiled_warnings() -> Iterator[None]:
    """Within the block, a warning on stderr when a controller (or vehicle) of the runs is outside numba's subset
    and runs uncompiled: a study's notices, which do not tell numba's compile progress."""
    from auvctl.engine.bind import compile_notices

    def warn(event: CompileEvent) -> None:
        if event.uncompiled is not None:
            warning(event.uncompiled)

    with compile_notices(warn):
        yield
