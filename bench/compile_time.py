"""Cold-cache time of a first run (a new controller/plant pair) for several source trees, interleaved.

Usage (from the repository root): ``.venv/bin/python bench/compile_time.py TREE [TREE ...] [--rounds 3]
[--set KEY=VALUE ...]``, each TREE a folder holding an ``auvctl`` package (this checkout is ``.``; an
older commit is a ``git worktree add``). Each round runs every tree once in a fresh process
(``PYTHONPATH=TREE``) with an empty numba cache (``NUMBA_CACHE_DIR`` a new temporary folder): the
process imports auvctl and simulates ``scenarios/paper_case2.yaml`` (with the ``--set`` overrides; with
``--first``, after an untimed process simulated it without them in the same cache: a second pair).
Per run it measures the process's wall and CPU time (the CPU time is the steadier on a busy machine:
numba compiles on one thread), the simulation's wall time, the seconds of each compile notice
(``auvctl.engine.bind.compile_notices``), and where numba spent them by its event API
(``numba.core.event``): type inference, the other compiler passes, and LLVM (``numba:llvm_lock``:
optimisation and machine code), each exclusive of what nests in it. The table gives medians.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "paper_case2.yaml"
COLUMNS = ("process", "cpu", "simulate", "typing", "passes", "llvm")


def child(overrides: list[str]) -> None:
    """In a tree's process: one simulation on the (empty) cache, its timings as JSON on stdout."""
    from numba.core import event

    import auvctl
    from auvctl.engine.bind import CompileEvent, compile_notices

    spent = {"typing": 0.0, "passes": 0.0, "llvm": 0.0}
    stack: list[list] = []  # [what, start, seconds nested in it]

    class Exclusive(event.Listener):
        """Adds each event's seconds, less those of the events nested in it, to its column."""

        def __init__(self, what: str | None) -> None:
            self.what = what

        def on_start(self, ev: event.Event) -> None:
            what = self.what or ("typing" if "type_inference" in ev.data["name"] else "passes")
            stack.append([what, time.perf_counter(), 0.0])

        def on_end(self, ev: event.Event) -> None:
            what, start, nested = stack.pop()
            seconds = time.perf_counter() - start
            if what in spent:
                spent[what] += seconds - nested
            if stack:
                stack[-1][2] += seconds

    for kind, what in (("numba:compile", "compile"), ("numba:run_pass", None), ("numba:llvm_lock", "llvm")):
        event.register(kind, Exclusive(what))
    notices: list[CompileEvent] = []
    scenario = auvctl.load_scenario(SCENARIO, overrides)
    start = time.perf_counter()
    with compile_notices(notices.append):
        result = auvctl.simulate(scenario)
    parts: dict[str, float] = {}
    for notice in notices:
        if notice.seconds is not None:
            parts[notice.part] = parts.get(notice.part, 0.0) + notice.seconds
    print(json.dumps({"package": auvctl.__file__, "compiled": bool(result.stats["compiled"]),
                      "simulate": time.perf_counter() - start, **spent, "parts": parts}))


def run_tree(tree: Path, overrides: list[str], first: bool = False) -> dict:
    """One fresh process on ``tree`` with an empty numba cache: its timings (``child``) and wall time. With
    ``first``, an untimed process runs the scenario without ``overrides`` in that cache before it."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=cache)
        if first:
            subprocess.run([sys.executable, __file__, "--child"], env=env, capture_output=True, check=True, cwd=ROOT)
        start, used = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
        out = subprocess.run([sys.executable, __file__, "--child", *overrides], env=env, capture_output=True,
                             text=True, check=True, cwd=ROOT)
        wall = time.perf_counter() - start
        now = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = now.ru_utime + now.ru_stime - used.ru_utime - used.ru_stime
    result = json.loads(out.stdout.strip().splitlines()[-1])
    if not result["compiled"]:
        raise SystemExit(f"{tree}: the run was not compiled")
    return {"process": wall, "cpu": cpu, **result}


def median(values: list[float]) -> float:
    """The middle value (the upper one of an even count)."""
    return sorted(values)[len(values) // 2]


def main() -> int:
    """``--rounds`` interleaved rounds of one cold process per tree; print the medians."""
    if sys.argv[1:2] == ["--child"]:
        child(sys.argv[2:])
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trees", nargs="+", type=Path, help="folders holding an auvctl package")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds (default 3)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="a scenario override, as auvctl run --set (repeatable)")
    ap.add_argument("--first", action="store_true",
                    help="before each timed run, an untimed one without the --set overrides in the same cache: with "
                    "--set controller.name=smc, the time of a second controller/plant pair after a first")
    args = ap.parse_args()
    trees = [t.resolve() for t in args.trees]
    runs: dict[Path, list[dict]] = {tree: [] for tree in trees}
    for i in range(args.rounds):
        for tree in trees:
            r = run_tree(tree, args.overrides, args.first)
            if not r["package"].startswith(str(tree)):
                raise SystemExit(f"{tree}: imported auvctl from {r['package']}, not from the tree")
            runs[tree].append(r)
            parts = "  ".join(f"{part} {s:.2f}" for part, s in r["parts"].items())
            print(f"# round {i + 1} {tree}: " + "  ".join(f"{c} {r[c]:.2f}" for c in COLUMNS) + f"  [{parts}]",
                  flush=True)
    first = median([r["process"] for r in runs[trees[0]]])
    print(f"{'tree':40s} " + " ".join(f"{c:>9s}" for c in COLUMNS) + f" {'vs first':>9s}   (median s)")
    for tree in trees:
        medians = [median([r[c] for r in runs[tree]]) for c in COLUMNS]
        change = 100 * (medians[0] / first - 1)
        print(f"{str(tree):40s} " + " ".join(f"{m:9.2f}" for m in medians) + f" {change:+8.1f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
