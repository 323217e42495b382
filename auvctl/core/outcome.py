"""How a run ended: a status and a reason code, each an enum that carries the user's message.

Every layer speaks these (the engine's drivers, ``simulate``, the studies' records, the logs): the
values are the strings written into logs, manifests and histories, so ``Status.SUCCESS ==
"success"`` and a row read back from a file compares equal to its enum member.
"""

from __future__ import annotations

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
        return _MESSAGES[self]


_MESSAGES = {
    Reason.NONFINITE: "the state or a signal became non-finite (the closed loop diverged); try a smaller step, "
                      "tighter tolerances or gentler gains",
    Reason.DIVERGED: "a state or the position error went beyond its bound in the scenario's limits section "
                     "(the closed loop diverged); try a smaller step, a shorter sampling period or gentler gains, "
                     "or raise the bound (limits.max_position_error, limits.max_speed, limits.max_state)",
    Reason.STEP_SIZE: "the integrator's step size collapsed; the closed loop is too stiff or discontinuous here",
    Reason.STEP_BUDGET: "the step budget (integrator.max_steps) ran out; raise it or loosen the tolerances",
    Reason.TIMEOUT: "the wall-clock budget ran out; raise --timeout (or --run-timeout)",
    Reason.SOLVER: "the solver reported a failure",
    Reason.SOLVER_NOT_CONVERGED: "an implicit update's solve did not converge (no state was accepted unconverged); "
                                 "try a shorter sampling.period, more sampling.substeps, a larger "
                                 "sampling.newton_iterations or sampling.newton_tolerance, or another discretisation",
    Reason.UNSTABLE_SAMPLING: "the controller's internal dynamics are unstable at this sampling period; "
                              "shorten sampling.period or raise sampling.substeps",
    Reason.INTERRUPTED: "the run was stopped on request (a signal)",
    Reason.EXCEPTION: "the run raised an exception",
    Reason.WORKER_CRASHED: "the worker process running it died",
    Reason.INVALID_SCENARIO: "the scenario is invalid",
    Reason.LOG_WRITE: "the run's log could not be written (a full disk, a vanished folder, ...)",
}
