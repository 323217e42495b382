"""Outputs only ever replace regular files (issue 14, class 5): a FIFO, a device node, a symbolic
link to one, a dangling link or a folder at an output's place is refused before any work (exit 2),
with or without --force, for logs, metrics files, figures and study folders; and the final rename
does not replace what appeared at the path meanwhile.

Device nodes are made in the test's folder (``os.mknod``, as root), never written at ``/dev``.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

import auvctl
from auvctl.core.errors import AuvctlError, OutputError
from auvctl.core.registry import allow_plugins
from auvctl.io.atomic import TMP_SUFFIX, atomic_write, atomic_write_text, check_output, make_folder
from auvctl.io.jsonl import read_objects
from auvctl.io.log import write_log
from auvctl.io.study_folder import MANIFEST, SWEEP_RUNS, SWEEP_SPEC, prepare_study_folder
from tests.paths import FAULTS, SCENARIOS

BASE = FAULTS / "base.yaml"  # one second of Case 2 with SMC


@pytest.fixture(autouse=True)
def plugins_allowed() -> Iterator[None]:
    """base.yaml sits beside faults.py; nothing here imports it, but the CLI may look."""
    with allow_plugins():
        yield


def fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def device(path: Path) -> Path:
    """A character device like /dev/null (1, 3), made at ``path`` (root only)."""
    if os.geteuid() != 0:
        pytest.skip("making a device node needs root")
    os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    return path


def link(path: Path, target: Path | str) -> Path:
    path.symlink_to(target)
    return path


def kind(path: Path) -> str:
    """What ``path`` is, without following a link: to check that it was left alone."""
    mode = os.lstat(path).st_mode
    for test, name in ((stat.S_ISLNK, "link"), (stat.S_ISFIFO, "fifo"), (stat.S_ISCHR, "device"),
                       (stat.S_ISDIR, "folder"), (stat.S_ISREG, "file")):
        if test(mode):
            return name
    return "other"


NOT_FILES: dict[str, Callable[[Path], Path]] = {
    "fifo": fifo,
    "device": device,
    "link to a device": lambda p: link(p, device(p.with_name(p.name + ".dev"))),
    "link to a fifo": lambda p: link(p, fifo(p.with_name(p.name + ".fifo"))),
    "dangling link": lambda p: link(p, p.with_name("nowhere") / "x"),
    "folder": lambda p: (p.mkdir(), p)[1],
}


# ---------------------------------------------------------------------------------------------
# In the library


@pytest.mark.parametrize("what", list(NOT_FILES))
@pytest.mark.parametrize("overwrite", [False, True])
def test_check_output_refuses_what_is_not_a_regular_file(tmp_path, what, overwrite):
    path = NOT_FILES[what](tmp_path / "out.h5")
    before = kind(path)
    with pytest.raises(OutputError, match="is a folder|only a regular file"):
        check_output(path, overwrite=overwrite)
    with pytest.raises(OutputError):
        atomic_write_text(path, "x", overwrite=overwrite)
    assert kind(path) == before and not list(tmp_path.glob(f".*{TMP_SUFFIX}"))


def test_a_link_to_a_regular_file_is_followed(tmp_path):
    (tmp_path / "real.txt").write_text("old")
    path = link(tmp_path / "out.txt", "real.txt")
    with pytest.raises(OutputError, match="exists; not overwritten"):
        check_output(path)
    assert check_output(path, overwrite=True) == path
    atomic_write_text(path, "new", overwrite=True)
    assert kind(path) == "link" and (tmp_path / "real.txt").read_text() == "new"


@pytest.mark.parametrize("what", ["fifo", "link to a fifo", "dangling link"])
@pytest.mark.parametrize("overwrite", [False, True])
def test_what_appears_at_the_path_while_writing_is_not_replaced(tmp_path, what, overwrite):
    path = tmp_path / "out.txt"

    def write(tmp: str) -> None:  # the lost race: something takes the path after the checks
        Path(tmp).write_text("new")
        NOT_FILES[what](path)

    with pytest.raises(OutputError, match="appeared there while writing"):
        atomic_write(path, write, overwrite)
    assert kind(path) in ("fifo", "link") and not list(tmp_path.glob(f".*{TMP_SUFFIX}"))


def test_a_regular_file_appearing_while_writing_is_kept_without_overwrite(tmp_path):
    path = tmp_path / "out.txt"

    def write(tmp: str) -> None:
        Path(tmp).write_text("new")
        path.write_text("theirs")

    with pytest.raises(OutputError, match="exists; not overwritten"):
        atomic_write(path, write, overwrite=False)
    assert path.read_text() == "theirs"
    atomic_write(path, lambda tmp: Path(tmp).write_text("new"), overwrite=True)
    assert path.read_text() == "new"


def test_logs_and_figures_refuse_a_fifo(tmp_path):
    r = auvctl.simulate(auvctl.load_scenario(BASE, ["duration=0.2"]))
    with pytest.raises(OutputError, match="FIFO"):
        write_log(r, fifo(tmp_path / "a.h5"), overwrite=True)
    from auvctl.analysis.plots import pyplot, save

    fig = pyplot().figure()
    with pytest.raises(OutputError, match="FIFO"):
        save(fig, fifo(tmp_path / "a.png"))
    assert kind(tmp_path / "a.h5") == kind(tmp_path / "a.png") == "fifo"


@pytest.mark.parametrize("what", ["fifo", "dangling link", "file"])
def test_a_folder_must_be_a_folder(tmp_path, what):
    path = tmp_path / "study"
    if what == "file":
        path.write_text("x")
    else:
        NOT_FILES[what](path)
    with pytest.raises(OutputError, match="not a folder"):
        make_folder(path)
    with pytest.raises(OutputError, match="not a folder"):
        prepare_study_folder(path, SWEEP_SPEC, "a: 1\n", False, "sweep", MANIFEST, (SWEEP_RUNS,))


@pytest.mark.parametrize("name", [SWEEP_SPEC, MANIFEST, SWEEP_RUNS])
@pytest.mark.parametrize("resume", [False, True])
def test_a_study_folders_files_must_be_regular_files(tmp_path, name, resume):
    make_folder(tmp_path / "study")
    fifo(tmp_path / "study" / name)
    with pytest.raises(OutputError, match="FIFO"):  # refused, not opened: opening a FIFO would block
        prepare_study_folder(tmp_path / "study", SWEEP_SPEC, "a: 1\n", resume, "sweep", MANIFEST, (SWEEP_RUNS,))


def test_reading_a_fifo_as_json_lines_is_refused(tmp_path):
    with pytest.raises(AuvctlError, match="not a regular file"):
        read_objects(fifo(tmp_path / MANIFEST))


# ---------------------------------------------------------------------------------------------
# Through the command line (in this process, as the console script runs it): exit 2 before anything is simulated


@pytest.mark.parametrize("what", ["fifo", "link to a device", "dangling link", "folder"])
def test_cli_run_refuses_a_non_regular_out_even_with_force(tmp_path, what, auvctl_cli):
    out = NOT_FILES[what](tmp_path / "out.h5")
    before = kind(out)
    r = auvctl_cli("run", str(BASE), "--out", str(out), "--force")
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "is a folder" in r.stderr or "only a regular file" in r.stderr
    assert kind(out) == before and not (tmp_path / "out.metrics.json").exists()
    if what == "dangling link":
        assert not (tmp_path / "nowhere").exists()


def test_cli_run_refuses_a_fifo_as_its_metrics_file(tmp_path, auvctl_cli):
    fifo(tmp_path / "out.metrics.json")
    r = auvctl_cli("run", str(BASE), "--out", str(tmp_path / "out.h5"), "--force")
    assert r.returncode == 2 and "FIFO" in r.stderr, r.stderr
    assert not (tmp_path / "out.h5").exists()  # refused before simulating


def test_cli_compare_refuses_non_regular_outputs_before_simulating(tmp_path, auvctl_cli):
    args = ["compare", str(BASE), "-c", "smc,no_neso", "--force"]
    r = auvctl_cli(*args, "--out", str(fifo(tmp_path / "cmp")))
    assert r.returncode == 2 and "not a folder" in r.stderr, r.stderr
    (tmp_path / "logs").mkdir()
    link(tmp_path / "logs" / "faults_base__no_neso.h5", tmp_path / "nowhere" / "x.h5")
    r = auvctl_cli(*args, "--out", str(tmp_path / "logs"))
    assert r.returncode == 2 and "dangling symbolic link" in r.stderr, r.stderr
    assert not (tmp_path / "logs" / "faults_base__smc.h5").exists()
    (tmp_path / "figs").mkdir()
    fifo(tmp_path / "figs" / "faults_base_tracking.png")
    r = auvctl_cli(*args, "--out", str(tmp_path / "logs2"), "--plots", str(tmp_path / "figs"))
    assert r.returncode == 2 and "FIFO" in r.stderr, r.stderr
    assert not list((tmp_path / "logs2").glob("*.h5"))  # refused before simulating


def test_cli_report_refuses_a_fifo_figure(tmp_path, auvctl_cli):
    log = write_log(auvctl.simulate(auvctl.load_scenario(BASE, ["duration=0.2"])), tmp_path / "a.h5")
    (tmp_path / "figs").mkdir()
    fifo(tmp_path / "figs" / "faults_base_tracking.png")
    r = auvctl_cli("report", str(log), "--plots", str(tmp_path / "figs"))
    assert r.returncode == 2 and "FIFO" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert kind(tmp_path / "figs" / "faults_base_tracking.png") == "fifo"


def test_cli_sweep_refuses_non_regular_outputs_before_simulating(tmp_path, auvctl_cli):
    args = ["sweep", str(BASE), "--grid", "controller.gains.kT=1.5,2.5", "--workers", "1"]
    (tmp_path / "file").write_text("x")
    r = auvctl_cli(*args, "--out", str(tmp_path / "file"))
    assert r.returncode == 2 and "not a folder" in r.stderr, r.stderr
    (tmp_path / "sweep" / SWEEP_RUNS).mkdir(parents=True)
    fifo(tmp_path / "sweep" / SWEEP_RUNS / "smc__p001__s0000.h5")
    r = auvctl_cli(*args, "--out", str(tmp_path / "sweep"))
    assert r.returncode == 2 and "FIFO" in r.stderr, r.stderr
    assert not (tmp_path / "sweep" / MANIFEST).exists()  # nothing ran
    make_folder(tmp_path / "sweep2")
    fifo(tmp_path / "sweep2" / MANIFEST)
    r = auvctl_cli(*args, "--out", str(tmp_path / "sweep2"))
    assert r.returncode == 2 and "FIFO" in r.stderr, r.stderr


def test_cli_tune_refuses_a_fifo_in_its_folder(tmp_path, auvctl_cli):
    make_folder(tmp_path / "tune")
    fifo(tmp_path / "tune" / "best.yaml")
    r = auvctl_cli("tune", str(SCENARIOS / "paper_case2.yaml"), "--controller", "smc",
                   "--param", "controller.gains.kT=1:3", "--objective", "pos_err_rms", "--budget", "2",
                   "--method", "random", "--set", "duration=1", "--out", str(tmp_path / "tune"))
    assert r.returncode == 2 and "FIFO" in r.stderr, r.stderr
    assert kind(tmp_path / "tune" / "best.yaml") == "fifo"


def test_a_folder_is_scanned_for_stale_temporaries_once_per_process(tmp_path, monkeypatch):
    """A sweep writes thousands of logs into one folder: listing it at every write would be quadratic."""
    import auvctl.io.atomic as atomic

    scanned: list[Path] = []
    real = atomic.clean_stale_temporaries
    monkeypatch.setattr(atomic, "clean_stale_temporaries", lambda folder: scanned.append(Path(folder)) or real(folder))
    for i in range(5):
        atomic_write_text(tmp_path / f"f{i}.txt", "x", overwrite=False)
    (tmp_path / "sub").mkdir()
    atomic_write_text(tmp_path / "sub" / "g.txt", "y", overwrite=False)
    assert scanned == [tmp_path, tmp_path / "sub"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f0.txt", "f1.txt", "f2.txt", "f3.txt", "f4.txt", "sub"]


@pytest.mark.parametrize("direct", [True, False])
def test_an_unbuffered_write_stores_exactly_the_bytes(tmp_path, monkeypatch, direct):
    """``write_unbuffered`` (a log's image, past the page cache): every length, aligned to O_DIRECT's blocks or
    not, reads back byte for byte at its own size, unbuffered or plainly (no O_DIRECT, a file too large for the
    buffer, or a device that refuses the alignment: EINVAL on the write)."""
    import errno

    import auvctl.io.atomic as atomic

    if not direct:
        monkeypatch.setattr(atomic, "DIRECT_MAX", 4096)  # larger ones plainly
        real_write = os.write

        def refusing(fd: int, data) -> int:  # the aligned write refused: the data goes through the page cache
            if len(data) % atomic.DIRECT_ALIGN == 0 and len(data) > 0:
                raise OSError(errno.EINVAL, "Invalid argument")
            return real_write(fd, data)

        monkeypatch.setattr(atomic.os, "write", refusing)
    for n in (1, 4095, 4096, 4097, 3 * 4096 + 5, 1_000_003, 12):
        path = tmp_path / f"f{n}"
        path.write_bytes(b"")
        data = os.urandom(n)
        atomic.write_unbuffered(str(path), data)
        assert path.read_bytes() == data, n
