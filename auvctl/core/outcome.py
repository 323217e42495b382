"""How a run ended: a status and a reason code, each an enum that carries the user's message.

Every layer speaks these (the engine's drivers, ``simulate``, the studies' records, the logs): the
values are the strings written into logs, manifests and histories, so ``Status.SUCCESS ==
"success"`` and a row read back from a file compares equal to its enum member.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import StrEnum


class Status(StrEnum):
    """The outcome of a run: finished, failed (with a ``Reason``), or stopped on request."""

    SUCCESS = "success"
    FAILED = "failed"
    INTERRUPTED = "interrupted"

    @property
    def ok(self) -> bool:
        """True for a run that finished."""
        return self is Status.SUCCESS


class Reason(StrEnum):
    """Why a run did not succeed; ``Reason.X.message`` is what a user reads about it."""

    NONFINITE = "nonfinite"
    DIVERGED = "diverged"
    STEP_SIZE = "step_size"
    STEP_BUDGET = "step_budget"
    TIMEOUT = "timeout"
    SOLVER = "solver"
    SOLVER_NOT_CONVERGED = "solver_not_converged"
    UNSTABLE_SAMPLING = "unstable_sampling"
    INTERRUPTED = "interrupted"
    EXCEPTION = "exception"
    WORKER_CRASHED = "worker_crashed"
    INVALID_SCENARIO = "invalid_scenario"
    LOG_WRITE = "log_write"

    @property
    def message(self) -> str:
        """One line on what happened and what to try."""
        what, remedy = _MESSAGES[self]
        return f"{what}; {remedy}" if remedy else what

    @property
    def remedy(self) -> str:
        """What to try about it ("" where nothing in the scenario helps): the tail of every message of this reason."""
        return _MESSAGES[self][1]


_MESSAGES: dict[Reason, tuple[str, str]] = {  # reason -> (what happened, what to try)
    Reason.NONFINITE: ("the state or a signal became non-finite (the closed loop diverged)",
                       "try a smaller step, tighter tolerances or gentler gains"),
    Reason.DIVERGED: ("a state or the position error went beyond its bound in the scenario's limits section "
                      "(the closed loop diverged; limits.max_position_error, limits.max_speed, limits.max_state)",
                      "try a smaller step, a shorter sampling period or gentler gains"),
    Reason.STEP_SIZE: ("the integrator's step size collapsed; the closed loop is too stiff or discontinuous here", ""),
    Reason.STEP_BUDGET: ("the step budget (integrator.max_steps) ran out",
                         "raise integrator.max_steps or loosen the tolerances"),
    Reason.TIMEOUT: ("the wall-clock budget ran out", "raise --timeout (or --run-timeout)"),
    Reason.SOLVER: ("the solver reported a failure", ""),
    Reason.SOLVER_NOT_CONVERGED: ("an implicit update's solve did not converge (no state was accepted unconverged)",
                                  "try a shorter sampling.period, more sampling.substeps, a larger "
                                  "sampling.newton_iterations or sampling.newton_tolerance, or another "
                                  "discretisation"),
    Reason.UNSTABLE_SAMPLING: ("the controller's internal dynamics are unstable at this sampling period",
                               "shorten sampling.period or raise sampling.substeps"),
    Reason.INTERRUPTED: ("the run was stopped on request (a signal)", ""),
    Reason.EXCEPTION: ("the run raised an exception", ""),
    Reason.WORKER_CRASHED: ("the worker process running it died", ""),
    Reason.INVALID_SCENARIO: ("the scenario is invalid", ""),
    Reason.LOG_WRITE: ("the run's log could not be written (a full disk, a vanished folder, ...)", ""),
}

# How a run's endings combine (``combine``): the higher rank wins; within a rank, the earlier time (on a tie,
# the ending found first). A stop on request beats any failure (the user's word is final); a divergence beats
# every other failure (it came first: a failure found later in the same run follows from it, and the log ends
# where the bound was crossed); a verdict on the whole run (sampling unstable at its linearisation) fails a run
# that would have succeeded, and is kept as a note on one that failed otherwise.
RANK: dict[Reason | None, int] = {
    None: 0,  # success
    Reason.UNSTABLE_SAMPLING: 1,
    **{r: 2 for r in Reason if r not in (Reason.UNSTABLE_SAMPLING, Reason.DIVERGED, Reason.INTERRUPTED)},
    Reason.DIVERGED: 3,
    Reason.INTERRUPTED: 4,
}
NOTED = frozenset({Reason.UNSTABLE_SAMPLING})  # reasons kept as a note where another ending wins


@dataclass(frozen=True)
class Ending:
    """How a run ended, as ``combine`` composes it: status, reason (None: success), the specific detail (what,
    where, when), the time [s] it happened, and notes (the details of every ``NOTED`` ending combined into it)."""

    status: Status = Status.SUCCESS
    reason: Reason | None = None
    detail: str = "completed"
    time: float | None = None
    notes: tuple[str, ...] = ()

    @property
    def message(self) -> str:
        """What the user reads: the detail, the other notes, then the reason's remedy, once."""
        parts = [self.detail, *(note for note in self.notes if note != self.detail)]
        if self.reason is not None and self.reason.remedy:
            parts.append(self.reason.remedy)
        return "; ".join(parts)

    def noted(self, note: str) -> Ending:
        """This ending with ``note`` added (a hint on how it came about)."""
        return replace(self, notes=tuple(sorted({*self.notes, note})))


def failure(reason: Reason, detail: str, t: float) -> Ending:
    """A run failed at time ``t`` [s] for ``reason`` (interrupted, for ``Reason.INTERRUPTED``)."""
    status = Status.INTERRUPTED if reason is Reason.INTERRUPTED else Status.FAILED
    return Ending(status, reason, detail, float(t), (detail,) if reason in NOTED else ())


def _key(e: Ending) -> tuple[int, float]:
    """The order ``combine`` keeps the larger of: rank, then the earlier time."""
    return RANK[e.reason], -(e.time if e.time is not None else math.inf)


def combine(old: Ending, new: Ending) -> Ending:
    """The ending of a run that ended as ``old`` and then was found to have ended as ``new``: the larger by
    ``RANK`` and then the earlier time (on a tie, ``old``), with the notes of both. Associative and
    idempotent, so a run's ending does not depend on how its checks are grouped."""
    win = new if _key(new) > _key(old) else old
    return replace(win, notes=tuple(sorted({*old.notes, *new.notes})))
