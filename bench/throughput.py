"""Study throughput: runs per second of ``simulate_many`` (batch), ``run_sweep`` (logs written) and
``run_tune`` on copies of the paper's Case 2, with 1 and N local workers, and where one run's time goes.

    .venv/bin/python bench/throughput.py                      # 32 runs, loose tolerances (rtol = atol = 1e-3)
    .venv/bin/python bench/throughput.py --runs 64 --defaults # the scenario's own tolerances
    .venv/bin/python bench/throughput.py --only sweep --workers 2

``runs_per_s(kind, workers, runs, overrides)`` (and ``measure``, which adds the CPU time per run) is
what other benchmarks call (``bench/bench_engine.py``). Each rate is timed after one untimed call of
the same study (numba's cache loaded, the imports warm), so it measures a study's steady state:
forking the workers, the runs, their logs and the driver's records; each call writes into a new folder, made
and removed outside its time (a study does not delete its logs: removing a 64-run sweep's took 44-54 ms,
3 % of its time). Wall times grow with other load
on the machine, CPU times hardly: compare within one run.
"""

from __future__ import annotations

import argparse
import math
import os
import pickle
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASE2 = ROOT / "scenarios" / "paper_case2.yaml"
LOOSE = ["integrator.rtol=1e-3", "integrator.atol=1e-3"]  # pos_err_max within 0.5 mm of the tight reference
SWEPT = "initial_state.x"  # the sweep's random axis and the tune's parameter: every run differs a little
SPREAD = "uniform(-3.0, -1.0)"  # [m] around Case 2's -2 m


def cpu_seconds() -> tuple[float, float]:
    """CPU seconds of this process (the driver) and of its finished (reaped) children (the workers)."""
    t = os.times()
    return t.user + t.system, t.children_user + t.children_system


def timed_once(fn: Callable[[], object]) -> float:
    """Wall seconds of one call of ``fn``."""
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def batch_study(workers: int, runs: int, overrides: list[str]) -> Callable[[Path], None]:
    """``simulate_many`` on ``runs`` copies of Case 2 on ``workers`` local processes: metrics only, no logs
    (``auvctl batch``; the folder it is given is not used)."""
    from auvctl.config.reading import load_scenario
    from auvctl.studies.batch import simulate_many

    scenarios = [load_scenario(CASE2, overrides)] * runs

    def study(folder: Path) -> None:
        records = simulate_many(scenarios, workers=workers)
        assert all(r.ok for r in records), [r.message for r in records if not r.ok]

    return study


def sweep_study(workers: int, runs: int, overrides: list[str]) -> Callable[[Path], None]:
    """``run_sweep`` of Case 2 with ``runs`` samples of a random initial x on ``workers`` local processes,
    into a new folder in the (empty) folder it is given: one HDF5 log per run and the manifest (``auvctl sweep``)."""
    from auvctl.studies.executors import LocalExecutor
    from auvctl.studies.sweep import SweepSpec, run_sweep

    spec = SweepSpec(scenario=str(CASE2), random={SWEPT: SPREAD}, samples=runs, set=overrides)

    def study(folder: Path) -> None:
        out = run_sweep(spec, ROOT, folder / "sweep", LocalExecutor(workers))
        assert len(out.executed) == runs and not out.failed, out.failed

    return study


def tune_study(workers: int, runs: int, overrides: list[str]) -> Callable[[Path], None]:
    """``run_tune`` (``method: random``: ``runs`` sets of Case 2's initial x) on ``workers`` local processes,
    into a new folder in the (empty) folder it is given: the history and best.yaml (``auvctl tune``)."""
    from auvctl.studies.tune import run_tune
    from auvctl.studies.tune_spec import TuneSpec

    spec = TuneSpec(scenarios=[str(CASE2)], controller="neso_backstepping", params={SWEPT: "-3.0:-1.0"},
                    objective="pos_err_rms_after", budget=runs, method="random", set=overrides)

    def study(folder: Path) -> None:
        out = run_tune(spec, ROOT, folder / "tune", workers=workers)
        assert out.simulated == runs, out.simulated

    return study


STUDIES = {"batch": batch_study, "sweep": sweep_study, "tune": tune_study}


def measure(kind: str, workers: int, runs: int = 32, overrides: list[str] | None = None,
            repeats: int = 1) -> tuple[float, float]:
    """(runs/s, CPU ms per run of the driver and its workers together) of the study ``kind`` (batch, sweep
    or tune) of ``runs`` runs of Case 2 (``overrides`` applied) on ``workers`` local processes: the best of
    ``repeats`` timed calls after an untimed one. The CPU time does not grow when other processes share
    the cores; the wall time does."""
    rate, driver, done = measure_split(kind, workers, runs, overrides, repeats)
    return rate, driver + done


def measure_split(kind: str, workers: int, runs: int = 32, overrides: list[str] | None = None,
                  repeats: int = 1) -> tuple[float, float, float]:
    """``measure`` with the CPU ms per run split: (runs/s, the driver's, the workers'). The driver's is
    serial; on N idle cores a study can reach at most min(1000 / driver, N 1000 / (driver + workers)) runs/s."""
    if kind not in STUDIES:
        raise ValueError(f"unknown study '{kind}' ({', '.join(STUDIES)})")
    study = STUDIES[kind](workers, runs, overrides or [])
    best, driver, done = math.inf, math.inf, math.inf
    for timed in [False] + [True] * max(1, repeats):
        # a new folder for each call, made and removed outside its time: deleting a sweep's logs is not the study's
        with tempfile.TemporaryDirectory(prefix="auvctl-throughput-") as tmp:
            d0, w0 = cpu_seconds()
            wall = timed_once(partial(study, Path(tmp)))
            d1, w1 = cpu_seconds()
        if timed and wall < best:
            best, driver, done = wall, d1 - d0, w1 - w0
    return runs / best, 1e3 * driver / runs, 1e3 * done / runs


def runs_per_s(kind: str, workers: int, runs: int = 32, overrides: list[str] | None = None,
               repeats: int = 1) -> float:
    """Runs/s of the study ``kind`` (batch, sweep or tune): ``measure``'s first number."""
    return measure(kind, workers, runs, overrides, repeats)[0]


def phases(overrides: list[str] | None = None, repeats: int = 5) -> dict[str, tuple[float, float]]:
    """(wall, CPU) milliseconds of each step a sweep's run takes, each the best of ``repeats``, done in this
    process: the driver's scenario YAML, the worker's parse of it, simulate, metrics, the log's write,
    a record pickled back (with and without the result's arrays), and the driver's manifest line."""
    from auvctl.analysis.metrics import DEFAULT_TRANSIENT, compute_metrics
    from auvctl.config.reading import load_scenario, parse_scenario
    from auvctl.io.jsonl import append_line
    from auvctl.io.log import write_log
    from auvctl.result import RunRecord
    from auvctl.simulation import simulate

    sc = load_scenario(CASE2, overrides or [])
    text = sc.to_yaml()
    result = simulate(sc)  # numba's cache loaded before anything is timed
    metrics = compute_metrics(result, transient=DEFAULT_TRANSIENT)
    with_arrays = RunRecord.from_result(result, metrics, run_id="r", keep_result=True)
    record = RunRecord.from_result(result, metrics, run_id="r")
    out: dict[str, tuple[float, float]] = {}
    with tempfile.TemporaryDirectory(prefix="auvctl-throughput-") as tmp:
        steps: dict[str, Callable[[], object]] = {
            "scenario to YAML (driver)": sc.to_yaml,
            "parse scenario YAML": lambda: parse_scenario(text, "<run>", base_dir=CASE2.parent),
            "simulate": lambda: simulate(sc),
            "metrics": lambda: compute_metrics(result, transient=DEFAULT_TRANSIENT),
            "write HDF5 log": lambda: write_log(result, Path(tmp) / "run.h5", metrics, DEFAULT_TRANSIENT,
                                                overwrite=True, compression=sc.logging.compression),
            "pickle record + result": lambda: pickle.loads(pickle.dumps(with_arrays)),
            "pickle record": lambda: pickle.loads(pickle.dumps(record)),
            "manifest line (fsync)": lambda: append_line(Path(tmp) / "manifest.jsonl", record.to_row()),
        }
        for name, step in steps.items():
            wall, cpu = math.inf, math.inf
            for _ in range(repeats):
                c0 = time.process_time()
                wall = min(wall, timed_once(step))
                cpu = min(cpu, time.process_time() - c0)
            out[name] = (1e3 * wall, 1e3 * cpu)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=32, help="runs per timed study (default 32)")
    ap.add_argument("--workers", type=int, nargs="+", default=None,
                    help="worker counts (default: 1 and os.cpu_count())")
    ap.add_argument("--repeats", type=int, default=1, help="timed repeats per rate; the best is kept (default 1)")
    ap.add_argument("--defaults", action="store_true", help="the scenario's own tolerances, not rtol = atol = 1e-3")
    ap.add_argument("--only", nargs="+", choices=sorted(STUDIES), default=list(STUDIES), help="which studies to time")
    ap.add_argument("--no-phases", action="store_true", help="skip the per-run split")
    args = ap.parse_args()
    overrides = [] if args.defaults else LOOSE
    workers = args.workers or sorted({1, os.cpu_count() or 1})
    print(f"# Case 2, {'default tolerances' if args.defaults else 'rtol = atol = 1e-3'}, {args.runs} runs per study, "
          f"os.cpu_count() = {os.cpu_count()}, load average {os.getloadavg()[0]:.2f}")
    if not args.no_phases:
        print("# one run's steps, in this process: wall and CPU [ms]")
        for name, (wall, cpu) in phases(overrides).items():
            print(f"  {name:28s} {wall:8.2f} {cpu:8.2f}")
    print("# runs/s; CPU ms per run: driver + workers; the most N idle cores could give, from the CPU times")
    for kind in args.only:
        rates = {w: measure_split(kind, w, args.runs, overrides, args.repeats) for w in workers}
        for w, (rate, driver, done) in rates.items():
            bound = min(1e3 / driver, w * 1e3 / (driver + done))
            print(f"  {kind:6s} {w:2d} worker(s) {rate:8.2f} runs/s   CPU {driver:6.1f} + {done:6.1f} ms   "
                  f"at most {bound:6.1f} runs/s on {w} idle core(s)")
        if len(rates) > 1:
            print(f"  {kind:6s} speedup {rates[workers[-1]][0] / rates[workers[0]][0]:.2f}x")

if __name__ == "__main__":
    main()
