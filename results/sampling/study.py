"""The lowest controller update rate at which each controller still tracks, per discretisation of its states.

    .venv/bin/python results/sampling/study.py      # writes results/sampling/rates.md and .json

Sampled-data control (scenario key ``sampling``): the controller runs every period with its commands
held (zero-order hold) and its states advanced by one step of ``sampling.discretisation`` (euler,
backward_euler: solved to sampling.newton_tolerance or the run fails, zoh) with the plant reading
held; the plant is integrated between samples (RK4, steps <= 5e-4 s). A rate "tracks" when the run
succeeds (not diverged, not reported unstable, every implicit step converged) and its
pos_err_rms_after (after 20 s) is within 10 % of the same controller's continuous run.

Cases: scenarios/paper_case2.yaml and scenarios/remus_case2.yaml, both cut to their first 200 s (two
lines and the first arc), with each built-in controller at the scenario's gains, and the paper's
controller once more with the NESO's high-gain coefficient g lowered to 1.1 (Table 3: 40). Every
controller runs at 10, 20, 50 and 100 Hz; above 100 Hz the rates are tried upwards until one tracks.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Literal

import auvctl
from auvctl.analysis.metrics import compute_metrics
from auvctl.config.scenario import LoggingSpec, SamplingSpec

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
CASES = ["paper_case2", "remus_case2"]
DURATION = 200.0  # [s]
ALWAYS = [10, 20, 50, 100]  # [Hz]: the rates real vehicles' autopilots run at, and the next
HIGHER = [200, 500, 1000, 2000, 3200, 5000]  # [Hz]: tried upwards until one tracks
DISCRETISATIONS: list[Literal["euler", "backward_euler", "zoh"]] = ["euler", "backward_euler", "zoh"]
CONTROLLERS = [  # (label, controller name, gain overrides)
    ("neso_backstepping", "neso_backstepping", []),
    ("neso_backstepping g=1.1", "neso_backstepping", ["controller.gains.g=1.1"]),
    ("no_neso", "no_neso", []),
    ("smc", "smc", []),
    ("los_pid", "los_pid", []),
]
TOLERANCE = 0.10
AFTER = 20.0  # [s]: pos_err_rms_after's start


def rms(result: auvctl.SimulationResult) -> float | None:
    """pos_err_rms_after [m] of a successful run, else None."""
    return compute_metrics(result, AFTER)["pos_err_rms_after"] if result.ok else None


def finite_or_text(value: float | None) -> float | str | None:
    """A JSON-able step: inf as the text "inf" (strict JSON has no infinity)."""
    return "inf" if value is not None and math.isinf(value) else value


def main() -> None:
    start = time.perf_counter()
    rows: list[dict] = []
    lowest: dict[str, int | None] = {}  # "case | controller | discretisation" -> the lowest tracking rate [Hz]
    for case in CASES:
        base = auvctl.load_scenario(ROOT / "scenarios" / f"{case}.yaml", [f"duration={DURATION}"])
        for label, name, overrides in CONTROLLERS:
            sc = base.with_controller(name)
            if overrides:
                sc = auvctl.load_scenario(ROOT / "scenarios" / f"{case}.yaml",
                                          [f"duration={DURATION}", *overrides])
            ref = rms(auvctl.simulate(sc))
            for disc in DISCRETISATIONS:
                key = f"{case} | {label} | {disc}"
                lowest[key] = None
                for rate in ALWAYS + HIGHER:
                    if rate in HIGHER and lowest[key] is not None:
                        break
                    period = 1.0 / rate
                    interval = period * math.ceil(0.1 / period - 1e-9)
                    t0 = time.perf_counter()
                    r = auvctl.simulate(sc.model_copy(update={
                        "sampling": SamplingSpec(period=period, discretisation=disc),
                        "logging": LoggingSpec(interval=interval)}))
                    value = rms(r)
                    tracks = value is not None and ref is not None and abs(value - ref) <= TOLERANCE * ref
                    s = r.stats["sampling"]
                    rows.append({"case": case, "controller": label, "discretisation": disc, "rate_hz": rate,
                                 "status": str(r.status), "reason": str(r.reason), "pos_err_rms_after": value,
                                 "continuous_rms_after": ref, "tracks": tracks, "radius": s["radius"],
                                 "largest_stable_step": finite_or_text(s["largest_stable_step"]),
                                 "newton_iterations_mean": round(s["newton_iterations_mean"], 2),
                                 "newton_iterations_max": s["newton_iterations_max"],
                                 "line_search_steps": s["line_search_steps"], "max_residual": s["max_residual"],
                                 "wall_time": round(time.perf_counter() - t0, 2)})
                    print(json.dumps(rows[-1]), flush=True)
                    if tracks and lowest[key] is None:
                        lowest[key] = rate
    seconds = time.perf_counter() - start
    (HERE / "rates.json").write_text(json.dumps(
        {"duration": DURATION, "tolerance": TOLERANCE, "rows": rows, "lowest_tracking_rate_hz": lowest,
         "study_seconds": round(seconds, 1)}, indent=1, allow_nan=False) + "\n")
    (HERE / "rates.md").write_text(markdown(rows, lowest) + "\n")
    print(markdown(rows, lowest))
    print(f"study: {seconds:.0f} s")


def markdown(rows: list[dict], lowest: dict) -> str:
    """The summary (lowest tracking rate, pos_err_rms_after at 10-100 Hz) and every run."""
    fmt = lambda v: "-" if v is None else f"{v:.4g}"  # noqa: E731
    by = {(r["case"], r["controller"], r["discretisation"], r["rate_hz"]): r for r in rows}
    lines = [f"pos_err_rms_after [m] over the first {DURATION:g} s (after {AFTER:g} s) of the controller at each "
             "update rate, beside its continuous run's; a failed run by its reason; * where the run tracks (within "
             f"{TOLERANCE:.0%} of the continuous run).", "",
             "| case | controller | discretisation | continuous | 10 Hz | 20 Hz | 50 Hz | 100 Hz "
             "| lowest rate that tracks |",
             "|---|---|---|---|---|---|---|---|---|"]
    for key, rate in lowest.items():
        case, label, disc = key.split(" | ")
        cells = []
        for hz in ALWAYS:
            row = by[case, label, disc, hz]
            cells.append((fmt(row["pos_err_rms_after"]) + ("*" if row["tracks"] else ""))
                         if row["pos_err_rms_after"] is not None else row["reason"])
        ref = by[case, label, disc, ALWAYS[0]]["continuous_rms_after"]
        lines.append(f"| {case} | {label} | {disc} | {fmt(ref)} | " + " | ".join(cells) + " | "
                     + (f"{rate} Hz" if rate is not None else f"none up to {HIGHER[-1]} Hz") + " |")
    lines += ["", "Every run:", "",
              "| case | controller | discretisation | rate [Hz] | status | reason | pos_err_rms_after [m] | tracks "
              "| spectral radius at t = 0 | Newton iterations per step, mean / max | line-search steps |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        lines.append(f"| {row['case']} | {row['controller']} | {row['discretisation']} | {row['rate_hz']} | "
                     f"{row['status']} | {row['reason'] or '-'} | {fmt(row['pos_err_rms_after'])} | "
                     f"{'yes' if row['tracks'] else 'no'} | {fmt(row['radius'])} | "
                     + (f"{row['newton_iterations_mean']:.3g} / {row['newton_iterations_max']} | "
                        f"{row['line_search_steps']} |" if row["discretisation"] == "backward_euler" else "- | - |"))
    return "\n".join(lines)


if __name__ == "__main__":
    main()
