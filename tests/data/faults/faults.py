"""Controllers for the study fault-injection tests (tests/studies/test_runs.py): the paper's SMC,
except that ``AT_START`` raises while its initial state is computed at a run's start (before the first sample),
``MID_RUN`` raises at t > 0.5 s and ``SLOW`` sleeps on every call after t = 0.2 s. Plain Python."""

from __future__ import annotations

import dataclasses
import time

from auvctl.controllers.smc import SMC, smc_initial_state, smc_rhs


def initial_state_raises(t, xp, ref, vp, ap, gp, kp):
    """Raises at base.yaml's start (y = 48 m); at the registry's lookup check, whose standard point is Case 1's
    start (y = 98 m), it is the SMC's, so the spec is served and the fault happens in the run."""
    if xp[1] < 90.0:
        raise RuntimeError("injected fault at the start")
    return smc_initial_state(t, xp, ref, vp, ap, gp, kp)


def rhs_raises_mid_run(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    if t > 0.5:
        raise RuntimeError("injected fault mid-run")
    smc_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig)


def rhs_slow(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    if t > 0.2:
        time.sleep(0.05)
    smc_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig)


AT_START = dataclasses.replace(SMC, name="fault_at_start", version="0.1", initial_state=initial_state_raises,
                               description="SMC whose initial state raises (tests)")
MID_RUN = dataclasses.replace(SMC, name="fault_mid_run", version="0.1", rhs=rhs_raises_mid_run,
                              initial_state=smc_initial_state, description="SMC that raises at t > 0.5 s (tests)")
SLOW = dataclasses.replace(SMC, name="slow", version="0.1", rhs=rhs_slow, description="SMC, slowly (tests)")
