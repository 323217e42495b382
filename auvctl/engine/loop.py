"""``ClosedLoop``: a scenario packed for the engine (parameters, buffers, breakpoints, initial
state), with the pure-Python or compiled right-hand side and the recorder of every logged signal."""

from __future__ import annotations

import numpy as np

from auvctl.config.scenario import Scenario
from auvctl.controllers import get_controller
from auvctl.engine import bind as engine
from auvctl.engine import kernels
from auvctl.engine.bind import Bindings, bind
from auvctl.engine.closed_loop import ERROR_SIGNALS, N_PLANT, closed_loop_rhs
from auvctl.engine.drivers import Segment
from auvctl.physics.guidance import GUIDANCE_SIGNALS, GUIDANCE_UNITS
from auvctl.physics.lumped import PLANT_STATES, PLANT_UNITS, TAU1_MAX, TAU2_MAX, VehicleParams, lumped_disturbance
from auvctl.physics.sensors import MEASURED, MEASURED_UNITS
from auvctl.physics.trajectory import REFERENCE_SIGNALS, REFERENCE_UNITS, Trajectory
from auvctl.vehicles import get_vehicle


class ClosedLoop:
    """A scenario packed for the numerical core: parameters, buffers, breakpoints and initial state."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.spec = get_controller(scenario.controller.name)
        self.vehicle = get_vehicle(scenario.plant.vehicle)
        self.bindings = Bindings(self.spec.name, self.spec.rhs, self.vehicle.name, self.vehicle.rhs)
        self.f = bind(closed_loop_rhs, self.bindings, compiled=False)  # the pure-Python closed loop
        self.trajectory = Trajectory(scenario.trajectory)
        self.t_end = scenario.t_end
        self.dist = scenario.disturbances.to_table()
        self.cur = scenario.current.to_table(self.t_end)
        self.noise = scenario.sensors.to_table(self.t_end, scenario.sampling.period)
        params = scenario.vehicle if self.vehicle.params is VehicleParams else scenario.plant.params
        mismatch = scenario.plant.mismatch
        self.vp_plant = self.vehicle.pack(params if mismatch.none else self.vehicle.apply_mismatch(params, mismatch))
        model = scenario.model if scenario.model is not None else self.vehicle.nominal(params)
        self.vp_model = model.to_array()  # the controller's nominal model
        self.ap = scenario.actuator.to_array()
        self.gp = scenario.guidance.to_array()
        self.kp = self.spec.pack(scenario.controller.gains, scenario.controller.options)
        self.n_states = N_PLANT + len(self.spec.states)
        self.state_names = PLANT_STATES + self.spec.states
        self._ref = np.zeros(len(REFERENCE_SIGNALS))
        self._xm = np.zeros(N_PLANT)
        self._cmd = np.zeros(2)
        self._sig = np.zeros(len(self.spec.signals))
        self.n_rhs = 0  # right-hand-side evaluations by the integrators (Jacobian columns included)
        self.nonfinite_rhs_time: float | None = None  # first time the right-hand side was non-finite

    def rhs(self, t: float, X: np.ndarray, k: int) -> np.ndarray:
        """dX/dt as a new array (for the integrators)."""
        self.n_rhs += 1
        dX = np.empty(self.n_states)
        self.f(t, X, k, *self.packed(), dX)
        if self.nonfinite_rhs_time is None and not np.isfinite(dX).all():
            self.nonfinite_rhs_time = t
        return dX

    def use_compiled(self) -> bool:
        """Switch ``rhs`` to the compiled closed loop if the controller compiles; True if it did."""
        x0 = self.initial_state()
        probe = (0.0, x0, 0, *self.packed(), np.empty(self.n_states))
        if engine.run(closed_loop_rhs, self.bindings, probe):
            self.f = bind(closed_loop_rhs, self.bindings, compiled=True)
            return True
        return False

    def packed(self) -> tuple:
        """The arrays the kernels take after the state: parameters, then the work buffers."""
        return (self.trajectory.table, self.dist, self.cur, self.noise, self.vp_plant, self.vp_model, self.ap,
                self.gp, self.kp, self._ref, self._xm, self._cmd, self._sig)

    def breakpoints(self) -> np.ndarray:
        """Times where the right-hand side is discontinuous (joins, disturbance steps) within [0, t_end]."""
        times = set(self.trajectory.breakpoints.tolist())
        times.update(self.scenario.disturbances.breakpoints())
        times.update((0.0, self.t_end))
        return np.array(sorted(t for t in times if 0.0 <= t <= self.t_end))

    def initial_state(self) -> np.ndarray:
        """Plant at the scenario's initial state; controller states from the controller's own rule."""
        xp = np.array(self.scenario.initial_state.to_list(), dtype=np.float64)
        ref = self.trajectory.evaluate(0.0)
        xc = self.spec.initial_state(0.0, xp, ref, self.vp_model, self.ap, self.gp, self.kp)
        return np.concatenate([xp, np.asarray(xc, dtype=np.float64)])

    def segments(self, t_log: np.ndarray) -> list[Segment]:
        """Segments between breakpoints, each with the log samples that fall in it."""
        bps = self.breakpoints()
        segs = []
        for i in range(len(bps) - 1):
            t0, t1 = bps[i], bps[i + 1]
            last = i == len(bps) - 2
            mask = (t_log >= t0 - 1e-12) & ((t_log < t1 - 1e-12) | (last & (t_log <= t1 + 1e-12)))
            piece = self.trajectory.piece_index(0.5 * (t0 + t1))
            segs.append(Segment(float(t0), float(t1), piece, np.flatnonzero(mask)))
        return segs

    def record(self, t_log: np.ndarray, X_log: np.ndarray, compiled: bool = False) -> tuple[dict, dict]:
        """Evaluate every logged signal at the sampled states; returns (signals, units) by group."""
        n = len(t_log)
        spec = self.spec
        ref_log = np.zeros((n, len(REFERENCE_SIGNALS)))
        cmd_log = np.zeros((n, 2))
        sig_log = np.zeros((n, len(spec.signals)))
        gd_log = np.zeros((n, len(GUIDANCE_SIGNALS)))
        d_log = np.zeros((n, 2))
        pieces = np.array([self.trajectory.piece_index(float(t)) for t in t_log], dtype=np.int64)
        dX_log = np.zeros((n, self.n_states))
        xm_log = np.zeros((n, N_PLANT))
        args = (np.ascontiguousarray(t_log), np.ascontiguousarray(X_log), pieces, *self.packed()[:9],
                ref_log, xm_log, cmd_log, sig_log, gd_log, d_log, dX_log)
        if not (compiled and engine.run(kernels.record_run, self.bindings, args)):
            engine.bind(kernels.record_run, self.bindings, compiled=False)(*args)
        if self.noise.shape[0] == 1:  # exact measurements: the controller saw the state
            xm_log[:, :] = X_log[:, :N_PLANT]
        limits = (self.ap[TAU1_MAX], self.ap[TAU2_MAX])
        applied = np.clip(cmd_log, -np.array(limits), np.array(limits))  # sat(), eq. (19)
        signals: dict[str, dict[str, np.ndarray]] = {}
        units: dict[str, dict[str, str]] = {}

        def put(group: str, name: str, data: np.ndarray, unit: str) -> None:
            signals.setdefault(group, {})[name] = np.ascontiguousarray(data)
            units.setdefault(group, {})[name] = unit

        for j, (name, unit) in enumerate(zip(PLANT_STATES, PLANT_UNITS)):
            put("plant", name, X_log[:, j], unit)
        put("inputs", "tau1", cmd_log[:, 0], "N/s")
        put("inputs", "tau2", cmd_log[:, 1], "N m/s")
        put("inputs", "tau1_applied", applied[:, 0], "N/s")
        put("inputs", "tau2_applied", applied[:, 1], "N m/s")
        put("inputs", "sat_tau1", (np.abs(cmd_log[:, 0]) >= limits[0]).astype(np.int8), "1")
        put("inputs", "sat_tau2", (np.abs(cmd_log[:, 1]) >= limits[1]).astype(np.int8), "1")
        for j, (name, unit) in enumerate(zip(REFERENCE_SIGNALS, REFERENCE_UNITS)):
            put("reference", name, ref_log[:, j], unit)
        for j, (name, unit) in enumerate(zip(GUIDANCE_SIGNALS, GUIDANCE_UNITS)):
            put("errors" if name in ERROR_SIGNALS else "guidance", name, gd_log[:, j], unit)
        put("disturbance", "d1", d_log[:, 0], "N")
        put("disturbance", "d2", d_log[:, 1], "N m")
        d1_lumped, d2_lumped = lumped_disturbance(X_log, dX_log, self.vp_model)
        put("disturbance", "d1_lumped", d1_lumped, "N")
        put("disturbance", "d2_lumped", d2_lumped, "N m")
        current = np.column_stack([np.interp(t_log, self.cur[:, 0], self.cur[:, j]) for j in (1, 2)])
        put("environment", "current_x", current[:, 0], "m/s")
        put("environment", "current_y", current[:, 1], "m/s")
        for j, (name, unit) in enumerate(zip(MEASURED, MEASURED_UNITS)):  # what the controller saw
            put("measured", name, xm_log[:, j], unit)
        skip = set(GUIDANCE_SIGNALS) | {"tau1", "tau2"}
        for j, (name, unit) in enumerate(zip(spec.signals, spec.signal_units)):
            if name not in skip:
                put("controller", name, sig_log[:, j], unit)
        for j, (name, unit) in enumerate(zip(spec.states, spec.state_units)):
            put("controller", name, X_log[:, N_PLANT + j], unit)
        return signals, units
