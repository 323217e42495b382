#!/usr/bin/env python
"""Benchmark auvctl against a plain C99 RK4 of the paper's Case 2: issue 17's rows, each with its target.

Run from a clone with the project installed (``pip install -e '.[test]'``)::

    .venv/bin/python bench/bench_engine.py [--repeats N] [--quick] [--strict]

Everything is measured in this one run on this machine; times are medians of the repeats. The C
baseline (``bench/case2_rk4.c``) is compiled with the system C compiler into a temporary folder
and reads its inputs (initial state, trajectory and disturbance tables, parameter arrays,
segments) from a text file written here from ``auvctl.engine.loop.ClosedLoop``; its final state is
checked against auvctl's compiled RK4 before any ratio is printed (exit 1 if it differs). The rows:
the engine as shipped, the engine at <= 1 mm, ``auvctl run`` end to end, study throughput
(bench/throughput.py), a first run on an empty numba cache, and scenarios/remus_current_noise.yaml; and
row s, the sampled path's implicit update (backward_euler's Newton solve) per controller sample.
See bench/README.md. Nothing is downloaded; nothing is written outside a temporary folder (numba's
own cache aside).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from auvctl.engine.loop import ClosedLoop
    from auvctl.result import SimulationResult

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
REMUS = ROOT / "scenarios" / "remus_current_noise.yaml"
CASE2_REF_STEP = 1.25e-4  # [s] Case 2's reference in a full run: compiled RK4 (rosenbrock at TIGHT beside it)
TIGHT = 1e-9  # rtol = atol of the compiled rosenbrock references (Case 2 with --quick, remus_current_noise)
ACCURACY_REFERENCE = ROOT / "tests" / "data" / "accuracy_reference.json"  # bench/accuracy.py's references
REMUS_QUICK_TIGHT = 1e-8  # remus_current_noise's cheaper reference (--quick; beside TIGHT in a full run)
ADAPTIVE = ("rosenbrock", "radau", "bdf")  # methods with rtol/atol
LOOSER = (10.0, 100.0)  # row 2: rtol and atol this many times the defaults'
TRACKING_ONLY = (1e-5, 1e-3)  # row 2: (rtol, atol), the accuracy study's cheapest pair for the tracking metrics alone
LOG_20HZ = "logging.interval=0.05"  # [s] row 2's log
WARM_DURATION = 0.5  # [s] the untimed run that compiles or loads a scenario's kernels
SAMPLED_PERIOD = 0.05  # [s] row s: the controller's update period (20 Hz, where backward_euler tracks Case 2)
SAMPLED_DURATION = 50.0  # [s] row s: the window timed (the first trajectory piece)
STUDY_S, QUICK_STUDY_S = 4.0, 1.0  # [s] about this much work on all cores per timed study
QUICK_BUDGET_S = 60.0  # [s] --quick's whole run; row 5 (cold compile) runs last, only in what is left
QUICK_RESERVE_S = 2.0  # [s] kept back for the table
TARGETS = {  # issue 27's table ("the moonshot is half of each"), with issue 17's row R
    "rk4_per_rhs": 1.5,  # compiled RK4 <= 1.5x C per RHS evaluation (issue 17)
    "accuracy_mm": 1.0,  # the accuracy rule: every paper metric within 1 mm of a converged reference
    "engine_default": 0.03, "engine_default_moonshot": 0.015,  # row 1: the engine at its defaults, x the C RK4 run
    "engine_1mm": 0.02, "engine_1mm_moonshot": 0.01,  # row 2: the engine at <= 1 mm, 20 Hz log, x the C RK4 run
    "e2e_run": 0.8, "e2e_run_moonshot": 0.4,  # row 3: `auvctl run` end to end, x the C RK4 run
    "runs_per_s": 40.0, "runs_per_s_moonshot": 80.0,  # row 4: batch / sweep / tune on 2 cores
    "speedup": 1.8,  # row 4: all workers vs 1 worker (issue 17)
    "first_run_s": 3.0, "first_run_s_moonshot": 1.5,  # [s] row 5: a new controller/plant pair, empty numba cache
    "remus_s": 1.5, "remus_s_moonshot": 0.75,  # [s] row 6: remus_current_noise.yaml, one warm run
}
DRIFT = 0.10  # the C baseline's change between the run's start and end beyond which its ratios are not trusted
PEER_RHS_RTOL = 1e-12  # the LSODA peer's cfunc against auvctl's RHS: same operations, so equal to rounding
QUICK_COLD_MIN_S = 10.0  # [s] --quick starts row 5 only with this much of its budget left (a cold run took 5-8 s)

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


def load(overrides: list[str] | None = None, path: Path = SCENARIO):
    import auvctl

    return auvctl.load_scenario(path, overrides or [])


def timed_simulate(sc) -> tuple[float, SimulationResult]:
    import auvctl

    start = time.perf_counter()
    r = auvctl.simulate(sc)
    wall = time.perf_counter() - start
    if r.status != "success":
        raise RuntimeError(f"simulation failed: {r.message}")
    return wall, r


def repeat_simulate(sc, repeats: int, label: str,
                    before: Callable[[], None] | None = None) -> tuple[list[float], list[float], SimulationResult]:
    """Wall and integration times of ``repeats`` (>= 1) runs of ``sc``, and the last run; ``before()`` (untimed)
    before each run."""
    walls, integ, runs = [], [], []
    for _ in range(max(1, repeats)):
        if before is not None:
            before()
        w, r = timed_simulate(sc)
        walls.append(w)
        integ.append(float(r.stats["integration_time"]))
        runs.append(r)
    say(f"#   {label}: wall {spread(walls)}; integration {spread(integ)}")
    return walls, integ, runs[-1]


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


def write_c_input(sc, path: Path) -> tuple[ClosedLoop, np.ndarray, list]:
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
# Rows and targets


@dataclass
class Row:
    """One line of the results table."""

    item: str
    wall: str = ""
    counts: str = ""
    per: str = ""
    vs_c: str = ""


@dataclass
class Target:
    """A target of issue 27 (or 17): ``value`` against ``limit`` (``higher``: value >= limit passes, else <=)."""

    label: str
    value: float | None
    limit: float
    higher: bool = False
    unit: str = "x C"
    why_na: str = ""
    note: str = ""
    moonshot: float | None = None

    def ok(self) -> bool | None:
        if self.value is None:
            return None
        return self.value >= self.limit if self.higher else self.value <= self.limit

    def line(self) -> str:
        """'[PASS] label: value (by how much); note'."""
        ok = self.ok()
        if ok is None:
            return (f"  [n/a ] {self.label}: not measured ({self.why_na or 'skipped'})"
                    + (f"; {self.note}" if self.note else ""))
        v, lim = float(self.value), self.limit  # type: ignore[arg-type]
        if self.higher:
            by = f"{v / lim:.2f}x the target" if ok else (f"{lim / v:.2f}x short" if v > 0 else "none")
        else:
            inside = f"{lim / v:.2f}x inside the target" if v > 0 else "inside the target"
            by = inside if ok else f"{v / lim:.2f}x over"
        text = f"  [{'PASS' if ok else 'FAIL'}] {self.label}: {v:.3g}{self.unit} ({by})"
        if self.moonshot is not None:
            hit = v >= self.moonshot if self.higher else v <= self.moonshot
            text += f"; moonshot {self.moonshot:g}{self.unit}: {'reached' if hit else 'not reached'}"
        return text + (f"; {self.note}" if self.note else "")


def fmt_ratio(x: float | None, digits: int = 2) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}x"


def vs_run(wall: float, base: float | None, digits: int) -> str:
    """'0.09x run': ``wall`` over the C run's ``base`` [s]; n/a without a C run."""
    return f"{fmt_ratio(wall / base, digits)} run" if base else "n/a"


def candidate_tolerances(rtol: float, atol: float) -> list[tuple[str, float, float]]:
    """Row 2's settings: the scenario's defaults, two looser ones (rtol and atol 10x and 100x; rtol < 1), and the
    accuracy study's cheapest pair for the tracking metrics alone (results/accuracy/README.md)."""
    out = [("defaults", rtol, atol)]
    for factor in LOOSER:
        if rtol * factor < 1.0:
            out.append((f"{factor:g}x looser", rtol * factor, atol * factor))
    if (rtol, atol) != TRACKING_ONLY:
        out.append(("tracking only", *TRACKING_ONLY))
    return out


def overrides_of(rtol: float, atol: float) -> list[str]:
    return [f"integrator.rtol={rtol!r}", f"integrator.atol={atol!r}"]


def warm(path: Path, overrides: list[str]) -> float:
    """Wall time of a short run (compiles, or loads numba's cache for, the scenario's kernels)."""
    w, _ = timed_simulate(load(overrides + [f"duration={WARM_DURATION!r}"], path))
    return w


def reference_runs(path: Path, refs: list[tuple[str, float]]) -> dict[str, SimulationResult]:
    """Runs of ``path`` by name ('compiled RK4 h=...' or 'compiled rosenbrock rtol=atol=...'): the first is
    the reference, the others show how far it is from converged."""
    out = {}
    for method, value in refs:
        if method == "rk4":
            name, ov = f"compiled RK4 h={value:g} s", ["integrator.method=rk4", f"integrator.step={value!r}"]
        elif method == "rosenbrock":
            name, ov = f"compiled rosenbrock rtol=atol={value:g}", [  # every state to it, the controller's too
                "integrator.method=rosenbrock", *overrides_of(value, value), "integrator.controller_rtol=null",
                "integrator.controller_atol=null"]
        else:
            raise ValueError(f"unknown reference method '{method}' (rk4 or rosenbrock)")
        w, out[name] = timed_simulate(load(ov, path))
        say(f"# reference {path.name}: {name}: {w:.2f} s")
    return out


def convergence(runs: dict[str, SimulationResult], ref_metrics: dict) -> str:
    """'; <other> within X mm of it' for the runs after the reference (how far from converged it is)."""
    notes = []
    for name, r in list(runs.items())[1:]:
        err, metric = metric_error_mm(r, ref_metrics)
        notes.append(f"{name} within {err:.4f} mm of it ({metric})")
    return "".join(f"; {n}" for n in notes)


def stored_reference(scenario: str) -> tuple[str, dict, dict] | None:
    """(name, metrics, bound per paper metric [m]) of ``scenario`` in the accuracy study's stored references
    (ACCURACY_REFERENCE, bench/accuracy.py: rosenbrock at rtol 1e-9, atol 1e-11; bound = max(abs_tol,
    rel_tol |reference|), its rule for the scenario), or None if that file or the scenario is absent."""
    if not ACCURACY_REFERENCE.exists():
        return None
    data = json.loads(ACCURACY_REFERENCE.read_text())
    entry = data.get("scenarios", {}).get(scenario)
    if entry is None:
        return None
    ref, rule = entry["metrics"], entry["rule"]
    bound = {k: max(rule["abs_tol"], rule["rel_tol"] * abs(ref[k])) for k in PAPER_METRICS}
    how = data["reference"]
    name = (f"{how['method']} rtol {how['rtol']:g} atol {how['atol']:g} as stored in "
            f"{ACCURACY_REFERENCE.relative_to(ROOT)}, bounds max({rule['abs_tol'] * 1e3:g} mm, "
            f"{rule['rel_tol']:g} x reference)")
    if rule.get("why"):
        say(f"#   {scenario}'s bounds, from that file: {rule['why']}")
    return name, ref, bound


def compile_seconds(stderr: str) -> float | None:
    """Sum of the CLI's '... done in X s' compile notices, None if it printed none."""
    found = [float(v) for v in re.findall(r"done in ([0-9.]+) s", stderr)]
    return sum(found) if found else None


def lsoda_peer(sc, cands: list[dict], template: SimulationResult | None, ref_metrics: dict, repeats: int,
               vs_c: Callable[[float, int], str]) -> tuple[list[Row], list[Target], str, bool]:
    """The LSODA peer (bench/peer_lsoda.py, issue 27) at every setting of row 2 (``cands``): its rows beside
    auvctl's, one target per setting (auvctl's integration time over LSODA's: each the integration alone, the
    states at the 8001 log times; auvctl's whole run, its recording of every signal included, is in the note
    and in rows 1 and 2), its verification line (the hand-written cfunc
    against auvctl's RHS at random states) and whether that passed (False: no LSODA row is trusted, the benchmark
    exits 1). n/a rows, saying why, where numbalsoda does not import."""
    import dataclasses

    from auvctl.analysis.metrics import compute_metrics
    from auvctl.engine.loop import ClosedLoop
    from auvctl.simulation import log_times

    why = ""
    try:
        import peer_lsoda  # bench/ is on sys.path when this file is run as a script
    except Exception as exc:
        peer_lsoda, why = None, f"bench/peer_lsoda.py does not import ({type(exc).__name__}: {exc})"
    lsoda, why = peer_lsoda.available() if peer_lsoda is not None else (None, why)
    if lsoda is not None and template is None:
        lsoda, why = None, "no auvctl run at the default tolerances to compare with"
    peer = None
    if lsoda is not None:
        try:
            loop = ClosedLoop(sc)
            check_layout(loop)
            start = time.perf_counter()
            peer = peer_lsoda.Peer(lsoda, loop, kp_index(loop))
            say(f"#   cfunc and lsoda compiled or loaded from numba's cache in {time.perf_counter() - start:.2f} s")
        except LayoutMismatch as exc:
            why = f"auvctl's layout changed since bench/peer_lsoda.py was written ({exc})"
    if peer is None:
        say(f"#   skipped: {why}")
        line = f"LSODA peer verification: not done ({why})"
        rows = [Row(f"P  LSODA peer, {x['label']}: rtol {x['rtol']:g} atol {x['atol']:g}", "n/a", why[:90])
                for x in cands]
        return rows, [Target(f"P auvctl's integration <= 1x the LSODA peer's at {x['label']} (rtol {x['rtol']:g}, "
                             f"atol {x['atol']:g})", None, 1.0, unit="x the peer", why_na=why)
                      for x in cands], line, True
    x0 = loop.initial_state()
    worst = peer.check(x0)
    ok = worst <= PEER_RHS_RTOL
    line = (f"LSODA peer verification: the cfunc vs auvctl's RHS at 64 random states, max rel diff {worst:.3g} "
            f"(limit {PEER_RHS_RTOL:g}) -> {'OK' if ok else 'MISMATCH'}")
    say(f"#   {line}")
    if not ok:
        say("#   !! bench/peer_lsoda.py's right-hand side does not match auvctl's: no LSODA row is run")
        return [Row("P  LSODA peer", "n/a", "its RHS does not match auvctl's (see its verification line)")], [], \
            line, False
    t_log = log_times(loop.t_end, sc.logging.interval)
    segments = loop.segments(t_log)
    say(f"#   {t_log.size} log times, {len(segments)} segments (LSODA restarted at each breakpoint)")
    loop.use_compiled()  # the recorder of the peer's states, for its metrics
    rows: list[Row] = []
    targets: list[Target] = []
    for x in cands:
        walls, failed = [], ""
        for _ in range(max(1, repeats)):
            wall, X_log, n_rhs, failed = peer.integrate(x0, segments, t_log, x["rtol"], x["atol"])
            walls.append(wall)
        label = f"{x['label']} (rtol {x['rtol']:g}, atol {x['atol']:g})"
        if failed:
            say(f"#   LSODA {label}: {failed}")
            rows.append(Row(f"P  LSODA peer, {x['label']}: rtol {x['rtol']:g} atol {x['atol']:g}", "failed", failed))
            targets.append(Target(f"P auvctl's integration <= 1x the LSODA peer's at {label}", None, 1.0,
                                  unit="x the peer", why_na=failed))
            continue
        signals, units = loop.record(t_log, X_log, compiled=True)
        m = compute_metrics(dataclasses.replace(template, time=t_log, signals=signals, units=units))
        err, name = max((abs(m[k] - ref_metrics[k]) * 1e3, k) for k in PAPER_METRICS)
        pem = abs(m["pos_err_max"] - ref_metrics["pos_err_max"]) * 1e3
        wall = median(walls)
        say(f"#   LSODA {label}: {spread(walls)}; rhs {n_rhs}; err {err:.4f} mm ({name}), pos_err_max {pem:.4f} mm")
        ratio = x["integ"] / wall if "integ" in x else None  # integration against integration
        rows.append(Row(f"P  LSODA peer, {x['label']}: rtol {x['rtol']:g} atol {x['atol']:g}", f"{wall:.3f}",
                        f"rhs {n_rhs}, err {err:.4f} mm (pos_err_max {pem:.4f} mm)",
                        "" if ratio is None else f"auvctl: {fmt_ratio(ratio)} its integration, {x['err_mm']:.4f} mm",
                        vs_c(wall, 3)))
        accurate = "failed" not in x and x["err_mm"] <= err
        targets.append(Target(f"P auvctl's integration <= 1x the LSODA peer's at {label}", ratio, 1.0,
                              unit="x the peer", why_na=x.get("failed", ""),
                              note="" if ratio is None else
                              f"auvctl {x['integ']:.3f} s ({x['wall']:.3f} s with its recording), {x['err_mm']:.4f} mm;"
                              f" LSODA {wall:.3f} s, {err:.4f} mm"
                              + ("" if accurate else " (auvctl is the less accurate here)")))
    return rows, targets, line, True


def current_bytecode() -> str:
    """Make auvctl's bytecode current, as a second start of the command line finds it, and say what was done: where
    PYTHONDONTWRITEBYTECODE is set (as on this project's machines) Python writes none itself, and every start of an
    editable install compiled the package from source (~0.13 s of row 3 here: 0.86 -> 0.74 s, interleaved)."""
    import compileall

    import auvctl

    def is_stale(source: Path) -> bool:
        cached = Path(importlib.util.cache_from_source(str(source)))
        return not cached.exists() or cached.stat().st_mtime < source.stat().st_mtime

    package = Path(auvctl.__file__).parent
    sources = list(package.rglob("*.py"))
    stale = [f for f in sources if is_stale(f)]
    compileall.compile_dir(package, quiet=1)
    flag = " (PYTHONDONTWRITEBYTECODE is set: Python writes none itself)" if sys.flags.dont_write_bytecode else ""
    return f"auvctl's bytecode: {len(stale)} of its {len(sources)} modules compiled now{flag}"


def load_throughput() -> tuple[Callable[..., tuple[float, float]] | None, str]:
    """bench/throughput.py's ``measure(kind, workers, runs, overrides, repeats) -> (runs/s, CPU ms per run)``,
    or why not."""
    try:
        import throughput  # bench/ is on sys.path when this file is run as a script
    except Exception as exc:  # absent, or being written
        return None, f"bench/throughput.py does not import ({type(exc).__name__}: {exc})"
    measure = getattr(throughput, "measure", None)
    if not callable(measure):
        return None, "bench/throughput.py has no measure()"
    return measure, ""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3, help="timed repeats per item (median reported); default 3")
    ap.add_argument("--quick", action="store_true",
                    help=f"for CI, well under a minute: 1 repeat, cheaper references, fewer study runs, no Radau, "
                         f"pure-Python or plain-C rows, the cold-compile row only in what is left of "
                         f"{QUICK_BUDGET_S:.0f} s")
    ap.add_argument("--study-runs", type=int, default=None,
                    help="runs per timed batch/sweep/tune (default: about 4 s of work on all cores, 1 s with "
                         "--quick; 4 to 64)")
    ap.add_argument("--strict", action="store_true", help="exit 1 also when a target is missed")
    args = ap.parse_args()
    quick = args.quick
    repeats = 1 if quick else max(1, args.repeats)
    ncpu = os.cpu_count() or 1
    t_bench = time.perf_counter()
    whole = LoadProbe()

    import numba
    import scipy

    import auvctl
    from auvctl.analysis.metrics import compute_metrics

    say("# auvctl engine benchmark (issue 17's rows): paper Case 2 (scenarios/paper_case2.yaml) against a plain C "
        "RK4, and scenarios/remus_current_noise.yaml")
    say(f"# machine: {platform.machine()} {platform.processor() or ''} os.cpu_count() = {ncpu}; "
        f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    say(f"# python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
        f"scipy {scipy.__version__}, auvctl {auvctl.__version__}")
    say(f"# repeats {repeats} (medians){'; --quick' if quick else ''}")
    probe = LoadProbe()
    time.sleep(1.0)
    busy = probe.others()
    if busy is not None and busy > 0.2:
        say(f"# note: the machine is not idle (other processes use {busy:.2f} cores now): timings, the studies' "
            "most of all, may be inflated")
    rows: list[Row] = []
    targets: list[Target] = []
    c: dict | None = None
    c_plain: dict | None = None

    with tempfile.TemporaryDirectory(prefix="auvctl-bench-") as tmpname:
        tmp = Path(tmpname)

        # ---- C baseline -----------------------------------------------------------------------
        sc_rk4 = load(RK4_5E4)
        say("# C: plain C RK4 baseline")
        exe, cdesc, exe_plain, pdesc = compile_c(tmp)
        inp = tmp / "case2_input.txt"
        c_skip: str | None = None
        if exe is None:
            c_skip = cdesc
        else:
            try:
                loop, x0, segs = write_c_input(sc_rk4, inp)
            except LayoutMismatch as exc:
                c_skip = f"auvctl's layout changed since case2_rk4.c was written ({exc})"
        c_runs = repeats if quick else max(repeats, 3)  # cheap: at least 3 in a full run
        if c_skip or exe is None:
            say(f"#   C baseline skipped: {c_skip}")
        else:
            say(f"#   compiler: {cdesc}")
            say(f"#   segments: {', '.join(f'[{s.t0:g},{s.t1:g}] piece {s.piece}' for s in segs)}")
            walls, integ = [], []
            try:
                run_c(exe, inp)  # untimed: the CPU at full speed first (after the compile and the idle second above
                # it ran up to 1.7x slower here: this VM's clock ramps up under load)
                for _ in range(c_runs):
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
            if exe_plain is not None and not quick:
                walls, integ = [], []
                try:
                    for _ in range(c_runs):
                        w, xq, _, _, it = run_c(exe_plain, inp)
                        walls.append(w)
                        integ.append(it)
                    c_plain = {"wall": median(walls), "integ": median(integ), "x": xq, "desc": pdesc}
                    say(f"#   C plain ({pdesc}): process wall {spread(walls)}; integration {spread(integ)}")
                except RuntimeError as exc:
                    say(f"#   C plain build failed to run: {exc}")
        cw = c["wall"] if c else None

        def vs_c(wall: float, digits: int = 2) -> str:
            return vs_run(wall, cw, digits)

        # ---- R: compiled RK4, and the verification of the C program ---------------------------
        say("# R: auvctl compiled RK4, h = 5e-4 s")
        w_first = warm(SCENARIO, RK4_5E4)
        say(f"#   warm-up ({WARM_DURATION:g} s run; numba cache as found): {w_first:.2f} s")
        # each auvctl run right after a C run, so that the per-RHS ratio is taken pair by pair: this VM's speed
        # moves by 10-35 % within minutes, and a C baseline measured once at the start may fall in a slow moment
        c_beside: list[float | None] = []

        def c_before() -> None:
            try:
                c_beside.append(run_c(exe, inp)[4])
            except RuntimeError:
                c_beside.append(None)

        walls, integ, r_rk4 = repeat_simulate(sc_rk4, repeats, "warm",
                                              before=c_before if c is not None and exe is not None else None)
        pairs = [a / b for a, b in zip(integ, c_beside, strict=False) if b is not None]
        if pairs:
            say(f"#   against the C run just before each: {', '.join(f'{p:.3f}' for p in pairs)}")
        rk4 = {"wall": median(walls), "integ": median(integ), "n_rhs": int(r_rk4.stats["n_rhs"]),
               "n_steps": int(r_rk4.stats["n_steps"]), "compiled": r_rk4.stats["compiled"]}
        rk4["ns_rhs"] = rk4["integ"] / rk4["n_rhs"] * 1e9

        verify = None
        if c is not None and exe is not None:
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

        # ---- the converged reference of Case 2 ------------------------------------------------
        # RK4 at h = 5e-4 s is ~1 mm off on pos_err_final (near its stability limit): not a reference.
        refs = [("rosenbrock", TIGHT)] if quick else [("rk4", CASE2_REF_STEP), ("rosenbrock", TIGHT)]
        ref_runs = reference_runs(SCENARIO, refs)
        ref_name, r_ref = next(iter(ref_runs.items()))
        ref_metrics = compute_metrics(r_ref)
        say("#   " + ", ".join(f"{k} {ref_metrics[k]:.6f} m" for k in PAPER_METRICS))
        ref_note = convergence(ref_runs, ref_metrics)
        rk4["err_mm"], rk4["err_name"] = metric_error_mm(r_rk4, ref_metrics)
        if c:
            rows.append(Row("C  plain C RK4 h=5e-4 (baseline)", f"{c['wall']:.3f}",
                            f"rhs {c['n_rhs']}, steps {c['n_steps']}, loop {c['integ']:.3f} s",
                            f"{c['ns_rhs']:.0f} ns/rhs", "1.00x"))
        else:
            rows.append(Row("C  plain C RK4 h=5e-4 (baseline)", "n/a", c_skip or "", "", "n/a"))
        if c_plain is not None and c is not None:
            rows.append(Row("   C RK4, plain -O2 -march=native", f"{c_plain['wall']:.3f}",
                            f"loop {c_plain['integ']:.3f} s (FMA contraction: not bitwise, see below)",
                            f"{c_plain['integ'] / c['n_rhs'] * 1e9:.0f} ns/rhs",
                            f"{fmt_ratio(c_plain['integ'] / c['integ'])}/rhs"))
        # the median of the paired ratios (the same RHS count on both sides); the start's C where none was paired
        per_rhs = (median(pairs) * c["n_rhs"] / rk4["n_rhs"] if pairs else rk4["ns_rhs"] / c["ns_rhs"]) if c else None
        rows.append(Row("R  compiled RK4 h=5e-4" + ("" if rk4["compiled"] else " (NOT compiled)"), f"{rk4['wall']:.3f}",
                        f"rhs {rk4['n_rhs']}, steps {rk4['n_steps']}, integ {rk4['integ']:.3f} s, "
                        f"err {rk4['err_mm']:.4f} mm",
                        f"{rk4['ns_rhs']:.0f} ns/rhs",
                        f"{fmt_ratio(per_rhs)}/rhs, {vs_c(rk4['wall'])}" if c else "n/a"))
        rows.append(Row(f"   warm-up, {WARM_DURATION:g} s run", f"{w_first:.3f}",
                        "first call in this process: numba cache as found (compile or load)"))
        targets.append(Target(f"R compiled RK4 <= {TARGETS['rk4_per_rhs']}x C per RHS evaluation", per_rhs,
                              TARGETS["rk4_per_rhs"], why_na=c_skip or ""))

        # ---- 1, 2: the engine as shipped, and at <= 1 mm --------------------------------------
        sc_default = load()
        method = sc_default.integrator.method
        rtol, atol = sc_default.integrator.rtol, sc_default.integrator.atol
        say(f"# 1. the engine as shipped: {method}, rtol {rtol:g}, atol {atol:g}, log every "
            f"{sc_default.logging.interval:g} s")
        try:
            say(f"#   warm-up ({WARM_DURATION:g} s run): {warm(SCENARIO, []):.2f} s")
        except RuntimeError as exc:  # the timed runs below report it
            say(f"#   warm-up: {exc}")
        adaptive = method in ADAPTIVE
        settings = candidate_tolerances(rtol, atol) if adaptive else [("defaults", rtol, atol)]
        cands: list[dict] = []
        template: SimulationResult | None = None  # a run of Case 2 whose signals the LSODA peer's replace
        local_c = [run_c(exe, inp)[0]] if c is not None and exe is not None else []  # C beside rows 1 and 2
        for label, rt, at in settings:
            ov = [LOG_20HZ] + (overrides_of(rt, at) if adaptive else [])
            try:
                walls, integ, r = repeat_simulate(load(ov), repeats, f"{label} (rtol {rt:g}, atol {at:g})")
            except RuntimeError as exc:
                say(f"#   {label}: {exc}")
                cands.append({"label": label, "rtol": rt, "atol": at, "failed": str(exc)})
                continue
            err, name = metric_error_mm(r, ref_metrics)
            template = template or r
            cands.append({"label": label, "rtol": rt, "atol": at, "wall": median(walls), "integ": median(integ),
                          "n_rhs": int(r.stats["n_rhs"]), "n_steps": int(r.stats["n_steps"]),
                          "n_jac": int(r.stats.get("n_jac", 0)), "err_mm": err, "err_name": name})
            say(f"#     err {err:.4f} mm ({name})")
        differenced: dict = {}  # row 1 again on the differenced Jacobian: what the Jacobian by hand saves
        if method == "rosenbrock":
            ov = [LOG_20HZ, *overrides_of(rtol, atol), "integrator.jacobian=finite_difference"]
            try:
                walls, integ, r = repeat_simulate(load(ov), repeats, "defaults, Jacobian differenced")
                err, name = metric_error_mm(r, ref_metrics)
                differenced = {"wall": median(walls), "integ": median(integ), "n_rhs": int(r.stats["n_rhs"]),
                               "n_steps": int(r.stats["n_steps"]), "err_mm": err}
            except RuntimeError as exc:
                say(f"#   defaults, Jacobian differenced: {exc}")
        if local_c:
            local_c.append(run_c(exe, inp)[0])
            say(f"#   C RK4 just before and after rows 1 and 2: {local_c[0]:.3f} s, {local_c[1]:.3f} s (their mean is "
                "these rows' baseline)")
        c_local = sum(local_c) / len(local_c) if local_c else cw

        def vs_local(wall: float) -> str:
            return vs_run(wall, c_local, 3)

        default = cands[0]
        if "failed" in default:
            rows.append(Row("1  engine, default tolerances", "failed", default["failed"]))
        else:
            rows.append(Row(f"1  engine, default tolerances ({method} rtol {rtol:g} atol {atol:g})",
                            f"{default['wall']:.3f}",
                            f"rhs {default['n_rhs']}, steps {default['n_steps']}, jac {default['n_jac']}, "
                            f"err {default['err_mm']:.4f} mm", "", vs_local(default["wall"])))
        if differenced:
            rows.append(Row("   the same, Jacobian differenced (integrator.jacobian=finite_difference)",
                            f"{differenced['wall']:.3f}",
                            f"rhs {differenced['n_rhs']}, steps {differenced['n_steps']}, "
                            f"err {differenced['err_mm']:.4f} mm", "", vs_local(differenced["wall"])))
        meets = [x for x in cands if "failed" not in x and x["err_mm"] <= TARGETS["accuracy_mm"]]
        best = min(meets, key=lambda x: x["wall"]) if meets else None
        rows.append(Row(f"2  engine at <= {TARGETS['accuracy_mm']:g} mm, 20 Hz log"
                        + (f": {best['label']}" if best else ": no setting"),
                        f"{best['wall']:.3f}" if best else "n/a",
                        f"rtol {best['rtol']:g}, atol {best['atol']:g}, err {best['err_mm']:.4f} mm" if best
                        else f"none of {len(cands)} settings within {TARGETS['accuracy_mm']:g} mm",
                        "", vs_local(best["wall"]) if best else "n/a"))
        for x in cands:
            rows.append(Row(f"     {x['label']}: rtol {x['rtol']:g} atol {x['atol']:g}",
                            "failed" if "failed" in x else f"{x['wall']:.3f}",
                            x["failed"][:60] if "failed" in x else
                            f"rhs {x['n_rhs']}, steps {x['n_steps']}, jac {x['n_jac']}, err {x['err_mm']:.4f} mm"
                            + ("" if x["err_mm"] <= TARGETS["accuracy_mm"] else " (over 1 mm)"),
                            "", "" if "failed" in x else vs_local(x["wall"])))
        r1 = default["wall"] / c_local if ("failed" not in default and c_local) else None
        targets.append(Target(f"1 engine at its defaults (the accuracy rule met), 20 Hz log, <= "
                              f"{TARGETS['engine_default']}x the C RK4 run", r1, TARGETS["engine_default"],
                              why_na=c_skip or "the run failed", moonshot=TARGETS["engine_default_moonshot"],
                              note="" if "failed" in default else f"{default['err_mm']:.4f} mm"))
        r2 = best["wall"] / c_local if (best and c_local) else None
        targets.append(Target(f"2 engine at <= {TARGETS['accuracy_mm']:g} mm on every paper metric, 20 Hz log, "
                              f"<= {TARGETS['engine_1mm']}x the C RK4 run", r2, TARGETS["engine_1mm"],
                              why_na=c_skip or "no setting within 1 mm", moonshot=TARGETS["engine_1mm_moonshot"],
                              note=f"{best['label']}: rtol {best['rtol']:g}, atol {best['atol']:g}, "
                                   f"{best['err_mm']:.4f} mm" if best else ""))

        # ---- P: the LSODA peer at every setting of row 2 (issue 27) ------------------------------
        say("# P. the LSODA peer (bench/peer_lsoda.py: Case 2 as a numba cfunc, numbalsoda's lsoda), at row 2's "
            "settings")
        peer_rows, peer_targets, peer_line, peer_ok = lsoda_peer(load([LOG_20HZ]), cands, template, ref_metrics,
                                                                 repeats, vs_c)
        rows += peer_rows
        targets += peer_targets

        # ---- s: the sampled path's implicit update (issue 27 item 5) ------------------------------
        say(f"# s. sampled-data control at {1 / SAMPLED_PERIOD:g} Hz, {SAMPLED_DURATION:g} s: backward_euler's "
            "implicit update (damped Newton) against zoh's explicit one, per controller sample")
        per_sample: dict[str, tuple[float, SimulationResult]] = {}
        for disc in ("backward_euler", "zoh"):
            ov = [f"sampling.period={SAMPLED_PERIOD:g}", f"sampling.discretisation={disc}",
                  f"duration={SAMPLED_DURATION:g}", LOG_20HZ]
            try:
                warm(SCENARIO, ov)
                _, integ, r = repeat_simulate(load(ov), repeats, disc)
            except RuntimeError as exc:
                say(f"#   {disc}: {exc}")
                continue
            per_sample[disc] = (median(integ) / round(SAMPLED_DURATION / SAMPLED_PERIOD), r)
        if "backward_euler" in per_sample:
            be, r_be = per_sample["backward_euler"]
            smp = r_be.stats["sampling"]
            extra = f" (zoh: {per_sample['zoh'][0] * 1e6:.0f} us)" if "zoh" in per_sample else ""
            rows.append(Row(f"s  sampled {1 / SAMPLED_PERIOD:g} Hz, backward_euler implicit update",
                            f"{be * round(SAMPLED_DURATION / SAMPLED_PERIOD):.3f}",
                            f"{smp['implicit_steps']} solves, {smp['newton_iterations_mean']:.1f} Newton it. each, "
                            f"{smp['line_search_steps']} line searches",
                            f"{be * 1e6:.0f} us/sample{extra}, its plant steps included"))
        else:
            rows.append(Row("s  sampled, backward_euler implicit update", "failed", "see above"))

        # ---- info rows (full run only) --------------------------------------------------------
        if quick:
            rows.append(Row("i1 pure-Python RK4, 2 s window", "n/a", "skipped with --quick"))
            rows.append(Row("i2 scipy Radau, default rtol/atol", "n/a", "skipped with --quick"))
        else:
            say("# i1. auvctl pure-Python RK4 (integrator.compiled=false), duration = 2 s")
            walls, integ, r_py = repeat_simulate(load(RK4_5E4 + ["integrator.compiled=false", "duration=2"]),
                                                 repeats, "run")
            n_rhs, n_steps = int(r_py.stats["n_rhs"]), int(r_py.stats["n_steps"])
            rows.append(Row("i1 pure-Python RK4, 2 s window", f"{median(walls):.3f}",
                            f"rhs {n_rhs}, steps {n_steps}, integ {median(integ):.3f} s",
                            f"{median(integ) / n_steps * 1e6:.0f} us/step",
                            f"{fmt_ratio(median(integ) / n_rhs * 1e9 / c['ns_rhs'], 0)}/rhs" if c else "n/a"))
            say("# i2. scipy Radau (integrator.method=radau), default rtol/atol")
            walls, integ, r_rad = repeat_simulate(load(["integrator.method=radau"]), repeats, "run")
            err, _ = metric_error_mm(r_rad, ref_metrics)
            rows.append(Row("i2 scipy Radau, default rtol/atol", f"{median(walls):.3f}",
                            f"rhs {int(r_rad.stats['n_rhs'])}, steps {int(r_rad.stats['n_steps'])}, "
                            f"err {err:.4f} mm", "", vs_c(median(walls))))

        # ---- 3. end to end --------------------------------------------------------------------
        say(f"# 3. end to end: auvctl run scenarios/paper_case2.yaml ({method})")
        say(f"#   {current_bytecode()}")
        exe_auvctl = Path(sys.executable).parent / "auvctl"
        cli = [str(exe_auvctl)] if exe_auvctl.exists() else [sys.executable, "-m", "auvctl"]

        def cli_run(extra: list[str], env: dict | None = None, timeout: float | None = None) -> tuple[float, str]:
            """(wall [s], stderr) of the command line; RuntimeError if it fails."""
            start = time.perf_counter()
            p = subprocess.run(cli + extra, capture_output=True, text=True, cwd=str(ROOT), env=env, timeout=timeout)
            wall = time.perf_counter() - start
            if p.returncode != 0:
                raise RuntimeError(f"{' '.join(cli + extra)} exited {p.returncode}: {p.stderr.strip()[-400:]}")
            return wall, p.stderr

        run_cmd = ["run", str(SCENARIO), "--out", str(tmp / "x.h5"), "--force"]
        e2e: dict = {}
        c_row3 = cw
        try:
            if not quick:
                cli_run(run_cmd)  # warm the caches (files, numba; --quick: warm from this process's runs)
            around = [run_c(exe, inp)[0]] if c is not None and exe is not None else []  # C beside it
            runs = [cli_run(run_cmd)[0] for _ in range(repeats)]
            if around:
                around.append(run_c(exe, inp)[0])
                c_row3 = sum(around) / len(around)
                say(f"#   C RK4 just before and after these runs: {around[0]:.3f} s, {around[1]:.3f} s (their mean is "
                    "this row's baseline)")
            cli_run(["--help"])
            helps = [cli_run(["--help"])[0] for _ in range(repeats if quick else max(repeats, 3))]
            e2e = {"run": median(runs), "help": median(helps)}
            say(f"#   run: {spread(runs)}; --help: {spread(helps)}")
            rows.append(Row(f"3  auvctl run ({method}), end to end", f"{e2e['run']:.3f}",
                            "subprocess, warm caches, writes HDF5 + metrics JSON", "",
                            vs_run(e2e["run"], c_row3, 2)))
            rows.append(Row("   auvctl --help", f"{e2e['help']:.3f}", "subprocess: the start-up floor"))
        except RuntimeError as exc:
            say(f"#   end to end failed: {exc}")
            rows.append(Row("3  auvctl run, end to end", "failed", str(exc)[:80]))
        targets.append(Target(f"3 auvctl run end to end <= {TARGETS['e2e_run']}x the C RK4 run",
                              e2e["run"] / c_row3 if (e2e and c_row3) else None, TARGETS["e2e_run"],
                              why_na=c_skip or "the command failed", moonshot=TARGETS["e2e_run_moonshot"]))

        # ---- 4. study throughput (bench/throughput.py) ----------------------------------------
        per_run = default.get("wall") or rk4["wall"]
        n_study = args.study_runs or int(min(32 if quick else 64, max(4, round(
            (QUICK_STUDY_S if quick else STUDY_S) * ncpu / per_run))))
        measure, tp_why = load_throughput()
        kinds = (("batch", "simulate_many; no logs: auvctl batch writes none"),
                 ("sweep", "run_sweep; an HDF5 log per run, manifest"),
                 ("tune", "run_tune, random; history.jsonl, no logs"))
        say(f"# 4. study throughput at the default tolerances (20 Hz log), bench/throughput.py: {n_study} runs per "
            f"study, after an untimed one; 1 worker and {ncpu}" + (" (1 worker: batch only, --quick)" if quick else ""))
        for kind, what in kinds:
            rates: dict[int, float] = {}
            cpu_ms: dict[int, float] = {}
            note = ""
            if measure is None:
                note = tp_why
            else:
                for workers in sorted({1, ncpu}):
                    if quick and workers == 1 and kind != "batch" and ncpu > 1:
                        continue
                    try:
                        lp = LoadProbe()
                        rates[workers], cpu_ms[workers] = measure(kind, workers, n_study, [], 1)
                        others = lp.others()
                        say(f"#   {kind}, {workers} worker(s): {rates[workers]:.2f} runs/s, "
                            f"{cpu_ms[workers]:.0f} ms CPU per run"
                            + ("" if others is None else f"; other processes meanwhile: {others:.2f} cores"))
                    except Exception as exc:  # a study that fails is reported, not fatal
                        note = f"failed: {type(exc).__name__}: {str(exc)[:120]}"
                        say(f"#   {kind}, {workers} worker(s): {note}")
            top = rates.get(ncpu)
            speedup = top / rates[1] if (top and 1 in rates and ncpu > 1) else None
            for workers, rate in rates.items():
                rows.append(Row(f"4{'abc'[[k for k, _ in kinds].index(kind)]} {kind}, {workers} worker"
                                f"{'s' if workers > 1 else ''}", f"{n_study / rate:.3f}",
                                f"{n_study} runs, {rate:.2f} runs/s ({what})", f"{cpu_ms[workers]:.0f} ms CPU/run",
                                vs_c(1 / rate)))
            if not rates:
                rows.append(Row(f"4{'abc'[[k for k, _ in kinds].index(kind)]} {kind}", "n/a", note[:90]))
            targets.append(Target(f"4 {kind} >= {TARGETS['runs_per_s']:g} runs/s on {ncpu} workers", top,
                                  TARGETS["runs_per_s"], higher=True, unit=" runs/s", why_na=note,
                                  moonshot=TARGETS["runs_per_s_moonshot"],
                                  note="" if ncpu == 2 else f"this machine has {ncpu} CPUs, not 2"))
            targets.append(Target(f"4 {kind} on {ncpu} workers >= {TARGETS['speedup']}x 1 worker", speedup,
                                  TARGETS["speedup"], higher=True, unit="x",
                                  why_na=note or ("1 worker not timed with --quick" if quick else
                                                  "one CPU" if ncpu == 1 else "")))

        # ---- 6. the noisy REMUS scenario ------------------------------------------------------
        say("# 6. scenarios/remus_current_noise.yaml, as shipped")
        remus: dict = {}
        remus_rows: list[Row] = []  # printed after row 5, which runs last
        remus_targets: list[Target] = []
        try:
            say(f"#   warm-up ({WARM_DURATION:g} s run): {warm(REMUS, []):.2f} s")
            walls, integ, r_remus = repeat_simulate(load([], REMUS), repeats, "warm")
            remus = {"wall": median(walls), "n_rhs": int(r_remus.stats["n_rhs"]),
                     "n_steps": int(r_remus.stats["n_steps"]), "method": r_remus.stats["method"]}
        except RuntimeError as exc:
            say(f"#   failed: {exc}")
        stored = stored_reference(REMUS.stem)
        if stored is not None:
            remus_ref_name, remus_ref, remus_bound = stored
            remus_note = ""
            say(f"# reference {REMUS.name}: {remus_ref_name}")
        else:
            remus_refs = [("rosenbrock", REMUS_QUICK_TIGHT)] if quick else [("rosenbrock", TIGHT),
                                                                             ("rosenbrock", REMUS_QUICK_TIGHT)]
            remus_runs = reference_runs(REMUS, remus_refs)
            remus_ref_name, r_remus_ref = next(iter(remus_runs.items()))
            remus_ref = compute_metrics(r_remus_ref)
            remus_bound = {k: TARGETS["accuracy_mm"] * 1e-3 for k in PAPER_METRICS}
            remus_note = convergence(remus_runs, remus_ref)
        if remus:
            got = compute_metrics(r_remus)
            share = {k: abs(got[k] - remus_ref[k]) / remus_bound[k] for k in PAPER_METRICS}
            off = max(share, key=share.__getitem__)
            remus.update(share=share[off], worst=off, err_mm=abs(got[off] - remus_ref[off]) * 1e3,
                         bound_mm=remus_bound[off] * 1e3)
            say(f"#   {off} off by {remus['err_mm']:.4f} mm, bound {remus['bound_mm']:.4g} mm, against "
                f"{remus_ref_name}")
            remus_rows.append(Row(f"6  remus_current_noise ({remus['method']}), warm run", f"{remus['wall']:.3f}",
                                  f"steps {remus['n_steps']}, rhs {remus['n_rhs']}, {off} off by "
                                  f"{remus['err_mm']:.4g} mm (bound {remus['bound_mm']:.4g} mm)", "",
                                  vs_c(remus["wall"])))
        else:
            remus_rows.append(Row("6  remus_current_noise, warm run", "failed"))
        remus_targets.append(Target(f"6 remus_current_noise warm run <= {TARGETS['remus_s']:g} s", remus.get("wall"),
                                    TARGETS["remus_s"], unit=" s", why_na="the run failed",
                                    moonshot=TARGETS["remus_s_moonshot"]))
        remus_targets.append(Target("6 remus_current_noise at the same accuracy: every paper metric's error over its "
                                    f"bound <= 1 (against {remus_ref_name})", remus.get("share"), 1.0, unit="",
                                    why_na="the run failed",
                                    note=f"{remus['worst']}: {remus['err_mm']:.4g} mm, bound {remus['bound_mm']:.4g} mm"
                                    if remus else ""))

        # ---- 5. first run of a new controller/plant pair (last: with --quick, only if it fits) -
        say("# 5. first run, empty numba cache: auvctl run scenarios/paper_case2.yaml in a new process, "
            "NUMBA_CACHE_DIR a new temporary folder")
        left = QUICK_BUDGET_S - QUICK_RESERVE_S - (time.perf_counter() - t_bench)
        cold: dict = {}
        cold_why = ""
        if quick and left < QUICK_COLD_MIN_S:
            cold_why = (f"--quick: {time.perf_counter() - t_bench:.0f} s spent, it does not fit the "
                        f"{QUICK_BUDGET_S:.0f} s budget")
        else:
            env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / "numba-cache-cold"))
            try:
                wall, err_text = cli_run(["run", str(SCENARIO), "--out", str(tmp / "cold.h5"), "--force"], env,
                                         timeout=left if quick else None)
                cold = {"process": wall, "compile": compile_seconds(err_text)}
            except subprocess.TimeoutExpired:
                cold_why = f"--quick: stopped after {left:.0f} s, the rest of the {QUICK_BUDGET_S:.0f} s budget"
            except RuntimeError as exc:
                cold_why = f"failed: {exc}"
        if cold:
            comp = cold["compile"]
            how = "its compile notices" if comp is not None else "no compile notice printed"
            if comp is None and e2e:
                comp = cold["process"] - e2e["run"]
                how = "no compile notice printed: process minus the warm run of row 3"
            say(f"#   process {cold['process']:.2f} s; compile {'n/a' if comp is None else f'{comp:.2f} s'} ({how})")
            rows.append(Row("5  first run, empty numba cache", f"{cold['process']:.3f}",
                            f"process total; compile {'n/a' if comp is None else f'{comp:.2f} s'} ({how})", "",
                            vs_c(cold["process"], 1)))
        else:
            say(f"#   skipped: {cold_why}")
            rows.append(Row("5  first run, empty numba cache", "n/a", cold_why))
        targets.append(Target(f"5 first run of a new controller/plant pair (empty cache, new process) <= "
                              f"{TARGETS['first_run_s']:g} s", cold.get("process"), TARGETS["first_run_s"],
                              unit=" s", why_na=cold_why, moonshot=TARGETS["first_run_s_moonshot"]))
        # 5b: a second pair in the same cache: the integrator loops are cached, only its closed loop compiles
        second: dict = {}
        second_why = cold_why or ("--quick: not measured" if quick else "")
        if cold and not quick:
            say("# 5b. a new pair once the kernels are cached: the same, --set controller.name=smc, same cache")
            try:
                wall, err_text = cli_run(["run", str(SCENARIO), "--out", str(tmp / "second.h5"), "--force",
                                          "--set", "controller.name=smc"], env)
                second = {"process": wall, "compile": compile_seconds(err_text)}
                comp = second["compile"]
                say(f"#   process {wall:.2f} s; compile {'n/a' if comp is None else f'{comp:.2f} s'}")
                rows.append(Row("5b new pair, kernels cached (smc)", f"{wall:.3f}",
                                f"process total; compile {'n/a' if comp is None else f'{comp:.2f} s'}", "",
                                vs_c(wall, 1)))
            except RuntimeError as exc:
                second_why = f"failed: {exc}"
        if not second:
            rows.append(Row("5b new pair, kernels cached (smc)", "n/a", second_why))
        targets.append(Target(f"5b first run of a new controller/plant pair once the integrator loops are cached <= "
                              f"{TARGETS['first_run_s']:g} s", second.get("process"), TARGETS["first_run_s"],
                              unit=" s", why_na=second_why))
        rows += remus_rows
        targets += remus_targets

        # ---- the C baseline again: did the machine's speed hold through the run? -------------------
        drift: float | None = None
        if c is not None and exe is not None:
            try:
                again = median([run_c(exe, inp)[0] for _ in range(c_runs)])
                drift = again / c["wall"] - 1.0
                say(f"# C RK4 again at the end: {again:.3f} s (at the start {c['wall']:.3f} s): {drift:+.0%}")
            except RuntimeError as exc:
                say(f"# C RK4 again at the end: failed ({exc})")

    # ---- table --------------------------------------------------------------------------------
    say()
    say(f"Results (os.cpu_count() = {ncpu}; wall = median of {repeats}; 'vs C' = auvctl / C; "
        f"C: {cdesc if c else 'skipped'})")
    say(f"err = max |metric - reference| over the {len(PAPER_METRICS)} paper metrics ({', '.join(PAPER_METRICS)}); "
        f"against a converged reference")
    say(f"Case 2's reference: {ref_name}{ref_note}")
    say(f"remus_current_noise's reference: {remus_ref_name}{remus_note}")
    head = Row("item", "wall [s]", "counts", "per eval", "vs C")
    keys = ("item", "wall", "counts", "per", "vs_c")
    widths = {k: max(len(getattr(row, k)) for row in rows + [head]) for k in keys}
    line = "  ".join(f"{getattr(head, k):<{widths[k]}}" for k in keys)
    say(line)
    say("-" * len(line))
    for row in rows:
        say("  ".join(f"{getattr(row, k):<{widths[k]}}" for k in keys).rstrip())
    say()
    if verify:
        say(f"C verification: final state max rel diff {verify['max_rel']:.3g} ({verify['worst']}, limit "
            f"{VERIFY_RTOL:g}), single-RHS max rel diff {verify['probe_rel']:.3g}, RHS counts "
            f"{'equal' if verify['n_rhs_match'] else 'DIFFER'} -> {'OK' if verify['ok'] else 'MISMATCH'}")
    else:
        say(f"C verification: not done ({c_skip})")
    say(peer_line)
    if c_plain is not None and "max_rel" in c_plain:
        say(f"C plain -O2 -march=native build (fused multiply-adds) vs auvctl: final state max rel diff "
            f"{c_plain['max_rel']:.3g} ({c_plain['worst']}), max abs diff {c_plain['max_abs']:.3g}")

    say()
    say("Targets:")
    for target in targets:
        say(target.line())
    missed = [target for target in targets if target.ok() is False]
    say()
    other = whole.others()
    say(f"benchmark wall time {time.perf_counter() - t_bench:.0f} s; load average at the end "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}"
        + ("" if other is None else f"; other processes used {other:.2f} of the {ncpu} cores on average meanwhile"))
    if other is not None and other > 0.2:
        say("warning: the machine was shared during this run; timings (the studies' most of all) are inflated")
    if drift is not None and abs(drift) > DRIFT:
        say(f"warning: the C baseline took {drift:+.0%} at the end against the start: the machine's speed changed "
            "during this run (a shared host), so every ratio against C and every wall time is off by about as much")
    if (verify is not None and not verify["ok"]) or not peer_ok:
        return 1
    return 1 if (args.strict and missed) else 0


if __name__ == "__main__":
    sys.exit(main())
