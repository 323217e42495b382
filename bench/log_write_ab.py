"""``write_log`` of Case 2 by an older commit's ``auvctl/io/log.py`` and ``auvctl/io/atomic.py`` against this
tree's, alternating in one process, so that the machine's load falls on both alike.

Usage (from the repository root): ``.venv/bin/python bench/log_write_ab.py COMMIT [--writes 150]``. The old
modules are read with ``git show COMMIT:PATH`` and loaded beside the new ones (the old log module writing
through the old atomic one); each writes ``--writes`` logs of one Case 2 result into its own folder, plain
and then gzip, alternating which goes first. Prints the medians of wall and CPU ms per write, their ratios,
and whether the two logs read back the same (``read_log``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def old_module(commit: str, path: str, name: str, replace: tuple[str, str] | None = None) -> types.ModuleType:
    """The module ``path`` as it was at ``commit``, loaded under ``name`` (``replace``: a text swap first)."""
    text = subprocess.run(["git", "show", f"{commit}:{path}"], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout
    if replace is not None:
        text = text.replace(*replace)
    module = types.ModuleType(name)
    module.__file__ = f"{commit}:{path}"
    sys.modules[name] = module
    exec(compile(text, module.__file__, "exec"), module.__dict__)
    return module


def main() -> int:
    """Write the logs, alternating old and new; print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("commit", help="the older commit (e.g. main)")
    ap.add_argument("--writes", type=int, default=150, help="logs written by each, per layout (default 150)")
    args = ap.parse_args()
    import auvctl
    from auvctl.analysis.metrics import compute_metrics
    from auvctl.io import log as new_log

    old_module(args.commit, "auvctl/io/atomic.py", "old_auvctl_atomic")
    old_log = old_module(args.commit, "auvctl/io/log.py", "old_auvctl_log",
                         ("from auvctl.io.atomic import atomic_write", "from old_auvctl_atomic import atomic_write"))
    result = auvctl.simulate(auvctl.load_scenario(ROOT / "scenarios" / "paper_case2.yaml"))
    metrics = compute_metrics(result, transient=20.0)
    writers = {"old": old_log.write_log, "new": new_log.write_log}
    with tempfile.TemporaryDirectory(prefix="auvctl-log-ab-") as tmp:
        for compression in ("none", "gzip"):
            wall: dict[str, list[float]] = {k: [] for k in writers}
            cpu: dict[str, list[float]] = {k: [] for k in writers}
            for i in range(args.writes):
                for k in (("old", "new") if i % 2 else ("new", "old")):
                    folder = Path(tmp) / f"{k}-{compression}"
                    folder.mkdir(exist_ok=True)
                    c0, t0 = time.process_time(), time.perf_counter()
                    writers[k](result, folder / f"r{i:05d}.h5", metrics, 20.0, compression=compression)
                    wall[k].append(time.perf_counter() - t0)
                    cpu[k].append(time.process_time() - c0)
            med = {k: (1e3 * float(np.median(wall[k])), 1e3 * float(np.median(cpu[k]))) for k in writers}
            for k, (w, c) in med.items():
                print(f"{compression:5s} {k}: wall {w:7.2f} ms  CPU {c:7.2f} ms  (medians of {args.writes})")
            a = new_log.read_log(Path(tmp) / f"new-{compression}" / "r00000.h5")
            b = new_log.read_log(Path(tmp) / f"old-{compression}" / "r00000.h5")
            same = (a.names() == b.names() and a.units == b.units and np.array_equal(a.time, b.time)
                    and all(np.array_equal(a[key], b[key]) and a[key].dtype == b[key].dtype for key in b.names()))
            print(f"{compression:5s} new/old: wall {med['new'][0] / med['old'][0]:.2f}  CPU "
                  f"{med['new'][1] / med['old'][1]:.2f}  read back the same: {same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
