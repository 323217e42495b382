"""The disturbance-term registry: every declared term type round-trips (YAML -> model -> table -> eval),
the hints and the table width derive from the declarations, and unknown table codes fail as NaN.

The formulas of each term against hand-computed values are in test_equations.py.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from auvctl.config.reading import parse_scenario
from auvctl.core.errors import ScenarioErrors
from auvctl.engine.loop import ClosedLoop
from auvctl.physics import disturbances
from auvctl.physics.disturbances import (
    N_PARAMS,
    SURGE,
    TABLE_COLUMNS,
    TERM_NAMES,
    TERM_TYPES,
    YAW,
    DisturbanceSpec,
    disturbance_eval,
)
from auvctl.physics.lumped import A12, A23, M1, M3, NR, XU, VehicleParams

XP = np.array([0.0, 0.0, 0.0, 1.2, 0.1, 0.05, 3.0, 1.0])  # u = 1.2, v = 0.1, r = 0.05
VP = VehicleParams().to_array()
U, V, R = XP[3], XP[4], XP[5]

# One term per declared type, with its value at t = 10 s in each channel (surge, yaw); a new type adds its own.
TERM_EXAMPLES = {
    "constant": ({"type": "constant", "value": 0.7}, (0.7, 0.7)),
    "step": ({"type": "step", "value": 0.5, "time": 4.0}, (0.5, 0.5)),
    "sinusoid": ({"type": "sinusoid", "amplitude": 0.3, "omega": 0.05, "phase": 0.1},
                 (0.3 * math.sin(0.6), 0.3 * math.sin(0.6))),
    "model_uncertainty": ({"type": "model_uncertainty", "fraction": 0.2, "coupling": "a12"},
                          (0.2 * VP[M1] * (-VP[XU] * U + VP[A23] * V * R),
                           0.2 * VP[M3] * (-VP[NR] * R + VP[A12] * U * V))),
}


def scenario_text(surge: list[dict], yaw: list[dict]) -> str:
    line = {"type": "line", "start": [0.0, 0.0], "velocity": [1.0, 0.0], "duration": 20.0}
    return (f"name: terms\ntrajectory:\n  pieces:\n    - {json.dumps(line)}\ndisturbances:\n"
            f"  surge: {json.dumps(surge)}\n  yaw: {json.dumps(yaw)}\n")


def test_every_term_type_has_an_example_and_its_own_kind():
    assert set(TERM_EXAMPLES) == set(TERM_NAMES)
    kinds = [cls.kind for cls in TERM_TYPES]
    assert len(set(kinds)) == len(kinds) and disturbances.NO_TERM not in kinds
    # bench/case2_rk4.c hard-codes these codes
    assert (SURGE, YAW) == (0.0, 1.0)
    assert [cls.kind for cls in TERM_TYPES] == [0.0, 1.0, 2.0, 3.0]
    assert TABLE_COLUMNS == ("channel", "kind", "p0", "p1", "p2")
    assert N_PARAMS == max(len(cls.params) for cls in TERM_TYPES)


@pytest.mark.parametrize("name", TERM_NAMES)
def test_every_term_type_round_trips(name):
    cls = TERM_TYPES[TERM_NAMES.index(name)]
    term, (d1, d2) = TERM_EXAMPLES[name]
    scenario = parse_scenario(scenario_text([term], [term]))
    spec = scenario.disturbances
    assert type(spec.surge[0]) is cls and type(spec.yaw[0]) is cls
    table = spec.to_table()
    assert table.shape == (3, len(TABLE_COLUMNS))
    assert table[0, :2].tolist() == [SURGE, disturbances.NO_TERM]  # the no-op row
    assert table[1, :2].tolist() == [SURGE, cls.kind] and table[2, :2].tolist() == [YAW, cls.kind]
    assert not table[1:, 2 + len(cls.params):].any()  # unused columns are zero
    assert disturbance_eval(10.0, XP, table, VP) == pytest.approx((d1, d2), rel=1e-15)
    # each channel alone
    assert disturbance_eval(10.0, XP, DisturbanceSpec(surge=spec.surge).to_table(), VP) == pytest.approx((d1, 0.0))
    assert disturbance_eval(10.0, XP, DisturbanceSpec(yaw=spec.yaw).to_table(), VP) == pytest.approx((0.0, d2))
    # the resolved YAML loads back to the same table
    assert np.array_equal(parse_scenario(scenario.to_yaml()).disturbances.to_table(), table)


def test_breakpoints_come_from_the_terms():
    spec = DisturbanceSpec.model_validate({
        "surge": [{"type": "step", "value": 1.0, "time": 7.0}, TERM_EXAMPLES["sinusoid"][0]],
        "yaw": [{"type": "step", "value": 1.0, "time": 3.0}, {"type": "step", "value": 2.0, "time": 7.0}],
    })
    assert spec.breakpoints() == [3.0, 7.0]
    assert DisturbanceSpec().breakpoints() == []
    scenario = parse_scenario(scenario_text(spec.model_dump()["surge"], spec.model_dump()["yaw"]))
    assert ClosedLoop(scenario).breakpoints().tolist() == [0.0, 3.0, 7.0, 20.0]


def test_error_hints_list_every_term_type():
    with pytest.raises(ScenarioErrors) as missing:
        parse_scenario(scenario_text([], [{"value": 1.0}]), "x.yaml")
    assert f"disturbances.yaw.0: the key 'type' is missing (one of: {', '.join(TERM_NAMES)})" in str(missing.value)
    with pytest.raises(ScenarioErrors) as unknown:
        parse_scenario(scenario_text([{"type": "gust", "value": 1.0}], []), "x.yaml")
    assert "expected tags: " + ", ".join(f"'{n}'" for n in TERM_NAMES) in str(unknown.value)


def compiled_disturbance_eval():
    """disturbance_eval compiled as the engine compiles it (``auvctl.engine.bind``: nopython, its callees alike)."""
    pytest.importorskip("numba")
    from auvctl.engine.bind import Bindings, bind
    from auvctl.engine.closed_loop import unbound

    return bind(disturbance_eval, Bindings("none", unbound, "none", unbound), compiled=True)


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("column, code", [(1, 99.0), (0, 2.0), (3, 5.0)], ids=["kind", "channel", "coupling"])
def test_unknown_codes_give_nan(compiled, column, code):
    fn = compiled_disturbance_eval() if compiled else disturbance_eval
    spec = DisturbanceSpec.model_validate({"yaw": [TERM_EXAMPLES["model_uncertainty"][0]]})
    table = spec.to_table()
    assert fn(10.0, XP, table, VP) == pytest.approx((0.0, TERM_EXAMPLES["model_uncertainty"][1][1]))
    table[1, column] = code
    d1, d2 = fn(10.0, XP, table, VP)
    assert math.isnan(d2) and (math.isnan(d1) or column != 0)  # an unknown channel spoils both
