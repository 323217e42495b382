"""The closed loop (trajectory -> controller -> actuators and plant, with disturbances) as the
engine's right-hand side over packed arrays (numba's subset).

Its controller and plant are the globals ``CONTROLLER_RHS`` and ``PLANT_RHS``, which
``auvctl.engine.bind.bind`` sets in a copy (compiled or plain Python): the same source is the
compiled engine and its pure-Python reference. The kernels take that copy as an argument
(``ClosedLoopRhs``, ``ControllerEval``, ``PlantArrays``), so that they compile once for every pair.

The kernels pass the scenario's arrays as two named tuples, ``Params`` (read-only parameters) and
``Work`` (buffers the closed loop writes) to ``closed_loop_rhs`` and ``controller_eval``, which unpack
them into ``controller_arrays`` and ``plant_arrays``. The sampled kernel calls ``plant_arrays`` itself
on the plant's fields of ``Params`` (unpacked once a call: an indirect call passes every array of a
tuple, and it calls the plant four times per RK4 step). An input added to the closed loop is one field
here, its use in one of those, and one line in ``auvctl.engine.loop.ClosedLoop``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from auvctl.controllers.base import CMD_ROWS, ControllerJacobian, ControllerRhs
from auvctl.physics.currents import current_eval
from auvctl.physics.disturbances import disturbance_eval, disturbance_jacobian
from auvctl.physics.lumped import PLANT_STATES
from auvctl.physics.sensors import measure
from auvctl.physics.trajectory import trajectory_eval
from auvctl.vehicles.base import JP, PlantJacobian, PlantRhs

N_PLANT = len(PLANT_STATES)
ERROR_SIGNALS = ("xe", "ye", "pos_err")
DISTURBANCE_READS = ("u", "v", "r")  # the plant states disturbance_eval's terms read (the model-uncertainty terms)


class Params(NamedTuple):
    """The closed loop's read-only parameter arrays (numba types it as a tuple of arrays)."""

    table: np.ndarray  # trajectory pieces (auvctl.physics.trajectory)
    dist: np.ndarray  # disturbance terms (auvctl.physics.disturbances)
    cur: np.ndarray  # ocean current over time (auvctl.physics.currents)
    noise: np.ndarray  # sensor noise table; one row: exact measurements (auvctl.physics.sensors)
    vp_plant: np.ndarray  # the plant vehicle's packed parameters
    vp_model: np.ndarray  # the controller's nominal model (eq. 2), packed
    ap: np.ndarray  # actuators (eq. 29)
    gp: np.ndarray  # guidance (Proposition 1)
    kp: np.ndarray  # the controller's gains, then options


class Work(NamedTuple):
    """The closed loop's work buffers: what it writes besides the state derivative."""

    ref: np.ndarray  # the reference at t (REFERENCE_SIGNALS)
    xm: np.ndarray  # the measured plant state
    cmd: np.ndarray  # the commands tau1, tau2
    sig: np.ndarray  # the controller's signals


class JacobianWork(NamedTuple):
    """The buffers of ``closed_loop_jacobian``: the partials of the controller (commands, then its states; over
    every state), of its signals (scratch), of the plant (over ``auvctl.vehicles.base.PLANT_JACOBIAN_COLUMNS``)
    and of the disturbances (over the plant state)."""

    jc: np.ndarray  # (CMD_ROWS + the controller's states, n)
    dsig: np.ndarray  # (the controller's signals, n)
    jp: np.ndarray  # (N_PLANT, N_PLANT + 4)
    dd: np.ndarray  # (2, N_PLANT)


# What the kernels take as the closed loop (``auvctl.engine.bind`` passes a bound copy of these functions):
ClosedLoopRhs = Callable[[float, np.ndarray, int, Params, Work, np.ndarray], tuple[float, float]]  # closed_loop_rhs
ControllerEval = Callable[[float, np.ndarray, int, Params, Work, np.ndarray], None]  # controller_eval
ClosedLoopJacobian = Callable[[float, np.ndarray, int, Params, Work, np.ndarray, JacobianWork], None]
PlantArrays = Callable[  # plant_arrays
    [float, np.ndarray, float, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    tuple[float, float],
]


def unbound(*args: object) -> None:
    """What ``CONTROLLER_RHS`` and ``PLANT_RHS`` are until ``auvctl.engine.bind.bind`` sets them in a copy."""
    raise RuntimeError("call a copy of the closed loop bound by auvctl.engine.bind.bind")


def differenced(
    t: float, X: np.ndarray, k: int, params: Params, work: Work, J: np.ndarray, jw: JacobianWork,
) -> None:
    """What a kernel takes as the closed loop's Jacobian where the controller or the vehicle gives none: never
    called (the kernel differences the closed loop instead), compiled once for every such pair."""
    raise RuntimeError("this pair gives no Jacobian: the integrator differences the closed loop")


CONTROLLER_RHS: ControllerRhs = unbound  # the controller's right-hand side, set per controller by bind
PLANT_RHS: PlantRhs = unbound  # the plant vehicle's right-hand side, set per vehicle by bind
CONTROLLER_JAC: ControllerJacobian = unbound  # the controller's Jacobian, set by bind where both sides give one
PLANT_JAC: PlantJacobian = unbound  # the plant vehicle's Jacobian, likewise


def closed_loop_rhs(t: float, X: np.ndarray, k: int, params: Params, work: Work, dX: np.ndarray) -> tuple[float, float]:
    """Write dX/dt of the full state X = (plant, controller) on trajectory piece k; return (d1, d2).

    The controller is ``CONTROLLER_RHS`` (on the nominal model ``params.vp_model``, seeing the
    measured state) and the plant ``PLANT_RHS`` (on its own parameters ``params.vp_plant``): call a
    copy bound by ``auvctl.engine.bind.bind``.
    """
    table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp = params
    ref, xm, cmd, sig = work
    controller_arrays(t, X, k, table, noise, vp_model, ap, gp, kp, ref, xm, cmd, sig, dX)
    return plant_arrays(t, X[:N_PLANT], cmd[0], cmd[1], dist, cur, vp_plant, vp_model, ap, dX[:N_PLANT])


def controller_eval(t: float, X: np.ndarray, k: int, params: Params, work: Work, dX: np.ndarray) -> None:
    """The controller at (t, X) on piece k, seeing the measured plant state (written into ``work.xm``):
    commands into ``work.cmd``, its state derivatives into dX[N_PLANT:] (``controller_arrays``)."""
    controller_arrays(t, X, k, params.table, params.noise, params.vp_model, params.ap, params.gp, params.kp,
                      work.ref, work.xm, work.cmd, work.sig, dX)


def controller_arrays(
    t: float, X: np.ndarray, k: int, table: np.ndarray, noise: np.ndarray, vp_model: np.ndarray, ap: np.ndarray,
    gp: np.ndarray, kp: np.ndarray, ref: np.ndarray, xm: np.ndarray, cmd: np.ndarray, sig: np.ndarray,
    dX: np.ndarray,
) -> None:
    """``controller_eval`` on the arrays it reads and writes. A one-row noise table means exact
    measurements (``SensorSpec.to_table``): the controller then reads the state itself.

    (The tuples are unpacked before the call, not inside: numba passes every array of a tuple on the
    stack at each call, and the closed loop is called millions of times a run.)"""
    trajectory_eval(t, table, k, ref)
    if noise.shape[0] > 1:
        measure(t, X[:N_PLANT], noise, xm)
        CONTROLLER_RHS(t, xm, ref, vp_model, ap, gp, kp, X[N_PLANT:], cmd, dX[N_PLANT:], sig)
    else:
        CONTROLLER_RHS(t, X[:N_PLANT], ref, vp_model, ap, gp, kp, X[N_PLANT:], cmd, dX[N_PLANT:], sig)


def plant_arrays(
    t: float, xp: np.ndarray, tau1: float, tau2: float, dist: np.ndarray, cur: np.ndarray,
    vp_plant: np.ndarray, vp_model: np.ndarray, ap: np.ndarray, dxp: np.ndarray,
) -> tuple[float, float]:
    """d/dt of the plant state for commands tau1, tau2 into dxp, returning (d1, d2): disturbances
    (model-uncertainty terms on the nominal model), the plant vehicle, and the current drifting the
    position (u, v are through the water)."""
    d1, d2 = disturbance_eval(t, xp, dist, vp_model)
    PLANT_RHS(xp, tau1, tau2, d1, d2, vp_plant, ap, dxp)
    vx, vy = current_eval(t, cur)
    dxp[0] += vx
    dxp[1] += vy
    return d1, d2


def closed_loop_jacobian(
    t: float, X: np.ndarray, k: int, params: Params, work: Work, J: np.ndarray, jw: JacobianWork,
) -> None:
    """J = d(closed_loop_rhs)/dX at (t, X) on piece k, by the chain rule through the commands and the
    disturbances from the controller's and the vehicle's Jacobians (``CONTROLLER_JAC``, ``PLANT_JAC``) and the
    disturbances' (``disturbance_jacobian``); the sensor noise and the current are functions of time. Call it
    right after ``closed_loop_rhs`` at (t, X, k): it reads the values that left in ``work`` (the reference, the
    measurement, the commands and the controller's signals), so that the closed loop is neither evaluated nor
    compiled a second time here."""
    table, dist, cur, noise, vp_plant, vp_model, ap, gp, kp = params
    ref, xm, cmd, sig = work
    jc, dsig, jp, dd = jw
    d1, d2 = disturbance_eval(t, X[:N_PLANT], dist, vp_model)
    for a in (jc, dsig, jp, dd):
        zero_matrix(a)
    xp = xm if noise.shape[0] > 1 else X[:N_PLANT]  # what the controller saw: its partials are the same over X
    CONTROLLER_JAC(t, xp, ref, vp_model, ap, gp, kp, X[N_PLANT:], sig, jc, dsig)
    disturbance_jacobian(t, X[:N_PLANT], dist, vp_model, dd)
    PLANT_JAC(X[:N_PLANT], cmd[0], cmd[1], d1, d2, vp_plant, ap, jp)
    n = X.shape[0]
    for i in range(N_PLANT):
        a1, a2, b1, b2 = jp[i, JP.tau1], jp[i, JP.tau2], jp[i, JP.d1], jp[i, JP.d2]
        for j in range(n):
            J[i, j] = a1 * jc[0, j] + a2 * jc[1, j]
        for j in range(N_PLANT):
            J[i, j] += jp[i, j] + b1 * dd[0, j] + b2 * dd[1, j]
    for i in range(n - N_PLANT):
        for j in range(n):
            J[N_PLANT + i, j] = jc[CMD_ROWS + i, j]


def zero_matrix(a: np.ndarray) -> None:
    """a[:, :] = 0, element by element (a slice assignment compiles its broadcasting, for nothing here)."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            a[i, j] = 0.0
