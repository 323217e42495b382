"""The recorder: every logged signal at the sampled states, by the closed loop itself."""

from __future__ import annotations

import numpy as np

from auvctl.engine.closed_loop import N_PLANT, ClosedLoopRhs, Params, Work
from auvctl.physics.guidance import guidance_eval


def record_run(
    rhs: ClosedLoopRhs, t_log: np.ndarray, X_log: np.ndarray, pieces: np.ndarray, params: Params, ref_log: np.ndarray,
    xm_log: np.ndarray, cmd_log: np.ndarray, sig_log: np.ndarray, gd_log: np.ndarray, d_log: np.ndarray,
    dX_log: np.ndarray, guidance: bool,
) -> None:
    """Every logged signal at each sample: reference, commands, controller signals, guidance (``guidance``:
    evaluated on the true state; else left to the caller, whose controller logged it on that state), disturbances,
    and the plant's state derivative (its first ``dX_log.shape[0]`` rows: for the disturbance the controller's model
    sees).
    ``X_log`` holds a sample per row; the ``*_log`` arrays a signal per row: column i of each is the
    closed loop's work buffer at sample i (``X_log[i]``), so that each signal is one contiguous row.

    The closed loop works in buffers of its own, zeroed before each sample (as a fresh buffer is) and copied
    into column i after it: no view of the logs is made per sample (each costs numba's reference counting)."""
    x = np.empty(X_log.shape[1])
    dx = np.empty(X_log.shape[1])
    work = Work(np.empty(ref_log.shape[0]), np.empty(xm_log.shape[0]), np.empty(cmd_log.shape[0]),
                np.empty(sig_log.shape[0]))
    gd = np.empty(gd_log.shape[0])
    xp = x[:N_PLANT]
    for i in range(t_log.shape[0]):
        row_into(x, X_log, i)
        zero(dx)
        zero(work.ref)
        zero(work.xm)
        zero(work.cmd)
        zero(work.sig)
        zero(gd)
        d1, d2 = rhs(t_log[i], x, pieces[i], params, work, dx)
        d_log[0, i] = d1
        d_log[1, i] = d2
        into_column(dX_log, i, dx)
        into_column(ref_log, i, work.ref)
        into_column(xm_log, i, work.xm)
        into_column(cmd_log, i, work.cmd)
        into_column(sig_log, i, work.sig)
        if guidance:
            guidance_eval(xp, work.ref, params.gp, params.vp_model, gd)
            into_column(gd_log, i, gd)


def row_into(out: np.ndarray, a: np.ndarray, i: int) -> None:
    """out[:] = a[i], element by element (no view of the row)."""
    for j in range(out.shape[0]):
        out[j] = a[i, j]


def into_column(a: np.ndarray, i: int, x: np.ndarray) -> None:
    """a[:, i] = x[:a.shape[0]], element by element (no view of the column)."""
    for j in range(a.shape[0]):
        a[j, i] = x[j]


def zero(x: np.ndarray) -> None:
    """x[:] = 0, element by element."""
    for j in range(x.shape[0]):
        x[j] = 0.0
