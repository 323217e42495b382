"""The output folders of sweeps and tunes: their file names, defined here once, and their creation.

A sweep folder holds ``SWEEP_SPEC`` (the resolved sweep), ``MANIFEST`` (one JSON line per finished
run) and the logs under ``SWEEP_RUNS``; a tune folder holds ``TUNE_SPEC``, ``HISTORY`` (one JSON
line per evaluated parameter set), ``BEST`` (the best set as an overlay) and ``CONVERGENCE``. The
studies write them; the readers (statistics, reports, folder detection) import these names.
"""

from __future__ import annotations

from pathlib import Path

from auvctl.core.errors import OutputError
from auvctl.io.atomic import atomic_write_text, check_folder_target, check_target, make_folder

SWEEP_SPEC = "sweep.yaml"
MANIFEST = "manifest.jsonl"
SWEEP_RUNS = "runs"
TUNE_SPEC = "tune.yaml"
HISTORY = "history.jsonl"
BEST = "best.yaml"
CONVERGENCE = "convergence.png"
SUITE_SPEC = "suite-run.yaml"  # a suite run's folder: what was asked, its manifest, logs and scorecard
SCORECARD = "scorecard.json"


def prepare_study_folder(folder: Path, spec_file: str, spec_yaml: str, resume: bool, what: str, data_file: str,
                         subfolders: tuple[str, ...] = (), files: tuple[str, ...] = ()) -> None:
    """Create a sweep's or tune's output folder with its resolved definition ``spec_file``, or check
    that ``resume`` continues the same ``what`` there (``OutputError`` otherwise). The folder, its
    ``subfolders`` and the files the study writes there (``spec_file``, ``data_file``, ``files``)
    must be folders and regular files, or not exist yet: nothing else is read, written or replaced."""
    check_folder_target(folder)
    for sub in subfolders:
        check_folder_target(folder / sub)
    for name in (spec_file, data_file, *files):
        check_target(folder / name, overwrite=True)
    existing = folder / spec_file
    if existing.exists():
        if not resume:
            raise OutputError(f"{folder}: holds a {what} already",
                              hint="pass --resume to continue it, or choose another --out")
        if existing.read_text(encoding="utf-8") != spec_yaml:
            raise OutputError(f"{folder}: holds a different {what} ({spec_file} differs); not resumed",
                              hint=f"resume with the same {what} definition, or choose another --out")
        return
    if (folder / data_file).exists():
        raise OutputError(f"{folder}: holds a {data_file} but no {spec_file}; not overwritten",
                          hint="choose another --out")
    for sub in ("", *subfolders):
        make_folder(folder / sub)
    atomic_write_text(existing, spec_yaml, overwrite=False)
