"""The integrators as objects, built once from a scenario's ``integrator`` and ``sampling`` sections
(``integrator_for``): each carries its name, its settings, the kernel it runs (``auvctl.engine.kernels``,
none for scipy's) and its part of the run's statistics (``statistics``, the one schema of a run's
``stats``). ``auvctl.engine.drivers.solve`` runs one; past this module no method string or tuple of
settings travels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from auvctl import __version__
from auvctl.config.scenario import Scenario
from auvctl.engine.bind import Kernel
from auvctl.engine.closed_loop import N_PLANT
from auvctl.engine.kernels.rk4 import rk4_run
from auvctl.engine.kernels.rosenbrock import ros_run
from auvctl.engine.kernels.sampled import DISCRETISATIONS, sampled_run

Discretisation = Literal["euler", "backward_euler", "zoh"]


@dataclass(frozen=True)
class RK4:
    """Classical fixed-step Runge-Kutta (``kernels.rk4``), step ``step`` [s]; a cross-check of the adaptive ones."""

    step: float
    compiled: bool = True
    name: ClassVar[str] = "rk4"

    @property
    def kernel(self) -> Kernel:
        """The kernel this integrator runs."""
        return rk4_run
    per_segment_log: ClassVar[bool] = True  # the kernel takes each segment's range of log samples

    def controls(self, n_states: int) -> tuple:
        """The kernel's control arguments, after the segments."""
        return (self.step,)

    def settings(self) -> dict:
        """This integrator's part of the run's statistics."""
        return {"sampling": None, "rtol": None, "atol": None, "step": self.step}

    def failure_note(self) -> str:
        """A hint on a run that blew up under this integrator."""
        return f"fixed-step RK4 at step {self.step:g} s may be unstable (the paper's observer needs <= 6.5e-4 s)"


@dataclass(frozen=True)
class Rosenbrock:
    """The L-stable Rosenbrock-W method ROS34PW2 (``kernels.rosenbrock``), adaptive to ``rtol`` [-], ``atol``
    [state units] on the plant's states and ``controller_rtol``, ``controller_atol`` on the controller's (None:
    the plant's), steps at most ``max_step`` [s] (None: unbounded); one Jacobian serves ``jacobian_age``
    accepted steps [-] and ``jacobian_interval`` of simulated time [s] at most, and a step size the error
    estimate would grow by less than ``hold_growth`` [-] is held, keeping its LU (the defaults here, 1, inf
    and 1: both new every step, the reference; a scenario's come from its ``integrator`` section). The
    Jacobian (``jacobian``): "auto", by hand where the controller and the vehicle give theirs, else by finite
    differences over the declared pattern; "finite_difference", always differenced (the checked reference)."""

    rtol: float
    atol: float
    max_step: float | None = None
    compiled: bool = True
    controller_rtol: float | None = None
    controller_atol: float | None = None
    jacobian_age: int = 1
    jacobian_interval: float = math.inf
    hold_growth: float = 1.0
    jacobian: Literal["auto", "finite_difference"] = "auto"
    name: ClassVar[str] = "rosenbrock"

    @property
    def kernel(self) -> Kernel:
        """The kernel this integrator runs."""
        return ros_run
    per_segment_log: ClassVar[bool] = True

    def controls(self, n_states: int) -> tuple:
        """The kernel's control arguments, after the segments: per-state tolerances (plant, then controller),
        the largest step, the Jacobian's rule, and the arrays that keep the Jacobian, f_t and the LU with its
        pivots across the run's kernel calls (entries outside the declared pattern stay 0)."""
        rtol, atol = np.full(n_states, self.rtol), np.full(n_states, self.atol)
        rtol[N_PLANT:] = self.rtol if self.controller_rtol is None else self.controller_rtol
        atol[N_PLANT:] = self.atol if self.controller_atol is None else self.controller_atol
        return (rtol, atol, np.inf if self.max_step is None else self.max_step, self.jacobian_age,
                self.jacobian_interval, self.hold_growth, np.zeros((n_states, n_states)), np.zeros(n_states),
                np.zeros((n_states, n_states)), np.zeros(n_states, dtype=np.int64))

    def settings(self) -> dict:
        """This integrator's part of the run's statistics."""
        return {"sampling": None, "rtol": self.rtol, "atol": self.atol, "step": None}

    def failure_note(self) -> str:
        """A hint on a run that blew up under this integrator (none)."""
        return ""


@dataclass(frozen=True)
class Sampled:
    """Sampled-data control (``kernels.sampled``): the controller updated every ``period`` [s] with zero-order
    hold on its commands, its states advanced ``substeps`` times a period by ``discretisation`` (backward_euler:
    Newton to ``newton_tolerance`` [-] in ``newton_iterations`` at most), the plant on RK4 steps <= ``step`` [s]."""

    period: float
    substeps: int
    discretisation: Discretisation
    newton_tolerance: float
    newton_iterations: int
    step: float
    compiled: bool = True
    name: ClassVar[str] = "sampled"

    @property
    def kernel(self) -> Kernel:
        """The kernel this integrator runs."""
        return sampled_run
    per_segment_log: ClassVar[bool] = False

    @property
    def controller_step(self) -> float:
        """The step of the controller's states [s]: period / substeps."""
        return self.period / self.substeps

    def controls(self, n_states: int) -> tuple:
        """The kernel's control arguments, after the segments."""
        return (self.period, self.substeps, DISCRETISATIONS[self.discretisation], self.newton_iterations,
                self.newton_tolerance, self.step)

    def settings(self) -> dict:
        """This integrator's part of the run's statistics (the sampling record is completed by ``statistics``)."""
        return {"sampling": {"period": self.period, "substeps": self.substeps,
                             "newton_iterations": self.newton_iterations, "newton_tolerance": self.newton_tolerance},
                "rtol": None, "atol": None, "step": self.step}

    def failure_note(self) -> str:
        """A hint on a run that blew up under this integrator (none)."""
        return ""


@dataclass(frozen=True)
class ScipyImplicit:
    """scipy's implicit Radau or BDF, stepped in Python (``drivers.integrate_scipy``) on the closed loop
    (compiled when ``compiled``), adaptive to ``rtol`` [-], ``atol`` [state units], steps <= ``max_step`` [s]."""

    method: Literal["radau", "bdf"]
    rtol: float
    atol: float
    max_step: float | None = None
    compiled: bool = True

    @property
    def name(self) -> str:
        """The method's name, as the scenario spells it."""
        return self.method

    def settings(self) -> dict:
        """This integrator's part of the run's statistics."""
        return {"sampling": None, "rtol": self.rtol, "atol": self.atol, "step": None}

    def failure_note(self) -> str:
        """A hint on a run that blew up under this integrator (none)."""
        return ""


KernelIntegrator = RK4 | Rosenbrock | Sampled
Integrator = RK4 | Rosenbrock | Sampled | ScipyImplicit


def integrator_for(scenario: Scenario) -> Integrator:
    """The integrator a scenario asks for: its ``sampling`` section when a period is set, else its
    ``integrator`` section's method."""
    integ, sampling = scenario.integrator, scenario.sampling
    if sampling.period is not None:
        return Sampled(sampling.period, sampling.substeps, sampling.discretisation, sampling.newton_tolerance,
                       sampling.newton_iterations, integ.step, integ.compiled)
    match integ.method:
        case "rk4":
            return RK4(integ.step, integ.compiled)
        case "rosenbrock":
            return Rosenbrock(integ.rtol, integ.atol, integ.max_step, integ.compiled, integ.controller_rtol,
                              integ.controller_atol, integ.jacobian_age,
                              math.inf if integ.jacobian_interval is None else integ.jacobian_interval,
                              integ.hold_growth, integ.jacobian)
        case "radau" | "bdf":
            return ScipyImplicit(integ.method, integ.rtol, integ.atol, integ.max_step, integ.compiled)
    raise ValueError(f"unknown integrator.method {integ.method!r}")


def statistics(integrator: Integrator | None, *, compiled: bool = False, n_steps: int = 0, n_rhs: int = 0,
               n_jac: int = 0, n_lu: int = 0, n_lu_pivoted: int = 0, n_segments: int = 0, integration_time: float = 0.0,
               wall_time: float = 0.0, sampling: dict | None = None) -> dict:
    """A run's ``stats``, the one schema (logs, summaries, records), also of a run that did no work: the
    integrator's name and settings, the work done, wall times [s] and the version; ``sampling`` completes a
    sampled run's record (its stability verdict, its implicit solves)."""
    settings = integrator.settings() if integrator is not None else {"sampling": None, "rtol": None, "atol": None,
                                                                      "step": None}
    if settings["sampling"] is not None:
        settings["sampling"] = {**settings["sampling"], **(sampling or {})}
    return {
        "method": None if integrator is None else integrator.name,
        "sampling": settings["sampling"],
        "compiled": compiled,
        "rtol": settings["rtol"],
        "atol": settings["atol"],
        "step": settings["step"],
        "n_steps": n_steps,
        "n_rhs": n_rhs,
        "n_jac": n_jac,
        "n_lu": n_lu,
        "n_lu_pivoted": n_lu_pivoted,
        "n_segments": n_segments,
        "integration_time": integration_time,
        "wall_time": wall_time,
        "auvctl_version": __version__,
    }

