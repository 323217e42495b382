"""A controller for the sweep tests' fault injection: the paper's SMC, except that gain ``mode``
makes it raise (1), kill its own process (2) or stall (3). Plain Python (not numba's subset)."""

from __future__ import annotations

import dataclasses
import os
import signal
import time

from pydantic import Field

from auvctl.controllers.smc import SMC, SmcGains, smc_rhs


class FaultyGains(SmcGains):
    mode: float = Field(0.0, ge=0, description="0 normal, 1 raise, 2 SIGKILL its own process, 3 stall")


MODE = len(SmcGains.model_fields)


def faulty_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig):
    mode = kp[MODE]
    if mode == 1.0 and t > 0.5:
        raise RuntimeError("injected fault")
    if mode == 2.0 and t > 0.5:
        os.kill(os.getpid(), signal.SIGKILL)
    if mode == 3.0 and t > 0.5:
        time.sleep(0.05)
    smc_rhs(t, xp, ref, vp, ap, gp, kp, xc, cmd, dxc, sig)


SPEC = dataclasses.replace(SMC, name="faulty", description="SMC with injected faults (tests)", version="0.1",
                           gains=FaultyGains, rhs=faulty_rhs)  # everything else (signals, shared, ...) as SMC's
