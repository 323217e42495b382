"""The corpus of invalid scenarios: each one gets FILE:LINE:COLUMN: key.path: message, in the library and the CLI.

Every file in tests/data/bad/ starts with ``# expect: <fragment of the first message>``. Inputs that
are not text (not UTF-8, control characters), and those that are not files at all, are written
into a temporary folder by ``generated`` below instead of being committed.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

import auvctl
from auvctl.config.strict_yaml import MAX_NODES
from auvctl.core.errors import ScenarioError, ScenarioErrors
from auvctl.core.files import MAX_SCENARIO_BYTES
from tests.conftest import spawn_cli
from tests.paths import BAD, ROOT

BAD_FILES = sorted(BAD.glob("*.yaml"))
LINE = "trajectory:\n  pieces:\n    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}\n"

# name: (content, expected fragment, whether the message has a line and column); content None: no file,
# "dir": a directory, "fifo": a named pipe with no writer (reading it would block for ever).
GENERATED: dict[str, tuple[bytes | str | None, str, bool]] = {
    "latin1.yaml": (b"name: latin1\ndescription: caf\xe9\n", "latin1.yaml:2:17: not a text file (not UTF-8)", True),
    "utf16.yaml": ("name: utf16\n".encode("utf-16"), "utf16.yaml:1:1: not a text file (not UTF-8)", True),
    "nul.yaml": (
        b"name: nul\ndescription: a\x00b\n", "nul.yaml:2:15: not valid YAML: character #x0000 is not allowed", True,
    ),
    "bell.yaml": (b"name: bell\x07\n", "bell.yaml:1:11: not valid YAML: character #x0007 is not allowed", True),
    "empty.yaml": (b"", "empty.yaml:1:1: a scenario must be a YAML mapping", True),
    "only_comments.yaml": (
        b"# nothing but a comment\n", "only_comments.yaml:1:1: a scenario must be a YAML mapping", True,
    ),
    "only_a_number.yaml": (b"42\n", "only_a_number.yaml:1:1: a scenario must be a YAML mapping", True),
    "crlf.yaml": (
        b"name: crlf\r\ntrajectory:\r\n  pieces: []\r\n",
        "crlf.yaml:3:11: trajectory.pieces: List should have at least 1 item", True,
    ),
    "bom.yaml": (
        ("\ufeffname: bom\n" + LINE + "integrator: {compiled: off}\n").encode(),
        "bom.yaml:5:24: integrator.compiled: Input should be a valid boolean", True,
    ),
    # '[/x]' would be a closing tag if the CLI printed messages as rich markup unescaped.
    "markup_in_key.yaml": (
        ('name: markup_in_key\n"[/x]": 1\n' + LINE).encode(), "markup_in_key.yaml:2:1: [/x]: unknown key", True,
    ),
    "too_large.yaml": (
        b"#" * (MAX_SCENARIO_BYTES + 1), f"too_large.yaml: larger than {MAX_SCENARIO_BYTES} bytes", False,
    ),
    "a_directory.yaml": ("dir", "a_directory.yaml: is a directory, not a scenario file", False),
    "a_fifo.yaml": ("fifo", "a_fifo.yaml: is a FIFO (named pipe), not a regular file", False),
    # Half a megabyte of zeros: more values than a scenario may hold, refused while they are read.
    "too_many_values.yaml": (
        ("name: too_many_values\nbig: [" + "0," * MAX_NODES + "0]\n").encode(),
        f"big.{MAX_NODES - 5}: more than {MAX_NODES} values", True,
    ),
    "missing.yaml": (None, "missing.yaml: no such file", False),
}


def expected_fragment(path: Path) -> str:
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# expect: "), f"{path.name} must start with '# expect: <fragment>'"
    return first[len("# expect: "):]


@pytest.fixture(scope="module")
def generated(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("bad")
    paths = {}
    for name, (content, _, _) in GENERATED.items():
        path = folder / name
        if content == "dir":
            path.mkdir()
        elif content == "fifo":
            os.mkfifo(path)
        elif content is not None:
            path.write_bytes(content)
        paths[name] = path
    return paths


def _cases(generated: dict[str, Path]) -> list[tuple[Path, str, bool]]:
    cases = [(p, expected_fragment(p), True) for p in BAD_FILES]
    return cases + [(generated[name], fragment, located) for name, (_, fragment, located) in GENERATED.items()]


def _check_message(message: str, path: Path, fragment: str, located: bool) -> None:
    assert fragment in message, message
    first = message.splitlines()[0]
    assert first.startswith(str(path)), first
    if located:
        assert re.match(r"^\S+\.yaml:\d+:\d+: ", first), first


def test_corpus_is_large_and_every_file_has_an_expectation():
    assert len(BAD_FILES) >= 45
    for path in BAD_FILES:
        assert expected_fragment(path)


@pytest.mark.parametrize("path", BAD_FILES, ids=lambda p: p.name)
def test_bad_scenario_gives_located_message(path):
    with pytest.raises((ScenarioError, ScenarioErrors)) as exc:
        auvctl.load_scenario(path)
    _check_message(str(exc.value), path, expected_fragment(path), True)


@pytest.mark.parametrize("name", GENERATED)
def test_generated_bad_input_gives_message(name, generated):
    _, fragment, located = GENERATED[name]
    with pytest.raises((ScenarioError, ScenarioErrors)) as exc:
        auvctl.load_scenario(generated[name])
    _check_message(str(exc.value), generated[name], fragment, located)


def test_unknown_controller_reports_only_the_name():
    with pytest.raises(ScenarioErrors) as exc:
        auvctl.load_scenario(BAD / "unknown_controller.yaml")
    assert len(exc.value.errors) == 1


def test_several_problems_are_reported_together(tmp_path):
    path = tmp_path / "many.yaml"
    path.write_text("name: many\n" + LINE + "vehicle: {Xu: '20', Yv: -1.0}\nintegrator: {compiled: yes, rtol: 2.0}\n")
    with pytest.raises(ScenarioErrors) as exc:
        auvctl.load_scenario(path)
    found = {(e.line, e.column, e.key_path) for e in exc.value.errors}
    assert found == {
        (5, 15, "vehicle.Xu"), (5, 25, "vehicle.Yv"), (6, 24, "integrator.compiled"), (6, 35, "integrator.rtol"),
    }
    assert "hint: a quoted number is text" in str(exc.value)


# --- the command line: exit status 2, the message on stderr, never a traceback ---------------------

ENV = {**os.environ, "NO_COLOR": "1", "COLUMNS": "200"}

# Starting Python and importing auvctl.cli takes about 0.6 s of CPU, which for some eighty files is
# most of a minute on two cores. This driver imports the CLI once and runs `python -m auvctl validate
# FILE` for each file in a fork of itself: a separate process each, with its own stdout, stderr and
# exit status, going through the same __main__ module. test_fork_runner_matches_the_entry_point
# checks it against real `python -m auvctl validate` processes.
FORK_RUNNER = r"""
import json, os, runpy, sys, traceback
import auvctl.cli, auvctl.config.reading, auvctl.physics.trajectory  # what `validate` imports
out, paths = sys.argv[1], sys.argv[2:]
codes = []
for i, path in enumerate(paths):
    sys.stdout.flush(); sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            for fd, ext in ((1, "out"), (2, "err")):
                f = os.open(os.path.join(out, f"{i}.{ext}"), os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
                os.dup2(f, fd)
                os.close(f)
            sys.argv = ["auvctl", "validate", path]
            try:
                runpy.run_module("auvctl", run_name="__main__", alter_sys=True)
                code = 0
            except SystemExit as exc:
                if exc.code is None or isinstance(exc.code, int):
                    code = exc.code or 0
                else:
                    print(exc.code, file=sys.stderr)
            except BaseException:
                traceback.print_exc()
        finally:
            sys.stdout.flush(); sys.stderr.flush()
            os._exit(code)
    codes.append(os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]))
print(json.dumps(codes))
"""


def _validate(path: Path) -> subprocess.CompletedProcess:
    return spawn_cli("validate", path, cwd=ROOT, env=ENV, timeout=60)


def _validate_all(paths: list[Path], out: Path) -> list[subprocess.CompletedProcess]:
    if not hasattr(os, "fork"):
        with ThreadPoolExecutor(max_workers=(os.cpu_count() or 2) + 1) as pool:
            return list(pool.map(_validate, paths))
    driver = subprocess.run(
        [sys.executable, "-c", FORK_RUNNER, str(out), *map(str, paths)],
        capture_output=True, text=True, cwd=ROOT, env=ENV, timeout=300,
    )
    assert driver.returncode == 0, driver.stderr
    codes = json.loads(driver.stdout.splitlines()[-1])
    return [
        subprocess.CompletedProcess(
            [str(p)], code, (out / f"{i}.out").read_text(encoding="utf-8"),
            (out / f"{i}.err").read_text(encoding="utf-8"),
        )
        for i, (p, code) in enumerate(zip(paths, codes, strict=True))
    ]


@pytest.fixture(scope="module")
def cli_results(generated, tmp_path_factory) -> dict[Path, subprocess.CompletedProcess]:
    """``auvctl validate FILE`` for every case."""
    paths = [case[0] for case in _cases(generated)]
    return dict(zip(paths, _validate_all(paths, tmp_path_factory.mktemp("cli")), strict=True))


@pytest.mark.parametrize("name", [p.name for p in BAD_FILES] + list(GENERATED))
def test_cli_validate_reports_bad_scenario(name, generated, cli_results):
    path, fragment, _ = next(c for c in _cases(generated) if c[0].name == name)
    result = cli_results[path]
    output = result.stdout + result.stderr
    assert "Traceback" not in output, output
    assert result.returncode == 2, output
    assert fragment in result.stderr, result.stderr
    assert result.stderr.startswith(f"error: {path}"), result.stderr


def test_fork_runner_matches_the_entry_point(generated, cli_results):
    picks = [BAD / "python_tag.yaml", BAD / "billion_laughs.yaml", generated["latin1.yaml"], generated["missing.yaml"]]
    with ThreadPoolExecutor(max_workers=len(picks)) as pool:
        real = list(pool.map(_validate, picks))
    for path, result in zip(picks, real, strict=True):
        assert (result.returncode, result.stdout, result.stderr) == (
            cli_results[path].returncode, cli_results[path].stdout, cli_results[path].stderr,
        )
