"""A fair comparison: every built-in controller tuned with the same budget on the same training
scenarios, then judged on held-out scenarios none of them was tuned on.

    .venv/bin/python results/tuned/fair.py [--resume]    # writes runs/tuned/*/ and results/tuned/heldout.{md,json}

Tuning: results/tuned/CONTROLLER.tune.yaml (4 gains each, differential evolution, budget 40,
seed 1, objective pos_err_rms_after averaged over paper_case2 and train_case2_b, constraint
sat_frac_tau_r <= 0.1), equivalent to `auvctl tune results/tuned/CONTROLLER.tune.yaml --out
runs/tuned/CONTROLLER`. Held out: 20 draws of Case 2 with other disturbance amplitudes and phases
and other initial offsets (seed 99; mean and bootstrap 95 % CI from auvctl.analysis.sweep_stats), the
paper's Case 1, and both REMUS cases; each controller with its paper/default gains and tuned. The four
controllers: neso_backstepping, no_neso, smc and los_pid (the practitioner's baseline).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import auvctl
from auvctl.studies.batch import simulate_many
from auvctl.studies.sweep import draw, parse_draw
from auvctl.analysis.sweep_stats import summarize
from auvctl.config.overlay import read_overlay, with_params
from auvctl.result import ManifestRow, SweepCoordinates
from auvctl.studies.tune import run_tune
from auvctl.studies.tune_spec import load_tune

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
OUT = ROOT / "runs" / "tuned"
CONTROLLERS = ["neso_backstepping", "no_neso", "smc", "los_pid"]
# What the untuned runs use: Table 3 for the backstepping pair, this project's SMC defaults (the "paper gains" of
# results/paper), and los_pid's own defaults (docs/controllers.md#los_pid; not in the paper).
UNTUNED = {"neso_backstepping": "paper gains", "no_neso": "paper gains", "smc": "paper gains",
           "los_pid": "default gains"}
METRICS = ["pos_err_max", "pos_err_rms_after", "sat_frac_tau_r", "effort_T", "effort_tau_r"]
DRAWS = 20
SEED = 99
HELD_OUT_AXES = {  # the held-out Case-2 variations (training used the paper's values and one other set)
    "disturbances.surge.1.amplitude": "uniform(0.2, 1.0)",
    "disturbances.surge.1.phase": "uniform(0, 6.283185307179586)",
    "disturbances.yaw.1.amplitude": "uniform(0.05, 0.3)",
    "disturbances.yaw.1.phase": "uniform(0, 6.283185307179586)",
    "initial_state.x": "uniform(-6, 2)",
    "initial_state.y": "uniform(44, 52)",
    "initial_state.psi": "normal(0, 0.2)",
}
SINGLE = ["paper_case1", "remus_case1", "remus_case2"]


def held_out(controller: str, tuned: list[str] | None) -> list[tuple[str, int, auvctl.Scenario]]:
    """(set name, sample, scenario) for every held-out run of ``controller``, tuned or not."""
    def prepare(sc):
        return with_params(sc, controller, tuned, ROOT / "scenarios") if tuned else sc.with_controller(controller)

    runs = []
    axes = {k: parse_draw(v, k) for k, v in HELD_OUT_AXES.items()}
    for s in range(DRAWS):
        values = [f"{k}={draw(kind, args, SEED, s, k)!r}" for k, (kind, args) in axes.items()]
        runs.append(("case2_draws", s, prepare(auvctl.load_scenario(ROOT / "scenarios" / "paper_case2.yaml", values))))
    for name in SINGLE:
        runs.append((name, 0, prepare(auvctl.load_scenario(ROOT / "scenarios" / f"{name}.yaml"))))
    return runs


def main() -> None:
    resume = "--resume" in sys.argv[1:]
    timings = {}
    for controller in CONTROLLERS:
        spec, base_dir = load_tune(HERE / f"{controller}.tune.yaml")
        start = time.perf_counter()
        result = run_tune(spec, base_dir, OUT / controller, resume=resume)
        timings[controller] = round(time.perf_counter() - start, 1)
        print(f"# tuned {controller}: objective {result.best_objective:.6g} after {result.evaluations} evaluations "
              f"({result.simulated} simulated, {timings[controller]} s): {result.best_params}", flush=True)
    rows, models, table = [], [], []
    for controller in CONTROLLERS:
        overlay = read_overlay(OUT / controller / "best.yaml")
        for label, tuned in ((UNTUNED[controller], None), ("tuned", overlay.set)):
            runs = held_out(controller, tuned)
            results = simulate_many([sc for _, _, sc in runs], transient=20.0)
            for (name, sample, _), r in zip(runs, results):
                rows.append({"run_id": f"{controller}/{label}/{name}/{sample}", "controller": f"{controller} ({label})",
                             "point": 0 if name == "case2_draws" else 1 + SINGLE.index(name), "sample": sample,
                             "grid": {"set": name}, "random": {}, "status": r.status, "reason": r.reason,
                             "metrics": {k: r.metrics.get(k) for k in METRICS}})
                at = SweepCoordinates(point=rows[-1]["point"], sample=sample, grid={"set": name})
                models.append(ManifestRow(run_id=rows[-1]["run_id"], at=at,
                                          record=r.replace(controller=rows[-1]["controller"])))
    for m in summarize(models, METRICS, seed=0):
        table.append(m)
    fmt = lambda v: "-" if v is None else f"{v:.4g}"  # noqa: E731
    lines = ["| held-out set | controller | n | failed | " + " | ".join(METRICS) + " |", "|" + "---|" * (4 + len(METRICS))]
    cells: dict[tuple, dict] = {}
    for m in table:
        cells.setdefault((m.grid["set"], m.controller), {})[m.metric] = m
    for (name, controller), by_metric in cells.items():
        first = next(iter(by_metric.values()))
        vals = []
        for k in METRICS:
            s = by_metric[k]
            vals.append(fmt(s.mean) if s.n < 2 else f"{fmt(s.mean)} [{fmt(s.ci_low)}, {fmt(s.ci_high)}]")
        lines.append(f"| {name} | {controller} | {first.n} | {first.n_failed} | " + " | ".join(vals) + " |")
    tuned_gains = {c: read_overlay(OUT / c / "best.yaml").model_dump() for c in CONTROLLERS}
    (HERE / "heldout.json").write_text(json.dumps({"tuning_wall_s": timings, "tuned": tuned_gains, "rows": rows},
                                                  indent=1) + "\n")
    (HERE / "heldout.md").write_text("\n".join(lines) + "\n")
    for c in CONTROLLERS:
        (HERE / f"{c}.best.yaml").write_text((OUT / c / "best.yaml").read_text())
    print("\n".join(lines))


if __name__ == "__main__":
    main()
