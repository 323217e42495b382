"""The fault corpus of issue 23, by class: each test is a member of one class of faults that a shared
mechanism closes (not the issue's own examples), run as the user would (real processes where the fault
is the process's: closed streams, file-size limits, signals) and asserting the exit code, the one-line
message and that nothing was lost or written outside the requested place.

- classes 5, 6 (I/O errors, closed and full streams): ``auvctl.cli.console.to_stdout`` and
  ``stream_exit``, ``auvctl.core.errors.StorageError`` (exit 74), ``auvctl.io.jsonl.append_lines``.
- class 2 (outputs that clobber inputs or each other): ``auvctl.core.files.check_not_input`` (called by
  ``auvctl.io.atomic.check_target``, so by every writer), ``auvctl.io.names.file_names``.
- class 1 (inputs that are not what they claim): ``auvctl.core.files.regular_input`` (every reader, before
  it opens), ``auvctl.io.log.check_claims`` (before any sample is read).
- class 3 (resumes and baselines): ``auvctl.io.study_folder.study_locked``, ``check_sources`` (sweeps,
  tunes and benchmark suite runs); baseline entries checked against the metric registry
  (``auvctl.analysis.report``).
- class 4 (resources): ``auvctl.core.bounds`` (runs, draws, ranges, workers), called at validation.
- class 7 (success that did nothing): ``integrator.atol`` and ``controller_atol`` bounded; ``TuneResult.found_nothing``.
- class 8 (liveness, code execution): ``DaskExecutor.run`` polls; ``auvctl.core.registry.no_imports``.
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

import auvctl
from auvctl.core.errors import StorageError
from auvctl.io.jsonl import append_lines, read_objects
from tests.conftest import spawn_cli as cli
from tests.paths import FAULTS

DATA = FAULTS
BASE = DATA / "base.yaml"
EXIT_IO = 74


def file_size_limit(size: int) -> Callable[[], None]:
    """A ``preexec_fn`` that makes every file of the child stop growing at ``size`` bytes (a full disk)."""
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))
    return limit


def closed_reader() -> int:
    """The write end of a pipe whose reader has gone (``| head`` after its first line)."""
    r, w = os.pipe()
    os.close(r)
    return w


def one_error_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr and "internal error" not in stderr, stderr
    return lines[0]


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    """One short run's log (the gate's input)."""
    folder = tmp_path_factory.mktemp("log")
    path = folder / "a.h5"
    auvctl.write_log(auvctl.simulate(auvctl.load_scenario(BASE)), path)
    return path


# ---------------------------------------------------------------------------------------------
# Classes 5 and 6: an exit code tells the truth whatever happens to stdout; a full disk is not a bug


@pytest.mark.parametrize("fmt", ["json", "csv", "markdown"])
def test_a_gate_whose_stdout_reader_went_away_keeps_its_verdict(log, fmt):
    """``report --format F --fail-if ... | head -c0``: a passing gate exits 0, a failing one 1, in every format."""
    for condition, code in (("pos_err_max>1e6", 0), ("pos_err_max<1e6", 1)):
        w = closed_reader()
        try:
            done = cli("report", log.name, "--format", fmt, "--fail-if", condition, cwd=log.parent, stdout=w)
        finally:
            os.close(w)
        assert done.returncode == code, done.stderr
        assert "Traceback" not in done.stderr and "error:" not in done.stderr
        assert ("all checks passed" if code == 0 else "1 of 2 check(s) failed") in done.stderr


def test_validate_with_stdout_closed_exits_0(tmp_path):
    """``auvctl validate S.yaml >&-`` (no stdout at all): still 0, the lint on stderr."""
    done = cli("validate", BASE, cwd=tmp_path, stdout=subprocess.DEVNULL, preexec_fn=lambda: os.close(1))
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
@pytest.mark.parametrize("args", [("metrics", "--json"), ("schema",), ("controllers",)])
def test_stdout_on_a_full_device_is_exit_74_naming_stdout(tmp_path, args):
    """``auvctl metrics > /dev/full``: one line naming stdout and the cause, exit 74 (never 70, never 0)."""
    with open("/dev/full", "w") as full:
        done = cli(*args, cwd=tmp_path, stdout=full.fileno())
    assert done.returncode == EXIT_IO, done.stderr
    line = one_error_line(done.stderr)
    assert "<stdout>" in line and "No space left on device" in line
    assert list(tmp_path.iterdir()) == []  # nothing written anywhere else


def test_a_run_log_over_the_file_size_limit_is_a_failed_write_not_a_bug(tmp_path):
    """``run`` under a file-size limit smaller than its log: exit 3 (its log could not be written), one
    line naming the log, nothing left at the final path and no temporary left beside it."""
    done = cli("run", BASE, "--out", "a.h5", cwd=tmp_path, preexec_fn=file_size_limit(20_000))
    assert done.returncode == 3, done.stderr
    assert "a.h5" in done.stderr and "File too large" in done.stderr and "internal error" not in done.stderr
    assert not (tmp_path / "a.h5").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".auvctl-tmp")]


def test_a_sweep_whose_manifest_cannot_grow_stops_with_74_keeping_every_line(tmp_path):
    """A sweep without logs under a file-size limit: the manifest stops growing after some runs; the
    sweep stops (74, one line naming the manifest), every line before is whole, and --resume (without
    the limit) runs exactly the rest."""
    args = ("sweep", BASE, "--grid", "guidance.kx=0.1,0.2,0.3,0.4,0.5", "--no-logs", "--out", "sw")
    done = cli(*args, cwd=tmp_path, preexec_fn=file_size_limit(2000))
    assert done.returncode == EXIT_IO, done.stderr
    line = one_error_line(done.stderr)
    assert "manifest.jsonl" in line and "cannot grow" in line and "File too large" in line
    kept = read_objects(tmp_path / "sw" / "manifest.jsonl")
    assert 0 < len(kept) < 5
    assert (tmp_path / "sw" / "manifest.jsonl").read_text().endswith("\n")  # no torn line
    again = cli(*args, "--resume", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    rows = [row for _, row in read_objects(tmp_path / "sw" / "manifest.jsonl")]
    assert sorted(r["run_id"] for r in rows) == sorted({r["run_id"] for r in rows})  # each run once
    assert len(rows) == 5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sw"]


def test_append_lines_that_cannot_grow_keeps_the_file_as_it_was(tmp_path):
    """The library's side of the manifest: a failed append leaves the earlier lines byte for byte."""
    path = tmp_path / "m.jsonl"
    append_lines(path, [{"a": 1}])
    before = path.read_bytes()
    code = (f"import resource; resource.setrlimit(resource.RLIMIT_FSIZE, ({len(before) + 10}, {len(before) + 10}));"
            "from pathlib import Path; from auvctl.io.jsonl import append_lines; from auvctl.core.errors import "
            "StorageError\ntry:\n    append_lines(Path('m.jsonl'), [{'b': 'x' * 100}])\nexcept StorageError as e:\n"
            "    print(e)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert "m.jsonl: cannot grow" in done.stdout, done.stderr
    assert path.read_bytes() == before
    assert issubclass(StorageError, auvctl.core.errors.OutputError)  # every writer's callers catch it already


# ---------------------------------------------------------------------------------------------
# Class 2: no output of a command is one of its inputs; derived names are distinct and stay in their folder
# (auvctl.core.files.check_not_input, called by auvctl.io.atomic.check_target; auvctl.io.names.file_names)


def test_run_refuses_its_params_overlay_as_its_log(tmp_path):
    """``run S.yaml --params best.yaml --out best.yaml --force``: exit 2, the overlay untouched."""
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    overlay = tmp_path / "best.yaml"
    overlay.write_text("controller: smc\nset:\n  - controller.gains.kr=0.7\n")
    before = overlay.read_bytes()
    done = cli("run", "s.yaml", "--params", "best.yaml", "--out", "best.yaml", "--force", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    line = one_error_line(done.stderr)
    assert "best.yaml: is the" in line and "this command reads; an output never replaces an input" in line
    assert overlay.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["best.yaml", "s.yaml"]


def test_run_refuses_a_hard_link_to_its_scenario_as_its_log(tmp_path):
    """The same file under another name (a hard link): still the scenario, still refused."""
    scenario = tmp_path / "s.yaml"
    scenario.write_text(BASE.read_text())
    os.link(scenario, tmp_path / "other.h5")
    done = cli("run", "s.yaml", "--out", "other.h5", "--force", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "other.h5: is the scenario file s.yaml this command reads" in one_error_line(done.stderr)
    assert scenario.read_text() == BASE.read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other.h5", "s.yaml"]


def test_report_refuses_junit_over_one_of_its_logs(log, tmp_path):
    """``report a.h5 --junit a.h5`` through a symbolic link: exit 2, the log still readable."""
    link = tmp_path / "junit.xml"
    link.symlink_to(log)
    before = log.read_bytes()
    done = cli("report", log, "--fail-if", "pos_err_max>1e6", "--junit", link, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "is the log" in one_error_line(done.stderr)
    assert log.read_bytes() == before


def test_compare_refuses_its_baseline_log_folder_file_as_an_output(tmp_path):
    """``compare S.yaml --out DIR`` where DIR/S__smc.h5 is a hard link to the scenario itself: refused."""
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    (tmp_path / "out").mkdir()
    os.link(tmp_path / "s.yaml", tmp_path / "out" / "faults_base__smc.h5")
    done = cli("compare", "s.yaml", "-c", "smc,los_pid", "--out", "out", "--force", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "is the scenario file" in one_error_line(done.stderr)
    assert (tmp_path / "s.yaml").read_text() == BASE.read_text()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["faults_base__smc.h5"]


PLUGINS = {  # two modules whose module:attribute names sanitise to the same file name (a_b_c)
    "a_b.py": "import dataclasses\nfrom auvctl.controllers.smc import SMC\nc = dataclasses.replace(SMC, name='abc1')\n",
    "a.py": "import dataclasses\nfrom auvctl.controllers.smc import SMC\nb_c = dataclasses.replace(SMC, name='abc2')\n",
}


def test_compare_of_two_controllers_whose_names_sanitise_alike_keeps_both_logs(tmp_path):
    """``compare -c a_b:c,a:b_c`` (both ``a_b_c`` as file names): two logs, one per controller."""
    for name, text in PLUGINS.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    done = cli("compare", "s.yaml", "-c", "a_b:c,a:b_c", "--out", "out", "--allow-plugins", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    logs = sorted((tmp_path / "out").glob("*.h5"))
    assert len(logs) == 2
    assert {auvctl.read_log(p).controller["name"] for p in logs} == {"abc1", "abc2"}  # the specs' own names


def test_sweep_of_two_controllers_whose_names_sanitise_alike_has_a_log_per_manifest_row(tmp_path):
    for name, text in PLUGINS.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    done = cli("sweep", "s.yaml", "-c", "a_b:c,a:b_c", "--out", "sw", "--allow-plugins", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = [row for _, row in read_objects(tmp_path / "sw" / "manifest.jsonl")]
    assert len(rows) == 2 and len({row["log"] for row in rows}) == 2
    for row in rows:
        spec = {"a_b:c": "abc1", "a:b_c": "abc2"}[row["controller"]]
        assert auvctl.read_log(tmp_path / "sw" / row["log"]).controller["name"] == spec


@pytest.mark.parametrize("names", [["a:b", "a_b"], ["SMC", "smc"], ["x/y", "x:y", "x_y"], ["..", "."]])
def test_file_names_are_distinct_case_insensitively_and_inside_their_folder(names):
    from auvctl.io.names import file_names

    parts = file_names(names)
    assert len({p.casefold() for p in parts.values()}) == len(names)
    for part in parts.values():
        assert "/" not in part and part not in (".", "..") and part


# ---------------------------------------------------------------------------------------------
# Class 1: inputs that are not what they claim (auvctl.core.files.regular_input before every open;
# auvctl.io.log.check_claims before any sample is read)


def fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


@pytest.mark.parametrize("args", [
    ("report", "SPECIAL", "--fail-if", "pos_err_max>1"),  # a log named like one
    ("report", "REAL", "--baseline", "SPECIAL"),  # a baseline (a FIFO named .json)
    ("run", "s.yaml", "--params", "SPECIAL"),  # an overlay
])
def test_a_fifo_as_any_input_is_refused_at_once(tmp_path, log, args):
    """A FIFO without a writer would block the read forever: one line, exit 2, within seconds."""
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    special = fifo(tmp_path / "special.h5")
    argv = [str(special) if a == "SPECIAL" else str(log) if a == "REAL" else a for a in args]
    done = cli(*argv, cwd=tmp_path, timeout=60)
    assert done.returncode == 2, done.stderr
    assert "FIFO" in one_error_line(done.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml", "special.h5"]


def test_a_sweep_manifest_that_is_a_fifo_is_refused(tmp_path):
    (tmp_path / "sw").mkdir()
    fifo(tmp_path / "sw" / "manifest.jsonl")
    from auvctl.analysis.sweep_stats import read_manifest

    with pytest.raises(auvctl.core.errors.AuvctlError, match="FIFO"):
        read_manifest(tmp_path / "sw")


@pytest.mark.parametrize("where", ["file", "in its folder"])
def test_a_suite_scorecard_that_is_a_fifo_is_refused_at_once(tmp_path, where):
    """``auvctl suite compare``'s reader: a FIFO named scorecard.json is refused, not read until a writer comes."""
    import threading

    from auvctl.studies.suite import read_scorecard

    special = fifo(tmp_path / "scorecard.json")
    raised: list[BaseException] = []

    def read() -> None:
        try:
            read_scorecard(special if where == "file" else tmp_path)
        except BaseException as exc:  # handed to the test's thread
            raised.append(exc)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout=20)
    if reader.is_alive():  # blocked in open(): let it go before failing
        os.close(os.open(special, os.O_WRONLY | os.O_NONBLOCK))
        pytest.fail("read_scorecard blocked on a FIFO")
    assert len(raised) == 1 and isinstance(raised[0], auvctl.core.errors.AuvctlError)
    assert "is a FIFO (named pipe), not a regular file; a scorecard must be a regular file" in str(raised[0])


def damaged_log(log: Path, tmp_path: Path, change: Callable) -> Path:
    import shutil

    import h5py

    path = tmp_path / "damaged.h5"
    shutil.copy(log, path)
    with h5py.File(path, "r+") as f:
        change(f)
    return path


def declare_unwritten(f) -> None:
    """Replace a signal by a dataset that declares 1e8 samples and stores none (a 40 kB file)."""
    group = next(g for g in f if g != "time")
    name = next(n for n in f[group] if n != "time")
    del f[group][name]
    f[group].create_dataset(name, shape=(100_000_000,), dtype="f8")


def declare_unwritten_time(f) -> None:
    del f["time"]
    f.create_dataset("time", shape=(100_000_000,), dtype="f8", chunks=(4096,))


def time_backwards(f) -> None:
    f["time"][...] = f["time"][()][::-1]


def contradiction(f) -> None:
    f.attrs["reason"] = "nonfinite"  # a successful run that failed


def success_that_failed_at(f) -> None:
    f.attrs["failure_time"] = 0.5


def external_link(f) -> None:
    f["elsewhere"] = __import__("h5py").ExternalLink("/etc/hostname", "/")


@pytest.mark.parametrize("change, message", [
    (declare_unwritten, "declares 100000000 samples but stores 0"),
    (declare_unwritten_time, "declares 100000000 samples but stores only 0 of their"),
    (time_backwards, "'time' must be finite and strictly increasing"),
    (contradiction, "status 'success' with reason 'nonfinite' contradict each other"),
    (success_that_failed_at, "status 'success' with a failure_time (0.5 s) contradict each other"),
    (external_link, "'elsewhere' is a ExternalLink; a log links to no other file"),
])
def test_a_log_whose_claims_are_false_is_refused_before_its_samples_are_read(log, tmp_path, change, message):
    """``report`` of a log whose own claims do not hold: exit 2, one line naming the claim, in well under
    a second's worth of memory (a dataset declaring 1e8 unwritten samples would take 800 MB)."""
    path = damaged_log(log, tmp_path, change)
    code = "import resource; resource.setrlimit(resource.RLIMIT_AS, (1_500_000_000, 1_500_000_000))\n" \
           "import sys; from auvctl.cli import main; sys.argv = ['auvctl', 'report', sys.argv[1]]; main()"
    done = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120,
                          cwd=tmp_path, env={**os.environ, "NO_COLOR": "1"})
    assert done.returncode == 2, done.stderr
    line = one_error_line(done.stderr)
    assert "damaged.h5" in line and message in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["damaged.h5"]


# ---------------------------------------------------------------------------------------------
# Class 3: a study folder is held by one process at a time, and a resume checks the content of what it
# resumes (auvctl.io.study_folder.study_locked, check_sources; analysis.report's baseline entries)


def lock_of(pid: int, host: str | None = None, start: str | None = "same") -> str:
    import json
    import socket

    from auvctl.io.study_folder import process_start

    return json.dumps({"pid": pid, "host": host or socket.gethostname(),
                       "start": process_start(pid) if start == "same" else start, "since": "then", "command": "x"})


def a_sweep(tmp_path: Path) -> tuple[tuple, Path]:
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    args = ("sweep", "s.yaml", "--grid", "guidance.kx=0.1,0.2", "--no-logs", "--out", "sw")
    done = cli(*args, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    return args, tmp_path / "sw"


def test_a_resume_of_a_folder_held_by_a_live_process_is_refused_naming_it(tmp_path):
    args, folder = a_sweep(tmp_path)
    manifest = (folder / "manifest.jsonl").read_bytes()
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (folder / "study.lock").write_text(lock_of(holder.pid))
        done = cli(*args, "--resume", cwd=tmp_path)
    finally:
        holder.kill()
        holder.wait()
    assert done.returncode == 2, done.stderr
    line = one_error_line(done.stderr)
    assert f"in use by auvctl process {holder.pid} on " in line and "study.lock" in line and "not run twice" in line
    assert (folder / "manifest.jsonl").read_bytes() == manifest  # nothing recorded twice


@pytest.mark.parametrize("why", ["pid gone", "pid reused"])
def test_a_stale_lock_is_taken_over_and_given_back(tmp_path, why):
    """A holder killed with -9 leaves its lock: its pid gone (or reused by a later process), it is stale."""
    args, folder = a_sweep(tmp_path)
    if why == "pid gone":
        gone = subprocess.Popen([sys.executable, "-c", "pass"])
        gone.wait()
        (folder / "study.lock").write_text(lock_of(gone.pid))
    else:
        (folder / "study.lock").write_text(lock_of(os.getpid(), start="1"))  # alive, but started at another time
    done = cli(*args, "--resume", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert not (folder / "study.lock").exists()


def test_a_lock_of_another_host_is_never_taken_over(tmp_path):
    args, folder = a_sweep(tmp_path)
    (folder / "study.lock").write_text(lock_of(1, host="elsewhere.example"))
    done = cli(*args, "--resume", cwd=tmp_path)
    assert done.returncode == 2
    assert "on elsewhere.example" in one_error_line(done.stderr)
    assert (folder / "study.lock").exists()


def test_a_resume_whose_recorded_inputs_were_tampered_with_is_refused(tmp_path):
    args, folder = a_sweep(tmp_path)
    (folder / "sources.json").write_text("{not json")
    done = cli(*args, "--resume", cwd=tmp_path)
    assert done.returncode == 2
    assert "sources.json: not the record of this sweep's inputs" in one_error_line(done.stderr)


def test_a_tune_resume_after_its_training_scenario_changed_is_refused(tmp_path):
    from auvctl.core.errors import OutputError
    from auvctl.studies.tune import read_history, run_tune
    from auvctl.studies.tune_spec import tune_from_scenarios

    scenario = tmp_path / "s.yaml"
    scenario.write_text(BASE.read_text())
    spec, base = tune_from_scenarios([scenario], {"controller": "smc", "params": {"controller.gains.kr": "0.5:1.0"},
                                                  "objective": "pos_err_rms", "budget": 2, "method": "random"})
    run_tune(spec, base, tmp_path / "t", workers=1)
    rows = read_history(tmp_path / "t")
    scenario.write_text(BASE.read_text().replace("duration: 1.0", "duration: 0.8", 1))
    with pytest.raises(OutputError, match=r"its input scenario file .*s.yaml changed since the tune began"):
        run_tune(spec, base, tmp_path / "t", workers=1, resume=True)
    assert read_history(tmp_path / "t") == rows
    assert not (tmp_path / "t" / "study.lock").exists()


class NoRuns:
    """An executor that runs nothing (as if stopped at once): a suite folder is prepared, nothing simulated."""

    shares_files = True
    writes_behind = False

    def run(self, fn, tasks, run_timeout, stop=None):
        return iter(())

    def kept_warm(self):
        import contextlib

        return contextlib.nullcontext()


SUITE_CASE = "AUVT1-remus-line-pathchange"


def test_a_suite_folder_held_by_a_live_process_is_refused_naming_it(tmp_path):
    """The benchmark suite's runs take the same study lock as sweeps and tunes: nothing is prepared."""
    from auvctl.core.errors import OutputError
    from auvctl.studies.suite import run_suite, suite_entries
    from auvctl.studies.suite_spec import load_suite

    folder = tmp_path / "suite"
    folder.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (folder / "study.lock").write_text(lock_of(holder.pid))
        with pytest.raises(OutputError, match=rf"in use by auvctl process {holder.pid} on .*not run twice"):
            run_suite(load_suite(), suite_entries(["smc"]), folder, cases=[SUITE_CASE], seeds=1, executor=NoRuns())
    finally:
        holder.kill()
        holder.wait()
    assert sorted(p.name for p in folder.iterdir()) == ["study.lock"]  # no suite-run.yaml, no manifest


def test_a_suite_resume_whose_runs_changed_since_it_began_is_refused(tmp_path):
    """``run_suite(resume=True)`` checks the content hash it recorded of its runs' resolved scenarios."""
    import json

    from auvctl.core.errors import OutputError
    from auvctl.studies.suite import run_suite, suite_entries
    from auvctl.studies.suite_spec import load_suite

    loaded, entries, folder = load_suite(), suite_entries(["smc"]), tmp_path / "suite"
    kwargs = {"cases": [SUITE_CASE], "seeds": 1, "executor": NoRuns(), "figures": False}
    first = run_suite(loaded, entries, folder, **kwargs)
    assert first.interrupted and first.executed == [] and not (folder / "study.lock").exists()
    recorded = json.loads((folder / "sources.json").read_text())
    assert list(recorded) == ["the runs' resolved scenarios"]
    assert recorded["the runs' resolved scenarios"].startswith("sha256:")
    assert run_suite(loaded, entries, folder, resume=True, **kwargs).interrupted  # unchanged: resumed
    (folder / "sources.json").write_text(json.dumps({"the runs' resolved scenarios": "sha256:" + "0" * 64}))
    with pytest.raises(OutputError, match=r"its input the runs' resolved scenarios changed since the suite run began"):
        run_suite(loaded, entries, folder, resume=True, **kwargs)
    assert not (folder / "study.lock").exists()


def test_a_baseline_listing_a_misspelt_metric_is_refused_with_the_closest_name(log, tmp_path):
    """``report --baseline`` whose entry names ``pos_err_rsm``: exit 2 and the name it meant, not a pass."""
    import json

    baseline = tmp_path / "b.json"
    baseline.write_text(json.dumps({"logs": [{"scenario": "faults_base", "controller": "smc",
                                              "metrics": {"pos_err_rsm": 1e9}}]}))
    done = cli("report", log, "--baseline", baseline, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    line = one_error_line(done.stderr)
    assert "logs[0] metrics: unknown metric 'pos_err_rsm'; did you mean 'pos_err_rms'?" in line


# ---------------------------------------------------------------------------------------------
# Class 4: resources bounded at validation, from the numbers and this machine's limits, before any
# allocation (auvctl.core.bounds: runs_problem, draw_problem, finite_width, workers_problem)


def assert_refused_before_work(done: subprocess.CompletedProcess, tmp_path: Path, *words: str) -> None:
    assert done.returncode == 2, done.stderr
    line = one_error_line(done.stderr)
    for word in words:
        assert word in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"] or "sweep.yaml" in os.listdir(tmp_path)


def test_a_sweep_files_grid_product_is_bounded_before_it_is_expanded(tmp_path):
    """A sweep file of 300 x 300 x 300 grid values (27 million runs): refused at once, nothing created."""
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    values = "[" + ", ".join(f"{0.1 + 0.001 * i:.3f}" for i in range(300)) + "]"
    (tmp_path / "sweep.yaml").write_text(f"scenario: s.yaml\ngrid:\n  guidance.kx: {values}\n"
                                         f"  guidance.ky: {values}\n  controller.gains.kr: {values}\n")
    done = cli("sweep", "sweep.yaml", "--out", "big", cwd=tmp_path, timeout=60)
    assert_refused_before_work(done, tmp_path, "sweep.yaml", "= 27000000 runs, more than 1000000 in one study")
    assert not (tmp_path / "big").exists()


def test_samples_times_controllers_is_bounded_too(tmp_path):
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    done = cli("sweep", "s.yaml", "-c", "smc,los_pid", "--samples", "1000000", "--random",
               "initial_state.x=uniform(-1,1)", "--out", "big", cwd=tmp_path, timeout=60)
    assert_refused_before_work(done, tmp_path, "2 controllers", "1000000 samples = 2000000 runs")
    assert not (tmp_path / "big").exists()


def test_a_normal_draw_whose_reach_overflows_is_refused(tmp_path):
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    done = cli("sweep", "s.yaml", "--random", "initial_state.y=normal(0, 1e307)", "--out", "o", cwd=tmp_path)
    assert_refused_before_work(done, tmp_path, "normal() for 'initial_state.y'", "wider than a float can hold")
    assert not (tmp_path / "o").exists()


def test_a_tune_range_wider_than_a_float_is_refused(tmp_path):
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    done = cli("tune", "s.yaml", "-c", "smc", "-p", "controller.gains.kr=-1e308:1e308", "--objective",
               "pos_err_rms", "--budget", "4", "--method", "random", "--out", "t", cwd=tmp_path)
    assert_refused_before_work(done, tmp_path, "controller.gains.kr", "high - low is wider than a float can hold")
    assert not (tmp_path / "t").exists()


@pytest.mark.parametrize("command", ["sweep", "tune"])
def test_more_workers_than_the_machine_holds_are_refused_before_any_fork(tmp_path, command):
    from auvctl.core.bounds import max_workers

    (tmp_path / "s.yaml").write_text(BASE.read_text())
    n = max_workers() + 1
    tune = ("-c", "smc", "-p", "controller.gains.kr=0.5:1", "--objective", "pos_err_rms", "--budget", "4")
    extra = ("--out", "o") if command == "sweep" else (*tune, "--method", "random", "--out", "o")
    done = cli(command, "s.yaml", "--workers", str(n), *extra, cwd=tmp_path, timeout=60)
    assert_refused_before_work(done, tmp_path, f"--workers {n}: {n} workers are more than this machine can hold",
                               f"at most {n - 1}")
    assert not (tmp_path / "o").exists()


def test_the_worker_bound_follows_the_open_file_limit():
    """With RLIMIT_NOFILE lowered, fewer workers fit: the bound is computed from the limit, not fixed."""
    code = ("import resource; resource.setrlimit(resource.RLIMIT_NOFILE, (100, 100));"
            "from auvctl.core.bounds import max_workers, FDS_RESERVED, FDS_PER_WORKER; "
            "print(max_workers(), (100 - FDS_RESERVED) // FDS_PER_WORKER)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    got, expected = map(int, done.stdout.split())
    assert got == min(expected, 8 * (os.cpu_count() or 1)) == min(9, 8 * (os.cpu_count() or 1))


# ---------------------------------------------------------------------------------------------
# Class 7: success that did nothing (integrator.atol bounded like rtol, in the scenario model; a tune that
# found nothing fails: auvctl.studies.tune.TuneResult.found_nothing, exit 3, no best.yaml)


@pytest.mark.parametrize("key", ["atol", "controller_atol"])
@pytest.mark.parametrize("atol", ["0.5", "1", "1e300"])
def test_an_atol_the_method_cannot_honour_is_refused_before_the_run(tmp_path, atol, key):
    """``run --set integrator.atol=A`` (or the controller states' own ``controller_atol``) beyond 1e-2 state
    units: exit 2, located, no log."""
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    done = cli("run", "s.yaml", "--set", f"integrator.{key}={atol}", "--out", "a.h5", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    line = one_error_line(done.stderr)
    assert f"--set integrator.{key}={atol}: integrator.{key}: Input should be less than or equal to 0.01" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


def test_an_atol_in_a_file_is_located_at_its_line(tmp_path):
    (tmp_path / "s.yaml").write_text(BASE.read_text() + "integrator:\n  atol: 0.1\n")
    done = cli("validate", "s.yaml", cwd=tmp_path)
    assert done.returncode == 2
    line_no = len(BASE.read_text().splitlines()) + 2
    assert f"s.yaml:{line_no}:9: integrator.atol: Input should be less than or equal to 0.01" in done.stderr


def test_the_tolerances_used_are_recorded_with_the_run(log):
    stats = auvctl.read_log(log).stats
    assert (stats["method"], stats["rtol"], stats["atol"]) == ("rosenbrock", 1e-5, 1e-6)


TUNE = ("-c", "smc", "-p", "controller.gains.kr=0.5:1", "--budget", "2", "--method", "random", "--workers", "1")


@pytest.mark.parametrize("objective, constraint", [
    ("1 / (sat_frac_T - 1)", None),  # sat_frac_T is 1 in every run of this scenario: 1/0, undefined everywhere
    ("pos_err_rms", "pos_err_max<=0"),  # no run can meet it
])
def test_a_tune_that_found_nothing_exits_3_and_writes_no_best(tmp_path, objective, constraint):
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    extra = ("--constraint", constraint) if constraint else ()
    done = cli("tune", "s.yaml", *TUNE, "--objective", objective, *extra, "--out", "t", cwd=tmp_path)
    assert done.returncode == 3, done.stderr
    assert "no evaluated set had a defined objective within the constraints; nothing tuned, no best.yaml" \
        in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "t" / "best.yaml").exists()
    assert len(read_objects(tmp_path / "t" / "history.jsonl")) == 2  # every evaluation kept, each penalised
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml", "t"]


# ---------------------------------------------------------------------------------------------
# Class 8: liveness on Dask (auvctl.studies.executors.DaskExecutor.run polls the stop and the run budget
# every DASK_POLL, whether or not results arrive) and code execution under validate


@pytest.fixture
def scheduler(tmp_path: Path):
    """A Dask scheduler on loopback (a ``dask`` subprocess, no workers yet) and a function starting a worker
    without a nanny (nothing restarts it when killed: an external cluster's worker dying); yields both."""
    import json

    dask = Path(sys.executable).parent / "dask"
    if not dask.exists():
        pytest.skip("needs dask's command line (pip install 'auvctl[dask]')")
    env = {**os.environ, "AUVCTL_ALLOW_PLUGINS": "1", "PYTHONPATH": str(DATA)}
    info = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(info)], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)]

    def start_worker() -> subprocess.Popen:
        procs.append(subprocess.Popen([str(dask), "worker", str(address), "--no-nanny", "--nthreads", "1",
                                       "--no-dashboard", "--host", "127.0.0.1"], env=env, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL, start_new_session=True))
        return procs[-1]

    try:
        deadline = time.monotonic() + 60
        while not info.exists():
            assert time.monotonic() < deadline and procs[0].poll() is None
            time.sleep(0.2)
        time.sleep(0.5)
        address = json.loads(info.read_text())["address"]
        yield address, start_worker
    finally:
        for proc in reversed(procs):
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_dask_runs_that_no_worker_runs_fail_within_their_run_timeout(scheduler):
    """The library: a cluster without workers, run timeout 0.5 s: every run fails (timeout) within about
    1.1 x 0.5 + 5 s, rather than the call waiting forever."""
    from auvctl.studies.executors import DaskExecutor

    address, _ = scheduler
    executor = DaskExecutor(address)
    try:
        start = time.monotonic()
        from auvctl.studies.sweep import run_one  # importable by the scheduler; never run (no worker)

        records = dict(executor.run(run_one, [("a", ("a",)), ("b", ("b",))], run_timeout=0.5))
        took = time.monotonic() - start
    finally:
        executor.close()
    assert sorted(records) == ["a", "b"]
    assert all(r.reason == "timeout" and "no worker is running it" in r.message for r in records.values()), records
    assert 5.5 <= took < 20.0


def test_a_dask_sweep_whose_only_worker_is_killed_fails_within_its_run_timeout(tmp_path, scheduler):
    """An external cluster's only worker dies mid-run: the sweep ends (exit 3, each run failed with reason
    timeout, manifest kept) within the run timeout's budget, not never."""
    from distributed import Client

    address, start_worker = scheduler
    worker = start_worker()
    with Client(address, timeout="30s") as client:
        client.wait_for_workers(1, timeout=60)
        sweep = subprocess.Popen(
            [sys.executable, "-m", "auvctl", "sweep", str(BASE), "-c", "faults:SLOW", "--grid", "guidance.kx=0.1,0.2",
             "--run-timeout", "2", "--no-logs", "--executor", "dask", "--scheduler", address, "--out", "sw"],
            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            env={**os.environ, "AUVCTL_ALLOW_PLUGINS": "1", "NO_COLOR": "1"})
        deadline = time.monotonic() + 120
        while not any(client.processing().values()):  # a run is on the worker
            assert time.monotonic() < deadline and sweep.poll() is None, sweep.communicate()
            time.sleep(0.1)
        os.killpg(worker.pid, signal.SIGKILL)
        killed = time.monotonic()
        _, stderr = sweep.communicate(timeout=60)
        took = time.monotonic() - killed
    assert sweep.returncode == 3, stderr
    assert took < 1.1 * 2 + 5 + 5, took  # the budget, and a few seconds of start-up and exit
    rows = [row for _, row in read_objects(tmp_path / "sw" / "manifest.jsonl")]
    assert len(rows) == 2 and all(row["reason"] == "timeout" for row in rows)
    assert "Traceback" not in stderr


def test_sigint_ends_a_dask_sweep_that_receives_no_result(tmp_path, scheduler):
    """No worker at all and no run timeout: SIGINT still ends the sweep, exit 130, nothing recorded."""
    from distributed import Client

    address, _ = scheduler
    with Client(address, timeout="30s") as client:
        sweep = subprocess.Popen(
            [sys.executable, "-m", "auvctl", "sweep", str(BASE), "--grid", "guidance.kx=0.1,0.2", "--no-logs",
             "--executor", "dask", "--scheduler", address, "--out", "sw"],
            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            env={**os.environ, "NO_COLOR": "1"})
        deadline = time.monotonic() + 120
        while not client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)):  # submitted
            assert time.monotonic() < deadline and sweep.poll() is None, sweep.communicate()
            time.sleep(0.1)
        time.sleep(0.5)
        sweep.send_signal(signal.SIGINT)
        sent = time.monotonic()
        _, stderr = sweep.communicate(timeout=30)
    assert sweep.returncode == 130, stderr
    assert time.monotonic() - sent < 10
    assert "interrupted" in stderr and "Traceback" not in stderr
    manifest = tmp_path / "sw" / "manifest.jsonl"
    assert not manifest.exists() or manifest.read_text() == ""  # no run finished: nothing recorded


PLUGIN = '''
import dataclasses, pathlib
from auvctl.controllers.smc import SMC
from auvctl.vehicles.paper import PAPER
pathlib.Path(__file__).with_name("IMPORTED").write_text("imported")
CTL = dataclasses.replace(SMC, name="v_ctl")
BOAT = dataclasses.replace(PAPER, name="v_boat")
'''


@pytest.mark.parametrize("files, args", [
    ({"t.yaml": "scenarios: [s.yaml]\ncontroller: vmod:CTL\nparams:\n  controller.gains.kr: '0.5:1'\n"
               "objective: pos_err_rms\nbudget: 4\nmethod: random\n"}, ["t.yaml"]),  # a tune's controller
    ({"t.yaml": "scenarios: [b.yaml]\ncontroller: smc\nparams:\n  controller.gains.kr: '0.5:1'\n"
               "objective: pos_err_rms\nbudget: 4\nmethod: random\n",
      "b.yaml": BASE.read_text() + "plant:\n  vehicle: vmod:BOAT\n"}, ["t.yaml"]),  # a tune's scenario's vehicle
    ({"t.yaml": "scenarios: [s.yaml]\ncontroller: smc\nparams:\n  controller.gains.kr: '0.5:1'\n"
               "objective: pos_err_rms\nbudget: 4\nmethod: random\n"}, ["t.yaml", "--controller", "vmod:CTL"]),
    ({"w.yaml": "scenario: s.yaml\ncontrollers: [vmod:CTL]\ngrid:\n  guidance.kx: [0.1, 0.2]\n"}, ["w.yaml"]),
    ({}, ["s.yaml", "--set", "plant.vehicle=vmod:BOAT"]),
])
def test_validate_imports_no_code_for_any_file_kind_or_option_even_with_the_opt_in(tmp_path, files, args):
    """``validate --allow-plugins`` on tune and sweep files and with --controller/--set: the plugin module's
    import side effect never happens; the answer is ok or one line saying that nothing was imported."""
    (tmp_path / "vmod.py").write_text(PLUGIN)
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    done = cli("validate", *args, "--allow-plugins", cwd=tmp_path)
    assert not (tmp_path / "IMPORTED").exists(), done.stderr
    assert done.returncode in (0, 2) and "Traceback" not in done.stderr
    if done.returncode == 2:
        assert "nothing was imported" in one_error_line(done.stderr)


def test_a_study_refused_before_it_starts_leaves_no_folder_or_lock(tmp_path):
    """The lock's folder is made for the study: refused at expansion, neither it nor its parents stay."""
    from auvctl.core.errors import AuvctlError
    from auvctl.studies.sweep import SweepSpec, run_sweep

    spec = SweepSpec(scenario=str(BASE), grid={"guidance.kx": [0.1, -1.0]}, logs=False)
    with pytest.raises(AuvctlError, match="run smc/p001/s0000"):
        run_sweep(spec, DATA, tmp_path / "a" / "b" / "sw")
    assert list(tmp_path.iterdir()) == []


def test_a_tune_whose_history_cannot_grow_stops_with_74_keeping_its_lines(tmp_path):
    """Class 5 for a tune: the history stops growing under a file-size limit; one line naming it, exit 74,
    every line before whole, and no best.yaml made of a half-recorded tune."""
    (tmp_path / "s.yaml").write_text(BASE.read_text())
    done = cli("tune", "s.yaml", *TUNE[:4], "--budget", "6", "--method", "random", "--workers", "1", "--objective",
               "pos_err_rms", "--out", "t", cwd=tmp_path, preexec_fn=file_size_limit(4000))
    assert done.returncode == EXIT_IO, done.stderr
    line = one_error_line(done.stderr)
    assert "history.jsonl" in line and "cannot grow" in line
    history = tmp_path / "t" / "history.jsonl"
    assert history.read_text() == "" or history.read_text().endswith("\n")
    assert len(read_objects(history)) < 6
    assert not (tmp_path / "t" / "best.yaml").exists()
