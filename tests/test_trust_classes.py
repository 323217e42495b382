"""The fault corpus of issue 23, by class: each test is a member of one class of faults that a shared
mechanism closes (not the issue's own examples), run as the user would (real processes where the fault
is the process's: closed streams, file-size limits, signals) and asserting the exit code, the one-line
message and that nothing was lost or written outside the requested place.

- classes 5, 6 (I/O errors, closed and full streams): ``auvctl.cli.console.to_stdout`` and
  ``stream_exit``, ``auvctl.core.errors.StorageError`` (exit 74), ``auvctl.io.jsonl.append_lines``.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

import auvctl
from auvctl.core.errors import StorageError
from auvctl.io.jsonl import append_lines, read_objects

DATA = Path(__file__).resolve().parent / "data" / "faults"
BASE = DATA / "base.yaml"
EXIT_IO = 74


def cli(*args: str | Path, cwd: Path, stdout: int | None = subprocess.PIPE,
        preexec_fn: Callable[[], None] | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """``auvctl ARGS`` in a real process from ``cwd``; stdout as given (a pipe, a file descriptor)."""
    env = {**os.environ, "NO_COLOR": "1"}
    return subprocess.run([sys.executable, "-m", "auvctl", *map(str, args)], stdout=stdout, stderr=subprocess.PIPE,
                          text=True, cwd=cwd, env=env, preexec_fn=preexec_fn, timeout=timeout)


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
