"""Paired differences of the shipped sweep, draw by draw: NESO-backstepping against no-NESO, SMC and los_pid
(the practitioner's baseline), and los_pid against SMC.

    .venv/bin/python results/sweeps/paired.py [MANIFEST]   (default: the committed manifest beside this file)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from auvctl.analysis.sweep_stats import read_manifest

HERE = Path(__file__).resolve().parent
PAIRS = [("neso_backstepping", "no_neso"), ("neso_backstepping", "smc"), ("neso_backstepping", "los_pid"),
         ("los_pid", "smc")]


def main() -> None:
    rows = read_manifest(sys.argv[1] if len(sys.argv) > 1 else HERE / "paper_case2_robustness.manifest.jsonl")
    by = {(r.record.controller, r.at.point, r.at.sample): r.record.metrics for r in rows}
    pairs = sorted({(p, s) for _, p, s in by})
    for metric in ("pos_err_max", "pos_err_rms_after", "pos_err_final"):
        for first, other in PAIRS:
            d = np.array([by[first, p, s][metric] - by[other, p, s][metric] for p, s in pairs])
            print(f"{metric:18s} {first:17s} - {other:8s}: mean {d.mean():+.3f}, min {d.min():+.3f}, "
                  f"max {d.max():+.3f}; {first} smaller in {int(np.sum(d < 0))} of {len(d)} pairs")
    for controller in ("neso_backstepping", "smc", "los_pid"):
        runs = [r for r in rows if r.record.controller == controller]
        offset = [np.hypot(r.at.random["initial_state.x"], r.at.random["initial_state.y"] - 50.0) for r in runs]
        worst = [r.record.metrics["pos_err_max"] for r in runs]
        when = [r.record.metrics["pos_err_max_time"] for r in runs]
        print(f"{controller}: corr(initial distance from (0, 50), pos_err_max) = {np.corrcoef(offset, worst)[0, 1]:.2f}; "
              f"pos_err_max at t = {min(when):g} .. {max(when):g} s")


if __name__ == "__main__":
    main()
