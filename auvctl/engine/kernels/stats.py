"""The statistics array the kernels fill and the drivers read (float64, length ``N_STATS``).

Status (``OK``, ``NONFINITE`` state, ``STEP_COLLAPSE``, ``NONFINITE_RHS``: the step size collapsed on
a non-finite right-hand side), accepted and rejected steps, right-hand-side evaluations, Jacobians,
failure time, the number of log samples stored, and where a chunked run stands.
"""

from __future__ import annotations

OK, NONFINITE, STEP_COLLAPSE, NONFINITE_RHS = 0, 1, 2, 3
STATUS, N_STEPS, N_REJECTED, N_RHS, N_JAC, FAIL_T, STORED = 0, 1, 2, 3, 4, 5, 6
SEG, SEG_STEPS, T_NOW, H_NOW, P_NEXT, DONE = 7, 8, 9, 10, 11, 12  # where a chunked run stands
N_STATS = 13
