"""The four built-in controllers on the idealised plant and on a REMUS 100, side by side.

    .venv/bin/python results/realism/compare.py      # writes results/realism/comparison.md and .json

For each scenario (the paper's two cases on the paper's vehicle, the same on a REMUS 100, Case 2 on a
REMUS in a current with noisy sensors, and a straight line on a REMUS across a constant current) it runs
neso_backstepping, no_neso, smc and los_pid (the practitioner's baseline) with the scenario's gains and
records the tracking metrics, the saturation and, for the observer, how well d^ follows the lumped
disturbance its model sees (disturbance/d1_lumped, d2_lumped).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

import auvctl

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
SCENARIOS = ["paper_case1", "remus_case1", "paper_case2", "remus_case2", "remus_current_noise", "remus_current_los"]
CONTROLLERS = ["neso_backstepping", "no_neso", "smc", "los_pid"]
METRICS = ["pos_err_max", "pos_err_rms_after", "pos_err_final", "sat_frac_tau_r", "effort_tau_r"]


def rms_after(x: np.ndarray, t: np.ndarray, transient: float = 20.0) -> float:
    return float(np.sqrt(np.mean(x[t >= transient] ** 2)))


def main() -> None:
    rows = []
    for name in SCENARIOS:
        base = auvctl.load_scenario(ROOT / "scenarios" / f"{name}.yaml")
        for controller in CONTROLLERS:
            start = time.perf_counter()
            r = auvctl.simulate(base.with_controller(controller))
            m = auvctl.compute_metrics(r, 20.0)
            row = {"scenario": name, "controller": controller, "status": r.status, "reason": r.reason,
                   **{k: m.get(k) for k in METRICS}, "wall_s": round(time.perf_counter() - start, 2)}
            if controller == "neso_backstepping" and r.ok:
                row["d1_est_err_rms"] = rms_after(r["controller/d1_hat"] - r["disturbance/d1_lumped"], r.time)
                row["d2_est_err_rms"] = rms_after(r["controller/d2_hat"] - r["disturbance/d2_lumped"], r.time)
                row["d1_lumped_rms"] = rms_after(r["disturbance/d1_lumped"], r.time)
                row["d2_lumped_rms"] = rms_after(r["disturbance/d2_lumped"], r.time)
            rows.append(row)
            print(json.dumps(row), flush=True)
    (HERE / "comparison.json").write_text(json.dumps(rows, indent=1) + "\n")
    fmt = lambda v: "-" if v is None else f"{v:.4g}"  # noqa: E731
    lines = ["| scenario | controller | status | " + " | ".join(METRICS) + " |", "|" + "---|" * (3 + len(METRICS))]
    for row in rows:
        lines.append(f"| {row['scenario']} | {row['controller']} | {row['status']} | "
                     + " | ".join(fmt(row[k]) for k in METRICS) + " |")
    lines += ["", "| scenario | rms(d1_lumped) [N] | rms(d1^ - d1_lumped) [N] | rms(d2_lumped) [N m] | rms(d2^ - d2_lumped) [N m] |",
              "|---|---|---|---|---|"]
    for row in rows:
        if "d1_est_err_rms" in row:
            lines.append(f"| {row['scenario']} | {fmt(row['d1_lumped_rms'])} | {fmt(row['d1_est_err_rms'])} | "
                         f"{fmt(row['d2_lumped_rms'])} | {fmt(row['d2_est_err_rms'])} |")
    (HERE / "comparison.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
