"""Sweep (or batch, tune) throughput of several source trees, interleaved: before/after ratios on a shared machine.

Usage (from the repository root): ``.venv/bin/python bench/throughput_trees.py TREE [TREE ...] [--rounds 3]
[--kind sweep] [--workers 2] [--runs 32] [--defaults]``, each TREE a folder holding an ``auvctl`` package (this
checkout is ``.``; an older commit: ``git worktree add`` or ``git archive COMMIT auvctl | tar -x -C DIR``).
Each round runs every tree once in a fresh process (``PYTHONPATH=TREE``) that calls ``bench/throughput.py``'s
``measure_split`` (an untimed study, then a timed one), so that other load falls on all trees alike. The
table gives each tree's best runs/s, its median CPU ms per run (driver + workers), both against the
first tree's, and (paired) the median over the rounds of its CPU per run against the first tree's in the
same round.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def child(kind: str, workers: int, runs: int, defaults: bool) -> None:
    """In a tree's process: ``measure_split`` of the study, as JSON on stdout."""
    sys.path.insert(0, str(ROOT / "bench"))
    # an editable install's finder imports the checkout's package whatever PYTHONPATH says: the tree's instead
    sys.meta_path[:] = [f for f in sys.meta_path if not getattr(f, "__module__", "").startswith("__editable__")]
    from throughput import LOOSE, measure_split

    import auvctl

    rate, driver, done = measure_split(kind, workers, runs, [] if defaults else LOOSE)
    print(json.dumps({"package": auvctl.__file__, "rate": rate, "driver": driver, "workers": done}))


def run_tree(tree: Path, args: argparse.Namespace) -> dict:
    """One process on ``tree``: its ``child`` answer."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, __file__, "--child", args.kind, str(args.workers), str(args.runs), str(int(args.defaults))]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    """``--rounds`` interleaved rounds over the trees; print the table."""
    if sys.argv[1:2] == ["--child"]:
        child(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5] == "1")
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trees", nargs="+", type=Path, help="folders holding an auvctl package")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds (default 3)")
    ap.add_argument("--kind", default="sweep", choices=("batch", "sweep", "tune"), help="the study (default sweep)")
    ap.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    ap.add_argument("--runs", type=int, default=32, help="runs per timed study (default 32)")
    ap.add_argument("--defaults", action="store_true", help="the scenario's own tolerances, not rtol = atol = 1e-3")
    args = ap.parse_args()
    trees = [t.resolve() for t in args.trees]
    got: dict[Path, list[dict]] = {tree: [] for tree in trees}
    for i in range(args.rounds):
        for tree in trees:
            answer = run_tree(tree, args)
            if not answer["package"].startswith(str(tree)):
                raise SystemExit(f"{tree}: imported auvctl from {answer['package']}, not from the tree")
            got[tree].append(answer)
        print(f"# round {i + 1}: " + "  ".join(f"{got[t][-1]['rate']:.2f} runs/s "
                                             f"{got[t][-1]['driver'] + got[t][-1]['workers']:.1f} CPU ms/run"
                                             for t in trees), flush=True)

    def best(tree: Path) -> float:
        return max(a["rate"] for a in got[tree])

    def cpu(tree: Path) -> float:
        values = sorted(a["driver"] + a["workers"] for a in got[tree])
        return values[len(values) // 2]

    def paired(tree: Path) -> float:
        """The median over the rounds of this tree's CPU per run against the first tree's in the same round."""
        ratios = sorted((a["driver"] + a["workers"]) / (b["driver"] + b["workers"])
                        for a, b in zip(got[tree], got[trees[0]], strict=True))
        return ratios[len(ratios) // 2]

    print(f"{'tree':40s} {'runs/s':>8s} {'x first':>8s} {'CPU ms/run':>11s} {'x first':>8s} {'paired':>7s}")
    for tree in trees:
        print(f"{str(tree):40s} {best(tree):8.2f} {best(tree) / best(trees[0]):8.2f} {cpu(tree):11.1f} "
              f"{cpu(tree) / cpu(trees[0]):8.2f} {paired(tree):7.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
