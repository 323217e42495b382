"""The statistics array the kernels fill and the drivers read (float64, length ``N_STATS``).

Status (``OK``, ``NONFINITE`` state, ``STEP_COLLAPSE``, ``NONFINITE_RHS``: the step size collapsed on
a non-finite right-hand side, ``NOT_CONVERGED``: an implicit update's Newton solve did not converge),
accepted and rejected steps, right-hand-side evaluations, Jacobians, failure time, the number of log
samples stored, where a chunked run stands, and the sampled kernel's implicit solves: the largest
scaled residual accepted, the most Newton iterations one step took, the steps that needed the line
search, the Newton iterations in all, and the residual of a solve that failed; the Rosenbrock kernel's LU
factorisations and what it keeps across calls: its Jacobian's age in accepted steps, the time it was taken at,
the step size of its LU and which LU it is (the sparse one, or the pivoted dense one it fell back to, counted).
"""

from __future__ import annotations

OK, NONFINITE, STEP_COLLAPSE, NONFINITE_RHS, NOT_CONVERGED = 0, 1, 2, 3, 4
STATUS, N_STEPS, N_REJECTED, N_RHS, N_JAC, FAIL_T, STORED = 0, 1, 2, 3, 4, 5, 6
SEG, SEG_STEPS, T_NOW, H_NOW, P_NEXT, DONE = 7, 8, 9, 10, 11, 12  # where a chunked run stands
MAX_RESIDUAL, MAX_ITERATIONS, N_LINE_SEARCH, N_NEWTON, FAIL_RESIDUAL = 13, 14, 15, 16, 17  # implicit solves
N_IMPLICIT = 18  # implicit solves (controller steps under backward_euler)
N_LU, JAC_AGE, H_LU, JAC_T = 19, 20, 21, 22  # the Rosenbrock kernel's kept Jacobian and LU
LU_SPARSE, N_LU_PIVOTED = 23, 24  # whether the kept LU is the sparse one; the LUs that fell back to pivoting
N_STATS = 25
