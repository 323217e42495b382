"""Per-right-hand-side time of compiled RK4 on Case 2 (h = 5e-4 s) for several source trees, interleaved.

Usage (from the repository root): ``.venv/bin/python bench/per_rhs.py TREE [TREE ...] [--rounds 5]``,
each TREE a folder holding an ``auvctl`` package (this checkout is ``.``; an older commit is a
``git worktree add``). Each round runs every tree once in a fresh process (``PYTHONPATH=TREE``), so
load from other processes falls on all of them alike; a run is ``--repeats`` simulations after one
that compiles or loads numba's cache, timed in process CPU time over the right-hand-side evaluations.
The table gives each tree's best and median over the rounds, and the best against the first tree's.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "paper_case2.yaml"
OVERRIDES = ["integrator.method=rk4", "integrator.step=5e-4"]


def child(repeats: int) -> None:
    """In a tree's process: the best per-RHS CPU time [ns] of ``repeats`` runs, as JSON on stdout."""
    import auvctl

    sc = auvctl.load_scenario(SCENARIO, OVERRIDES)
    r = auvctl.simulate(sc)  # compiles, or loads numba's cache
    if not r.stats["compiled"]:
        raise SystemExit("the run was not compiled")
    ns = []
    for _ in range(repeats):
        c0 = time.process_time()
        r = auvctl.simulate(sc)
        ns.append((time.process_time() - c0) / r.stats["n_rhs"] * 1e9)
    print(json.dumps({"package": auvctl.__file__, "ns": min(ns)}))


def run_tree(tree: Path, repeats: int) -> tuple[float, str]:
    """One process on ``tree``: (best per-RHS ns, the package it imported)."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, __file__, "--child", str(repeats)], env=env, capture_output=True,
                         text=True, check=True, cwd=ROOT)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    return float(result["ns"]), str(result["package"])


def main() -> int:
    """Warm every tree once, then ``--rounds`` interleaved rounds; print the table."""
    if sys.argv[1:2] == ["--child"]:
        child(int(sys.argv[2]))
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trees", nargs="+", type=Path, help="folders holding an auvctl package")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds (default 5)")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per process, best kept (default 3)")
    args = ap.parse_args()
    trees = [t.resolve() for t in args.trees]
    for tree in trees:
        _, package = run_tree(tree, 1)
        if not package.startswith(str(tree)):
            raise SystemExit(f"{tree}: imported auvctl from {package}, not from the tree")
    times: dict[Path, list[float]] = {tree: [] for tree in trees}
    for i in range(args.rounds):
        for tree in trees:
            times[tree].append(run_tree(tree, args.repeats)[0])
        print(f"# round {i + 1}: " + "  ".join(f"{times[t][-1]:.1f}" for t in trees), flush=True)
    first = min(times[trees[0]])
    print(f"{'tree':40s} {'best ns':>8s} {'median':>8s} {'vs first':>9s}")
    for tree in trees:
        best, med = min(times[tree]), sorted(times[tree])[len(times[tree]) // 2]
        print(f"{str(tree):40s} {best:8.1f} {med:8.1f} {100 * (best / first - 1):+8.2f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
