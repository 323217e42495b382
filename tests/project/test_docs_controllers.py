"""docs/controllers.md stays true: its example controller runs, and its gain tables match the code."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterator
from pathlib import Path

import pytest

import auvctl
from auvctl.analysis.metrics import compute_metrics
from auvctl.controllers import check_controller, get_controller
from auvctl.controllers.check import ControllerCheckError
from auvctl.studies.compare import compare
from tests.paths import ROOT

DOC = ROOT / "docs" / "controllers.md"


def doc_block(name: str) -> str:
    """The fenced code block that follows the marker ``<!-- file: demo/NAME -->`` in docs/controllers.md."""
    text = DOC.read_text(encoding="utf-8")
    m = re.search(rf"<!-- file: demo/{re.escape(name)} -->\n```[a-z]*\n(.*?)\n```", text, re.S)
    assert m, f"docs/controllers.md has no block marked '<!-- file: demo/{name} -->'"
    return m.group(1) + "\n"


def doc_section(heading: str) -> str:
    """The text from the line ``heading`` to the next heading of the same or a higher level."""
    text = DOC.read_text(encoding="utf-8")
    level = len(heading) - len(heading.lstrip("#"))
    start = text.index("\n" + heading + "\n")
    nxt = re.compile(rf"^#{{1,{level}}} ", re.M).search(text, start + len(heading) + 2)
    return text[start: nxt.start() if nxt else len(text)]


@pytest.fixture
def example(tmp_path: Path) -> Iterator[Path]:
    """The example controller and its scenario, written side by side as the doc says; a module:attribute
    reference runs code, so the tests opt in as the doc does (--allow-plugins)."""
    (tmp_path / "p_course.py").write_text(doc_block("p_course.py"))
    path = tmp_path / "p_course_demo.yaml"
    path.write_text(doc_block("p_course_demo.yaml"))
    with auvctl.allow_plugins():
        yield path


def test_example_controller_runs_as_documented(example):
    """Observed on these 30 s: pos_err_max 3.82 m, pos_err_final 0.18 m (the doc quotes them)."""
    sc = auvctl.load_scenario(example, ["duration=30"])
    assert sc.controller.name == "p_course:SPEC"
    spec = get_controller("p_course:SPEC")
    check_controller(spec)
    result = auvctl.simulate(sc)
    assert result.ok, result.message
    assert result.controller["name"] == "p_course"
    assert result.controller["version"] == "0.1"
    assert result.controller["source"] == "p_course:SPEC"
    assert result.controller["gains"]["ku"] == 40.0
    assert set(result.signals["controller"]) == {"r_d", "T_d", "tau_r_d", "q_u"}
    m = compute_metrics(result)
    # the figures the doc quotes (section "Route 1", run), to the 3 significant figures printed there
    assert m["pos_err_max"] == pytest.approx(3.82, abs=0.005)
    assert m["pos_err_final"] == pytest.approx(0.18, abs=0.005)


def test_example_compares_with_a_built_in(example):
    """compare finds a reference that the scenario names (docs: Route 1, compare)."""
    sc = auvctl.load_scenario(example, ["duration=10"])
    comp = compare(sc, ["neso_backstepping", "p_course:SPEC"])
    assert comp.all_ok, [r.message for r in comp.runs]
    # with_controller: neso_backstepping shares only kr with p_course, the rest are its defaults
    assert sc.with_controller("neso_backstepping").controller.gains.kr == sc.controller.gains.kr


def _table_defaults(section: str) -> dict[str, str]:
    """``| `name` | default | ...`` rows of the Markdown tables in a section."""
    return {k: v.strip("`") for k, v in re.findall(r"^\| `(\w+)` \| ([^|]+?) \|", section, re.M)}


def _same(doc_value: str, default) -> bool:
    if isinstance(default, bool):
        return doc_value == str(default).lower()
    return float(doc_value) == float(default)


@pytest.mark.parametrize(("name", "heading"), [("neso_backstepping", "## `neso_backstepping`"), ("smc", "## `smc`"),
                                              ("los_pid", "## `los_pid`")])
def test_gain_tables_match_the_code(name, heading):
    rows = _table_defaults(doc_section(heading))
    d = get_controller(name).describe()
    params = {**d["gains"], **d["options"]}
    assert set(params) <= set(rows), f"undocumented: {sorted(set(params) - set(rows))}"
    for key, info in params.items():
        assert _same(rows[key], info["default"]), f"{name}.{key}: doc {rows[key]}, code {info['default']}"


def test_no_neso_parameters_are_neso_backsteppings():
    """The doc says no_neso takes a subset of neso_backstepping's parameters with the same defaults."""
    plain, neso = get_controller("no_neso").describe(), get_controller("neso_backstepping").describe()
    for part in ("gains", "options"):
        for key, info in plain[part].items():
            assert neso[part][key]["default"] == info["default"]


def test_documented_signals_match_the_specs():
    section = doc_section("## Logged signals")
    for name in ("neso_backstepping", "smc"):
        spec = get_controller(name)
        for signal in spec.signals[10:] + spec.states:
            assert f"`{signal}`" in section, f"{name}: {signal} is not listed"


smc_rhs = get_controller("smc").rhs
DEFAULT_GAINS = get_controller("smc").gains()  # a pydantic object: outside numba's subset
BIG = 2**62


def pydantic_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    smc_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig)
    cmd[0] += 0.0 * DEFAULT_GAINS.kT


def overflow_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    smc_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig)
    cmd[0] += float((BIG * 4) % 7)  # Python's integers: 2; numba's int64 wraps around to 0


def test_check_controller_compiles_the_rhs_with_numba():
    """docs: check_controller and "Compiling": a rhs numba cannot compile fails with numba's own words
    (what and where); one that compiles but computes otherwise compiled fails too."""
    smc = get_controller("smc")
    with pytest.raises(ControllerCheckError, match=r"(?s)'p_bad': rhs does not compile with numba.*"
                       r"Untyped global name 'DEFAULT_GAINS'.*test_docs_controllers\.py"):
        check_controller(dataclasses.replace(smc, name="p_bad", rhs=pydantic_rhs))
    with pytest.raises(ControllerCheckError, match=r"writes other values than in Python for \['tau1'\]"):
        check_controller(dataclasses.replace(smc, name="wraps", rhs=overflow_rhs))
