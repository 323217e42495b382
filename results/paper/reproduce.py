"""Re-run the paper's two cases with the paper's three controllers and the practitioner's baseline (los_pid).

    .venv/bin/python results/paper/reproduce.py                   # the full study (about a minute)
    .venv/bin/python results/paper/reproduce.py --quick --out DIR  # shortened runs (what the tests run)

Writes: README.md (each claim of Li et al. (2023) with its verdict and numbers), case1_metrics.md/.csv,
case2_metrics.md/.csv, smc_sweep.md/.csv (the Case-2 ranking as the SMC's gains move),
printed_variants.md, summary.json (every number above) and figures/ (Figs. 3-8 counterparts). Output goes to
results/paper/ unless --out says otherwise.
Every number in README.md is computed here from the runs; nothing is typed in by hand.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import auvctl
from auvctl.analysis.metrics import compute_metrics
from auvctl.analysis.plots import plot_all
from auvctl.config.scenario import Scenario
from auvctl.studies.compare import Comparison, compare

ROOT = Path(__file__).resolve().parents[2]
CASES = {"case1": ROOT / "scenarios/paper_case1.yaml", "case2": ROOT / "scenarios/paper_case2.yaml"}
PRINTED_CASE2 = ROOT / "scenarios/paper_case2_printed.yaml"
PAPER_CONTROLLERS = ["neso_backstepping", "no_neso", "smc"]  # the paper's own comparison (and its printed variants)
# LOS guidance with PID autopilots, what real AUVs fly (issue 16; docs/controllers.md#los_pid); not in the paper.
BASELINE = "los_pid"
CONTROLLERS = [*PAPER_CONTROLLERS, BASELINE]
ERROR_METRICS = ("pos_err_max", "pos_err_rms_after", "pos_err_max_after", "pos_err_final")
TRANSIENT = 20.0  # [s] the "after" metrics skip the initial convergence
TURNS_FROM = 50.0  # [s] Case 2's first sudden turn; "largest error from the turns on"
PAPER_REDUCTION = 1.0 / 3.0  # Case 2: largest error "about 33.3 %" smaller than the SMC's
# "About 33.3 %" is read as 25-42 %: the claim is supported if the reduction falls in this band.
REDUCTION_BAND = (0.25, 0.42)
TABLE_METRICS = [
    ("pos_err_max", "max error [m]"),
    ("pos_err_max_time", "at [s]"),
    ("pos_err_rms_after", f"RMS error, t>={TRANSIENT:g} s [m]"),
    ("pos_err_max_after", f"max error, t>={TRANSIENT:g} s [m]"),
    ("pos_err_final", "final error [m]"),
    ("T_max_abs", "max abs T [N]"),
    ("tau_r_max_abs", "max abs tau_r [N m]"),
    ("sat_frac_T", "tau1 saturated [-]"),
    ("sat_frac_tau_r", "tau2 saturated [-]"),
]
# One-at-a-time moves of the SMC's gains around its defaults (pairs move together).
SWEEP = {
    "eta (eta1, eta2)": (("eta1", "eta2"), (0.125, 0.25, 0.5, 1.0, 2.0, 4.0)),
    "phi (phi1, phi2)": (("phi1", "phi2"), (0.25, 0.5, 1.0, 2.0, 4.0)),
    "lam (lam1, lam2)": (("lam1", "lam2"), (0.25, 0.5, 1.0, 2.0, 4.0)),
    # x0.05 gives kT = 0.1, the backstepping's actuator gains k2 = k5 (Table 3).
    "kT": (("kT",), (0.05, 0.25, 0.5, 1.0, 2.0, 4.0)),
}
QUICK_SWEEP = {"eta (eta1, eta2)": (("eta1", "eta2"), (0.25, 1.0))}
# Proposition 1's guidance corrects the position error by at most kx, ky (0.1 m/s in Table 3); los_pid's speed
# law by up to k_s = 0.5 m/s. NESO-backstepping with kx = ky raised towards that shows what the bound costs.
GUIDANCE_GAINS = (0.3, 0.5)


@dataclass
class Study:
    """Where to write, and how long each case runs (None: the scenario's own duration)."""

    out: Path
    duration: dict[str, float | None]
    beta_dot_duration: float | None  # the printed-r_s runs are slow (stiff), so quick mode cuts them most
    sweep: dict
    quick: bool


def log(msg: str) -> None:
    """Progress on stderr."""
    print(msg, file=sys.stderr, flush=True)


def load(path: Path, duration: float | None, overrides: list[str] = ()) -> Scenario:
    """A shipped scenario, shortened in quick mode."""
    extra = [] if duration is None else [f"duration={duration:g}"]
    return auvctl.load_scenario(path, [*extra, *overrides])


def fmt(value: float | None, digits: int = 4) -> str:
    """A number for a table: 4 significant figures, or '-' where undefined."""
    if value is None:
        return "-"
    return f"{value:.{digits}g}"


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A GitHub-flavoured Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def write_csv(path: Path, header: list[str], rows: list[list]) -> None:
    """Rows as CSV with a header."""
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def run_case(study: Study, case: str) -> dict:
    """All four controllers on one case: metrics table, figures and the numbers the verdicts use."""
    sc = load(CASES[case], study.duration[case])
    t0 = time.perf_counter()
    comp: Comparison = compare(sc, CONTROLLERS, baseline="neso_backstepping", transient=TRANSIENT)
    log(f"{case}: {len(comp.runs)} runs in {time.perf_counter() - t0:.1f} s")
    plot_all([r.result for r in comp.runs if r.result is not None], study.out / "figures", prefix=case)
    rows, numbers = [], {}
    for r in comp.runs:
        m = dict(r.metrics)
        if r.result is not None:
            m["pos_err_max_turns"] = compute_metrics(r.result, transient=TURNS_FROM)["pos_err_max_after"]
            after = r.result.time >= TRANSIENT
            m["M1_d1_max"] = sc.vehicle.M1 * float(abs(r.result["disturbance/d1"][after]).max())
            m["M3_d2_max"] = sc.vehicle.M3 * float(abs(r.result["disturbance/d2"][after]).max())
            m["n_steps"] = r.result.stats.get("n_steps")
            m["wall_s"] = r.result.stats.get("wall_time")
        numbers[r.controller] = {"status": r.status, "message": r.message, **m}
        rows.append([r.controller, r.status] + [m.get(k) for k, _ in TABLE_METRICS])
    header = ["controller", "status"] + [label for _, label in TABLE_METRICS]
    write_csv(study.out / f"{case}_metrics.csv", ["controller", "status"] + [k for k, _ in TABLE_METRICS], rows)
    md_rows = [[str(row[0]), str(row[1])] + [fmt(v) for v in row[2:]] for row in rows]
    table = markdown_table(header, md_rows)
    (study.out / f"{case}_metrics.md").write_text(f"# {sc.name}: {sc.t_end:g} s\n\n{table}")
    return {"scenario": sc.name, "duration": sc.t_end, "table": table, "runs": numbers,
            "neso_gains": sc.controller.gains.model_dump(),
            "smc_gains": sc.with_controller("smc").controller.gains.model_dump(),
            "baseline_gains": sc.with_controller(BASELINE).controller.gains.model_dump(),
            "guidance": sc.guidance.model_dump()}


def run_sweep(study: Study, neso_max: float) -> dict:
    """Case 2 with the SMC's gains moved one group at a time; the NESO run is the fixed reference."""
    base = load(CASES["case2"], study.duration["case2"])
    defaults = base.with_controller("smc").controller.gains.model_dump()
    rows, points = [], []
    for group, (names, factors) in study.sweep.items():
        for factor in factors:
            overrides = [f"controllers.smc.gains.{n}={defaults[n] * factor!r}" for n in names]
            sc = load(CASES["case2"], study.duration["case2"], overrides).with_controller("smc")
            r = auvctl.simulate(sc)
            m = compute_metrics(r, transient=TRANSIENT)
            smc_max = m["pos_err_max"]
            reduction = None if not r.ok or smc_max is None else 1.0 - neso_max / smc_max
            values = ", ".join(f"{n}={defaults[n] * factor:g}" for n in names)
            points.append({"group": group, "factor": factor, "gains": values, "status": r.status,
                           "smc_max": smc_max, "smc_rms_after": m["pos_err_rms_after"],
                           "smc_final": m["pos_err_final"], "sat_frac_tau_r": m["sat_frac_tau_r"],
                           "reduction": reduction})
            rows.append([group, factor, values, r.status, smc_max, m["pos_err_rms_after"], m["pos_err_final"],
                         m["sat_frac_tau_r"], reduction])
            log(f"sweep {values}: {r.status}, SMC max error {fmt(smc_max)} m")
    header = ["group", "factor", "SMC gains", "status", "SMC max error [m]", f"SMC RMS t>={TRANSIENT:g} s [m]",
              "SMC final error [m]", "tau2 saturated [-]", "NESO reduction of max error [-]"]
    write_csv(study.out / "smc_sweep.csv", header, rows)
    md = [[str(r[0]), f"x{r[1]:g}", str(r[2]), str(r[3])] + [fmt(v) for v in r[4:8]]
          + ["-" if r[8] is None else f"{100 * r[8]:+.1f} %"] for r in rows]
    table = markdown_table(header[:1] + ["factor"] + header[2:], md)
    (study.out / "smc_sweep.md").write_text(
        f"# Case 2, SMC gains moved one group at a time (NESO-backstepping max error {neso_max:.4g} m)\n\n{table}")
    return {"defaults": defaults, "points": points, "table": table}


def run_matched_actuators(study: Study) -> dict:
    """NESO-backstepping with its actuator gains k2 = k5 set to the SMC's kT: like-for-like actuator loops."""
    out = {}
    for case in ("case1", "case2"):
        base = load(CASES[case], study.duration[case])
        kT = base.with_controller("smc").controller.gains.kT
        sc = load(CASES[case], study.duration[case], [f"controller.gains.k2={kT!r}", f"controller.gains.k5={kT!r}"])
        r = auvctl.simulate(sc)
        out[case] = {"k2": kT, "k5": kT, "status": r.status, **compute_metrics(r, transient=TRANSIENT)}
        log(f"{case} with k2 = k5 = {kT:g}: {r.status}, max error {fmt(out[case]['pos_err_max'])} m")
    return out


def run_guidance_gains(study: Study) -> dict:
    """NESO-backstepping with Proposition 1's correction gains kx = ky raised: is the paper's guidance the limit?"""
    out: dict[str, dict] = {}
    for case in ("case1", "case2"):
        for k in GUIDANCE_GAINS:
            sc = load(CASES[case], study.duration[case], [f"guidance.kx={k!r}", f"guidance.ky={k!r}"])
            r = auvctl.simulate(sc)
            out[f"{case}/{k:g}"] = {"kx": k, "status": r.status, **compute_metrics(r, transient=TRANSIENT)}
            log(f"{case} with kx = ky = {k:g}: {r.status}, RMS error after {TRANSIENT:g} s "
                f"{fmt(out[f'{case}/{k:g}']['pos_err_rms_after'])} m")
    return out


def run_printed(study: Study) -> dict:
    """The variants as printed: beta' in r_s (eq. 30) on both cases; Case 2's constants with their jumps."""
    rows, numbers = [], {}
    for case in ("case1", "case2"):
        for name in ("neso_backstepping", "no_neso"):
            duration = study.beta_dot_duration or study.duration[case]
            sc = load(CASES[case], duration, ["controller.options.beta_dot_in_rs=true"])
            t0 = time.perf_counter()
            r = auvctl.simulate(sc.with_controller(name))
            m = compute_metrics(r, transient=TRANSIENT)
            key = f"{case}/beta_dot/{name}"
            numbers[key] = {"status": r.status, "message": r.message, **m}
            rows.append([f"{case}, beta' in r_s", name, r.status, fmt(m["pos_err_max"]),
                         fmt(m["pos_err_rms_after"]), fmt(m["pos_err_final"]), fmt(m["gamma_e_max_after"])])
            log(f"{key}: {r.status} in {time.perf_counter() - t0:.1f} s")
    sc = load(PRINTED_CASE2, study.duration["case2"])
    comp = compare(sc, PAPER_CONTROLLERS, transient=TRANSIENT)
    plot_all([r.result for r in comp.runs if r.result is not None], study.out / "figures", prefix="case2_printed")
    last_jump = max(t for _, t, _ in _jumps(sc))
    for r in comp.runs:
        m = dict(r.metrics)
        if r.result is not None:
            m["pos_err_max_after_last_jump"] = compute_metrics(r.result, transient=last_jump + TRANSIENT)[
                "pos_err_max_after"]
        numbers[f"case2_printed/{r.controller}"] = {"status": r.status, "message": r.message, **m}
        rows.append(["case2, printed constants", r.controller, r.status, fmt(m.get("pos_err_max")),
                     fmt(m.get("pos_err_rms_after")), fmt(m.get("pos_err_final")), fmt(m.get("gamma_e_max_after"))])
    header = ["variant", "controller", "status", "max error [m]", f"RMS error, t>={TRANSIENT:g} s [m]",
              "final error [m]", f"max abs gamma_e, t>={TRANSIENT:g} s [rad]"]
    table = markdown_table(header, rows)
    (study.out / "printed_variants.md").write_text(f"# The paper's printed variants\n\n{table}")
    return {"runs": numbers, "table": table, "last_jump": last_jump,
            "jumps": [(t, d) for _, t, d in _jumps(sc)]}


def _jumps(sc: Scenario) -> list[tuple[int, float, float]]:
    from auvctl.physics.trajectory import Trajectory

    return [j for j in Trajectory(sc.trajectory).position_jumps() if j[1] <= sc.t_end]


def verdicts(case1: dict, case2: dict, sweep: dict, printed: dict) -> dict:
    """Each claim's verdict, computed from the numbers."""
    n1, p1 = case1["runs"]["neso_backstepping"], case1["runs"]["no_neso"]
    better = [k for k in ERROR_METRICS if n1[k] is not None and p1[k] is not None and n1[k] < p1[k]]
    claim1 = "supported" if len(better) == len(ERROR_METRICS) else "partly supported" if better else "not supported"

    n2, s2 = case2["runs"]["neso_backstepping"], case2["runs"]["smc"]
    reduction = 1.0 - n2["pos_err_max"] / s2["pos_err_max"]
    lo, hi = REDUCTION_BAND
    claim2 = "supported" if lo <= reduction <= hi else "direction only" if reduction > 0 else "not supported"
    valid = [p for p in sweep["points"] if p["reduction"] is not None]
    wins = [p for p in valid if p["reduction"] > 0]
    in_band = [p for p in valid if lo <= p["reduction"] <= hi]
    return {
        "claim1": claim1, "claim1_better_on": better,
        "claim2": claim2, "reduction": reduction,
        "sweep_points": len(valid), "sweep_neso_wins": len(wins), "sweep_in_band": len(in_band),
        "sweep_reduction_range": (min(p["reduction"] for p in valid), max(p["reduction"] for p in valid)) if valid else None,
        "turns_reduction": 1.0 - n2["pos_err_max_turns"] / s2["pos_err_max_turns"],
    }


def baseline_verdict(case1: dict, case2: dict) -> dict:
    """Does NESO-backstepping track better than the practitioner's baseline? Every error metric, both cases."""
    compared, better = [], []
    for case, numbers in (("case1", case1), ("case2", case2)):
        n, b = numbers["runs"]["neso_backstepping"], numbers["runs"][BASELINE]
        for k in ERROR_METRICS:
            if n[k] is not None and b[k] is not None:
                compared.append(f"{case}/{k}")
                if n[k] < b[k]:
                    better.append(f"{case}/{k}")
    verdict = ("supported" if compared and len(better) == len(compared) else "partly supported" if better
               else "not supported")
    return {"claim": verdict, "compared": compared, "neso_better_on": better}


def _than(reduction: float) -> str:
    """NESO's value relative to the other's, from 1 - neso/other: '33.3 % smaller' or '12.0 % larger'."""
    return f"{abs(100 * reduction):.1f} % {'smaller' if reduction >= 0 else 'larger'}"


def _sweep_lines(study: Study, sweep: dict) -> list[str]:
    """One line per gain group: where NESO's largest error is the smaller, and the SMC's range elsewhere."""
    lines = []
    for group in study.sweep:
        pts = [p for p in sweep["points"] if p["group"] == group and p["reduction"] is not None]
        wins = [p for p in pts if p["reduction"] > 0]
        rest = [p["smc_max"] for p in pts if p["reduction"] <= 0]
        text = f"- **{group}**: "
        if wins:
            text += "NESO's is the smaller at " + "; ".join(
                f"{p['gains']} (SMC {p['smc_max']:.4g} m, NESO {_than(p['reduction'])})" for p in wins)
        else:
            text += "NESO's is never the smaller"
        if rest:
            where = f"the other {len(rest)} point(s)" if wins else f"all {len(rest)} points"
            text += f"; the SMC's is the smaller at {where} ({min(rest):.4g}-{max(rest):.4g} m)"
        lines.append(text + ".")
    failed = [p for p in sweep["points"] if p["reduction"] is None]
    if failed:
        lines.append(f"- {len(failed)} sweep run(s) failed: " + ", ".join(p["gains"] for p in failed) + ".")
    return lines


def _sweep_reading(sweep: dict, case2: dict, band: tuple[float, float]) -> str:
    """What decides the ranking, stated only where the numbers bear it out."""
    s2 = case2["runs"]["smc"]
    defaults = sweep["defaults"]
    eta = [p for p in sweep["points"] if p["group"].startswith("eta") and p["reduction"] is not None]
    out = []
    if eta:
        below = {p["factor"] for p in eta if defaults["eta1"] * p["factor"] < s2["M1_d1_max"]}
        wins = {p["factor"] for p in eta if p["reduction"] > 0}
        bound = (f"The surge disturbance the SMC's switching term must dominate is at most M1 |d1| = "
                 f"{s2['M1_d1_max']:.3g} m/s^2 in its Case-2 run (t >= {TRANSIENT:g} s; yaw: M3 |d2| = "
                 f"{s2['M3_d2_max']:.3g} rad/s^2 against eta2 = {defaults['eta2']:g}). ")
        win_eta1 = sorted(defaults["eta1"] * p["factor"] for p in eta if p["reduction"] > 0)
        lose_below = sorted(defaults["eta1"] * p["factor"] for p in eta
                            if p["reduction"] <= 0 and p["factor"] in below)
        if not wins:
            out.append(bound + "No move of the switching gains makes NESO's largest error the smaller.")
        elif wins <= below:
            text = (f"Along the eta line NESO's largest error is the smaller only at eta1 <= {win_eta1[-1]:g} m/s^2, "
                    f"{win_eta1[-1] / s2['M1_d1_max']:.2g} of that bound or less, where the SMC no longer rejects "
                    f"the surge disturbance")
            if lose_below:
                text += (f"; at eta1 = {', '.join(f'{e:g}' for e in lose_below)} m/s^2, also below the bound, "
                         f"the SMC's is still the smaller")
            out.append(bound + text + ".")
        else:
            out.append(bound + "Along the eta line NESO also wins with switching gains above that bound.")
    slow = [p for p in sweep["points"] if p["group"] == "kT" and p["reduction"] is not None and p["reduction"] > 0]
    if slow:
        kt = ", ".join(p["gains"] for p in slow)
        out.append(f"A slow actuator-tracking loop ({kt}; the backstepping's own actuator gains are "
                   f"k2 = k5 = 0.1) makes the SMC lag its force and moment commands: it has no feed-forward "
                   f"of the command's derivative, which the backstepping law has (alpha1c' in eq. 38).")
    lo, hi = band
    in_band = [p for p in sweep["points"] if p["reduction"] is not None and lo <= p["reduction"] <= hi]
    if in_band:
        out.append("The paper's 33 % falls within the band at: " + "; ".join(
            f"{p['gains']} ({100 * p['reduction']:.1f} %)" for p in in_band) + ".")
    else:
        out.append(f"No point of the sweep gives a reduction within the paper's band ({100 * lo:.0f}-{100 * hi:.0f} %).")
    out.append("The paper does not print its SMC, so which tuning it compared against cannot be told.")
    return " ".join(out)


def write_readme(
    study: Study, case1: dict, case2: dict, sweep: dict, matched: dict, guidance: dict, printed: dict, v: dict,
    cmd: str, wall_s: float,
) -> None:
    """README.md: the claims, the verdicts and the numbers behind them, every sentence from the numbers."""
    n1, p1 = case1["runs"]["neso_backstepping"], case1["runs"]["no_neso"]
    n2, q2, s2 = (case2["runs"][k] for k in PAPER_CONTROLLERS)
    b1, b2 = case1["runs"][BASELINE], case2["runs"][BASELINE]
    bv = v["baseline"]
    lo, hi = REDUCTION_BAND
    smc_gains = ", ".join(f"{k}={val:g}" for k, val in case2["smc_gains"].items())
    bd = printed["runs"]
    pr = {k: bd[f"case2_printed/{k}"] for k in PAPER_CONTROLLERS}
    baseline_gains = ", ".join(f"{k}={val:g}" for k, val in case2["baseline_gains"].items())
    quick = ("\n> **Quick mode** (shortened runs, reduced sweep): these numbers check the script, they are "
             "not the study. Regenerate without `--quick`.\n") if study.quick else ""
    rr = v["sweep_reduction_range"]
    steady = p1["pos_err_final"] / n1["pos_err_final"] if n1["pos_err_final"] else None
    first = "NESO" if n2["pos_err_max"] < s2["pos_err_max"] else "the SMC"
    mc1, mc2 = matched["case1"], matched["case2"]

    def approach(a: dict, b: dict) -> str:
        """Say so when both largest errors fall before the first sudden turn: the initial approach sets them."""
        return ", both in the initial approach" if max(a["pos_err_max_time"], b["pos_err_max_time"]) < TURNS_FROM else ""

    def tracks(key: str, default: dict) -> str:
        m = bd[key]
        if m["status"] != "success":
            return f"fails ({m['message']})"
        return (f"max error {fmt(m['pos_err_max'])} m, RMS after {TRANSIENT:g} s {fmt(m['pos_err_rms_after'])} m, final "
                f"{fmt(m['pos_err_final'])} m (default r_s: {fmt(default['pos_err_max'])}, "
                f"{fmt(default['pos_err_rms_after'])}, {fmt(default['pos_err_final'])} m)")

    beta_keys = [(f"{c}/beta_dot/{n}", d) for c, n, d in (("case1", "neso_backstepping", n1), ("case1", "no_neso", p1),
                                                          ("case2", "neso_backstepping", n2), ("case2", "no_neso", q2))]
    worse = [k for k, d in beta_keys if bd[k]["status"] != "success" or (
        bd[k]["pos_err_rms_after"] is not None and d["pos_err_rms_after"] is not None
        and bd[k]["pos_err_rms_after"] > 2 * d["pos_err_rms_after"])]
    def ranking(case: dict) -> str:
        """The four controllers, smallest RMS error after the transient first."""
        runs = sorted(((m["pos_err_rms_after"], name) for name, m in case["runs"].items()
                       if m["pos_err_rms_after"] is not None))
        return " < ".join(f"{name} {value:.3g}" for value, name in runs) + " m"

    def guidance_line(case: str) -> str:
        """NESO-backstepping's errors at each raised kx = ky on one case."""
        return "; ".join(
            f"kx = ky = {g['kx']:g}: RMS after {TRANSIENT:g} s {fmt(g['pos_err_rms_after'], 3)} m, max "
            f"{fmt(g['pos_err_max'])} m, tau2 saturated {fmt(g['sat_frac_tau_r'], 2)}"
            if g["status"] == "success" else f"kx = ky = {g['kx']:g}: {g['status']}"
            for key, g in guidance.items() if key.startswith(case + "/"))

    def gap_closed() -> str:
        """How much of NESO's RMS-error gap to the baseline the largest raised kx = ky closes, per case."""
        k = max(GUIDANCE_GAINS)
        closed = {}
        for label, key, n, b in (("Case 1", "case1", n1, b1), ("Case 2", "case2", n2, b2)):
            g, gap = guidance[f"{key}/{k:g}"], n["pos_err_rms_after"] - b["pos_err_rms_after"]
            if g["status"] == "success" and gap > 0:
                closed[label] = (n["pos_err_rms_after"] - g["pos_err_rms_after"]) / gap
        if not closed:
            return ""
        sat = " and ".join(fmt(guidance[f"{key}/{k:g}"]["sat_frac_tau_r"], 2) for key in ("case1", "case2"))
        text = (f"At kx = ky = {k:g} that closes " + " and ".join(f"{100 * f:.0f} % on {c}" for c, f in closed.items())
                + f" of the gap between NESO-backstepping's RMS error after {TRANSIENT:g} s and `{BASELINE}`'s")
        if min(closed.values()) > 0.5:
            text += ": most of the difference is Proposition 1's bounded correction, not the control law"
        return text + f" (the yaw command is then saturated {sat} of the time on Case 1 and 2)."

    def after_approach(m: dict) -> str:
        return " (after the initial approach)" if m["pos_err_max_time"] >= TURNS_FROM else ""

    beta_summary = (f"In {len(worse)} of the {len(beta_keys)} runs the printed law fails or its RMS error after "
                    f"{TRANSIENT:g} s is more than twice the default's.")

    text = f"""# The paper's results, re-run

Li et al., *Observer-Based Adaptive Control for Trajectory Tracking of AUVs with Input Saturation*,
Appl. Sci. 2023. Every number and every verdict below was computed from the runs by

    {cmd}
{quick}
with auvctl {auvctl.__version__} ({wall_s:.0f} s), the reconstruction of `docs/scenario.md` (defaults)
and the scenarios `scenarios/paper_case1.yaml`, `paper_case2.yaml` and `paper_case2_printed.yaml`.
The SMC baseline is this project's design (the paper prints none; `docs/controllers.md`), with
gains {smc_gains}.
The practitioner's baseline `{BASELINE}` (not in the paper: integral line-of-sight guidance with PID
autopilots, `docs/controllers.md#los_pid`) runs with its default gains
{baseline_gains}.
"After" metrics skip the first {TRANSIENT:g} s.

## Verdicts

| claim of the paper | verdict | evidence |
|---|---|---|
| Case 1: the NESO controller tracks better than the one without NESO | **{v['claim1']}** | max error {n1['pos_err_max']:.4g} vs {p1['pos_err_max']:.4g} m; RMS after {TRANSIENT:g} s {n1['pos_err_rms_after']:.4g} vs {p1['pos_err_rms_after']:.4g} m; final error {n1['pos_err_final']:.3g} vs {p1['pos_err_final']:.3g} m |
| Case 2: the largest position error is about 33.3 % smaller than the SMC's | **{v['claim2']}** | NESO {n2['pos_err_max']:.4g} m (at t = {n2['pos_err_max_time']:.4g} s) vs SMC {s2['pos_err_max']:.4g} m (at t = {s2['pos_err_max_time']:.4g} s): NESO's is {_than(v['reduction'])} ("about 33.3 %" read as {100 * lo:.0f}-{100 * hi:.0f} % smaller) |
| not claimed by the paper: the NESO controller tracks better than what real AUVs fly, LOS guidance with PID autopilots (`{BASELINE}`) | **{bv['claim']}** | NESO better on {len(bv['neso_better_on'])} of {len(bv['compared'])} error metrics of the two cases ({', '.join(bv['neso_better_on']) or 'none'}); RMS after {TRANSIENT:g} s {n1['pos_err_rms_after']:.4g} vs {b1['pos_err_rms_after']:.4g} m (Case 1), {n2['pos_err_rms_after']:.4g} vs {b2['pos_err_rms_after']:.4g} m (Case 2); Case 2 max error {n2['pos_err_max']:.4g} vs {b2['pos_err_max']:.4g} m: NESO's is {_than(1 - n2['pos_err_max'] / b2['pos_err_max'])} |

### Case 1: NESO vs no NESO

NESO is better on {len(v['claim1_better_on'])} of 4 error metrics ({', '.join(v['claim1_better_on']) or 'none'}).
The largest errors are {n1['pos_err_max']:.4g} and {p1['pos_err_max']:.4g} m, at t = {n1['pos_err_max_time']:.4g} and
{p1['pos_err_max_time']:.4g} s{approach(n1, p1)}; at the end of the run the error is {n1['pos_err_final']:.3g} m with NESO and
{p1['pos_err_final']:.3g} m without{f' ({steady:.3g} times larger)' if steady and steady > 2 else ''}.
The estimates converge: RMS estimation error after {TRANSIENT:g} s {fmt(n1['d1_est_rms_after'])} N (d1) and
{fmt(n1['d2_est_rms_after'])} N m (d2). The SMC, for reference: max error {case1['runs']['smc']['pos_err_max']:.4g} m,
final {case1['runs']['smc']['pos_err_final']:.3g} m.

{case1['table']}
### Case 2: NESO vs SMC

With the SMC's default gains {first} has the smaller largest error: NESO {n2['pos_err_max']:.4g} m at
t = {n2['pos_err_max_time']:.4g} s, SMC {s2['pos_err_max']:.4g} m at t = {s2['pos_err_max_time']:.4g} s{approach(n2, s2)}. From the first sudden turn on (t >= {TURNS_FROM:g} s) the largest errors are
{n2['pos_err_max_turns']:.4g} m (NESO), {q2['pos_err_max_turns']:.4g} m (no NESO) and {s2['pos_err_max_turns']:.4g} m (SMC):
NESO's is {_than(v['turns_reduction'])} than the SMC's. The final errors are {n2['pos_err_final']:.3g},
{q2['pos_err_final']:.3g} and {s2['pos_err_final']:.3g} m.

The designs also differ in their actuator loops: the backstepping's actuator-error gains are
k2 = {case2['neso_gains']['k2']:g} and k5 = {case2['neso_gains']['k5']:g} 1/s (Table 3), the SMC drives T and tau_r to their targets at kT = {case2['smc_gains']['kT']:g} 1/s.
With k2 = k5 = {mc2['k2']:g}, NESO-backstepping's largest error is {fmt(mc1['pos_err_max'])} m on Case 1 and
{fmt(mc2['pos_err_max'])} m on Case 2, {_than(1 - mc2['pos_err_max'] / s2['pos_err_max'])} than the default SMC's
(final errors {fmt(mc1['pos_err_final'])} and {fmt(mc2['pos_err_final'])} m).

{case2['table']}
### Against the practitioner's baseline: LOS guidance with PID autopilots

The paper compares its controller with one without the NESO and with a sliding-mode one, all three on
Proposition 1's guidance. Real AUVs (the REMUS 100 included) fly integral line-of-sight guidance with a
PID heading autopilot and a PI speed loop; `{BASELINE}` is that, along the same time-parameterised
reference, through the same first-order actuators and saturation limits, with its default gains (no
tuning on these cases). NESO-backstepping is the better of the two on {len(bv['neso_better_on'])} of
{len(bv['compared'])} error metrics ({', '.join(bv['neso_better_on']) or 'none'}).

- **Case 1**: `{BASELINE}`'s RMS error after {TRANSIENT:g} s is {b1['pos_err_rms_after']:.3g} m against
  {n1['pos_err_rms_after']:.3g} m (NESO), {p1['pos_err_rms_after']:.3g} m (no NESO) and
  {case1['runs']['smc']['pos_err_rms_after']:.3g} m (SMC); its largest error {b1['pos_err_max']:.4g} m at
  t = {b1['pos_err_max_time']:.4g} s{after_approach(b1)}, its final error {b1['pos_err_final']:.3g} m (NESO
  {n1['pos_err_final']:.3g} m).
- **Case 2**: its largest error is {b2['pos_err_max']:.4g} m at t = {b2['pos_err_max_time']:.4g} s{after_approach(b2)}
  (NESO {n2['pos_err_max']:.4g} m, {_than(1 - n2['pos_err_max'] / b2['pos_err_max'])}; SMC {s2['pos_err_max']:.4g} m);
  from the first sudden turn on {b2['pos_err_max_turns']:.4g} m (NESO {n2['pos_err_max_turns']:.4g}, SMC
  {s2['pos_err_max_turns']:.4g} m); RMS after {TRANSIENT:g} s {b2['pos_err_rms_after']:.3g} m; final error
  {b2['pos_err_final']:.3g} m.
- Ranked by the RMS error after {TRANSIENT:g} s: Case 1 {ranking(case1)}; Case 2 {ranking(case2)}.
- Its actuator-tracking gain is k_a = {case2['baseline_gains']['k_a']:g} 1/s, the SMC's kT. With the backstepping's
  k2 = k5 at {mc2['k2']:g} too (above), NESO-backstepping's largest errors are {fmt(mc1['pos_err_max'])} m (Case 1) and
  {fmt(mc2['pos_err_max'])} m (Case 2) against `{BASELINE}`'s {b1['pos_err_max']:.4g} and {b2['pos_err_max']:.4g} m.
- Proposition 1's guidance corrects the position error by at most kx = ky = {case2['guidance']['kx']:g} m/s, where
  `{BASELINE}`'s speed law adds up to k_s = {case2['baseline_gains']['k_s']:g} m/s. NESO-backstepping with kx = ky raised
  (the other gains of Table 3): Case 1 {guidance_line('case1')}; Case 2 {guidance_line('case2')}.
  {gap_closed()}

### How the Case-2 ranking moves with the SMC's gains

Each group of the SMC's gains was multiplied by the factors in the table, the others held at their
defaults ({v['sweep_points']} runs; `smc_sweep.md`, `smc_sweep.csv`). NESO's largest error
({n2['pos_err_max']:.4g} m) is the smaller in {v['sweep_neso_wins']} of them and within the paper's band in
{v['sweep_in_band']}; relative to the SMC's it ranges from {_than(rr[1])} to {_than(rr[0])}.

{chr(10).join(_sweep_lines(study, sweep))}

{_sweep_reading(sweep, case2, REDUCTION_BAND)}

{sweep['table']}
### The printed variants

- **beta' in r_s (eq. 30 as printed)**, NESO-backstepping: Case 1
  {tracks('case1/beta_dot/neso_backstepping', n1)}; Case 2 {tracks('case2/beta_dot/neso_backstepping', n2)}.
  Without NESO: Case 1 {tracks('case1/beta_dot/no_neso', p1)}; Case 2 {tracks('case2/beta_dot/no_neso', q2)}.
  {beta_summary} (The SMC's r_s has no beta' term.)
- **Case 2's constants as printed**: the reference jumps by {', '.join(f'{d:.0f} m at t = {t:g} s' for t, d in printed['jumps'])}.
  The largest errors are those jumps ({fmt(pr['neso_backstepping']['pos_err_max'])}, {fmt(pr['no_neso']['pos_err_max'])}
  and {fmt(pr['smc']['pos_err_max'])} m for NESO, no NESO and SMC) and say nothing about the controllers. From
  t = {printed['last_jump'] + TRANSIENT:g} s ({TRANSIENT:g} s after the last jump) the largest errors are
  {fmt(pr['neso_backstepping'].get('pos_err_max_after_last_jump'))}, {fmt(pr['no_neso'].get('pos_err_max_after_last_jump'))} and
  {fmt(pr['smc'].get('pos_err_max_after_last_jump'))} m; the final errors {fmt(pr['neso_backstepping']['pos_err_final'])},
  {fmt(pr['no_neso']['pos_err_final'])} and {fmt(pr['smc']['pos_err_final'])} m.

{printed['table']}
## Figures

`figures/CASE_trajectory.png` (paths and position error; Figs. 3, 7), `CASE_tracking.png`
(gamma_e, u_e, v, r; Figs. 4, 8), `CASE_disturbances.png` (d1, d2 and their estimates; Fig. 5) and
`CASE_inputs.png` (T and tau_r; Fig. 6), for CASE = case1, case2 (the four controllers overlaid)
and case2_printed (the paper's three).

## Files

`case1_metrics.md/.csv`, `case2_metrics.md/.csv`, `smc_sweep.md/.csv`, `printed_variants.md`,
`summary.json` (every number, with run status and integrator statistics) and `figures/`.
"""
    (study.out / "README.md").write_text(text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent, help="output folder")
    parser.add_argument("--quick", action="store_true", help="shortened runs and a two-point sweep (for tests)")
    args = parser.parse_args(argv)
    if args.quick:  # Case 2 to just past its first jump (printed constants, t = 100 s)
        study = Study(args.out, {"case1": 30.0, "case2": 110.0}, 10.0, QUICK_SWEEP, True)
    else:
        study = Study(args.out, {"case1": None, "case2": None}, None, SWEEP, False)
    study.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    case1 = run_case(study, "case1")
    case2 = run_case(study, "case2")
    sweep = run_sweep(study, case2["runs"]["neso_backstepping"]["pos_err_max"])
    matched = run_matched_actuators(study)
    guidance = run_guidance_gains(study)
    printed = run_printed(study)
    v = verdicts(case1, case2, sweep, printed)
    v["baseline"] = baseline_verdict(case1, case2)
    cmd = "python results/paper/reproduce.py" + (" --quick" if args.quick else "")
    write_readme(study, case1, case2, sweep, matched, guidance, printed, v, cmd, time.perf_counter() - t0)
    summary = {"command": cmd, "auvctl": auvctl.__version__, "quick": args.quick, "verdicts": v,
               "case1": {k: x for k, x in case1.items() if k != "table"},
               "case2": {k: x for k, x in case2.items() if k != "table"},
               "smc_sweep": {k: x for k, x in sweep.items() if k != "table"},
               "matched_actuators": matched,
               "guidance_gains": guidance,
               "printed": {k: x for k, x in printed.items() if k != "table"},
               "wall_s": time.perf_counter() - t0}
    (study.out / "summary.json").write_text(json.dumps(summary, indent=1, default=str) + "\n")
    log(f"wrote {study.out} in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
