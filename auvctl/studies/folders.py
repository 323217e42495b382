"""Where runs and studies write by default, and what a folder handed to the command line holds.

These are decisions of the library, not of the command line: the default output paths under
``runs/``, how a report tells a tune's or a sweep's folder from logs (by the file each study
writes), the tuned values found in a folder of tunes, and the metrics a sweep report shows.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from enum import StrEnum
from pathlib import Path

from auvctl.core.errors import AuvctlError, OutputError
from auvctl.io.names import safe_name
from auvctl.io.study_folder import BEST, HISTORY, MANIFEST, SCORECARD, SUITE_SPEC

RUNS = Path("runs")  # the default root of every output, relative to the working directory
SWEEP_METRICS = ("pos_err_max", "pos_err_rms_after", "pos_err_final", "sat_frac_tau_r")  # a sweep report's default


class FolderKind(StrEnum):
    """What ``auvctl report`` was given: logs, a sweep's output folder, a tune's, or a suite run's (its
    folder or a scorecard JSON file)."""

    LOGS = "logs"
    SWEEP = "sweep"
    TUNE = "tune"
    SUITE = "suite"


class FileKind(StrEnum):
    """What a YAML input file is: a scenario, a sweep (it names its ``scenario``) or a tune (its ``scenarios``)."""

    SCENARIO = "scenario"
    SWEEP = "sweep"
    TUNE = "tune"


def file_kind(data: object) -> FileKind:
    """A file's kind by its top-level keys: a mapping with no ``trajectory`` that names a ``scenario`` is a
    sweep, one that names ``scenarios`` a tune; anything else is read as a scenario."""
    if isinstance(data, dict) and "trajectory" not in data:
        if "scenario" in data:
            return FileKind.SWEEP
        if "scenarios" in data:
            return FileKind.TUNE
    return FileKind.SCENARIO


def report_kind(paths: Sequence[str | Path]) -> FolderKind:
    """A single folder holding a tune's history is a tune, one holding a suite run's spec or scorecard (or
    a single JSON file: a scorecard) a suite run, one holding a sweep's manifest a sweep; anything else is
    logs, folders of logs or glob patterns."""
    if len(paths) == 1:
        folder = Path(paths[0])
        if (folder / HISTORY).is_file():
            return FolderKind.TUNE
        if (folder / SUITE_SPEC).is_file() or (folder / SCORECARD).is_file() or folder.suffix == ".json":
            return FolderKind.SUITE
        if (folder / MANIFEST).is_file():
            return FolderKind.SWEEP
    return FolderKind.LOGS


def default_log(scenario: str, tuned: bool = False, overrides: Sequence[str] = ()) -> Path:
    """``runs/NAME.h5``: where ``auvctl run`` writes a scenario's log; ``runs/NAME-tuned.h5`` with tuned
    values (``--params``), so that a tuned run does not take the untuned one's place; with ``--set``
    overrides, ``runs/NAME-HASH.h5`` (``overrides_suffix``), so that variants never collide."""
    return RUNS / f"{scenario}{'-tuned' if tuned else ''}{overrides_suffix(overrides)}.h5"


SUFFIX_DIGITS = 8  # hex digits of the overrides' hash in a default log name: 4e9 values, collisions unlikely


def overrides_suffix(overrides: Sequence[str]) -> str:
    """``-HASH`` for a run's ``--set`` overrides ("" for none): the first ``SUFFIX_DIGITS`` hex digits of
    SHA-256 over the overrides, each with the blanks around its key and value dropped, sorted and
    deduplicated; so the same overrides in any order give the same name, and any change another."""
    items = sorted({f"{key.strip()}={value.strip()}" for key, _, value in (o.partition("=") for o in overrides)})
    if not items:
        return ""
    return "-" + hashlib.sha256("\n".join(items).encode()).hexdigest()[:SUFFIX_DIGITS]


def default_compare_folder(scenario: str) -> Path:
    """``runs/NAME-compare``: where ``auvctl compare`` writes one log per controller."""
    return RUNS / f"{scenario}-compare"


def default_sweep_folder(source: Path) -> Path:
    """``runs/sweeps/STEM``: a sweep's folder, named after its sweep (or scenario) file."""
    return RUNS / "sweeps" / source.stem


def default_tune_folder(controller: str) -> Path:
    """``runs/tune/CONTROLLER``: a tune's folder, named after the tuned controller (file-name safe)."""
    return RUNS / "tune" / safe_name(controller)


def prepare_log(path: Path, overwrite: bool) -> None:
    """Check, before a run, that its log and metrics file may be written, creating the log's missing
    folders (``make_parents``); an ``AuvctlError`` otherwise, with no folder left behind."""
    from auvctl.io.atomic import check_output, check_target
    from auvctl.io.log import metrics_path

    check_target(path, overwrite)
    check_target(metrics_path(path), overwrite)
    created = make_parents(path.parent)
    try:
        check_output(path, overwrite)
        check_output(metrics_path(path), overwrite)
    except AuvctlError:
        remove_folders(created)
        raise


def make_parents(folder: Path) -> list[Path]:
    """Create ``folder`` and its missing parents (outermost first), all or none: on a failure the ones
    created are removed again and an ``OutputError`` raised. Returns the folders created."""
    from auvctl.io.atomic import check_folder_target

    missing = [p for p in (folder, *folder.parents) if not os.path.lexists(p)][::-1]
    created: list[Path] = []
    try:
        for path in missing:
            check_folder_target(path)
            try:
                path.mkdir()
            except FileExistsError:  # made meanwhile by someone else: theirs, not removed
                check_folder_target(path)
                continue
            created.append(path)
    except OSError as exc:
        remove_folders(created)
        raise OutputError(f"cannot create the folder {folder}: {exc.strerror}") from None
    except AuvctlError:
        remove_folders(created)
        raise
    return created


def remove_folders(created: list[Path]) -> None:
    """Remove the (empty) folders ``make_parents`` created, innermost first; what cannot go stays."""
    for path in reversed(created):
        try:
            path.rmdir()
        except OSError:
            break


def tuned_files(folder: Path) -> list[Path]:
    """Every ``folder/*/best.yaml`` (one ``auvctl tune --out`` per controller), then every
    ``folder/NAME.best.yaml`` (best files gathered in one folder, as results/tuned), each sorted; an
    error if none."""
    found = sorted(folder.glob(f"*/{BEST}")) + sorted(folder.glob(f"*.{BEST}"))
    if not found:
        raise AuvctlError(f"{folder}: no */{BEST} or *.{BEST} in it",
                          hint="give the folder holding one auvctl tune --out per controller, or their "
                          f"NAME.{BEST} files")
    return found


def tuned_overlays(params: Sequence[Path], tuned: Path | None) -> dict[str, list[str]]:
    """Tuned ``--set`` overrides by controller, from the overlay files ``params`` and those of the
    folder of tunes ``tuned``; each must name its controller, and a controller is tuned once."""
    from auvctl.config.overlay import read_overlay

    files = [*params, *(tuned_files(tuned) if tuned is not None else [])]
    out: dict[str, list[str]] = {}
    for path in files:
        overlay = read_overlay(path)
        if overlay.controller is None:
            raise AuvctlError(f"{path}: names no controller; compare needs to know which one it tunes")
        if overlay.controller in out:
            raise AuvctlError(f"{path}: a second set of tuned values for {overlay.controller}")
        out[overlay.controller] = overlay.set
    return out


def check_figures(folder: Path, prefix: str, fmt: str) -> None:
    """Check, before any work, that ``plot_all``'s figures may go into ``folder``: a folder (or
    nothing yet) holding regular files (or nothing) where they go; an ``OutputError`` otherwise."""
    from auvctl.analysis.plots import figure_paths
    from auvctl.io.atomic import check_folder_target, check_target

    check_folder_target(folder)
    for path in figure_paths(folder, prefix, fmt):
        check_target(path, overwrite=True)
