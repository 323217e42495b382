"""Would a fourth-order Rosenbrock method take fewer steps on Case 2 than the engine's ROS34PW2? A plain numpy
driver of a Rosenbrock method in the stages u = Gamma k (the form of ``auvctl.engine.kernels.rosenbrock``) over
the closed loop's compiled right-hand side, its Jacobian and f_t differenced at every step by the kernel's own
``jacobian`` and ``time_derivative``, the kernel's error norm (RMS over the states, each state's rtol and atol) and
step-size rule (the next step err^(-1/q) 0.9 times this one, within 0.2-5x after an accepted step and 0.2-0.9x
after a rejected one), restarted at every breakpoint; three tableaus:

- ROS34PW2 (Rang & Angermann 2005; 4 stages, order 3): the kernel's own coefficients, the calibration (its steps
  should be the engine's within a few per cent: the engine's Jacobian is by hand);
- ROS4, Hairer & Wanner's L-stable set (4 stages, order 4, 3 evaluations of f a step; not stiffly accurate);
- RODAS4 (Hairer & Wanner; 6 stages, order 4, stiffly accurate).

    .venv/bin/python bench/tableaus.py                   # Case 2 at its shipped tolerances: 30-40 s
    .venv/bin/python bench/tableaus.py --rtol 1e-4 --atol 1e-5
    .venv/bin/python bench/tableaus.py --hold-after-reject  # no growth on the step after a rejected one

It prints each method's accepted and rejected steps (and the error norm at the rejections: median, 10 and 90 %),
its evaluations of f (stages and f_t, Jacobian columns apart), the accepted steps in each 50 s of the run and the
final state's largest difference from ROS34PW2's. ``--hold-after-reject``: a step after a rejected one is not
larger than it (as Hairer & Wanner's codes do), the kernel's rule otherwise.
The fourth-order coefficients are Hairer & Wanner's (Solving ODEs II, Sec. IV.7, as in their codes ROS4 and
RODAS), in the u = Gamma k form (A, C, m, e, alpha, the row sums gamma_i of Gamma).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def lower(n: int, entries: list[float]) -> np.ndarray:
    """A strictly lower-triangular n x n matrix from its entries row by row: (2,1), (3,1), (3,2), ..."""
    out, k = np.zeros((n, n)), 0
    for i in range(1, n):
        for j in range(i):
            out[i, j], k = entries[k], k + 1
    return out


def tableaus() -> dict[str, dict]:
    """The three methods: gamma, A, C, m (the step), e (the error estimate), alpha (stage times), gamma_i (f_t's
    weights), new (whether a stage evaluates f anew; else it reuses the stage before's), q (the estimate's order
    + 1: the step rule's exponent is 1/q)."""
    from auvctl.engine.kernels import rosenbrock as ros

    A, C, M, E, _ = (np.asarray(a) for a in ros.transformed_coefficients())
    a4 = [2.0, 1.867943637803922, 0.2344449711399156, 1.867943637803922, 0.2344449711399156, 0.0]
    c4 = [-7.137615036412310, 2.580708087951457, 0.6515950076447975, -2.137148994382534, -0.3214669691237626,
          -0.6949742501781779]
    a6 = [1.544, 0.9466785280815826, 0.2557011698983284, 3.314825187068521, 2.896124015972201, 0.9986419139977817,
          1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950]
    a6 += a6[6:10] + [1.0]
    c6 = [-5.668800000000000, -2.430093356833875, -0.2063599157091915, -0.1073529058151375, -9.594562251023355,
          -20.47028614809616, 7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160,
          8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136, -6.058818238834054]
    return {
        "ROS34PW2": dict(gamma=ros.GAMMA, A=A, C=C, m=M, e=E, alpha=[0.0, ros.C2, ros.C3, 1.0],
                         g=[ros.GAMMA, ros.GS2, ros.GS3, 0.0], new=[True] * 4, q=3),
        "ROS4 (L-stable)": dict(gamma=0.57282, A=lower(4, a4), C=lower(4, c4),
                                m=np.array([2.255570073418735, 0.2870493262186792, 0.4353179431840180,
                                            1.093502252409163]),
                                e=np.array([-0.2815431932141155, -0.07276199124938920, -0.1082196201495311,
                                            -1.093502252409163]),
                                alpha=[0.0, 1.14564, 0.6552168638155900, 0.6552168638155900],
                                g=[0.57282, -1.769193891319233, 0.7592633437920482, -0.1049021087100450],
                                new=[True, True, True, False], q=4),
        "RODAS4": dict(gamma=0.25, A=lower(6, a6), C=lower(6, c6), m=np.array(a6[6:10] + [1.0, 1.0]),
                       e=np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0]), alpha=[0.0, 0.386, 0.21, 0.63, 1.0, 1.0],
                       g=[0.25, -0.1043, 0.1035, -0.03620000000000023, 0.0, 0.0], new=[True] * 6, q=4),
    }


def integrate(method: dict, loop, rtol: np.ndarray, atol: np.ndarray, hold_after_reject: bool = False) -> dict:
    """``method`` over the closed loop ``loop`` (``auvctl.engine.loop.ClosedLoop``) from its initial state to its
    end, restarted at every breakpoint: the error norms of the rejected steps, f's evaluations, the final state,
    the accepted steps' end times. A step size that collapses (below 1e-12 of t, as the kernel's STEP_COLLAPSE)
    raises RuntimeError rather than retrying for ever."""
    from auvctl.engine.kernels.rosenbrock import jacobian, time_derivative

    n, gamma, s = loop.n_states, method["gamma"], len(method["m"])
    J, ft, scratch = np.empty((n, n)), np.empty(n), np.empty(n)
    x = loop.initial_state().copy()
    bps = loop.breakpoints()
    h, evaluations, ends, rejected = 1e-3, 0, [], []
    for t0, t1 in zip(bps[:-1], bps[1:], strict=True):
        piece, t = loop.trajectory.piece_index(0.5 * (t0 + t1)), t0
        while t < t1 - 1e-12 * max(1.0, abs(t1)):
            h = min(h, t1 - t)
            f0 = loop.rhs(t, x, piece)
            jacobian(loop.f, t, x, f0, piece, J, scratch, loop.params, loop.work)  # the kernel's differences
            time_derivative(loop.f, t, x, f0, piece, ft, scratch, loop.params, loop.work)
            evaluations += 2
            retried = False
            while True:
                W = np.eye(n) - h * gamma * J
                u: list[np.ndarray] = []
                fy = f0
                for i in range(s):  # (I - h gamma J) u_i = h gamma f(.) + gamma sum_j c_ij u_j + h^2 gamma gamma_i f_t
                    if i > 0 and method["new"][i]:
                        y = x + sum(method["A"][i, j] * u[j] for j in range(i))
                        fy = loop.rhs(t + method["alpha"][i] * h, y, piece)
                        evaluations += 1
                    b = h * gamma * fy + h * h * gamma * method["g"][i] * ft
                    b = b + gamma * sum((method["C"][i, j] * u[j] for j in range(i)), np.zeros(n))
                    u.append(np.linalg.solve(W, b))
                xn = x + sum(method["m"][i] * u[i] for i in range(s))
                e = sum(method["e"][i] * u[i] for i in range(s))
                err = math.sqrt(np.mean((e / (atol + rtol * np.maximum(abs(x), abs(xn)))) ** 2))
                factor = 0.9 * max(err, 1e-10) ** (-1.0 / method["q"]) if math.isfinite(err) else 0.25
                if err <= 1.0:
                    break
                rejected.append(err)
                retried = True
                h *= max(0.2, min(factor, 0.9))
                if h < 1e-12 * max(1.0, abs(t)):  # the kernel's STEP_COLLAPSE: a failure, never an endless retry
                    raise RuntimeError(f"step size collapsed at t = {t:g} s (last error norm {err:g})")
            x, t = xn, t + h
            ends.append(t)
            h *= min(1.0 if retried and hold_after_reject else 5.0, max(0.2, factor))
    return {"rejected": np.array(rejected), "evaluations": evaluations, "x": x, "ends": np.array(ends)}


def main() -> None:
    from auvctl.config.reading import load_scenario
    from auvctl.engine.integrators import integrator_for
    from auvctl.engine.loop import ClosedLoop

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "paper_case2.yaml"))
    ap.add_argument("--rtol", type=float, help="every state's rtol (default: the scenario's)")
    ap.add_argument("--atol", type=float, help="every state's atol (default: the scenario's)")
    ap.add_argument("--hold-after-reject", action="store_true", help="no growth on the step after a rejected one")
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    loop = ClosedLoop(sc)
    loop.use_compiled()
    rtol, atol = integrator_for(sc).controls(loop.n_states)[:2]
    if args.rtol is not None:
        rtol[:] = args.rtol
    if args.atol is not None:
        atol[:] = args.atol
    windows = np.arange(0.0, sc.t_end + 50.0, 50.0)
    print(f"# {sc.name}: rtol {rtol.min():g}-{rtol.max():g}, atol {atol.min():g}-{atol.max():g}; accepted steps in "
          f"each 50 s from 0 to {sc.t_end:g} s")
    first = None
    for name, method in tableaus().items():
        out = integrate(method, loop, rtol, atol, args.hold_after_reject)
        first = out["x"] if first is None else first
        per_window = np.histogram(out["ends"], bins=windows)[0]
        errs = np.quantile(out["rejected"], [0.5, 0.1, 0.9]) if len(out["rejected"]) else np.full(3, np.nan)
        print(f"{name:16s} steps {len(out['ends']):6d}, rejected {len(out['rejected']):5d} (err {errs[0]:.2f}, "
              f"{errs[1]:.2f}-{errs[2]:.2f}), f {out['evaluations']:7d}; final state off ROS34PW2's by "
              f"{np.max(np.abs(out['x'] - first)):.2e}; per 50 s: {' '.join(str(k) for k in per_window)}")


if __name__ == "__main__":
    main()
