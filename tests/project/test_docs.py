"""The docs run: every shell and Python block of README.md and docs/*.md is executed, an output the
docs show is compared, and every YAML, JSON and TOML block parses (a whole scenario validates).

Each page's blocks run in order in one scratch folder of their own, so that a block can use what an
earlier one wrote; the folder links the repository's ``scenarios/``, ``examples/``, ``results/``,
``schemas/`` and ``bench/`` (read, never written) and ``.venv`` (the running interpreter's
environment), and nothing is written into the repository. Shell blocks run with ``bash -e -o pipefail``
and the environment's ``bin/`` first on ``PATH``, so a bare ``auvctl`` is the installed one.

A page steers a block with HTML comments on the lines right above its fence:

* ``<!-- docs-test: skip (REASON) -->``: not run; the reason is required. ``...; instead: COMMAND``
  runs a shorter shell command in its place (what later blocks need from it).
* ``<!-- docs-test: output -->`` above a ``text`` block: what the previous block prints (stdout and
  stderr). ``output of: COMMAND`` is what COMMAND prints, ``output exit N ...`` its exit status.
  Compared line by line: text exactly (trailing blanks aside), numbers to 4-5 significant figures,
  ``...`` within a line matches any text, a line that starts with ``...`` any number of lines.
* ``<!-- file: PATH -->``: the block is also written to PATH in the page's folder.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import pytest

import auvctl
from auvctl.config.strict_yaml import load as load_yaml
from tests.paths import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINKED = ("scenarios", "examples", "results", "schemas", "bench")  # what the pages' commands read
SHELL = {"bash", "sh", "shell"}
PYTHON = {"python", "py"}
DATA = {"yaml", "json", "toml"}
INERT = {"text"}  # diagrams, trees, synopses; output when marked so
BLOCK_TIMEOUT = 600  # [s] per block

FENCE = re.compile(r"^(?P<indent>[ ]*)(?P<fence>```+|~~~+)(?P<info>.*)$")
COMMENT = re.compile(r"^\s*<!--\s*(?P<body>.*?)\s*-->\s*$")
SKIP = re.compile(r"^skip\s*(?:\((?P<reason>[^()]*(?:\([^()]*\)[^()]*)*)\))?\s*(?:;\s*instead:\s*(?P<instead>.+))?$")
OUTPUT = re.compile(r"^output(?:\s+exit\s+(?P<exit>\d+))?(?:\s+of:\s*(?P<command>.+))?$")
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


@dataclass
class Block:
    """One fenced block of a page, with the directives written right above it."""

    page: Path
    line: int  # 1-based line of the opening fence
    lang: str
    code: str
    directives: list[str] = field(default_factory=list)  # the text after 'docs-test:'
    file: str | None = None  # <!-- file: PATH -->

    @property
    def id(self) -> str:
        return f"{shown(self.page)}:{self.line}"

    @property
    def runs(self) -> bool:
        return self.lang in SHELL | PYTHON

    def directive(self, pattern: re.Pattern) -> re.Match | None:
        """The first directive that matches ``pattern``."""
        return next((m for d in self.directives if (m := pattern.match(d))), None)


def shown(page: Path) -> str:
    """A page's path as the test ids show it: relative to the repository."""
    return str(page.relative_to(ROOT)) if page.is_relative_to(ROOT) else str(page)


def parse_page(page: Path) -> tuple[list[Block], list[str]]:
    """The fenced blocks of ``page`` and the problems of its directives (a stray or unknown one)."""
    lines = page.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    problems: list[str] = []
    attached: set[int] = set()
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, fence = len(m["indent"]), m["fence"]
        start = i
        body = []
        i += 1
        while i < len(lines) and not re.match(rf"^[ ]*{re.escape(fence[0])}{{{len(fence)},}}\s*$", lines[i]):
            body.append(lines[i][indent:] if lines[i][:indent].strip() == "" else lines[i])
            i += 1
        i += 1  # the closing fence
        lang = m["info"].split()[0] if m["info"].strip() else ""
        block = Block(page, start + 1, lang, "\n".join(body) + "\n")
        j = start - 1
        while j >= 0 and (c := COMMENT.match(lines[j])):
            text = c["body"]
            if text.startswith("docs-test:"):
                block.directives.insert(0, text.removeprefix("docs-test:").strip())
            elif text.startswith("file:"):
                block.file = text.removeprefix("file:").strip()
            attached.add(j)
            j -= 1
        blocks.append(block)
    for n, text in enumerate(lines):
        if "docs-test" in text and n not in attached:
            problems.append(f"{shown(page)}:{n + 1}: a docs-test directive not right above a block: {text}")
    for b in blocks:
        for d in b.directives:
            if not (SKIP.match(d) or OUTPUT.match(d)):
                problems.append(f"{b.id}: unknown directive 'docs-test: {d}'")
    return blocks, problems


ALL = {page: parse_page(page) for page in PAGES}
BLOCKS = [b for blocks, _ in ALL.values() for b in blocks]


def environment() -> dict[str, str]:
    """The environment of a page's commands: the running environment's bin/ first on PATH, no plugin opt-in
    inherited (a page that needs it says so), figures without a display."""
    env = {k: v for k, v in os.environ.items() if k != "AUVCTL_ALLOW_PLUGINS"}
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    return env


class PageRun:
    """A page's scratch folder and the blocks already run in it (each once, in the page's order)."""

    def __init__(self, page: Path, folder: Path) -> None:
        self.page = page
        self.folder = folder
        self.done: dict[int, subprocess.CompletedProcess | None] = {}
        for name in LINKED:
            if (ROOT / name).exists():
                (folder / name).symlink_to(ROOT / name, target_is_directory=True)
        venv = Path(sys.executable).parent.parent  # .venv/bin/python -> .venv (not resolved: a venv's python is a link)
        (folder / ".venv").symlink_to(venv, target_is_directory=True)

    def command(self, argv: list[str]) -> subprocess.CompletedProcess:
        """``argv`` run in the page's folder; stdout and stderr together, in the order printed."""
        return subprocess.run(argv, cwd=self.folder, env=environment(), stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, timeout=BLOCK_TIMEOUT)

    def shell(self, code: str) -> subprocess.CompletedProcess:
        return self.command(["bash", "-e", "-o", "pipefail", "-c", code])

    def python(self, code: str) -> subprocess.CompletedProcess:
        return self.command([sys.executable, "-c", code])

    def run(self, block: Block) -> subprocess.CompletedProcess | None:
        """Run the page's blocks up to ``block`` (the earlier ones first, once); ``block``'s result, None
        for a block that is not run."""
        blocks = ALL[self.page][0]
        for b in blocks[: blocks.index(block) + 1]:
            if b.line not in self.done:
                self.done[b.line] = self.execute(b)
        return self.done[block.line]

    def execute(self, block: Block) -> subprocess.CompletedProcess | None:
        if block.file:
            path = self.folder / block.file
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(block.code, encoding="utf-8")
        skip = block.directive(SKIP)
        if skip:
            return self.shell(skip["instead"]) if skip["instead"] else None
        if block.lang in SHELL:
            return self.shell(block.code)
        if block.lang in PYTHON:
            return self.python(block.code)
        return None


@pytest.fixture(scope="module")
def page_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[Path, PageRun]:
    return {page: PageRun(page, tmp_path_factory.mktemp(page.stem)) for page in PAGES}


def failure(block: Block, result: subprocess.CompletedProcess, what: str = "") -> str:
    return (f"{block.id}: {what or 'the block'} exited {result.returncode}\n--- code\n{block.code}"
            f"--- output (last 4000 characters)\n{result.stdout[-4000:]}")


def matches(expected: str, actual: str) -> str | None:
    """None if ``actual`` is what ``expected`` shows (rules in the module's docstring), else the first
    difference."""
    want = [line.rstrip() for line in expected.strip("\n").splitlines()]
    got = [line.rstrip() for line in actual.strip("\n").splitlines()]

    def line_ok(pattern: str, text: str) -> bool:
        parts = re.split(rf"(\.\.\.|{NUMBER.pattern})", pattern)
        regex = "".join(".*?" if p == "..." else f"({NUMBER.pattern})" if p and NUMBER.fullmatch(p) else re.escape(p)
                        for p in parts)
        m = re.fullmatch(regex, text)
        if not m:
            return False
        shown = [p for p in parts if p and p != "..." and NUMBER.fullmatch(p)]
        return all(float(a) == pytest.approx(float(b), rel=2e-5, abs=1e-12)
                   for a, b in zip(m.groups(), shown, strict=True))

    def walk(i: int, j: int) -> bool:
        if i == len(want):
            return j == len(got)
        if want[i].lstrip().startswith("..."):
            return any(walk(i + 1, k) for k in range(j, len(got) + 1))
        return j < len(got) and line_ok(want[i], got[j]) and walk(i + 1, j + 1)

    if walk(0, 0):
        return None
    return "--- shown\n" + "\n".join(want) + "\n--- printed\n" + "\n".join(got)


@pytest.mark.slow  # about 75 s for all pages on a 2-core machine, compiling aside
@pytest.mark.parametrize("block", [b for b in BLOCKS if b.runs or b.directive(OUTPUT)], ids=lambda b: b.id)
def test_block_runs(block: Block, page_runs: dict[Path, PageRun]) -> None:
    """A shell or Python block runs without error; an output block matches what it is the output of."""
    run = page_runs[block.page]
    skip = block.directive(SKIP)
    if skip:
        assert skip["reason"] and skip["reason"].strip(), f"{block.id}: a skip needs a reason: skip (WHY)"
    output = block.directive(OUTPUT)
    if output:
        blocks = ALL[block.page][0]
        runnable = [b for b in blocks[: blocks.index(block)] if b.runs]
        if runnable:
            run.run(runnable[-1])
        if output["command"]:
            result = run.shell(output["command"])
        else:
            assert runnable, f"{block.id}: an output block with no block before it"
            shown = run.done[runnable[-1].line]
            assert shown is not None, f"{block.id}: the output of a skipped block"
            result = shown
        assert result.returncode == int(output["exit"] or 0), failure(block, result, "the command shown")
        difference = matches(block.code, result.stdout)
        assert difference is None, f"{block.id}: the output differs from the doc\n{difference}"
        return
    result = run.run(block)
    if result is None:
        pytest.skip(f"docs-test: skip ({skip['reason'] if skip else '?'})")
    assert result.returncode == 0, failure(block, result)


@pytest.mark.parametrize("block", [b for b in BLOCKS if b.lang in DATA], ids=lambda b: b.id)
def test_data_block_parses(block: Block) -> None:
    """YAML (auvctl's YAML 1.2 reader), JSON and TOML blocks parse; a YAML block with a name and a
    trajectory is a whole scenario and validates (a plugin reference's syntax only)."""
    if block.lang == "json":
        json.loads(block.code)
    elif block.lang == "toml":
        tomllib.loads(block.code)
    else:
        _, data = load_yaml(block.code, block.id)
        if isinstance(data, dict) and {"name", "trajectory"} <= set(data):
            with auvctl.allow_plugins():  # as `auvctl validate --allow-plugins`: a reference is not imported
                auvctl.parse_scenario(block.code, block.id, import_plugins=False)


def test_every_block_declares_a_known_language() -> None:
    """A block without a language (or with an unknown one) would escape these tests: none has one."""
    bad = [f"{b.id}: '{b.lang}'" for b in BLOCKS if b.lang not in SHELL | PYTHON | DATA | INERT]
    assert not bad, "blocks with no or an unknown language (write ```text for diagrams):\n" + "\n".join(bad)


def test_directives_are_known_and_attached() -> None:
    problems = [p for _, page_problems in ALL.values() for p in page_problems]
    output_targets = [b.id for b in BLOCKS if b.directive(OUTPUT) and b.lang != "text"]
    assert not problems and not output_targets, "\n".join(problems + [f"{t}: output on a non-text block"
                                                                      for t in output_targets])


def test_skips_are_few_and_each_has_a_reason() -> None:
    """Blocks are skipped only by an explicit marker with a reason, and they stay a minority."""
    skipped = [(b.id, b.directive(SKIP)) for b in BLOCKS if b.directive(SKIP)]
    unreasoned = [bid for bid, m in skipped if not (m["reason"] or "").strip()]
    assert not unreasoned, f"skips without a reason: {unreasoned}"
    runnable = [b for b in BLOCKS if b.runs]
    assert len(skipped) <= len(runnable) // 2, f"{len(skipped)} of {len(runnable)} blocks skipped: {skipped}"


def test_the_matcher() -> None:
    """The output rules: numbers to 4-5 figures, '...' within a line and as whole lines."""
    assert matches("a = 3.09418 m\n... (more)\nend", "a = 3.094181 m\nx\ny\nend") is None
    assert matches("a = 3.09418 m", "a = 3.1 m") is not None
    assert matches("t = ... s, 2 runs", "t = 0.51 s, 2 runs") is None
    assert matches("2 runs", "3 runs") is not None
    assert matches("a\nb", "a") is not None
    assert matches("FAIL x: y", "FAIL x: y\nextra") is not None


def test_the_parser(tmp_path: Path) -> None:
    """Directives attach to the block right below them; a stray or unknown one, and a skip without a
    reason, are found; an indented block (in a list item) loses its indentation."""
    page = tmp_path / "page.md"
    page.write_text("<!-- docs-test: skip -->\n```bash\nexit 1\n```\n\n<!-- docs-test: skip (slow) -->\n\n"
                    "```python\npass\n```\n* item\n\n  <!-- docs-test: outptu -->\n  ```bash\n  echo hi\n  ```\n")
    blocks, problems = parse_page(page)
    assert [(b.lang, b.code) for b in blocks] == [("bash", "exit 1\n"), ("python", "pass\n"), ("bash", "echo hi\n")]
    skip = blocks[0].directive(SKIP)
    assert skip is not None and skip["reason"] is None
    assert blocks[1].directives == []  # a blank line parts it from the skip above
    assert any("page.md:6: a docs-test directive not right above a block" in p for p in problems)
    assert any("unknown directive 'docs-test: outptu'" in p for p in problems)


def test_every_shell_block_is_valid_bash() -> None:
    """Every shell block, a skipped one too, pastes into bash: ``bash -n`` finds no syntax error (issue 25:
    the sweep example's unquoted ``uniform(-6,2)`` did not, and its block is skipped for its run time)."""
    bad = []
    for block in (b for b in BLOCKS if b.lang in SHELL):
        p = subprocess.run(["bash", "-n"], input=block.code, capture_output=True, text=True, timeout=30)
        if p.returncode != 0:
            bad.append(f"{block.id}: {p.stderr.strip()}")
    assert not bad, "\n".join(bad)


def test_every_shipped_scenario_is_listed() -> None:
    """README's 'Shipped scenarios' and docs/scenario.md's table name every file in scenarios/ (issue 25: the
    list had drifted from the folder)."""
    shipped = {f"scenarios/{p.name}" for p in (ROOT / "scenarios").glob("*.yaml")}
    readme = (ROOT / "README.md").read_text(encoding="utf-8").split("Shipped scenarios:", 1)[1].split("\n\n", 2)[1]
    table = (ROOT / "docs" / "scenario.md").read_text(encoding="utf-8").split("## Shipped scenarios", 1)[1]
    for where, text in (("README.md", readme), ("docs/scenario.md", table)):
        missing = sorted(name for name in shipped if f"`{name}`" not in text)
        assert not missing, f"{where} does not list {missing}"


def test_the_exit_code_table_is_the_code() -> None:
    """README's exit-code table has a row for each ``EXIT_*`` code of cli/console.py and no other."""
    from auvctl.cli import console

    codes = {value for name, value in vars(console).items() if name.startswith("EXIT_") and isinstance(value, int)}
    text = (ROOT / "README.md").read_text(encoding="utf-8").split("- Exit codes", 1)[1].split("\n\n- ", 1)[0]
    rows = {int(m[1]) for m in re.finditer(r"^\s*\| (\d+) \|", text, re.MULTILINE)}
    assert rows == codes, f"README's rows {sorted(rows)}, the code's {sorted(codes)}"
