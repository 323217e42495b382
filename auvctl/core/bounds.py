"""Resources bounded before they are spent: counts, products, ranges and process resources, from the
numbers a file declares and this machine's limits (CPUs, open-file limit, available memory), checked at
validation so that a study, a log or a pool of workers that cannot fit is refused with a located message
instead of failing while it allocates (MemoryError, overflow, a fork or open that fails half-way)."""

from __future__ import annotations

import math
import os
import resource

MEMORY_SHARE = 0.5  # the part of the available memory one allocation may claim
FDS_PER_WORKER = 4  # descriptors a local worker costs its driver (its pipe end, its sentinel, and slack)
FDS_RESERVED = 64  # descriptors kept for the driver's own files (logs, the manifest, HDF5, numba's cache)
MAX_WORKERS_PER_CPU = 8  # workers beyond this many per CPU only queue for it


def available_memory() -> int:
    """The memory this process may still allocate [bytes]: the available physical memory (``sysconf``),
    at most the address-space limit (``RLIMIT_AS``); a large number where neither is known."""
    try:
        free = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        free = 1 << 62
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    return min(free, soft) if soft != resource.RLIM_INFINITY else free


def memory_problem(nbytes: float, what: str) -> str | None:
    """Why ``nbytes`` of ``what`` cannot be held (more than ``MEMORY_SHARE`` of ``available_memory``), or None."""
    limit = MEMORY_SHARE * available_memory()
    if nbytes > limit:
        return (f"{what} would take {nbytes / 1e9:.3g} GB, more than this machine can hold "
                f"({limit / 1e9:.3g} GB: half its available memory)")
    return None


def product(counts: list[int]) -> int:
    """The product of ``counts`` (exact, however large: Python integers)."""
    return math.prod(counts)


def finite_width(lo: float, hi: float) -> bool:
    """Whether ``hi - lo`` is a finite number (``uniform(-1e308, 1e308)``: no, it overflows)."""
    return math.isfinite(hi - lo)


def open_file_limit() -> int:
    """The soft limit on this process's open file descriptors (``RLIMIT_NOFILE``)."""
    soft, _ = resource.getrlimit(resource.RLIMIT_NOFILE)
    return soft if soft != resource.RLIM_INFINITY else 1 << 20


def max_workers() -> int:
    """The most local worker processes this driver can hold: its descriptors (``FDS_PER_WORKER`` each
    within ``RLIMIT_NOFILE`` less ``FDS_RESERVED``) and ``MAX_WORKERS_PER_CPU`` per CPU."""
    by_files = max(1, (open_file_limit() - FDS_RESERVED) // FDS_PER_WORKER)
    return max(1, min(by_files, MAX_WORKERS_PER_CPU * (os.cpu_count() or 1)))


def workers_problem(workers: int) -> str | None:
    """Why ``workers`` processes cannot run here, or None."""
    most = max_workers()
    if workers > most:
        return (f"{workers} workers are more than this machine can hold: at most {most} "
                f"({os.cpu_count() or 1} CPUs, open-file limit {open_file_limit()})")
    return None


MAX_RUNS = 1_000_000  # runs of one study at most (its manifest and statistics must fit a report)
RUN_BYTES = 10_000  # what one expanded run holds in its driver before it runs (its resolved scenario and ids)
NORMAL_SPAN = 40.0  # standard deviations a normal draw may reach (numpy's draws stay within ~40)


def runs_problem(factors: list[tuple[int, str]]) -> str | None:
    """Why a study of ``factors`` (count, what) runs cannot be expanded (more than ``MAX_RUNS``, or more
    than the memory holds at ``RUN_BYTES`` each), computed from the counts alone; or None."""
    n = product([count for count, _ in factors])
    said = " x ".join(f"{count} {what}" for count, what in factors)
    if n > MAX_RUNS:
        return f"{said} = {n} runs, more than {MAX_RUNS} in one study"
    return memory_problem(n * RUN_BYTES, f"{said} = {n} runs")


def draw_problem(kind: str, args: list[float]) -> str | None:
    """Why a random draw's range overflows (its width, or its reach of ``NORMAL_SPAN`` deviations, is not
    a finite number), or None."""
    lo, hi = (args[0], args[1]) if kind == "uniform" else (args[0] - NORMAL_SPAN * args[1],
                                                           args[0] + NORMAL_SPAN * args[1])
    if not finite_width(lo, hi):
        return f"its range is wider than a float can hold ({kind}{tuple(args)}); draws would overflow"
    return None
