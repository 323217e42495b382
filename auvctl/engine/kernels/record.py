"""The recorder: every logged signal at the sampled states, by the closed loop itself."""

from __future__ import annotations

import numpy as np

from auvctl.engine.closed_loop import N_PLANT, ClosedLoopRhs, Params, Work
from auvctl.physics.guidance import guidance_eval


def record_run(
    rhs: ClosedLoopRhs, t_log: np.ndarray, X_log: np.ndarray, pieces: np.ndarray, params: Params, ref_log: np.ndarray,
    xm_log: np.ndarray, cmd_log: np.ndarray, sig_log: np.ndarray, gd_log: np.ndarray, d_log: np.ndarray,
    dX_log: np.ndarray,
) -> None:
    """Every logged signal at each sample: reference, commands, controller signals, guidance,
    disturbances, and the state derivative (for the disturbance the controller's model sees).
    Row i of the ``*_log`` arrays is the closed loop's work buffer at sample i."""
    for i in range(t_log.shape[0]):
        work = Work(ref_log[i], xm_log[i], cmd_log[i], sig_log[i])
        d1, d2 = rhs(t_log[i], X_log[i], pieces[i], params, work, dX_log[i])
        d_log[i, 0] = d1
        d_log[i, 1] = d2
        guidance_eval(X_log[i, :N_PLANT], ref_log[i], params.gp, params.vp_model, gd_log[i])
