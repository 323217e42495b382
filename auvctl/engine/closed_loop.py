"""The closed loop (trajectory -> controller -> actuators and plant, with disturbances) as the
engine's right-hand side over packed arrays (numba's subset).

Its controller and plant are the globals ``CONTROLLER_RHS`` and ``PLANT_RHS``, which
``auvctl.engine.bind.bind`` sets in a copy (compiled or plain Python): the same source is the
compiled engine and its pure-Python reference.
"""

from __future__ import annotations

import numpy as np

from auvctl.controllers.base import ControllerRhs
from auvctl.physics.currents import current_eval
from auvctl.physics.disturbances import disturbance_eval
from auvctl.physics.lumped import PLANT_STATES
from auvctl.physics.sensors import measure
from auvctl.physics.trajectory import trajectory_eval
from auvctl.vehicles.base import PlantRhs

N_PLANT = len(PLANT_STATES)
ERROR_SIGNALS = ("xe", "ye", "pos_err")


CONTROLLER_RHS: ControllerRhs | None = None  # set per controller by auvctl.engine.bind.bind
PLANT_RHS: PlantRhs | None = None  # set per plant vehicle by auvctl.engine.bind.bind


def closed_loop_rhs(
    t: float, X: np.ndarray, k: int, table: np.ndarray, dist: np.ndarray, cur: np.ndarray, noise: np.ndarray,
    vp_plant: np.ndarray, vp_model: np.ndarray, ap: np.ndarray, gp: np.ndarray, kp: np.ndarray,
    ref: np.ndarray, xm: np.ndarray, cmd: np.ndarray, sig: np.ndarray, dX: np.ndarray,
) -> tuple[float, float]:
    """Write dX/dt of the full state X = (plant, controller) on trajectory piece k; return (d1, d2).

    The controller is ``CONTROLLER_RHS`` (on the nominal model ``vp_model``, seeing the measured
    state) and the plant ``PLANT_RHS`` (on its own parameters ``vp_plant``): call a copy bound by
    ``auvctl.engine.bind.bind``.
    """
    controller_eval(t, X, k, table, noise, vp_model, ap, gp, kp, ref, xm, cmd, sig, dX)
    return plant_loop_rhs(t, X[:N_PLANT], cmd[0], cmd[1], dist, cur, vp_plant, vp_model, ap, dX[:N_PLANT])


def controller_eval(
    t: float, X: np.ndarray, k: int, table: np.ndarray, noise: np.ndarray, vp_model: np.ndarray, ap: np.ndarray,
    gp: np.ndarray, kp: np.ndarray, ref: np.ndarray, xm: np.ndarray, cmd: np.ndarray, sig: np.ndarray,
    dX: np.ndarray,
) -> None:
    """The controller at (t, X) on piece k, seeing the measured plant state (written into ``xm``):
    commands into cmd, its state derivatives into dX[N_PLANT:]. A one-row noise table means exact
    measurements (``SensorSpec.to_table``): the controller then reads the state itself."""
    trajectory_eval(t, table, k, ref)
    if noise.shape[0] > 1:
        measure(t, X[:N_PLANT], noise, xm)
        CONTROLLER_RHS(t, xm, ref, vp_model, ap, gp, kp, X[N_PLANT:], cmd, dX[N_PLANT:], sig)
    else:
        CONTROLLER_RHS(t, X[:N_PLANT], ref, vp_model, ap, gp, kp, X[N_PLANT:], cmd, dX[N_PLANT:], sig)


def plant_loop_rhs(
    t: float, xp: np.ndarray, tau1: float, tau2: float, dist: np.ndarray, cur: np.ndarray,
    vp_plant: np.ndarray, vp_model: np.ndarray, ap: np.ndarray, dxp: np.ndarray,
) -> tuple[float, float]:
    """d/dt of the plant state for commands tau1, tau2: disturbances (model-uncertainty terms on the
    nominal model), the plant vehicle, and the current drifting the position (u, v are through the water)."""
    d1, d2 = disturbance_eval(t, xp, dist, vp_model)
    PLANT_RHS(xp, tau1, tau2, d1, d2, vp_plant, ap, dxp)
    vx, vy = current_eval(t, cur)
    dxp[0] += vx
    dxp[1] += vy
    return d1, d2
