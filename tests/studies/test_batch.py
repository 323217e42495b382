"""Batch bookkeeping (issue 17): the driver warms each engine once per process (a tune's batches do not
each pay a warm-up run), and a batch's JSON lines go out in one write (a refused row writes none)."""

from __future__ import annotations

import json
import math

import pytest

import auvctl
from auvctl.io.jsonl import append_lines
from auvctl.studies import batch
from tests.paths import SCENARIOS

CASE2 = SCENARIOS / "paper_case2.yaml"


def test_an_engine_is_warmed_once_per_process_and_told_apart_by_what_selects_it(monkeypatch):
    sc = auvctl.load_scenario(CASE2, ["duration=1"])
    others = [sc.with_controller("smc"), auvctl.load_scenario(CASE2, ["duration=1", "sampling.period=0.05"]),
              auvctl.load_scenario(CASE2, ["duration=1", "integrator.method=rk4", "integrator.step=0.01"]),
              auvctl.load_scenario(SCENARIOS / "remus_case2.yaml", ["duration=1"])]  # same controller, other plant
    assert len({batch.engine_key(s) for s in [sc, *others]}) == 5
    warmed = []
    monkeypatch.setattr(batch, "WARM", set())
    monkeypatch.setattr(batch, "simulate_one", lambda s, transient: warmed.append(batch.engine_key(s)))
    batch.warm_up([sc, sc, *others])
    batch.warm_up([sc, *others])  # the next batch: nothing left to warm
    assert warmed == [batch.engine_key(s) for s in [sc, *others]]


def test_a_batch_of_lines_is_appended_whole_and_a_refused_row_writes_none(tmp_path):
    path = tmp_path / "history.jsonl"
    append_lines(path, [{"index": 0}, {"index": 1}])
    append_lines(path, [{"index": 2}])
    assert [json.loads(line)["index"] for line in path.read_text().splitlines()] == [0, 1, 2]
    with pytest.raises(ValueError):
        append_lines(path, [{"index": 3}, {"index": math.nan}])
    assert len(path.read_text().splitlines()) == 3
