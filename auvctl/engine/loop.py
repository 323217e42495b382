"""``ClosedLoop``: a scenario packed for the engine (parameters, buffers, breakpoints, initial
state), with the pure-Python or compiled right-hand side and the recorder of every logged signal."""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

from auvctl.config.scenario import Scenario
from auvctl.controllers import ControllerSpec, get_controller
from auvctl.controllers.base import CMD_ROWS
from auvctl.controllers.check import ControllerCheckError
from auvctl.engine import bind as engine
from auvctl.engine.bind import Bindings, bind
from auvctl.engine.closed_loop import ERROR_SIGNALS, N_PLANT, JacobianWork, Params, Work, closed_loop_rhs
from auvctl.engine.drivers import Segment
from auvctl.engine.kernels.record import record_run
from auvctl.engine.sparsity import jacobian_groups, lu_elimination
from auvctl.physics.guidance import GUIDANCE_SIGNALS, GUIDANCE_UNITS
from auvctl.physics.lumped import PLANT_STATES, PLANT_UNITS, TAU1_MAX, TAU2_MAX, lumped_disturbance
from auvctl.physics.sensors import MEASURED, MEASURED_UNITS
from auvctl.physics.trajectory import REFERENCE_SIGNALS, REFERENCE_UNITS, Trajectory
from auvctl.vehicles import get_vehicle
from auvctl.vehicles.base import PLANT_JACOBIAN_COLUMNS

INPUT_SIGNALS = ("tau1", "tau2", "tau1_applied", "tau2_applied", "sat_tau1", "sat_tau2")
INPUT_UNITS = ("N/s", "N m/s", "N/s", "N m/s", "1", "1")
DISTURBANCE_SIGNALS = ("d1", "d2", "d1_lumped", "d2_lumped")
DISTURBANCE_UNITS = ("N", "N m", "N", "N m")
ENVIRONMENT_SIGNALS = ("current_x", "current_y")
ENVIRONMENT_UNITS = ("m/s", "m/s")
_GUIDANCE_UNIT = dict(zip(GUIDANCE_SIGNALS, GUIDANCE_UNITS, strict=True))
_STEERING = tuple(name for name in GUIDANCE_SIGNALS if name not in ERROR_SIGNALS)  # guidance/: the rest
# Every group the simulator logs itself, by name: (signal names, units). The controller's own
# signals and states follow under controller/.
SIMULATOR_GROUPS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "plant": (PLANT_STATES, PLANT_UNITS),
    "inputs": (INPUT_SIGNALS, INPUT_UNITS),
    "reference": (REFERENCE_SIGNALS, REFERENCE_UNITS),
    "errors": (ERROR_SIGNALS, tuple(_GUIDANCE_UNIT[name] for name in ERROR_SIGNALS)),
    "guidance": (_STEERING, tuple(_GUIDANCE_UNIT[name] for name in _STEERING)),
    "disturbance": (DISTURBANCE_SIGNALS, DISTURBANCE_UNITS),
    "environment": (ENVIRONMENT_SIGNALS, ENVIRONMENT_UNITS),
    "measured": (MEASURED, MEASURED_UNITS),
}


def controller_logged(spec: ControllerSpec) -> list[int]:
    """Positions of the controller's signals logged under controller/: all but its declared ``shared``
    ones. Raises ControllerCheckError for a shared name the simulator does not log, and for an
    undeclared signal or a state named like one of the simulator's (it would be lost or ambiguous)."""
    groups: dict[str, list[str]] = {}
    for group, (names, _) in SIMULATOR_GROUPS.items():
        for name in names:
            groups.setdefault(name, []).append(group)
    unknown = [name for name in spec.shared if name not in groups or name not in spec.signals]
    if unknown:
        raise ControllerCheckError(f"controller '{spec.name}' declares as shared {unknown}, which are not both its "
                                   "signals and signals the simulator logs")
    clash = [f"{name} ({'/'.join(groups[name])})" for name in spec.signals + spec.states
             if name in groups and name not in spec.shared]
    if clash:
        raise ControllerCheckError(f"controller '{spec.name}': signals or states named like the simulator's own: "
                                   f"{', '.join(clash)}; declare such signals in ControllerSpec.shared (logged "
                                   "once, by the simulator) or rename them")
    if "time" in spec.signals + spec.states:  # every group of the log holds the time coordinate (auvctl.io.log)
        raise ControllerCheckError(f"controller '{spec.name}': a signal or state named 'time' would collide with the "
                                   "log's time coordinate; rename it")
    return [j for j, name in enumerate(spec.signals) if name not in spec.shared]


class ClosedLoop:
    """A scenario packed for the numerical core: parameters, buffers, breakpoints and initial state."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.spec = get_controller(scenario.controller.name)
        self.logged_signals = controller_logged(self.spec)
        self.vehicle = get_vehicle(scenario.plant.vehicle)
        self.bindings = Bindings(self.spec.name, self.spec.rhs, self.vehicle.name, self.vehicle.rhs,
                                 self.spec.jacobian, self.vehicle.jacobian)
        self.f = bind(closed_loop_rhs, self.bindings, compiled=False)  # the pure-Python closed loop
        self.trajectory = Trajectory(scenario.trajectory)
        self.t_end = scenario.t_end
        params = scenario.plant_params
        mismatch = scenario.plant.mismatch
        plant = params if mismatch.none else self.vehicle.apply_mismatch(params, mismatch)
        model = scenario.model if scenario.model is not None else self.vehicle.nominal(params)
        gains, options = scenario.controller.gains, scenario.controller.options
        assert gains is not None and options is not None  # ControllerConfig fills both with the spec's defaults
        self.params = Params(  # the arrays the kernels read
            table=self.trajectory.table,
            dist=scenario.disturbances.to_table(),
            cur=scenario.current.to_table(self.t_end),
            noise=scenario.sensors.to_table(self.t_end, scenario.sampling.period),
            vp_plant=plant.to_array(),
            vp_model=model.to_array(),  # the controller's nominal model
            ap=scenario.actuator.to_array(),
            gp=scenario.guidance.to_array(),
            kp=self.spec.pack(gains, options),
        )
        self.work = Work(  # the buffers the closed loop writes
            ref=np.zeros(len(REFERENCE_SIGNALS)), xm=np.zeros(N_PLANT), cmd=np.zeros(2),
            sig=np.zeros(len(self.spec.signals)),
        )
        self.n_states = N_PLANT + len(self.spec.states)
        self.state_names = PLANT_STATES + self.spec.states
        # the Jacobian's declared pattern, columns grouped for differencing (dense where a side declares nothing)
        self.jacobian_groups = jacobian_groups(self.spec.states, self.spec.reads, self.vehicle.reads)
        # and the symbolic LU of the Rosenbrock step's I - h gamma J on it (none where the pattern is dense)
        self.lu_elimination = lu_elimination(self.spec.states, self.spec.reads, self.vehicle.reads)
        n = self.n_states
        self.jacobian_work = JacobianWork(  # the buffers of the Jacobian by hand, where both sides give theirs
            jc=np.zeros((CMD_ROWS + len(self.spec.states), n)),
            dsig=np.zeros((len(self.spec.signals), n)), jp=np.zeros((N_PLANT, len(PLANT_JACOBIAN_COLUMNS))),
            dd=np.zeros((2, N_PLANT)),
        )
        self.n_rhs = 0  # right-hand-side evaluations by the integrators (Jacobian columns included)
        self.nonfinite_rhs_time: float | None = None  # first time the right-hand side was non-finite

    def rhs(self, t: float, X: np.ndarray, k: int) -> np.ndarray:
        """dX/dt as a new array (for the integrators)."""
        self.n_rhs += 1
        dX = np.empty(self.n_states)
        self.f(t, X, k, self.params, self.work, dX)
        if self.nonfinite_rhs_time is None and not np.isfinite(dX).all():
            self.nonfinite_rhs_time = t
        return dX

    def use_compiled(self) -> bool:
        """Switch ``rhs`` to the compiled closed loop if the controller compiles; True if it did."""
        x0 = self.initial_state()
        probe = (0.0, x0, 0, self.params, self.work, np.empty(self.n_states))
        f = engine.compiled_first_call(closed_loop_rhs, self.bindings, probe)
        if f is not None:
            self.f = f
        return f is not None

    def breakpoints(self) -> np.ndarray:
        """Times where the right-hand side is discontinuous (joins, disturbance steps) within [0, t_end]."""
        times = set(self.trajectory.breakpoints.tolist())
        times.update(self.scenario.disturbances.breakpoints())
        times.update((0.0, self.t_end))
        return np.array(sorted(t for t in times if 0.0 <= t <= self.t_end))

    def initial_state(self) -> np.ndarray:
        """Plant at the scenario's initial state; controller states from the controller's own rule."""
        p = self.params
        xp = np.array(self.scenario.initial_state.to_list(), dtype=np.float64)
        ref = self.trajectory.evaluate(0.0)
        xc = self.spec.initial_state(0.0, xp, ref, p.vp_model, p.ap, p.gp, p.kp)
        return np.concatenate([xp, np.asarray(xc, dtype=np.float64)])

    def segments(self, t_log: np.ndarray) -> list[Segment]:
        """Segments between breakpoints, each with the log samples that fall in it."""
        bps = self.breakpoints()
        segs = []
        for i in range(len(bps) - 1):
            t0, t1 = bps[i], bps[i + 1]
            last = i == len(bps) - 2
            # t_log is sorted: the samples in [t0, t1) (the last segment: [t0, t1]), found by bisection
            lo = int(np.searchsorted(t_log, t0 - 1e-12, side="left"))
            hi = int(np.searchsorted(t_log, t1 + 1e-12, side="right") if last
                     else np.searchsorted(t_log, t1 - 1e-12, side="left"))
            piece = self.trajectory.piece_index(0.5 * (t0 + t1))
            segs.append(Segment(float(t0), float(t1), piece, np.arange(lo, max(lo, hi), dtype=np.int64)))
        return segs

    def record_arguments(self, t_log: np.ndarray, X_log: np.ndarray) -> tuple:
        """``record_run``'s arguments for the samples ``t_log``, ``X_log`` (a state per row), its output buffers
        made: a signal per row, each a contiguous row taken without a copy."""
        n = len(t_log)
        p = self.params
        # every column of these is written by record_run: np.empty (np.zeros of MBs costs its own pass)
        ref_log = np.empty((len(REFERENCE_SIGNALS), n))
        cmd_log = np.empty((2, n))
        sig_log = np.empty((len(self.spec.signals), n))
        gd_log = np.empty((len(GUIDANCE_SIGNALS), 0 if self.guidance_logged else n))
        d_log = np.empty((2, n))
        pieces = self.trajectory.piece_indices(t_log)
        dX_log = np.empty((N_PLANT, n))  # the plant's derivatives: all lumped_disturbance reads
        xm_log = np.empty((N_PLANT, n))
        return (np.ascontiguousarray(t_log), np.ascontiguousarray(X_log), pieces, p,
                ref_log, xm_log, cmd_log, sig_log, gd_log, d_log, dX_log, not self.guidance_logged)

    @property
    def guidance_logged(self) -> bool:
        """Does the controller log the guidance first, on the true state (exact measurements)? Then the recorder
        takes it from the controller's signals instead of evaluating it again."""
        return self.spec.signals[:len(GUIDANCE_SIGNALS)] == GUIDANCE_SIGNALS and self.params.noise.shape[0] == 1

    def recorder_call(self) -> tuple[Callable, tuple]:
        """``record_run`` with arguments of the types ``record`` gives it (one sample): what a first run's helper
        process compiles beside the closed loop (``auvctl.engine.bind.start_kernel_compile``)."""
        return record_run, self.record_arguments(np.zeros(1), np.zeros((1, self.n_states)))

    def record(self, t_log: np.ndarray, X_log: np.ndarray, compiled: bool = False,
               states: np.ndarray | None = None) -> tuple[dict, dict]:
        """Evaluate every logged signal at the sampled states; returns (signals, units) by group:
        the simulator's groups (``SIMULATOR_GROUPS``), then the controller's signals and states (rows of
        ``states``: ``X_log`` transposed, a state per contiguous row, made here where not given)."""
        spec = self.spec
        p = self.params
        args = self.record_arguments(t_log, X_log)
        _, _, _, _, ref_log, xm_log, cmd_log, sig_log, gd_log, d_log, dX_log, _ = args
        logged = self.guidance_logged
        if not (compiled and engine.compiled_first_call(record_run, self.bindings, args) is not None):
            engine.bind(record_run, self.bindings, compiled=False)(*args)
        if logged:
            gd_log = sig_log[:len(GUIDANCE_SIGNALS)]
        if states is None:
            states = np.ascontiguousarray(X_log.T)  # a state per row: one copy for all of them
        if p.noise.shape[0] == 1:  # exact measurements: the controller saw the state
            xm_log[:, :] = states[:N_PLANT]
        limits = np.array([[p.ap[TAU1_MAX]], [p.ap[TAU2_MAX]]])
        applied = np.clip(cmd_log, -limits, limits)  # sat(), eq. (19)
        saturated = (np.abs(cmd_log) >= limits).astype(np.int8)
        d1_lumped, d2_lumped = lumped_disturbance(states.T, dX_log.T, p.vp_model)
        current = np.array([np.interp(t_log, p.cur[:, 0], p.cur[:, j]) for j in (1, 2)])
        guidance = dict(zip(GUIDANCE_SIGNALS, gd_log, strict=True))
        columns: dict[str, Iterable[np.ndarray]] = {
            "plant": states[:N_PLANT],
            "inputs": (*cmd_log, *applied, *saturated),
            "reference": ref_log,
            "errors": [guidance[name] for name in ERROR_SIGNALS],
            "guidance": [guidance[name] for name in _STEERING],
            "disturbance": (*d_log, d1_lumped, d2_lumped),
            "environment": current,
            "measured": xm_log[:len(MEASURED)],  # what the controller saw
        }
        signals: dict[str, dict[str, np.ndarray]] = {}
        units: dict[str, dict[str, str]] = {}
        for group, (names, group_units) in SIMULATOR_GROUPS.items():
            signals[group] = {name: np.ascontiguousarray(x) for name, x in zip(names, columns[group], strict=True)}
            units[group] = dict(zip(names, group_units, strict=True))
        controller = {spec.signals[j]: (sig_log[j], spec.signal_units[j]) for j in self.logged_signals}
        controller.update({name: (states[N_PLANT + j], unit)
                           for j, (name, unit) in enumerate(zip(spec.states, spec.state_units, strict=True))})
        if controller:  # a controller with neither own signals nor states has no group
            signals["controller"] = {name: np.ascontiguousarray(x) for name, (x, _) in controller.items()}
            units["controller"] = {name: unit for name, (_, unit) in controller.items()}
        return signals, units
