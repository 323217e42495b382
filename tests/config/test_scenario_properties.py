"""Property tests: whatever the input, loading gives a Scenario or the project's own ScenarioError(s).

Inputs are the shipped scenarios mutated at random (keys deleted or added, values replaced by
random YAML scalars, lists and mappings, lines deleted, duplicated or spliced with junk), random
text, and random --set overrides. No other exception may escape: not from PyYAML, pydantic,
numpy or the models' own checks.
"""

from __future__ import annotations

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvctl.config.reading import parse_scenario
from auvctl.config.scenario import Scenario
from auvctl.config.strict_yaml import load as load_yaml
from auvctl.core.errors import ScenarioError, ScenarioErrors
from tests.paths import SCENARIOS

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

TEXTS = {p.name: p.read_text() for p in sorted(SCENARIOS.glob("*.yaml"))}
DATA = {name: load_yaml(text)[1] for name, text in TEXTS.items()}

# Scalars as written in a file: YAML 1.1/1.2 look-alikes, tags, anchors, flow starts and plain text.
# No ':' in plain words, so that no random 'module:attribute' controller name is imported.
SCALAR_TEXTS = st.one_of(
    st.sampled_from([
        "1e-6", "1E3", "-2.5e+3", "010", "0o17", "0x1F", "0b101", "1:30", "yes", "no", "on", "off", "y", "n",
        "true", "False", "null", "~", "", ".inf", "-.inf", ".nan", "1e400", "1" * 5000, "'1e-6'", '"true"',
        "!!python/object/apply:os.getcwd []", "!!binary aGk=", "!foo 1", "!!int 1.5", "!!str 3", "&a 1", "*a",
        "[1, 2]", "{a: 1}", "[", "{", "'", "\t", "- x", "? x", "|", ">", "%YAML 1.2", "---", "...", "#",
        "neso_backstepping", "no_neso", "smc", "rk4", "line", "arc", "constant", "step", "a12",
    ]),
    st.integers(-10**30, 10**30).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(alphabet=st.characters(blacklist_characters=":", blacklist_categories=("Cs",)), max_size=12),
)

WORDS = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_0123456789", min_size=1, max_size=10)
KEYS = st.one_of(WORDS, st.sampled_from(["type", "name", "pieces", "gains", "options", "start", "duration", "smc"]))

# Values as Python data, dumped back to YAML.
LEAVES = st.one_of(
    st.none(), st.booleans(), st.integers(-10**400, 10**400), st.floats(allow_nan=True, allow_infinity=True),
    st.text(alphabet=st.characters(blacklist_characters=":", blacklist_categories=("Cs",)), max_size=10),
    SCALAR_TEXTS,
)
VALUES = st.recursive(
    LEAVES, lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(KEYS, inner, max_size=4)),
    max_leaves=8,
)


def _load(text: str, overrides: list[str] | tuple[str, ...] = ()) -> None:
    try:
        result = parse_scenario(text, "p.yaml", overrides)
    except (ScenarioError, ScenarioErrors) as exc:
        message = str(exc)
        assert message.startswith(("p.yaml", "--set")), message
        return
    assert isinstance(result, Scenario)


def _paths(data, prefix=()):
    """Every key path of ``data``, the root included."""
    yield prefix
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _paths(v, prefix + (i,))


def _get(data, path):
    for part in path:
        data = data[part]
    return data


@st.composite
def mutated(draw):
    """A shipped scenario with a few random edits, as data."""
    import copy

    data = copy.deepcopy(DATA[draw(st.sampled_from(sorted(DATA)))])
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(data))
        path = draw(st.sampled_from(paths[1:]))  # not the root
        parent = _get(data, path[:-1])
        action = draw(st.sampled_from(["delete", "replace", "add"]))
        if action == "delete":
            del parent[path[-1]]
        elif action == "replace":
            parent[path[-1]] = draw(VALUES)
        elif isinstance(parent, dict):
            parent[draw(KEYS)] = draw(VALUES)
        else:
            parent.insert(draw(st.integers(0, len(parent))), draw(VALUES))
    return data


@SETTINGS
@given(mutated(), st.booleans())
def test_mutated_scenario_data_loads_or_fails_cleanly(data, flow):
    _load(yaml.safe_dump(data, default_flow_style=flow, sort_keys=False))


@SETTINGS
@given(mutated())
def test_mutated_scenario_data_in_our_dialect_loads_or_fails_cleanly(data):
    """The same, dumped by auvctl's own dumper (text that YAML 1.2 would misread is quoted)."""
    from auvctl.config.strict_yaml import dump

    _load(dump(data))


@st.composite
def edited_text(draw):
    """A shipped scenario file with lines deleted, duplicated, swapped or spliced with junk."""
    lines = TEXTS[draw(st.sampled_from(sorted(TEXTS)))].splitlines()
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(lines) - 1))
        action = draw(st.sampled_from(["delete", "duplicate", "swap", "junk", "value", "indent"]))
        if action == "delete" and len(lines) > 1:
            del lines[i]
        elif action == "duplicate":
            lines.insert(i, lines[i])
        elif action == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif action == "junk":
            at = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:at] + draw(SCALAR_TEXTS) + lines[i][at:]
        elif action == "value" and ":" in lines[i]:
            lines[i] = lines[i].split(":", 1)[0] + ": " + draw(SCALAR_TEXTS)
        elif action == "indent":
            lines[i] = draw(st.sampled_from([" ", "  ", "\t", ""])) + lines[i].lstrip()
    return "\n".join(lines) + "\n"


@SETTINGS
@given(edited_text())
def test_edited_scenario_text_loads_or_fails_cleanly(text):
    _load(text)


@SETTINGS
@given(st.text(max_size=200))
def test_random_text_fails_cleanly(text):
    _load(text)


@SETTINGS
@given(st.lists(SCALAR_TEXTS, min_size=1, max_size=8).map(lambda parts: "\n".join(f"{p}: {p}" for p in parts)))
def test_random_mappings_of_scalars_fail_cleanly(text):
    _load(text)


OVERRIDE_PATHS = st.one_of(
    st.sampled_from([
        "name", "duration", "integrator.method", "integrator.rtol", "integrator.compiled", "vehicle.Xu",
        "controller.name", "controller.gains", "controller.gains.k1", "controller.options.beta_dot_in_rs",
        "trajectory.pieces", "trajectory.pieces.0", "trajectory.pieces.0.duration", "trajectory.pieces.9.x",
        "trajectory.pieces.x", "disturbances.surge.0.value", "controllers.smc.gains.eta1", "name.sub", "", ".", "a..b",
    ]),
    st.lists(KEYS, min_size=1, max_size=4).map(".".join),
)


@SETTINGS
@given(
    st.sampled_from(sorted(TEXTS)),
    st.lists(st.tuples(OVERRIDE_PATHS, SCALAR_TEXTS, st.sampled_from(["=", "", "=="])), max_size=4),
)
def test_random_overrides_apply_or_fail_cleanly(name, overrides):
    _load(TEXTS[name], [f"{path}{sep}{value}" for path, value, sep in overrides])


EXTREMES = st.sampled_from([0, -0.0, 1e308, -1e308, 1.7976931348623157e308, 5e-324, -5e-324, 10**308, 1e-300, 2**63])


@st.composite
def extreme_numbers(draw):
    """A shipped scenario with some of its numbers replaced by extreme (finite) ones."""
    import copy

    data = copy.deepcopy(DATA[draw(st.sampled_from(sorted(DATA)))])
    numbers = [p for p in _paths(data) if p and isinstance(_get(data, p), float)]
    for path in draw(st.lists(st.sampled_from(numbers), min_size=1, max_size=6)):
        _get(data, path[:-1])[path[-1]] = draw(EXTREMES)
    return data


@SETTINGS
@given(extreme_numbers())
def test_extreme_numbers_load_or_fail_cleanly(data):
    from auvctl.config.strict_yaml import dump

    _load(dump(data))


JSON_VALUES = st.recursive(
    LEAVES, lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(KEYS, inner, max_size=4)),
    max_leaves=12,
)


@SETTINGS
@given(st.dictionaries(KEYS, JSON_VALUES, max_size=6))
def test_a_mapping_dumped_by_its_sections_is_the_text_dumped_whole(data):
    """``dump_sections`` (what ``Scenario.to_yaml`` uses, each top-level entry remembered by its ``repr``) gives
    ``dump``'s text byte for byte: NaN, infinities, -0.0, huge integers, text YAML would misread, empty
    containers; called again (every section remembered now), the same."""
    from auvctl.config.strict_yaml import dump, dump_sections

    assert dump_sections(data) == dump(data)
    assert dump_sections(data) == dump(data)


def test_every_shipped_scenario_to_yaml_is_its_whole_dump_and_a_changed_value_is_seen():
    """``to_yaml`` of every shipped scenario is ``dump`` of its data; a sweep-like edit of one value (the memo
    holds the old section) shows in the text, and only in that section."""
    from auvctl.config.reading import load_scenario
    from auvctl.config.strict_yaml import dump

    for path in sorted(SCENARIOS.glob("*.yaml")):
        scenario = load_scenario(path)
        assert scenario.to_yaml() == dump(scenario.model_dump(mode="json")), path.name
    scenario = load_scenario(SCENARIOS / "paper_case2.yaml")
    before = scenario.to_yaml()
    moved = load_scenario(SCENARIOS / "paper_case2.yaml", ["initial_state.x=-2.5"])
    after = moved.to_yaml()
    assert after == dump(moved.model_dump(mode="json")) != before
    changed = [(a, b) for a, b in zip(before.splitlines(), after.splitlines(), strict=True) if a != b]
    assert changed == [("  x: -2.0", "  x: -2.5")]
