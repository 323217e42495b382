#!/usr/bin/env python
"""Benchmark auvctl's engine on the paper's Case 2 against a plain C99 RK4 baseline.

Run from a clone with the project installed (``pip install -e '.[test]'``)::

    .venv/bin/python bench/bench_engine.py [--repeats N] [--quick]

Everything is measured in this one run on this machine; times are medians of the repeats. The C
baseline (``bench/case2_rk4.c``) is compiled with the system C compiler into a temporary folder
and reads its inputs (initial state, trajectory and disturbance tables, parameter arrays,
segments) from a text file written here from ``auvctl.engine.loop.ClosedLoop``; its final state is
checked against auvctl's compiled RK4 before any ratio is printed. See bench/README.md.
Nothing is downloaded; nothing is written outside a temporary folder (numba's own cache aside).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "paper_case2.yaml"
C_SOURCE = Path(__file__).resolve().parent / "case2_rk4.c"
RK4_5E4 = ["integrator.method=rk4", "integrator.step=5e-4"]
PAPER_METRICS = (
    "pos_err_max", "pos_err_rms", "pos_err_mean", "pos_err_max_after", "pos_err_rms_after",
    "pos_err_mean_after", "pos_err_final",
)
# The verified baseline is built so that its floating-point operations are those auvctl's numba/Python
# code performs, operation for operation: no multiply-add contraction (-ffp-contract=off) and no SLP
# vectorisation (GCC 12's SLP pass turns plant_rhs's rotation into a fused vfmaddsub even under
# -ffp-contract=off). The plain "-O2 -march=native" build is timed as well, for comparison.
C_FLAG_SETS = [
    ["-std=c99", "-O2", "-march=native", "-ffp-contract=off", "-fno-tree-slp-vectorize"],
    ["-std=c99", "-O2", "-march=native", "-ffp-contract=off"],  # compilers without the GCC flag
    ["-std=c99", "-O2", "-ffp-contract=off"],
]
C_PLAIN_FLAGS = ["-O2", "-march=native"]
C_LIBS = ["-lm"]
VERIFY_RTOL = 1e-9
LOOSE_TOL = {"rtol": 1e-4, "atol": 1e-6}  # row 3b: a looser rosenbrock setting, informational
TARGETS = {
    "rk4_per_rhs": 1.5,  # compiled RK4 <= 1.5x C per RHS evaluation
    "rosenbrock_run": 0.05,  # rosenbrock at <= 1 mm accuracy <= 0.05x the C RK4 run
    "rosenbrock_mm": 1.0,
    "e2e_run": 1.0,  # `auvctl run` end-to-end <= 1.0x the C RK4 run
    "batch_runs_per_s": 20.0,  # on 2 cores
    "batch_speedup": 1.7,  # N workers vs 1 worker
}

# The layout the C translation assumes (checked against auvctl before the C program is trusted).
C_PLANT_STATES = ("x", "y", "psi", "u", "v", "r", "T", "tau_r")
C_CONTROLLER_STATES = (
    "x11_hat", "d1_hat", "x21_hat", "d2_hat", "alpha1c", "alpha1c_dot", "alpha2c", "alpha2c_dot",
    "alpha3c", "alpha3c_dot", "xi1", "xi2", "xi3", "xi4", "xi5",
)
C_KP_NAMES = (
    "xi", "wn", "H_M", "H_R", "kr", "k1", "k2", "k3", "k4", "k5", "g", "kth", "k11", "k12", "k21", "k22",
)
C_OPTION_NAMES = ("beta_dot_in_rs", "implicit_d_term", "neso1_m1_scaling")


def say(text: str = "") -> None:
    print(text, flush=True)


def median(values: list[float]) -> float:
    return float(statistics.median(values))


def spread(values: list[float]) -> str:
    """'median (min-max, n)' for the progress lines."""
    if len(values) == 1:
        return f"{values[0]:.3f} s (n=1)"
    return f"{median(values):.3f} s (min {min(values):.3f}, max {max(values):.3f}, n={len(values)})"


def cpu_seconds() -> float:
    """User + system CPU time of this process and its waited-for children [s]."""
    import resource

    total = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        ru = resource.getrusage(who)
        total += ru.ru_utime + ru.ru_stime
    return total


def system_busy_seconds() -> float | None:
    """CPU time all processes on the machine have used since boot [s] (Linux /proc/stat; None elsewhere)."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
        user, nice, system, idle, iowait, irq, softirq, steal = (int(v) for v in fields[1:9])
        return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


class LoadProbe:
    """Cores used by *other* processes between start() and stop(): all busy CPU time minus ours, per second."""

    def __init__(self) -> None:
        self.sys0 = system_busy_seconds()
        self.me0 = cpu_seconds()
        self.t0 = time.perf_counter()

    def others(self) -> float | None:
        sys1 = system_busy_seconds()
        if self.sys0 is None or sys1 is None:
            return None
        wall = time.perf_counter() - self.t0
        return max(0.0, (sys1 - self.sys0) - (cpu_seconds() - self.me0)) / wall if wall > 0 else None


def load(overrides: list[str] | None = None):
    import auvctl

    return auvctl.load_scenario(SCENARIO, overrides or [])


def timed_simulate(sc):
    import auvctl

    start = time.perf_counter()
    r = auvctl.simulate(sc)
    wall = time.perf_counter() - start
    if r.status != "success":
        raise RuntimeError(f"simulation failed: {r.message}")
    return wall, r


def repeat_simulate(sc, repeats: int, label: str) -> tuple[list[float], list[float], object]:
    walls, integ = [], []
    r = None
    for _ in range(repeats):
        w, r = timed_simulate(sc)
        walls.append(w)
        integ.append(float(r.stats["integration_time"]))
    say(f"#   {label}: wall {spread(walls)}; integration {spread(integ)}")
    return walls, integ, r


def final_state(r) -> np.ndarray:
    import auvctl
    from auvctl.physics.lumped import PLANT_STATES

    states = auvctl.get_controller("neso_backstepping").states
    return np.array([r.signals["plant"][n][-1] for n in PLANT_STATES]
                    + [r.signals["controller"][n][-1] for n in states], dtype=np.float64)


def state_at(r, i: int) -> np.ndarray:
    import auvctl
    from auvctl.physics.lumped import PLANT_STATES

    states = auvctl.get_controller("neso_backstepping").states
    return np.array([r.signals["plant"][n][i] for n in PLANT_STATES]
                    + [r.signals["controller"][n][i] for n in states], dtype=np.float64)


def rel_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| / max(|a|, |b|) per component (0 where both are 0)."""
    den = np.maximum(np.abs(a), np.abs(b))
    out = np.zeros_like(a)
    nz = den > 0
    out[nz] = np.abs(a[nz] - b[nz]) / den[nz]
    return out


def metric_error_mm(r, ref_metrics: dict) -> tuple[float, str]:
    """Largest |metric - reference| over the Case-2 paper metrics [mm], and which metric."""
    from auvctl.analysis.metrics import compute_metrics

    m = compute_metrics(r)
    worst, name = -1.0, ""
    for k in PAPER_METRICS:
        d = abs(m[k] - ref_metrics[k]) * 1e3
        if d > worst:
            worst, name = d, k
    return worst, name


# ---------------------------------------------------------------------------------------------
# The C baseline


class LayoutMismatch(Exception):
    """auvctl's packing or state order is no longer what case2_rk4.c was translated against."""


def check_layout(loop) -> None:
    from auvctl.physics import disturbances, guidance, trajectory
    from auvctl.physics import lumped as vehicle

    problems = []
    if tuple(vehicle.PLANT_STATES) != C_PLANT_STATES:
        problems.append(f"plant states {vehicle.PLANT_STATES}")
    if tuple(loop.spec.states) != C_CONTROLLER_STATES:
        problems.append(f"controller states {loop.spec.states}")
    if (vehicle.M1, vehicle.M2, vehicle.M3, vehicle.XU, vehicle.YV, vehicle.NR, vehicle.A12, vehicle.A13,
            vehicle.A23) != tuple(range(9)) or len(loop.params.vp_plant) != 9 or len(loop.params.vp_model) != 9:
        problems.append("vehicle parameter order")
    if (vehicle.C1, vehicle.C2, vehicle.TAU1_MAX, vehicle.TAU2_MAX) != tuple(range(4)) or len(loop.params.ap) != 4:
        problems.append("actuator parameter order")
    if (guidance.KX, guidance.KY, guidance.U_MIN) != (0, 1, 2) or len(loop.params.gp) != 3:
        problems.append("guidance parameter order")
    if tuple(guidance.GUIDANCE_SIGNALS[:10]) != ("xe", "ye", "pos_err", "u_d", "u_d_dot", "gamma_d",
                                                  "gamma_d_dot", "gamma_e", "beta", "u_e"):
        problems.append("guidance signal order")
    # case2_rk4.c reads the first 8 columns, all that line and arc rows use (wider rows: other piece kinds).
    if trajectory.TABLE_COLUMNS[:8] != ("kind", "t0", "t1", "p0", "p1", "p2", "p3", "p4") or \
            (trajectory.LINE, trajectory.ARC) != (0.0, 1.0):
        problems.append("trajectory table layout")
    if (disturbances.SURGE, disturbances.YAW, disturbances.CONSTANT, disturbances.STEP, disturbances.SINUSOID,
            disturbances.MODEL_UNCERTAINTY) != (0.0, 1.0, 0.0, 1.0, 2.0, 3.0) or \
            disturbances.COUPLINGS != {"a23": 0.0, "a12": 1.0} or loop.params.dist.shape[1] != 5:
        problems.append("disturbance table layout")
    kinds = set(loop.trajectory.table[:, 0].tolist())
    if not kinds <= {0.0, 1.0}:
        problems.append(f"trajectory piece kinds {sorted(kinds)}")
    gains, options = list(loop.spec.gains.model_fields), list(loop.spec.options.model_fields)
    if set(gains) != set(C_KP_NAMES) or set(options) != set(C_OPTION_NAMES):
        problems.append(f"controller parameters {gains} / {options}")
    if problems:
        raise LayoutMismatch("; ".join(problems))


def kp_index(loop) -> dict[str, int]:
    """Positions in kp by name: gains in field order, then options (as ControllerSpec.pack)."""
    from auvctl.controllers.base import field_indices

    gains = field_indices(loop.spec.gains)
    opts = field_indices(loop.spec.options)
    idx = {n: gains[n] for n in C_KP_NAMES}
    idx.update({n: len(gains) + opts[n] for n in C_OPTION_NAMES})
    return idx


def fmt(x: float) -> str:
    return repr(float(x))


def write_c_input(sc, path: Path) -> tuple[object, np.ndarray, list]:
    """The text file case2_rk4.c reads: everything it needs from ClosedLoop(sc)."""
    from auvctl.engine.loop import ClosedLoop
    from auvctl.simulation import log_times

    loop = ClosedLoop(sc)
    check_layout(loop)
    x0 = loop.initial_state()
    t_log = log_times(loop.t_end, sc.logging.interval)
    segs = loop.segments(t_log)
    table, dist = loop.params.table[:, :8], loop.params.dist  # the columns case2_rk4.c reads (check_layout)
    lines = ["auvctl_case2_rk4_input 1", "n_plant 8", f"n_ctrl {len(loop.spec.states)}"]
    lines.append(f"x0 {len(x0)} " + " ".join(fmt(v) for v in x0))
    lines.append(f"trajectory {table.shape[0]} {table.shape[1]}")
    lines += [" ".join(fmt(v) for v in row) for row in table]
    lines.append(f"disturbances {dist.shape[0]} {dist.shape[1]}")
    lines += [" ".join(fmt(v) for v in row) for row in dist]
    for name in ("vp_plant", "vp_model", "ap", "gp", "kp"):
        arr = getattr(loop.params, name)
        lines.append(f"{name} {len(arr)} " + " ".join(fmt(v) for v in arr))
    idx = kp_index(loop)
    lines.append(f"kp_index {len(idx)} " + " ".join(f"{n} {i}" for n, i in idx.items()))
    lines.append(f"h {fmt(sc.integrator.step)}")
    lines.append(f"segments {len(segs)}")
    lines += [f"{fmt(s.t0)} {fmt(s.t1)} {int(s.piece)}" for s in segs]
    lines.append("end")
    path.write_text("\n".join(lines) + "\n")
    return loop, x0, segs


def compile_c(tmp: Path) -> tuple[Path | None, str, Path | None, str]:
    """(verified build, its description, plain -O2 -march=native build, its description); None where it failed."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None, "no C compiler (cc or gcc) on PATH", None, ""
    try:
        version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        version = "?"
    real = Path(cc).resolve().name

    def build(name: str, flags: list[str]) -> tuple[Path | None, str]:
        exe = tmp / name
        p = subprocess.run([cc, *flags, str(C_SOURCE), "-o", str(exe), *C_LIBS], capture_output=True, text=True)
        return (exe if p.returncode == 0 else None), p.stderr.strip()

    exe = None
    errors = ""
    for flags in C_FLAG_SETS:
        exe, errors = build("case2_rk4", flags)
        if exe is not None:
            break
    if exe is None:
        return None, f"compiling {C_SOURCE.name} failed with {cc}: {errors[-400:]}", None, ""
    desc = f"{cc} -> {real} ({version}) {' '.join(flags + C_LIBS)}"
    plain, _ = build("case2_rk4_plain", C_PLAIN_FLAGS)
    return exe, desc, plain, f"{Path(cc).name} {' '.join(C_PLAIN_FLAGS + C_LIBS)}"


def run_c(exe: Path, inp: Path) -> tuple[float, np.ndarray, int, int, float]:
    """(process wall [s], final state, n_rhs, n_steps, integration time [s]) of one C run."""
    start = time.perf_counter()
    p = subprocess.run([str(exe), str(inp)], capture_output=True, text=True)
    wall = time.perf_counter() - start
    if p.returncode != 0:
        raise RuntimeError(f"the C program failed ({p.returncode}): {p.stdout[-500:]} {p.stderr[-500:]}")
    out = p.stdout.split("\n")
    x = np.array([float(v) for v in out[:23]])
    kv = dict(line.split()[:2] for line in out[23:] if line.strip())
    return wall, x, int(kv["n_rhs"]), int(kv["n_steps"]), float(kv["integration_s"])


def probe_c(exe: Path, inp: Path, tmp: Path, loop, probes: list[tuple[float, int, np.ndarray]]) -> float:
    """Largest relative difference of single RHS evaluations, C vs ClosedLoop.rhs (pure Python)."""
    path = tmp / "probes.txt"
    lines = [f"probes {len(probes)}"]
    lines += [f"{fmt(t)} {k} " + " ".join(fmt(v) for v in X) for t, k, X in probes]
    path.write_text("\n".join(lines) + "\n")
    p = subprocess.run([str(exe), str(inp), "probe", str(path)], capture_output=True, text=True, check=True)
    worst = 0.0
    for (t, k, X), line in zip(probes, p.stdout.strip().split("\n"), strict=False):
        dc = np.array([float(v) for v in line.split()])
        dp = loop.rhs(t, X.copy(), k)
        worst = max(worst, float(np.max(rel_diff(dc, dp))))
    return worst


# ---------------------------------------------------------------------------------------------

COLD_CODE = r"""
import json, sys, time
t0 = time.perf_counter()
import auvctl
sc = auvctl.load_scenario(sys.argv[1], ["integrator.method=rk4", "integrator.step=5e-4"])
t1 = time.perf_counter()
r = auvctl.simulate(sc)
t2 = time.perf_counter()
print(json.dumps({"import_load_s": t1 - t0, "simulate_s": t2 - t1, "integration_s": r.stats["integration_time"],
                  "compiled": r.stats["compiled"], "status": r.status}))
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3, help="timed repeats per item (median reported); default 3")
    ap.add_argument("--quick", action="store_true",
                    help="smoke test: 1 repeat, reference rk4 h=2.5e-4 instead of 1.25e-4, no cold-process compile, "
                         "4 batch copies")
    ap.add_argument("--batch-copies", type=int, default=None,
                    help="copies of Case 2 per batch (default 16, 8 if one run takes over 2 s; 4 with --quick)")
    ap.add_argument("--batch-repeats", type=int, default=None,
                    help="timed repeats of each batch (default: --repeats, or 1 if that would take over 90 s)")
    args = ap.parse_args()
    repeats = 1 if args.quick else max(1, args.repeats)
    ncpu = os.cpu_count() or 1
    t_bench = time.perf_counter()
    whole = LoadProbe()

    import numba
    import scipy
    import scipy.integrate

    import auvctl

    say("auvctl engine benchmark: paper Case 2 (scenarios/paper_case2.yaml, neso_backstepping, defaults)")
    say(f"machine: {platform.machine()} {platform.processor() or ''} os.cpu_count() = {ncpu}; "
        f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    say(f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
        f"scipy {scipy.__version__}, auvctl {auvctl.__version__}")
    say(f"repeats {repeats} (medians){'; --quick' if args.quick else ''}")
    probe = LoadProbe()
    time.sleep(1.0)
    busy = probe.others()
    if busy is not None and busy > 0.2:
        say(f"note: the machine is not idle (other processes use {busy:.2f} cores now): timings, the batch's "
            "most of all, may be inflated")
    say()
    rows: list[dict] = []
    c: dict | None = None
    c_plain: dict | None = None

    with tempfile.TemporaryDirectory(prefix="auvctl-bench-") as tmpname:
        tmp = Path(tmpname)

        # ---- 1. C baseline --------------------------------------------------------------------
        sc_rk4 = load(RK4_5E4)
        say("# 1. plain C RK4 baseline")
        exe, cdesc, exe_plain, pdesc = compile_c(tmp)
        inp = tmp / "case2_input.txt"
        c_skip = None
        if exe is None:
            c_skip = cdesc
        else:
            try:
                loop, x0, segs = write_c_input(sc_rk4, inp)
            except LayoutMismatch as exc:
                c_skip = f"auvctl's layout changed since case2_rk4.c was written ({exc})"
        if c_skip:
            say(f"#   C baseline skipped: {c_skip}")
        else:
            say(f"#   compiler: {cdesc}")
            say(f"#   segments: {', '.join(f'[{s.t0:g},{s.t1:g}] piece {s.piece}' for s in segs)}")
            walls, integ = [], []
            try:
                for _ in range(max(repeats, 3)):  # cheap: at least 3
                    w, xc, n_rhs_c, n_steps_c, it = run_c(exe, inp)
                    walls.append(w)
                    integ.append(it)
            except RuntimeError as exc:
                c_skip = str(exc)
                say(f"#   C baseline skipped: {c_skip}")
        if not c_skip:
            c = {"wall": median(walls), "integ": median(integ), "x": xc, "n_rhs": n_rhs_c, "n_steps": n_steps_c}
            c["ns_rhs"] = c["integ"] / n_rhs_c * 1e9
            say(f"#   C: process wall {spread(walls)}; integration {spread(integ)}; {n_rhs_c} RHS, {n_steps_c} steps")
            if exe_plain is not None:
                walls, integ = [], []
                try:
                    for _ in range(max(repeats, 3)):
                        w, xq, _, _, it = run_c(exe_plain, inp)
                        walls.append(w)
                        integ.append(it)
                    c_plain = {"wall": median(walls), "integ": median(integ), "x": xq, "desc": pdesc}
                    say(f"#   C plain ({pdesc}): process wall {spread(walls)}; integration {spread(integ)}")
                except RuntimeError as exc:
                    say(f"#   C plain build failed to run: {exc}")

        # ---- 2. compiled RK4 ------------------------------------------------------------------
        say("# 2. auvctl compiled RK4, h = 5e-4 s")
        cold = None
        if not args.quick:
            env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / "numba-cache"))
            start = time.perf_counter()
            p = subprocess.run([sys.executable, "-c", COLD_CODE, str(SCENARIO)], capture_output=True, text=True,
                               env=env, cwd=str(ROOT))
            cold_wall = time.perf_counter() - start
            if p.returncode == 0:
                cold = json.loads(p.stdout.strip().splitlines()[-1])
                cold["process_s"] = cold_wall
                say(f"#   cold process, empty numba cache: simulate {cold['simulate_s']:.2f} s "
                    f"(integration incl. compile {cold['integration_s']:.2f} s), process {cold_wall:.2f} s")
            else:
                say(f"#   cold-process run failed: {p.stderr.strip()[-300:]}")
        w_first, r_first = timed_simulate(sc_rk4)
        say(f"#   first call in this process (numba cache as found): {w_first:.2f} s, "
            f"compiled={r_first.stats['compiled']}")
        walls, integ, r_rk4 = repeat_simulate(sc_rk4, repeats, "warm")
        rk4 = {"wall": median(walls), "integ": median(integ), "n_rhs": int(r_rk4.stats["n_rhs"]),
               "n_steps": int(r_rk4.stats["n_steps"]), "compiled": r_rk4.stats["compiled"]}
        rk4["ns_rhs"] = rk4["integ"] / rk4["n_rhs"] * 1e9

        verify = None
        if c is not None:
            xp = final_state(r_rk4)
            rel = rel_diff(c["x"], xp)
            worst = int(np.argmax(rel))
            probes = [(float(segs[0].t0), int(segs[0].piece), x0)]
            for t in (25.0, 75.0, 150.0, 225.0, 275.0, 350.0):
                i = int(np.argmin(np.abs(r_rk4.time - t)))
                ti = float(r_rk4.time[i])
                probes.append((ti, loop.trajectory.piece_index(ti), state_at(r_rk4, i)))
            probe_rel = probe_c(exe, inp, tmp, loop, probes)
            names = loop.state_names
            verify = {"max_rel": float(rel[worst]), "worst": names[worst],
                      "max_abs": float(np.max(np.abs(c["x"] - xp))),
                      "probe_rel": probe_rel, "n_rhs_match": c["n_rhs"] == rk4["n_rhs"]}
            verify["ok"] = verify["max_rel"] < VERIFY_RTOL
            if c_plain is not None:
                relq = rel_diff(c_plain["x"], xp)
                c_plain["max_rel"] = float(np.max(relq))
                c_plain["worst"] = names[int(np.argmax(relq))]
                c_plain["max_abs"] = float(np.max(np.abs(c_plain["x"] - xp)))
            say(f"#   verify C vs auvctl RK4 final state: max rel diff {verify['max_rel']:.3g} ({verify['worst']}), "
                f"max abs diff {verify['max_abs']:.3g}; single RHS at {len(probes)} states: max rel diff "
                f"{probe_rel:.3g}; RHS counts {c['n_rhs']} vs {rk4['n_rhs']} -> "
                f"{'OK' if verify['ok'] else 'MISMATCH'}")
            if not verify["ok"]:
                say("#   !! the C translation does not match auvctl: C ratios below are not trustworthy")
                for n, a, b, d in zip(names, c["x"], xp, rel, strict=False):
                    say(f"#      {n:12s} C {a: .17g}  auvctl {b: .17g}  rel {d:.3g}")

        # ---- fine reference -------------------------------------------------------------------
        h_ref = 2.5e-4 if args.quick else 1.25e-4
        say(f"# reference: compiled RK4 at h = {h_ref:g} s")
        w_ref, r_ref = timed_simulate(load(["integrator.method=rk4", f"integrator.step={h_ref!r}"]))
        from auvctl.analysis.metrics import compute_metrics

        ref_metrics = compute_metrics(r_ref)
        say(f"#   {w_ref:.2f} s; " + ", ".join(f"{k} {ref_metrics[k] * 1e3:.3f} mm" for k in PAPER_METRICS))
        rk4["err_mm"], rk4["err_name"] = metric_error_mm(r_rk4, ref_metrics)

        # ---- 3. rosenbrock --------------------------------------------------------------------
        say("# 3. auvctl rosenbrock (ROS34PW2), default rtol/atol")
        sc_ros = load(["integrator.method=rosenbrock"])
        w_first_ros, _ = timed_simulate(sc_ros)
        say(f"#   first call in this process: {w_first_ros:.2f} s")
        walls, integ, r_ros = repeat_simulate(sc_ros, repeats, "warm")
        ros = {"wall": median(walls), "integ": median(integ), "n_rhs": int(r_ros.stats["n_rhs"]),
               "n_steps": int(r_ros.stats["n_steps"]), "n_jac": int(r_ros.stats["n_jac"]),
               "rtol": r_ros.stats["rtol"], "atol": r_ros.stats["atol"]}
        ros["err_mm"], ros["err_name"] = metric_error_mm(r_ros, ref_metrics)
        ros["pt_mm"] = float(np.max(np.abs(r_ros["errors/pos_err"] - r_ref["errors/pos_err"]))) * 1e3
        # Informational: the default tolerances land far inside the 1 mm budget; row 3b shows what a
        # looser setting costs and gains.
        sc_loose = load(["integrator.method=rosenbrock"] + [f"integrator.{k}={v!r}" for k, v in LOOSE_TOL.items()])
        walls, integ, r_loose = repeat_simulate(sc_loose, repeats, f"looser rtol {LOOSE_TOL['rtol']:g}")
        loose = {"wall": median(walls), "integ": median(integ), "n_rhs": int(r_loose.stats["n_rhs"]),
                 "n_steps": int(r_loose.stats["n_steps"]), "n_jac": int(r_loose.stats["n_jac"])}
        loose["err_mm"], loose["err_name"] = metric_error_mm(r_loose, ref_metrics)

        # ---- 4. pure Python -------------------------------------------------------------------
        say("# 4. auvctl pure-Python RK4 (integrator.compiled=false), duration = 2 s")
        sc_py = load(RK4_5E4 + ["integrator.compiled=false", "duration=2"])
        walls, integ, r_py = repeat_simulate(sc_py, repeats, "run")
        py = {"wall": median(walls), "integ": median(integ), "n_rhs": int(r_py.stats["n_rhs"]),
              "n_steps": int(r_py.stats["n_steps"]), "compiled": r_py.stats["compiled"]}
        py["us_step"] = py["integ"] / py["n_steps"] * 1e6
        py["ns_rhs"] = py["integ"] / py["n_rhs"] * 1e9

        # ---- 5. radau -------------------------------------------------------------------------
        say("# 5. scipy Radau (integrator.method=radau), default rtol/atol")
        walls, integ, r_rad = repeat_simulate(load(["integrator.method=radau"]), repeats, "run")
        rad = {"wall": median(walls), "integ": median(integ), "n_rhs": int(r_rad.stats["n_rhs"]),
               "n_steps": int(r_rad.stats["n_steps"]), "n_jac": int(r_rad.stats["n_jac"]),
               "n_lu": int(r_rad.stats["n_lu"])}
        rad["err_mm"], rad["err_name"] = metric_error_mm(r_rad, ref_metrics)
        rad["pt_mm"] = float(np.max(np.abs(r_rad["errors/pos_err"] - r_ref["errors/pos_err"]))) * 1e3

        # ---- 6. end to end --------------------------------------------------------------------
        sc_default = load()
        say(f"# 6. end to end: auvctl run scenarios/paper_case2.yaml (its integrator: {sc_default.integrator.method})")
        exe_auvctl = Path(sys.executable).parent / "auvctl"
        cli = [str(exe_auvctl)] if exe_auvctl.exists() else [sys.executable, "-m", "auvctl"]

        def cli_time(extra: list[str]) -> float:
            start = time.perf_counter()
            p = subprocess.run(cli + extra, capture_output=True, text=True, cwd=str(ROOT))
            wall = time.perf_counter() - start
            if p.returncode != 0:
                raise RuntimeError(f"{' '.join(cli + extra)} exited {p.returncode}: {p.stderr.strip()[-400:]}")
            return wall

        run_cmd = ["run", str(SCENARIO), "--out", str(tmp / "x.h5"), "--force"]
        e2e = {}
        try:
            cli_time(run_cmd)  # warm the caches (files, numba)
            runs = [cli_time(run_cmd) for _ in range(repeats)]
            cli_time(["--help"])
            helps = [cli_time(["--help"]) for _ in range(max(repeats, 3))]
            e2e = {"run": median(runs), "help": median(helps), "method": sc_default.integrator.method}
            say(f"#   run: {spread(runs)}; --help: {spread(helps)}")
        except RuntimeError as exc:
            say(f"#   end-to-end failed: {exc}")

        # ---- 7. batch -------------------------------------------------------------------------
        method = sc_default.integrator.method
        per_run = {"rosenbrock": ros["wall"], "radau": rad["wall"]}.get(method)
        if per_run is None:
            per_run, _ = timed_simulate(sc_default)
        copies = args.batch_copies or (4 if args.quick else (16 if per_run <= 2.0 else 8))
        batch_repeats = args.batch_repeats
        if batch_repeats is None:
            batch_repeats = repeats
            if per_run * copies * (1.0 + 1.0 / ncpu) * repeats > 90.0:
                batch_repeats = 1
        say(f"# 7. batch: auvctl.studies.batch.simulate_many on {copies} copies of Case 2 (its integrator: {method}), "
            f"{batch_repeats} repeat(s)")
        batch: dict | None = None
        batch_note = ""
        try:
            from auvctl.studies.batch import simulate_many
        except ImportError as exc:
            say(f"batch: not available ({exc})")
            batch_note = "not available"
        except Exception as exc:  # being written: a module that does not import yet
            say(f"batch: not available (importing auvctl.studies.batch failed: {type(exc).__name__}: {exc})")
            batch_note = "not available"
        else:
            batch = {}
            for workers in sorted({1, ncpu}):
                try:
                    walls, cores, others, sims = [], [], [], []
                    for _ in range(max(1, batch_repeats)):
                        scs = [sc_default.model_copy() for _ in range(copies)]
                        cpu0 = cpu_seconds()
                        probe = LoadProbe()
                        start = time.perf_counter()
                        results = simulate_many(scs, workers=workers)
                        walls.append(time.perf_counter() - start)
                        cores.append((cpu_seconds() - cpu0) / walls[-1])
                        others.append(probe.others())
                        sims.append(sum(getattr(x, "wall_time", None) or 0.0 for x in results) / copies)
                        bad = [getattr(x, "status", "?") for x in results if getattr(x, "status", None) != "success"]
                        if len(results) != copies or bad:
                            raise RuntimeError(f"{len(results)} results for {copies} runs; statuses {bad[:4]}")
                    other = None if None in others else median(others)
                    batch[workers] = {"wall": median(walls), "rps": copies / median(walls), "cores": median(cores),
                                      "others": other}
                    say(f"#   workers={workers}: {spread(walls)} -> {copies / median(walls):.3f} runs/s; "
                        f"CPU time / wall = {median(cores):.2f} cores busy"
                        + ("" if other is None else f"; other processes meanwhile: {other:.2f} cores"))
                    per_worker = median(walls) * workers / copies  # wall per run and worker
                    say(f"#     per run and worker: {per_worker:.3f} s, of which simulate() {median(sims):.3f} s; "
                        f"the rest ({per_worker - median(sims):.3f} s) is metrics, IPC, the executor and waiting")
                except Exception as exc:  # the module is being written: report, do not stop the benchmark
                    say(f"#   workers={workers}: failed: {type(exc).__name__}: {exc}")
                    batch_note = f"failed: {type(exc).__name__}"
            if not batch:
                batch = None

    # ---- table --------------------------------------------------------------------------------
    def ratio(x: float | None, digits: int = 2) -> str:
        return "n/a" if x is None else f"{x:.{digits}f}x"

    cw = c["wall"] if c else None
    cns = c["ns_rhs"] if c else None
    rows.append({
        "item": "1 C RK4 h=5e-4 (baseline)",
        "wall": f"{c['wall']:.3f}" if c else "skipped",
        "counts": f"rhs {c['n_rhs']}, steps {c['n_steps']}, loop {c['integ']:.3f} s" if c else c_skip or "",
        "per": f"{c['ns_rhs']:.0f} ns/rhs" if c else "",
        "vs_c": "1.00x" if c else "n/a",
    })
    if c_plain is not None and c is not None:
        rows.append({
            "item": "   C RK4, plain -O2 -march=native",
            "wall": f"{c_plain['wall']:.3f}",
            "counts": f"loop {c_plain['integ']:.3f} s (FMA contraction: not bitwise, see below)",
            "per": f"{c_plain['integ'] / c['n_rhs'] * 1e9:.0f} ns/rhs",
            "vs_c": f"{ratio(c_plain['integ'] / c['integ'])}/rhs",
        })
    rows.append({
        "item": "2 compiled RK4 h=5e-4" + ("" if rk4["compiled"] else " (NOT compiled)"),
        "wall": f"{rk4['wall']:.3f}",
        "counts": f"rhs {rk4['n_rhs']}, steps {rk4['n_steps']}, integ {rk4['integ']:.3f} s, err {rk4['err_mm']:.3f} mm",
        "per": f"{rk4['ns_rhs']:.0f} ns/rhs",
        "vs_c": f"{ratio(rk4['ns_rhs'] / cns)}/rhs, {ratio(rk4['wall'] / cw)} run" if c else "n/a",
    })
    if cold:
        rows.append({
            "item": "2b compile + run, cold process",
            "wall": f"{cold['simulate_s']:.3f}",
            "counts": f"empty numba cache; process {cold['process_s']:.2f} s "
                      f"incl. import {cold['import_load_s']:.2f} s",
            "per": "",
            "vs_c": f"{ratio(cold['simulate_s'] / cw, 1)} run" if c else "n/a",
        })
    rows.append({
        "item": "   first call, this process",
        "wall": f"{w_first:.3f}",
        "counts": "numba cache as found (compile or cache load)",
        "per": "",
        "vs_c": f"{ratio(w_first / cw, 1)} run" if c else "n/a",
    })
    rows.append({
        "item": "3 rosenbrock ROS34PW2",
        "wall": f"{ros['wall']:.3f}",
        "counts": f"rhs {ros['n_rhs']}, steps {ros['n_steps']}, jac {ros['n_jac']}, integ {ros['integ']:.3f} s, "
                  f"err {ros['err_mm']:.3f} mm",
        "per": f"{ros['integ'] / ros['n_rhs'] * 1e9:.0f} ns/rhs",
        "vs_c": f"{ratio(ros['wall'] / cw, 3)} run" if c else "n/a",
    })
    rows.append({
        "item": f"3b rosenbrock rtol {LOOSE_TOL['rtol']:g} atol {LOOSE_TOL['atol']:g}",
        "wall": f"{loose['wall']:.3f}",
        "counts": f"rhs {loose['n_rhs']}, steps {loose['n_steps']}, jac {loose['n_jac']}, "
                  f"integ {loose['integ']:.3f} s, "
                  f"err {loose['err_mm']:.3f} mm",
        "per": f"{loose['integ'] / loose['n_rhs'] * 1e9:.0f} ns/rhs",
        "vs_c": f"{ratio(loose['wall'] / cw, 3)} run" if c else "n/a",
    })
    rows.append({
        "item": "4 pure-Python RK4, 2 s window",
        "wall": f"{py['wall']:.3f}",
        "counts": f"rhs {py['n_rhs']}, steps {py['n_steps']}, integ {py['integ']:.3f} s",
        "per": f"{py['us_step']:.0f} us/step",
        "vs_c": f"{ratio(py['ns_rhs'] / cns, 0)}/rhs" if c else "n/a",
    })
    rows.append({
        "item": "5 scipy Radau",
        "wall": f"{rad['wall']:.3f}",
        "counts": f"rhs {rad['n_rhs']}, steps {rad['n_steps']}, jac {rad['n_jac']}, lu {rad['n_lu']}, "
                  f"err {rad['err_mm']:.3f} mm",
        "per": f"{rad['integ'] / rad['n_rhs'] * 1e6:.0f} us/rhs",
        "vs_c": f"{ratio(rad['wall'] / cw)} run" if c else "n/a",
    })
    if e2e:
        rows.append({
            "item": f"6 auvctl run ({e2e['method']}), e2e",
            "wall": f"{e2e['run']:.3f}",
            "counts": "subprocess, warm caches, writes HDF5 + metrics JSON",
            "per": "",
            "vs_c": f"{ratio(e2e['run'] / cw)} run" if c else "n/a",
        })
        rows.append({"item": "   auvctl --help", "wall": f"{e2e['help']:.3f}", "counts": "subprocess", "per": "",
                     "vs_c": ""})
    else:
        rows.append({"item": "6 auvctl run, e2e", "wall": "failed", "counts": "", "per": "", "vs_c": ""})
    if batch:
        for workers, b in batch.items():
            rows.append({
                "item": f"7 batch, {workers} worker{'s' if workers > 1 else ''}",
                "wall": f"{b['wall']:.3f}",
                "counts": f"{copies} runs ({sc_default.integrator.method}), {b['rps']:.3f} runs/s, "
                          f"{b['cores']:.2f} cores busy"
                          + ("" if b["others"] is None else f" (others {b['others']:.2f})"),
                "per": f"{b['wall'] / copies:.3f} s/run",
                "vs_c": f"{ratio(b['wall'] / copies / cw)} run" if c else "n/a",
            })
    else:
        rows.append({"item": "7 batch", "wall": batch_note or "n/a", "counts": "", "per": "", "vs_c": ""})

    say()
    say(f"Results (os.cpu_count() = {ncpu}; wall = median of {repeats}; 'vs C' = auvctl / C; "
        f"C: {cdesc if c else 'skipped'})")
    say(f"errors 'err' = max |metric - reference| over the {len(PAPER_METRICS)} Case-2 paper metrics, "
        f"reference = compiled RK4 h={h_ref:g}")
    head = {"item": "item", "wall": "wall [s]", "counts": "counts", "per": "per eval", "vs_c": "vs C"}
    widths = {k: max(len(str(r[k])) for r in rows + [head]) for k in head}
    line = "  ".join(f"{head[k]:<{widths[k]}}" for k in head)
    say(line)
    say("-" * len(line))
    for r in rows:
        say("  ".join(f"{str(r[k]):<{widths[k]}}" for k in head))
    say()
    if verify:
        say(f"C verification: final state max rel diff {verify['max_rel']:.3g} ({verify['worst']}, limit "
            f"{VERIFY_RTOL:g}), single-RHS max rel diff {verify['probe_rel']:.3g}, RHS counts "
            f"{'equal' if verify['n_rhs_match'] else 'DIFFER'} -> {'OK' if verify['ok'] else 'MISMATCH'}")
    if c_plain is not None and "max_rel" in c_plain:
        say(f"C plain -O2 -march=native build (fused multiply-adds) vs auvctl: final state max rel diff "
            f"{c_plain['max_rel']:.3g} ({c_plain['worst']}), max abs diff {c_plain['max_abs']:.3g}")
    say(f"rosenbrock: rtol {ros['rtol']:g}, atol {ros['atol']:g}; max |pos_err - ref| at the log samples "
        f"{ros['pt_mm']:.3f} mm (radau {rad['pt_mm']:.3f} mm)")

    def verdict(ok: bool | None) -> str:
        return "n/a " if ok is None else ("PASS" if ok else "FAIL")

    say()
    say("Targets:")
    r1 = rk4["ns_rhs"] / cns if c else None
    say(f"  [{verdict(None if r1 is None else r1 <= TARGETS['rk4_per_rhs'])}] compiled RK4 <= "
        f"{TARGETS['rk4_per_rhs']}x C per RHS evaluation: {ratio(r1)}")
    within = [(x["wall"], label, x["err_mm"]) for label, x in (("default tolerances", ros), (
        f"rtol {LOOSE_TOL['rtol']:g}", loose)) if x["err_mm"] <= TARGETS["rosenbrock_mm"]]
    if within:
        w3, label3, e3 = min(within)
        r3 = w3 / cw if c else None
        say(f"  [{verdict(None if r3 is None else r3 <= TARGETS['rosenbrock_run'])}] rosenbrock at "
            f"<= {TARGETS['rosenbrock_mm']:g} mm <= {TARGETS['rosenbrock_run']}x the C RK4 run: {ratio(r3, 3)} "
            f"({label3}, {e3:.3f} mm; default tolerances: {ratio(ros['wall'] / cw if c else None, 3)} at "
            f"{ros['err_mm']:.3f} mm)")
    else:
        say(f"  [FAIL] rosenbrock at <= {TARGETS['rosenbrock_mm']:g} mm: no setting reached it "
            f"(default {ros['err_mm']:.3f} mm)")
    r6 = e2e["run"] / cw if (c and e2e) else None
    say(f"  [{verdict(None if r6 is None else r6 <= TARGETS['e2e_run'])}] auvctl run end-to-end <= "
        f"{TARGETS['e2e_run']}x the C run: {ratio(r6)}")
    if batch and ncpu in batch and 1 in batch:
        rps, sp = batch[ncpu]["rps"], batch[ncpu]["rps"] / batch[1]["rps"]
        ok = rps >= TARGETS["batch_runs_per_s"] and (ncpu == 1 or sp >= TARGETS["batch_speedup"])
        say(f"  [{verdict(ok)}] batch >= {TARGETS['batch_runs_per_s']:g} runs/s on 2 cores and >= "
            f"{TARGETS['batch_speedup']}x 1-core: {rps:.3f} runs/s on {ncpu} workers, {sp:.2f}x 1 worker"
            + ("" if ncpu == 2 else f" (this machine has {ncpu} CPUs, not 2)")
            + ("" if not batch[ncpu]["others"] or batch[ncpu]["others"] < 0.2 else
               f" -- other processes used {batch[ncpu]['others']:.2f} cores meanwhile: not a fair measurement"))
    else:
        say(f"  [n/a ] batch >= {TARGETS['batch_runs_per_s']:g} runs/s on 2 cores and >= "
            f"{TARGETS['batch_speedup']}x 1-core: {batch_note or 'not measured'}")
    say()
    other = whole.others()
    say(f"benchmark wall time {time.perf_counter() - t_bench:.0f} s; load average at the end "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}"
        + ("" if other is None else f"; other processes used {other:.2f} of the {ncpu} cores on average meanwhile"))
    if other is not None and other > 0.2:
        say("warning: the machine was shared during this run; timings (the batch's most of all) are inflated")
    return 0 if (verify is None or verify["ok"]) else 1


if __name__ == "__main__":
    sys.exit(main())
