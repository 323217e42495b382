"""Where runs and studies write by default, and what a folder handed to the command line holds.

These are decisions of the library, not of the command line: the default output paths under
``runs/``, how a report tells a tune's or a sweep's folder from logs (by the file each study
writes), the tuned values found in a folder of tunes, and the metrics a sweep report shows.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum
from pathlib import Path

from auvctl.core.errors import AuvctlError
from auvctl.io.names import safe_name
from auvctl.io.study_folder import BEST, HISTORY, MANIFEST

RUNS = Path("runs")  # the default root of every output, relative to the working directory
SWEEP_METRICS = ("pos_err_max", "pos_err_rms_after", "pos_err_final", "sat_frac_tau_r")  # a sweep report's default


class FolderKind(StrEnum):
    """What ``auvctl report`` was given: logs, a sweep's output folder or a tune's."""

    LOGS = "logs"
    SWEEP = "sweep"
    TUNE = "tune"


def report_kind(paths: Sequence[str | Path]) -> FolderKind:
    """A single folder holding a tune's history is a tune, one holding a sweep's manifest a sweep;
    anything else is logs, folders of logs or glob patterns."""
    if len(paths) == 1:
        folder = Path(paths[0])
        if (folder / HISTORY).is_file():
            return FolderKind.TUNE
        if (folder / MANIFEST).is_file():
            return FolderKind.SWEEP
    return FolderKind.LOGS


def default_log(scenario: str) -> Path:
    """``runs/NAME.h5``: where ``auvctl run`` writes a scenario's log."""
    return RUNS / f"{scenario}.h5"


def default_compare_folder(scenario: str) -> Path:
    """``runs/NAME-compare``: where ``auvctl compare`` writes one log per controller."""
    return RUNS / f"{scenario}-compare"


def default_sweep_folder(source: Path) -> Path:
    """``runs/sweeps/STEM``: a sweep's folder, named after its sweep (or scenario) file."""
    return RUNS / "sweeps" / source.stem


def default_tune_folder(controller: str) -> Path:
    """``runs/tune/CONTROLLER``: a tune's folder, named after the tuned controller (file-name safe)."""
    return RUNS / "tune" / safe_name(controller)


def prepare_log(path: Path, overwrite: bool, create_folder: bool) -> None:
    """Check, before a run, that its log and metrics file may be written (``create_folder``: make the
    log's folder first, as for the default ``runs/``); an ``AuvctlError`` otherwise."""
    from auvctl.io.atomic import check_output, make_folder
    from auvctl.io.log import metrics_path

    if create_folder:
        make_folder(path.parent)
    check_output(path, overwrite)
    check_output(metrics_path(path), overwrite)


def tuned_files(folder: Path) -> list[Path]:
    """Every ``folder/*/best.yaml`` (one ``auvctl tune --out`` per controller), sorted; an error if none."""
    found = sorted(folder.glob(f"*/{BEST}"))
    if not found:
        raise AuvctlError(f"{folder}: no */{BEST} in it",
                          hint="give the folder holding one auvctl tune --out per controller")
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
