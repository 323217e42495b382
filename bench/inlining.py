"""Check that LLVM inlines the closed loop's small physics functions into it, as compiled for the RK4 kernel
(the closed loop is compiled per controller and plant, apart from the kernel that takes it as an argument).

The closed loop's speed depends on a few inlining decisions that a small edit can undo without any
test failing: ``trajectory_eval`` into ``controller_arrays`` (lines and arcs only; a Bezier branch in
its body cost 2-3 % per right-hand side at LLVM's default threshold), the disturbances, the current and the
paper's plant into ``plant_arrays``, and the layers that the engine's own threshold
(``auvctl.engine.bind.INLINE_THRESHOLD``) inlines: the guidance into the backstepping law, the law into the
NESO controller, that into ``controller_arrays``, and ``plant_arrays`` into the closed loop. This compiles
the RK4 kernel for Case 2 afresh (a temporary numba cache) with LLVM's inlining remarks on, prints each
decision with its cost and threshold, and exits 1 if one of ``EXPECTED`` is not inlined. Run from the
repository root: ``.venv/bin/python bench/inlining.py`` (about 10 s; in ``.ci/run``).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXPECTED = {  # callee: the caller it must be inlined into
    "trajectory_eval": "controller_arrays",
    "disturbance_eval": "plant_arrays",
    "current_eval": "plant_arrays",
    "plant_rhs": "plant_arrays",
    # the layers the engine's threshold (auvctl.engine.bind.INLINE_THRESHOLD) inlines: ~27 % of an evaluation
    "guidance_eval": "backstepping_law",
    "backstepping_law": "neso_backstepping_rhs",
    "neso_backstepping_rhs": "controller_arrays",
    "plant_arrays": "closed_loop_rhs",
}
REMARK = re.compile(r"remark: .*?'(\S+)' (not inlined|inlined) into '(\S+)'.*?\(cost=(-?\d+|never), threshold=(\d+)\)")


def compile_with_remarks() -> None:
    """In the child process: one short compiled RK4 run of Case 2, LLVM printing its inlining remarks on stderr."""
    import llvmlite.binding as llvm

    llvm.set_option("", "--pass-remarks=inline")
    llvm.set_option("", "--pass-remarks-missed=inline")
    import auvctl

    sc = auvctl.load_scenario(ROOT / "scenarios" / "paper_case2.yaml", ["integrator.method=rk4", "duration=0.1"])
    assert auvctl.simulate(sc).stats["compiled"]


def function_name(mangled: str) -> str | None:
    """The auvctl function a numba-mangled symbol compiles (None for numba's wrappers and helpers)."""
    if mangled.startswith(("_ZN7cpython", "cfunc.")):
        return None
    for name in {*EXPECTED, *EXPECTED.values()}:
        if re.search(rf"\d{name}__", mangled):
            return name
    return None


def main() -> int:
    """Compile in a child process (LLVM writes remarks to the process's stderr), then check ``EXPECTED``."""
    if sys.argv[1:] == ["--child"]:
        compile_with_remarks()
        return 0
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        child = subprocess.run([sys.executable, __file__, "--child"], env=env, capture_output=True, text=True)
    if child.returncode != 0:
        print(child.stderr[-2000:], file=sys.stderr)
        return 1
    decisions: dict[tuple[str, str], set[tuple[bool, str, str]]] = {}
    for callee, verdict, caller, cost, threshold in REMARK.findall(child.stderr):
        name, into = function_name(callee), function_name(caller)
        if name is not None and name in EXPECTED and into == EXPECTED[name]:
            decisions.setdefault((name, into), set()).add((verdict == "inlined", cost, threshold))
    failed = False
    for callee, caller in EXPECTED.items():
        seen = decisions.get((callee, caller), set())
        ok = bool(seen) and all(inlined for inlined, _, _ in seen)
        failed |= not ok
        costs = ", ".join(sorted(f"cost {c} / threshold {t}" for _, c, t in seen)) or "no remark"
        print(f"{'ok ' if ok else 'NOT'} {callee} inlined into {caller}: {costs}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
