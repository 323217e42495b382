"""The lowest controller update rate at which each built-in controller still tracks Case 2.

    .venv/bin/python results/sampling/study.py      # writes results/sampling/rates.md and .json

Sampled-data control (scenario key ``sampling``): the controller runs every period with its commands
held (zero-order hold) and its states advanced by one forward-Euler step per period; the plant is
integrated exactly between samples (RK4, steps <= 5e-4 s). A rate "tracks" when the run succeeds
(not diverged, not reported unstable) and its pos_err_rms_after is within 10 % of the continuous
controller's, with the paper's gains (scenarios/paper_case2.yaml).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import auvctl
from auvctl.config.scenario import LoggingSpec, SamplingSpec

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
RATES = [10000, 5000, 3200, 2000, 1000, 500, 200, 100, 50, 20, 10, 5]  # [Hz]
CONTROLLERS = ["neso_backstepping", "no_neso", "smc"]
TOLERANCE = 0.10


def main() -> None:
    base = auvctl.load_scenario(ROOT / "scenarios" / "paper_case2.yaml")
    rows, lowest = [], {}
    for controller in CONTROLLERS:
        sc = base.with_controller(controller)
        ref = auvctl.compute_metrics(auvctl.simulate(sc), 20.0)["pos_err_rms_after"]
        for rate in RATES:
            period = 1.0 / rate
            interval = period * math.ceil(0.1 / period - 1e-9)
            r = auvctl.simulate(sc.model_copy(update={"sampling": SamplingSpec(period=period),
                                                      "logging": LoggingSpec(interval=interval)}))
            rms = r.metrics(20.0)["pos_err_rms_after"] if r.ok else None
            tracks = r.ok and rms is not None and abs(rms - ref) <= TOLERANCE * ref
            s = r.stats["sampling"]
            rows.append({"controller": controller, "rate_hz": rate, "status": r.status, "reason": r.reason,
                         "pos_err_rms_after": rms, "continuous_rms_after": ref, "tracks": tracks,
                         "euler_radius": s["radius"], "largest_stable_step": s["largest_stable_step"]})
            print(json.dumps(rows[-1]), flush=True)
            if tracks:
                lowest[controller] = rate
    (HERE / "rates.json").write_text(json.dumps({"rows": rows, "lowest_tracking_rate_hz": lowest}, indent=1) + "\n")
    fmt = lambda v: "-" if v is None else f"{v:.4g}"  # noqa: E731
    lines = ["| controller | rate [Hz] | status | reason | pos_err_rms_after [m] (continuous) | tracks | forward-Euler radius |",
             "|---|---|---|---|---|---|---|"]
    for row in rows:
        lines.append(f"| {row['controller']} | {row['rate_hz']} | {row['status']} | {row['reason'] or '-'} | "
                     f"{fmt(row['pos_err_rms_after'])} ({fmt(row['continuous_rms_after'])}) | "
                     f"{'yes' if row['tracks'] else 'no'} | {fmt(row['euler_radius'])} |")
    lines += ["", "Lowest rate that tracks: " + ", ".join(f"{c} {lowest.get(c, 'none')} Hz" for c in CONTROLLERS)]
    (HERE / "rates.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
