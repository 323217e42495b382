"""Bounds at validation (issue 14, classes 2, 3 and 11): steps, periods, intervals and grids against
the duration and ``limits``; no input that is not a regular file is opened; large files are read in
linear time, by libyaml's parser composed exactly as PyYAML composes.

The invalid members of each class are files in tests/data/bad/ (run by tests/config/test_scenario_errors.py, in the
library and through ``auvctl validate``); this file holds the boundaries, the properties and the
special files.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvctl.config import strict_yaml
from auvctl.config.overlay import load_overlay
from auvctl.config.reading import load_scenario, node_marks, parse_scenario
from auvctl.config.scenario import LimitsSpec, Scenario, log_samples
from auvctl.config.specfile import read_spec, top_level_keys
from auvctl.core.errors import AuvctlError, ScenarioError, ScenarioErrors
from auvctl.core.files import MAX_SCENARIO_BYTES, read_input
from auvctl.physics import trajectory
from auvctl.physics.currents import CurrentSpec
from auvctl.physics.sensors import SensorSpec
from auvctl.simulation import log_times
from tests.conftest import spawn_cli
from tests.paths import BAD, ROOT, SCENARIOS

LINE10 = ("name: b\ntrajectory:\n  pieces:\n"
          "    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}\n")
ENV = {**os.environ, "NO_COLOR": "1", "COLUMNS": "200"}


def parse(*overrides: str) -> Scenario:
    return parse_scenario(LINE10, "b.yaml", list(overrides))


def refused(*overrides: str) -> str:
    with pytest.raises((ScenarioError, ScenarioErrors)) as exc:
        parse(*overrides)
    return str(exc.value)


# --- each bound: at the limit it passes, one beyond it fails, naming the count and the limit -------------

# (overrides, limit, the count they ask for on the 10-s line, the key the message names)
AT_THE_LIMIT = [
    (["logging.interval=0.05"], "max_samples", 201, "logging.interval"),  # 0, 0.05, ..., 10
    (["logging.interval=0.03"], "max_samples", 335, "logging.interval"),  # 0, ..., 9.99 and 10 itself
    (["integrator.method=rk4", "integrator.step=0.01"], "max_implied_steps", 1000, "integrator.step"),
    (["integrator.method=rk4", "integrator.step=0.003"], "max_implied_steps", 3334, "integrator.step"),
    (["integrator.max_step=0.5"], "max_implied_steps", 20, "integrator.max_step"),
    (["integrator.method=radau", "integrator.max_step=0.25"], "max_implied_steps", 40, "integrator.max_step"),
    (["sampling.period=0.01", "integrator.step=0.01"], "max_implied_steps", 1000, "sampling.period"),
    (["sampling.period=0.01", "sampling.substeps=3", "integrator.step=0.01"], "max_implied_steps", 3000,
     "sampling.substeps"),
    (["sampling.period=0.05", "integrator.step=0.002"], "max_implied_steps", 5000, "integrator.step"),
    (["sensors={position: 0.1, dt: 0.1}"], "max_grid_points", 101, "sensors.dt"),
    (["sensors={position: 0.1}", "sampling.period=0.05", "integrator.step=0.05"], "max_grid_points", 201,
     "sampling.period"),
    (["current={type: gauss_markov, dt: 1.0}"], "max_grid_points", 11, "current.dt"),
]


@pytest.mark.parametrize("overrides, limit, count, key", AT_THE_LIMIT)
def test_a_count_at_its_limit_passes_and_one_more_is_refused(overrides, limit, count, key):
    parse(*overrides, f"limits.{limit}={count}")
    message = refused(*overrides, f"limits.{limit}={count - 1}")
    assert message.startswith("--set ") and f": {key}: " in message, message  # blames the override that set it
    assert f"asks for {count} " in message and f"more than the limit limits.{limit} = {count - 1}" in message
    assert "raise it in the scenario's limits section" in message


def test_the_counts_are_what_the_run_allocates():
    for t_end, interval in ((10.0, 0.05), (10.0, 0.03), (628.0, 0.05), (1.0, 0.3), (5.0, 5.0), (1e-3, 1e-4)):
        assert log_samples(t_end, interval) == len(log_times(t_end, interval))
    noisy = SensorSpec(position=0.1, dt=0.03)
    for t_end, dt in ((10.0, None), (10.0, 0.05), (0.1, None)):
        assert noisy.grid_points(t_end, dt) == noisy.to_table(t_end, dt).shape[0]
    assert SensorSpec(dt=1e-300).grid_points(10.0) == 1 == SensorSpec().to_table(10.0).shape[0]  # noiseless
    current = CurrentSpec(type="gauss_markov", speed=0.2, dt=0.7)
    assert current.grid_points(10.0) == current.to_table(10.0).shape[0]
    assert CurrentSpec(type="constant", dt=1e-300).grid_points(10.0) == 1


def test_a_step_may_equal_the_duration_not_exceed_it():
    parse("integrator.method=rk4", "integrator.step=10.0", "logging.interval=10.0")
    assert "the fixed step 10.5 s is longer than the duration 10 s" in refused("integrator.method=rk4",
                                                                              "integrator.step=10.5")
    assert "the logging interval 10.5 s is longer than the duration 10 s" in refused("logging.interval=10.5")


def test_keys_the_run_does_not_use_are_not_checked():
    parse("integrator.step=1e-300")  # rosenbrock: no fixed step
    parse("integrator.method=rk4", "integrator.max_step=1e-300")
    parse("sensors.dt=1e-300")  # no noise: the controller sees the state
    parse("current={type: constant, speed: 0.1, dt: 1e-300}")
    parse("sampling.period=0.01", "sensors={position: 0.1, dt: 1e-300}")  # the noise grid is the period


def test_limits_have_defaults_that_every_shipped_scenario_passes_with_a_margin():
    limits = LimitsSpec()
    for path in sorted(SCENARIOS.glob("*.yaml")):
        sc = load_scenario(path)
        assert log_samples(sc.t_end, sc.logging.interval) * 10 < limits.max_samples
        assert sc.sensors.grid_points(sc.t_end) * 10 < limits.max_grid_points
        assert sc.current.grid_points(sc.t_end) * 10 < limits.max_grid_points
        assert sc.t_end / sc.integrator.step * 100 < limits.max_implied_steps  # rk4 at the default step
    # the finest cases the tests run: RK4 Case 2 at 5e-5 s, sampled at 1e-4 s with noise for 20 s
    assert 400.0 / 5e-5 * 10 < limits.max_implied_steps and (20.0 / 1e-4 + 1) * 9 < limits.max_grid_points


def test_the_limits_section_round_trips_and_is_strict():
    sc = parse("limits.max_samples=1000")
    assert sc.limits.max_samples == 1000 and parse_scenario(sc.to_yaml()).limits == sc.limits
    assert "limits.max_samples: Input should be greater than 0" in refused("limits.max_samples=0")
    assert "less than or equal to 9007199254740992" in refused("limits.max_implied_steps=100000000000000000000")
    assert "limits.max_grid: unknown key" in refused("limits.max_grid=5")


# --- property: any number near the bounds gives a scenario of simulable size, or a located error ----------

EXPONENTS = st.floats(min_value=-330.0, max_value=4.0)
KEYS = st.sampled_from(["integrator.step", "integrator.max_step", "sampling.period", "logging.interval",
                        "sensors.dt", "current.dt"])
SETUPS = st.sampled_from([
    [], ["integrator.method=rk4"], ["integrator.method=bdf"], ["sensors={position: 0.1}"],
    ["current={type: gauss_markov, speed: 0.1}"], ["sampling.period=0.01", "logging.interval=0.05"],
])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(setup=SETUPS, key=KEYS, exponent=EXPONENTS, duration=st.sampled_from([1e-3, 0.1, 10.0, 1e4, 1e300]),
       limits=st.sampled_from([[], ["limits={max_samples: 100, max_grid_points: 100, max_implied_steps: 100}"]]))
def test_numbers_near_the_bounds_validate_to_simulable_sizes_or_fail_located(setup, key, exponent, duration, limits):
    value = 10.0**exponent
    text = LINE10.replace("duration: 10.0", f"duration: {duration!r}")
    try:
        sc = parse_scenario(text, "b.yaml", [*setup, *limits, f"{key}={value!r}"])
    except (ScenarioError, ScenarioErrors) as exc:
        assert str(exc).startswith(("b.yaml", "--set")), str(exc)
        return
    t_end, lim, integ, period = sc.t_end, sc.limits, sc.integrator, sc.sampling.period
    assert len(log_times(t_end, sc.logging.interval)) <= lim.max_samples
    assert sc.sensors.grid_points(t_end, period) <= lim.max_grid_points
    assert sc.current.grid_points(t_end) <= lim.max_grid_points
    if period is not None:  # controller updates and their substeps; the plant on steps <= min(step, period)
        assert math.floor(t_end / period + 1e-9) * sc.sampling.substeps <= lim.max_implied_steps
        assert 1 <= math.ceil(t_end / min(integ.step, period) - 1e-9) <= lim.max_implied_steps
    elif integ.method == "rk4":  # the engine's step count fits an int64 and is at least one
        assert 1 <= math.ceil(t_end / integ.step - 1e-9) <= lim.max_implied_steps
    elif integ.max_step is not None:
        assert math.ceil(t_end / integ.max_step - 1e-9) <= lim.max_implied_steps


# --- special files: refused before they are opened -----------------------------------------------------


def _returns_within(call: Callable[[], object], seconds: float = 20.0) -> BaseException | None:
    """Run ``call`` in a thread; the exception it raised, None if it returned; fails if it blocks."""
    outcome: list[BaseException | None] = []

    def target() -> None:
        try:
            call()
            outcome.append(None)
        except BaseException as exc:  # handed back to the test
            outcome.append(exc)

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(seconds)
    assert outcome, f"blocked for {seconds} s"
    return outcome[0]


@pytest.fixture
def specials(tmp_path: Path) -> dict[str, Path]:
    fifo, folder = tmp_path / "pipe.yaml", tmp_path / "folder.yaml"
    os.mkfifo(fifo)
    folder.mkdir()
    (tmp_path / "link.yaml").symlink_to(fifo)
    paths = {"fifo": fifo, "folder": folder, "link to a fifo": tmp_path / "link.yaml"}
    if Path("/dev/null").exists():
        paths["device"] = Path("/dev/null")
    return paths


READERS: dict[str, Callable[[Path], object]] = {
    "scenario": load_scenario,
    "spec file": lambda p: read_spec(p, "not a mapping"),
    "kind of spec file": top_level_keys,
    "overlay": load_overlay,
    "input bytes": read_input,
}


@pytest.mark.parametrize("reader", READERS)
def test_every_reader_refuses_what_is_not_a_regular_file(reader, specials):
    words = {"fifo": "is a FIFO (named pipe), not a regular file", "link to a fifo": "is a FIFO (named pipe)",
             "folder": "is a directory", "device": "is a character device, not a regular file"}
    for kind, path in specials.items():
        exc = _returns_within(lambda path=path: READERS[reader](path))
        assert isinstance(exc, ScenarioError), (kind, exc)
        assert str(exc).startswith(f"{path}: {words[kind]}"), str(exc)


def test_a_baseline_that_is_a_fifo_is_refused(specials):
    from auvctl.analysis.report import load_baseline

    exc = _returns_within(lambda: load_baseline(specials["fifo"]))
    assert isinstance(exc, AuvctlError) and "is a FIFO (named pipe), not a regular file; a baseline file" in str(exc)


def test_a_link_to_a_regular_file_is_read(tmp_path):
    (tmp_path / "real.yaml").write_text(LINE10)
    (tmp_path / "link.yaml").symlink_to(tmp_path / "real.yaml")
    assert load_scenario(tmp_path / "link.yaml").name == "b"


CLI_WITH_A_FIFO = {
    "validate": ["validate", "{fifo}"],
    "run": ["run", "{fifo}", "--json"],
    "sweep": ["sweep", "{fifo}", "--out", "{tmp}/sweep"],
    "run --params": ["run", str(SCENARIOS / "paper_case2.yaml"), "--params", "{fifo}", "--out", "{tmp}/a.h5"],
}


@pytest.mark.parametrize("command", CLI_WITH_A_FIFO)
def test_the_cli_refuses_a_fifo_at_once(command, specials, tmp_path):
    fifo = specials["fifo"]
    args = [a.format(fifo=fifo, tmp=tmp_path) for a in CLI_WITH_A_FIFO[command]]
    r = spawn_cli(*args, cwd=ROOT, env=ENV, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert f"error: {fifo}: is a FIFO (named pipe), not a regular file" in r.stderr, r.stderr


def test_the_cli_refuses_a_bound_with_the_located_message():
    r = spawn_cli("validate", BAD / "logging_interval_tiny.yaml", cwd=ROOT, env=ENV, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "logging_interval_tiny.yaml:7:13: logging.interval: the logging interval 1e-07 s asks for 1e+08 log " \
           "samples over 10 s, more than the limit limits.max_samples = 500000" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


# --- large files: linear work, and libyaml's events composed exactly as PyYAML composes them ------------


def _pieces_file(n: int) -> str:
    """A continuous trajectory of ``n`` short lines (each starts where the previous one ends, at a corner)."""
    lines = ["name: long", "trajectory:", "  allow_kinks: true", "  pieces:",
             "    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.5], duration: 1.0}"]
    lines += [f"    - {{type: line, velocity: [{1.0 + k % 7 / 8}, {0.5 - k % 5 / 4}], duration: 0.5}}"
              for k in range(n)]
    return "\n".join(lines) + "\n"


def test_a_large_scenario_validates_with_work_linear_in_its_pieces(monkeypatch, capsys):
    evaluations = {"rows": 0, "calls": 0}
    real_eval, real_check = trajectory.trajectory_eval, trajectory.piece_is_finite

    def counting_eval(t, table, k, out):
        evaluations["calls"] += 1
        real_eval(t, table, k, out)

    def counting_check(table, k):
        evaluations["rows"] += table.shape[0]  # packing each piece with a table of all so far is quadratic
        return real_check(table, k)

    monkeypatch.setattr(trajectory, "trajectory_eval", counting_eval)
    monkeypatch.setattr(trajectory, "piece_is_finite", counting_check)
    text = _pieces_file(16_000)
    assert 0.8 * MAX_SCENARIO_BYTES < len(text.encode()) < MAX_SCENARIO_BYTES
    start = time.process_time()
    sc = parse_scenario(text, "long.yaml")
    seconds = time.process_time() - start
    n = len(sc.trajectory.pieces)
    assert n == 16_001
    # packing: start, middle and end of each piece and its end position; joins: both sides of each
    assert evaluations["calls"] <= 4 * n + 2 * (n - 1) + 10
    assert evaluations["rows"] == n  # each piece is checked on its own row
    with capsys.disabled():  # a benchmark, printed, not asserted (the machine may be shared)
        print(f"\n[benchmark] {len(text.encode())} bytes, {n} pieces validated in {seconds:.2f} s of CPU")


def _signature(node: yaml.Node | None) -> object:
    """Everything of a node tree that loading reads: kind, tag, value, style, start and end marks."""
    if node is None:
        return None
    base = (type(node).__name__, node.tag, node.start_mark.line, node.start_mark.column, node.end_mark.line,
            node.end_mark.column, getattr(node, "style", None))
    if isinstance(node, yaml.ScalarNode):
        return (*base, node.value)
    if isinstance(node, yaml.SequenceNode):
        return (*base, tuple(_signature(item) for item in node.value))
    return (*base, tuple((_signature(k), _signature(v)) for k, v in node.value))


def _pure(text: str) -> object:
    loader = strict_yaml.StrictLoader(text)
    try:
        return _signature(loader.get_single_node())
    finally:
        loader.dispose()


EDGE_TEXTS = [
    "a: &x {b: [1, 2]}\nc: *x\nd: *x\n", "? complex\n: key\n", "'<<': 1\n", "a: |\n  two\n  lines\n",
    "a: >-\n  folded\n  text\n", "a: plain\n  continued\n", "a: 'it''s'\nb: \"tab\\tand \\u00e9\"\n",
    "%YAML 1.2\n---\na: 1\n...\n", "- !!str 3\n- !!int '4'\n- ! 5\n", "a:\nb: ~\nc: ''\n", "a: [x, {y: z}, [w]]\n",
    "a:\r\n  b: 1\r\n", "é: ü\n\u2028x: 1\n", "- - - deep\n", "key: value # comment\n", "", "# only a comment\n",
    "a:\n- 1\n- 2\n", "[1, 2]", "a: 1\n---\nb: 2\n", "a: *missing\n", "a: &x 1\nb: &x 2\n",
]


@pytest.mark.skipif(not yaml.__with_libyaml__, reason="PyYAML without libyaml reads with StrictLoader alone")
def test_libyaml_events_compose_to_the_same_tree_as_pyyaml():
    files = [p for p in ROOT.glob("**/*.yaml") if ".venv" not in p.parts]
    texts = [p.read_text(encoding="utf-8", errors="replace") for p in files] + EDGE_TEXTS
    assert len(texts) > 80
    for text in texts:
        try:
            pure = _pure(text)
        except yaml.YAMLError:
            continue  # errors: see the next test
        loader = strict_yaml.StrictLoader(text)
        assert _signature(strict_yaml.FastComposer(text, loader).single_node()) == pure, text[:200]


@pytest.mark.skipif(not yaml.__with_libyaml__, reason="PyYAML without libyaml reads with StrictLoader alone")
def test_loading_gives_the_same_data_marks_and_errors_with_and_without_libyaml(monkeypatch):
    texts = [p.read_text(encoding="utf-8", errors="replace") for p in [*BAD.glob("*.yaml"), *SCENARIOS.glob("*.yaml")]]
    texts += EDGE_TEXTS + ["\ufeffname: bom\n", "a: b: c\n", "a:\n\t- 1\n", "{a: 1", "x: [*a]\ny: &a 1\n"]

    def outcome(text: str) -> object:
        try:
            node, data = strict_yaml.load(text, "f.yaml")
        except ScenarioError as exc:
            return str(exc)
        return data, node_marks(node) if node is not None else None

    fast = [outcome(t) for t in texts]
    monkeypatch.setattr(yaml, "__with_libyaml__", False)
    assert [outcome(t) for t in texts] == fast


@pytest.mark.skipif(not yaml.__with_libyaml__, reason="PyYAML without libyaml reads with StrictLoader alone")
def test_a_syntax_error_far_into_a_large_file_is_reported_without_rereading_it():
    padding = "# " + "x" * 98 + "\n"
    early = "name: x\nvehicle:\n  Xu: 1\n   Yv: 2\n"
    late = padding * (strict_yaml.PURE_RERUN_CHARS // len(padding) + 1) + early
    with pytest.raises(ScenarioError, match="not valid YAML: mapping values are not allowed here"):
        strict_yaml.load(early, "f.yaml")  # PyYAML's words
    with pytest.raises(ScenarioError, match="not valid YAML: mapping values are not allowed in this context"):
        strict_yaml.load(late, "f.yaml")  # libyaml's words: re-reading would take as long as PyYAML alone


def test_a_document_of_more_values_than_the_limit_is_refused_where_it_crosses_it():
    text = "a: [" + "0, " * strict_yaml.MAX_NODES + "0]\n"
    with pytest.raises(ScenarioError) as exc:
        strict_yaml.load(text, "f.yaml")
    # the root mapping, the key 'a' and the list itself are three values
    column = 5 + 3 * (strict_yaml.MAX_NODES - 3)
    assert str(exc.value).startswith(f"f.yaml:1:{column}: a.{strict_yaml.MAX_NODES - 3}: more than "
                                     f"{strict_yaml.MAX_NODES} values"), str(exc.value)
    assert strict_yaml.load("a: [" + "0, " * (strict_yaml.MAX_NODES - 4) + "0]\n")[1]["a"][-1] == 0

