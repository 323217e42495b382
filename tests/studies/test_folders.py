"""auvctl.studies.folders: default output paths, what a folder given to report holds, tuned values of a folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from auvctl.core.errors import AuvctlError
from auvctl.io.log import metrics_path
from auvctl.studies import folders
from auvctl.studies.folders import FolderKind


def test_default_paths():
    assert folders.default_log("paper_case1") == Path("runs/paper_case1.h5")
    assert folders.default_compare_folder("paper_case2") == Path("runs/paper_case2-compare")
    assert folders.default_sweep_folder(Path("scenarios/sweeps/robust.yaml")) == Path("runs/sweeps/robust")
    assert folders.default_tune_folder("smc") == Path("runs/tune/smc")
    assert folders.default_tune_folder("pkg.mod:SPEC") == Path("runs/tune/pkg.mod_SPEC")


def test_report_kind_by_the_file_each_study_writes(tmp_path):
    tune, sweep, logs = tmp_path / "tune", tmp_path / "sweep", tmp_path / "logs"
    for folder in (tune, sweep, logs):
        folder.mkdir()
    (tune / "history.jsonl").write_text("")
    (sweep / "manifest.jsonl").write_text("")
    (logs / "a.h5").write_text("")
    assert folders.report_kind([str(tune)]) is FolderKind.TUNE
    assert folders.report_kind([sweep]) is FolderKind.SWEEP
    assert folders.report_kind([str(logs)]) is FolderKind.LOGS
    assert folders.report_kind([str(tune), str(sweep)]) is FolderKind.LOGS  # several paths are always logs
    (sweep / "history.jsonl").mkdir()  # a folder named like the history is not one
    assert folders.report_kind([sweep]) is FolderKind.SWEEP


def test_report_kind_of_a_suite_run(tmp_path):
    """A suite run's folder holds a manifest too; its spec (before the scorecard exists) or its scorecard
    makes it a suite run, as does a JSON file given alone (a scorecard: a log is HDF5)."""
    suite, done = tmp_path / "suite", tmp_path / "done"
    for folder in (suite, done):
        folder.mkdir()
        (folder / "manifest.jsonl").write_text("")
    (suite / "suite-run.yaml").write_text("")
    (done / "scorecard.json").write_text("")
    assert folders.report_kind([suite]) is FolderKind.SUITE
    assert folders.report_kind([str(done)]) is FolderKind.SUITE
    assert folders.report_kind([str(done / "scorecard.json")]) is FolderKind.SUITE
    assert folders.report_kind([str(done / "scorecard.json"), str(suite)]) is FolderKind.LOGS
    (suite / "suite-run.yaml").unlink()
    assert folders.report_kind([suite]) is FolderKind.SWEEP


def overlay(path: Path, controller: str | None, value: float) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    head = "" if controller is None else f"controller: {controller}\n"
    path.write_text(head + f"set:\n  - controller.gains.k1={value}\n")
    return path


def test_tuned_overlays_from_files_and_a_folder_of_tunes(tmp_path):
    overlay(tmp_path / "tuned" / "smc" / "best.yaml", "smc", 2.0)
    overlay(tmp_path / "tuned" / "a_nb" / "best.yaml", "neso_backstepping", 3.0)
    extra = overlay(tmp_path / "no_neso.yaml", "no_neso", 4.0)
    assert folders.tuned_files(tmp_path / "tuned") == [tmp_path / "tuned" / "a_nb" / "best.yaml",
                                                       tmp_path / "tuned" / "smc" / "best.yaml"]
    assert folders.tuned_overlays([extra], tmp_path / "tuned") == {
        "no_neso": ["controller.gains.k1=4.0"], "neso_backstepping": ["controller.gains.k1=3.0"],
        "smc": ["controller.gains.k1=2.0"]}
    assert folders.tuned_overlays([], None) == {}


def test_tuned_files_of_a_folder_of_best_files(tmp_path):
    """A folder of NAME.best.yaml files (as results/tuned holds) is a folder of tunes too; its other
    files (NAME.tune.yaml, notes) are not read."""
    overlay(tmp_path / "los_pid.best.yaml", "los_pid", 5.0)
    overlay(tmp_path / "smc.best.yaml", "smc", 6.0)
    (tmp_path / "smc.tune.yaml").write_text("not an overlay: [\n")
    assert folders.tuned_files(tmp_path) == [tmp_path / "los_pid.best.yaml", tmp_path / "smc.best.yaml"]
    assert folders.tuned_overlays([], tmp_path) == {"los_pid": ["controller.gains.k1=5.0"],
                                                    "smc": ["controller.gains.k1=6.0"]}


def test_tuned_overlays_errors(tmp_path):
    with pytest.raises(AuvctlError, match=r"no \*/best.yaml or \*.best.yaml in it") as exc:
        folders.tuned_overlays([], tmp_path)
    assert exc.value.hint.startswith("give the folder holding one auvctl tune --out per controller")
    anonymous = overlay(tmp_path / "x.yaml", None, 1.0)
    with pytest.raises(AuvctlError, match="names no controller; compare needs to know which one it tunes"):
        folders.tuned_overlays([anonymous], None)
    twice = overlay(tmp_path / "y.yaml", "smc", 1.0)
    with pytest.raises(AuvctlError, match="a second set of tuned values for smc"):
        folders.tuned_overlays([twice, twice], None)


def test_prepare_log_checks_both_files_and_makes_the_missing_folders(tmp_path):
    log = tmp_path / "runs" / "deep" / "a.h5"
    folders.prepare_log(log, overwrite=False)
    assert log.parent.is_dir() and not log.exists()
    metrics_path(log).write_text("{}")
    with pytest.raises(AuvctlError, match="exists"):
        folders.prepare_log(log, overwrite=False)
    folders.prepare_log(log, overwrite=True)


def test_prepare_log_leaves_no_half_made_folders(tmp_path):
    blocker = tmp_path / "a" / "b"
    blocker.parent.mkdir()
    blocker.write_text("a file where a folder should be")
    with pytest.raises(AuvctlError, match="cannot create the folder"):
        folders.prepare_log(blocker / "c" / "d" / "x.h5", overwrite=False)
    with pytest.raises(AuvctlError, match="not a folder|cannot create"):  # the last one fails: n and m go again
        folders.make_parents(tmp_path / "n" / "m" / ("x" * 300))
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a", "b"]
    made = folders.make_parents(tmp_path / "n" / "m")
    assert made == [tmp_path / "n", tmp_path / "n" / "m"] and made[-1].is_dir()


def test_default_log_of_a_tuned_run_is_its_own():
    assert folders.default_log("paper_case1", tuned=True) == Path("runs/paper_case1-tuned.h5")


def test_sweep_metrics_are_metrics():
    from auvctl.analysis.metrics import METRICS

    assert set(folders.SWEEP_METRICS) <= set(METRICS)
