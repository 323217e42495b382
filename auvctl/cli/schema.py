"""``auvctl schema``: the JSON Schema of scenario, sweep or tune files (for editors, docs/scenario.md) or run rows."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated, assert_never

import typer

from auvctl.cli.console import fail, print_json, tell
from auvctl.cli.help import examples
from auvctl.cli.options import choices
from auvctl.core.errors import AuvctlError

EPILOG = examples(
    "auvctl schema > scenario.json",
    "auvctl schema --kind sweep --out schemas/sweep.json",
) + "\n\nThen start a YAML file with: # yaml-language-server: $schema=scenario.json"


class SchemaKind(StrEnum):
    scenario = "scenario"
    sweep = "sweep"
    tune = "tune"
    run = "run"


def generate(kind: SchemaKind) -> dict:
    """The schema of ``kind`` files, from their models (and the registered controllers and vehicles)."""
    from auvctl.config.schema import model_schema, scenario_schema

    if kind is SchemaKind.scenario:
        return scenario_schema()
    if kind is SchemaKind.sweep:
        from auvctl.studies.sweep import SweepSpec

        return model_schema(SweepSpec, kind)
    if kind is SchemaKind.tune:
        from auvctl.studies.tune_spec import TuneSpec

        return model_schema(TuneSpec, kind)
    if kind is SchemaKind.run:
        from auvctl.analysis.metrics import run_schema

        return run_schema()
    assert_never(kind)


def schema(
    kind: Annotated[SchemaKind, typer.Option("--kind", "-k", metavar=choices(SchemaKind),
                                             help="Which files the schema describes.")] = (
        SchemaKind.scenario
    ),
    out: Annotated[
        Path | None, typer.Option("--out", "-o", metavar="FILE",
                                  help="Write the schema to this file (replaced; its folders made) instead of stdout.")
    ] = None,
) -> None:
    """Print the JSON Schema (draft 2020-12) of scenario, sweep or tune files: every key with its
    description and units, for editors that complete and check YAML (the YAML language server).
    With --kind run: of a run's JSON row (run --json, NAME.metrics.json), every registered metric named.

    Gains and options follow controller.name, and plant.params follows plant.vehicle, for the
    controllers and vehicles registered here (auvctl controllers, auvctl vehicles).
    """
    from auvctl.analysis.render import json_text
    from auvctl.io.atomic import atomic_write_text, make_folder

    data = generate(kind)
    if out is None:
        print_json(data)
        return
    try:
        make_folder(out.parent)  # as every command's --out: a missing folder is made (README's exit codes)
        atomic_write_text(out, json_text(data) + "\n", overwrite=True)
    except AuvctlError as exc:
        fail(exc)
    tell(f"wrote {out}")
