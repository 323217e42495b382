"""The LSODA peer of bench/bench_engine.py (issue 27): the paper's Case-2 closed loop written by hand as a numba
``cfunc`` and integrated by numbalsoda's LSODA (Adams/BDF switching, its Jacobian reused across steps).

The right-hand side is a translation of ``bench/case2_rk4.c`` (itself a line-by-line translation of auvctl's
``closed_loop_rhs`` with controller ``neso_backstepping`` on the paper's plant): trajectory (line and arc rows),
disturbances, guidance, the backstepping law with its command filters and compensators, NESO1/NESO2, and the
plant with its actuators; no ocean current and no sensor noise (Case 2 has neither). Every number of the
scenario comes from ``auvctl.engine.loop.ClosedLoop`` packed into one float64 array (``pack``); only the packing
order of the vehicle, actuator and guidance arrays and the state order are fixed here, and bench_engine.py checks
them (``check_layout``) before this runs. ``Peer.check`` compares the compiled cfunc with auvctl's own RHS at random
states; ``Peer.integrate`` runs LSODA segment by segment (restarted at each breakpoint, as auvctl's integrators are)
at the log times.

numbalsoda is a benchmark-only dependency (``pip install -e '.[bench]'``; it builds LSODA with gfortran):
``available()`` says why not where it does not import, and the benchmark prints the peer rows as n/a.
"""

from __future__ import annotations

import ctypes
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import carray, cfunc, njit, types

N_PLANT, N_CTRL = 8, 15
N_STATE = N_PLANT + N_CTRL
# the packed array: a header, then the tables and the parameter arrays
LEN, PIECE, N_TRAJ, N_DIST, COUNT = range(5)  # total length, trajectory piece, table rows, RHS evaluations
HEAD = 5
TRAJ_COLS, DIST_COLS = 8, 5
M1, M2, M3, XU, YV, NR, A12, A13, A23 = range(9)  # auvctl/physics/lumped.py: packed vehicle parameters
C1, C2, TAU1_MAX, TAU2_MAX = range(4)  # actuators
KX, KY, U_MIN = range(3)  # guidance
KP_NAMES = ("xi", "wn", "H_M", "H_R", "kr", "k1", "k2", "k3", "k4", "k5", "g", "kth", "k11", "k12", "k21", "k22",
            "beta_dot_in_rs", "implicit_d_term", "neso1_m1_scaling")  # the controller's numbers, in this order
(P_XI, P_WN, P_HM, P_HR, P_KR, P_K1, P_K2, P_K3, P_K4, P_K5, P_G, P_KTH, P_K11, P_K12, P_K21, P_K22,
 P_BETA_DOT_IN_RS, P_IMPLICIT_D_TERM, P_NESO1_M1_SCALING) = range(len(KP_NAMES))
LINE = 0.0
SURGE, CONSTANT, STEP, SINUSOID, MODEL_UNCERTAINTY = 0.0, 0.0, 1.0, 2.0, 3.0
MXSTEP = 100_000  # LSODA's step limit per output interval


def available() -> tuple[Callable[..., Any] | None, str]:
    """numbalsoda's ``lsoda``, or (None, why it cannot be used)."""
    try:
        from numbalsoda import lsoda
    except Exception as exc:  # not installed, or its shared library does not load
        return None, (f"numbalsoda not importable ({type(exc).__name__}: {str(exc)[:80]}); "
                      "pip install -e '.[bench]' (needs gfortran)")
    return lsoda, ""


def pack(loop: Any, kp_index: dict[str, int]) -> np.ndarray:
    """Everything the RHS reads from ``ClosedLoop`` ``loop``, in one array (the header, then the trajectory's
    first 8 columns, the disturbance table, vp_plant, vp_model, ap, gp, and the controller's numbers by name
    (``kp_index``: their positions in kp))."""
    p = loop.params
    table, dist = p.table[:, :TRAJ_COLS], p.dist
    kp = np.array([p.kp[kp_index[name]] for name in KP_NAMES])
    body = np.concatenate([table.ravel(), dist.ravel(), p.vp_plant, p.vp_model, p.ap, p.gp, kp])
    head = np.array([HEAD + body.size, 0.0, table.shape[0], dist.shape[0], 0.0])
    return np.ascontiguousarray(np.concatenate([head, body]), dtype=np.float64)


@njit(cache=True)
def sat(z: float, limit: float) -> float:
    """The actuator's hard limit (eq. 19)."""
    if z > limit:
        return limit
    if z < -limit:
        return -limit
    return z


@njit(cache=True)
def implicit_tau(a: float, m: float, limit: float) -> float:
    """The command with the saturation's deficit solved for (option implicit_d_term), as case2_rk4.c."""
    if abs(a) <= limit:
        return a
    return (a + (m - 1.0) * math.copysign(limit, a)) / m


@njit(cache=True)
def filter_rhs(alpha: float, zeta1: float, zeta2: float, xi: float, wn: float, amp_m: float,
               amp_r: float) -> tuple[float, float]:
    """The command integral filter (eq. 23): (zeta1', zeta2')."""
    two_xi_wn = 2.0 * xi * wn
    rate_cmd = wn * wn / two_xi_wn * (amp_m * math.tanh(alpha / amp_m) - zeta1)
    return zeta2, two_xi_wn * (amp_r * math.tanh(rate_cmd / amp_r) - zeta2)


@njit(cache=True)
def case2_rhs(t: float, X: np.ndarray, p: np.ndarray, dX: np.ndarray) -> None:
    """dX/dt of Case 2's closed loop (23 states: the plant's 8, then neso_backstepping's 15) on the piece
    ``p[PIECE]``, from the packed array ``p`` (``pack``)."""
    k = int(p[PIECE])
    n_traj, n_dist = int(p[N_TRAJ]), int(p[N_DIST])
    o_dist = HEAD + TRAJ_COLS * n_traj
    o_vpp = o_dist + DIST_COLS * n_dist
    o_vp = o_vpp + 9
    o_ap = o_vp + 9
    o_gp = o_ap + 4
    o_kp = o_gp + 3
    # trajectory (auvctl/physics/trajectory.py: line and arc rows)
    r0 = HEAD + TRAJ_COLS * k
    tau = t - p[r0 + 1]
    if p[r0] == LINE:
        vx, vy = p[r0 + 5], p[r0 + 6]
        xt, yt, xt1, yt1, xt2, yt2 = p[r0 + 3] + vx * tau, p[r0 + 4] + vy * tau, vx, vy, 0.0, 0.0
    else:
        radius, w = p[r0 + 5], p[r0 + 7]
        theta = p[r0 + 6] + w * tau
        c, s = math.cos(theta), math.sin(theta)
        xt, yt = p[r0 + 3] + radius * c, p[r0 + 4] + radius * s
        xt1, yt1 = -radius * w * s, radius * w * c
        xt2, yt2 = -radius * w * w * c, -radius * w * w * s
    x, y, psi, u, v, r, T, tau_r = X[0], X[1], X[2], X[3], X[4], X[5], X[6], X[7]
    # guidance on the nominal model (eqs. 3-8)
    kx, ky, u_min = p[o_gp + KX], p[o_gp + KY], p[o_gp + U_MIN]
    xe, ye = x - xt, y - yt
    c, s = math.cos(psi), math.sin(psi)
    xe_dot = u * c - v * s - xt1
    ye_dot = u * s + v * c - yt1
    tx, ty = math.tanh(xe), math.tanh(ye)
    xd_dot = -kx * tx + xt1
    yd_dot = -ky * ty + yt1
    xd_ddot = -kx * (1.0 - tx * tx) * xe_dot + xt2
    yd_ddot = -ky * (1.0 - ty * ty) * ye_dot + yt2
    v_dot_g = p[o_vp + M2] * (-p[o_vp + YV] * v - p[o_vp + A13] * u * r)
    speed2 = xd_dot * xd_dot + yd_dot * yd_dot
    s_u = speed2 - v * v
    if s_u > u_min * u_min:
        u_d = math.sqrt(s_u)
        u_d_dot = (xd_dot * xd_ddot + yd_dot * yd_ddot - v * v_dot_g) / u_d
    else:
        u_d = u_min
        u_d_dot = 0.0
    gamma_d = math.atan2(yd_dot, xd_dot)
    gamma_d_dot = (xd_dot * yd_ddot - yd_dot * xd_ddot) / speed2 if speed2 > 1e-12 else 0.0
    beta = math.atan2(v, u)
    gamma_e = (psi + beta - gamma_d + math.pi) % (2.0 * math.pi) - math.pi
    u_e = u - u_d
    # the backstepping law (auvctl/controllers/neso_backstepping.py), states X[8 + 4 ...]
    kr, k1, k2, k3 = p[o_kp + P_KR], p[o_kp + P_K1], p[o_kp + P_K2], p[o_kp + P_K3]
    k4, k5 = p[o_kp + P_K4], p[o_kp + P_K5]
    xi, wn, amp_m, amp_r = p[o_kp + P_XI], p[o_kp + P_WN], p[o_kp + P_HM], p[o_kp + P_HR]
    m1, m2, m3 = p[o_vp + M1], p[o_vp + M2], p[o_vp + M3]
    c1, c2, tau1_max, tau2_max = p[o_ap + C1], p[o_ap + C2], p[o_ap + TAU1_MAX], p[o_ap + TAU2_MAX]
    q = N_PLANT + 4
    x11h, d1h, x21h, d2h = X[N_PLANT], X[N_PLANT + 1], X[N_PLANT + 2], X[N_PLANT + 3]
    alpha1c, alpha1c_dot, alpha2c, alpha2c_dot = X[q], X[q + 1], X[q + 2], X[q + 3]
    alpha3c, alpha3c_dot = X[q + 4], X[q + 5]
    xi1, xi2, xi3, xi4, xi5 = X[q + 6], X[q + 7], X[q + 8], X[q + 9], X[q + 10]
    f_u = m1 * (-p[o_vp + XU] * u + p[o_vp + A23] * v * r)  # surge loop, eqs. (29)-(38)
    alpha1co = (-k1 * u_e - f_u - m1 * d1h + u_d_dot) / m1
    z1 = T - alpha1c
    v1 = u_e - xi1
    tau1 = c1 * T - k2 * z1 + alpha1c_dot - m1 * v1
    if p[o_kp + P_IMPLICIT_D_TERM] != 0.0:
        tau1 = implicit_tau(tau1, m1, tau1_max)
    D1 = sat(tau1, tau1_max) - tau1
    dX[q + 6] = -k1 * xi1 + m1 * (alpha1c - alpha1co) + m1 * xi2
    dX[q + 7] = -k2 * xi2 + D1
    r_s = -kr * gamma_e + gamma_d_dot  # yaw loop, eqs. (30), (46)-(57)
    if p[o_kp + P_BETA_DOT_IN_RS] != 0.0:
        u_dot = m1 * (-p[o_vp + XU] * u + p[o_vp + A23] * v * r + T + d1h)
        v_dot = m2 * (-p[o_vp + YV] * v - p[o_vp + A13] * u * r)
        sp2 = u * u + v * v
        if sp2 > 1e-12:
            r_s -= (u * v_dot - v * u_dot) / sp2
    v_s = -p[o_vp + A13] * u * r_s / p[o_vp + YV]
    v_c = v - v_s
    r_c = r - r_s
    u_g = u if abs(u) >= u_min else math.copysign(u_min, u)
    g_v = -m2 * p[o_vp + YV]
    g_r = -m2 * p[o_vp + A13] * u_g
    alpha2co = -(k3 + g_v) * v_c / g_r
    z2 = r_c - alpha2c
    v3 = v_c - xi3
    f_r = m3 * (-p[o_vp + NR] * r + p[o_vp + A12] * u * v)
    alpha3co = (-k4 * z2 - f_r - m3 * d2h + alpha2c_dot - g_r * v3) / m3
    z3 = tau_r - alpha3c
    v4 = z2 - xi4
    tau2 = c2 * tau_r - k5 * z3 + alpha3c_dot - m3 * v4
    if p[o_kp + P_IMPLICIT_D_TERM] != 0.0:
        tau2 = implicit_tau(tau2, m3, tau2_max)
    D2 = sat(tau2, tau2_max) - tau2
    dX[q + 8] = -k3 * xi3 + g_r * (alpha2c - alpha2co) + g_r * xi4
    dX[q + 9] = -k4 * xi4 + m3 * (alpha3c - alpha3co) + m3 * xi5
    dX[q + 10] = -k5 * xi5 + D2
    dX[q], dX[q + 1] = filter_rhs(alpha1co, alpha1c, alpha1c_dot, xi, wn, amp_m, amp_r)  # eq. (23)
    dX[q + 2], dX[q + 3] = filter_rhs(alpha2co, alpha2c, alpha2c_dot, xi, wn, amp_m, amp_r)
    dX[q + 4], dX[q + 5] = filter_rhs(alpha3co, alpha3c, alpha3c_dot, xi, wn, amp_m, amp_r)
    # NESO1 / NESO2 (eqs. 12-13)
    g, kth = p[o_kp + P_G], p[o_kp + P_KTH]
    f_u_plus_T = m1 * (-p[o_vp + XU] * u + p[o_vp + A23] * v * r + T)
    x11t = x11h - u_e
    gain = m1 if p[o_kp + P_NESO1_M1_SCALING] != 0.0 else 1.0
    dX[N_PLANT] = gain * d1h - g * p[o_kp + P_K11] * x11t + f_u_plus_T - u_d_dot
    dX[N_PLANT + 1] = -g * p[o_kp + P_K12] * math.tanh(g * kth * x11t)
    m_uv_plus_tau = m3 * (p[o_vp + A12] * u * v + tau_r)
    x21t = x21h - r
    dX[N_PLANT + 2] = -m3 * p[o_vp + NR] * x21h + m3 * d2h + m_uv_plus_tau - g * p[o_kp + P_K21] * x21t
    dX[N_PLANT + 3] = -g * p[o_kp + P_K22] * math.tanh(g * kth * x21t)
    # disturbances on the plant's own parameters (auvctl/physics/disturbances.py)
    d1, d2 = 0.0, 0.0
    for i in range(n_dist):
        row = o_dist + DIST_COLS * i
        kind = p[row + 1]
        if kind == CONSTANT:
            d = p[row + 2]
        elif kind == STEP:
            d = p[row + 2] if t >= p[row + 3] else 0.0
        elif kind == SINUSOID:
            d = p[row + 2] * math.sin(p[row + 3] * t + p[row + 4])
        elif kind == MODEL_UNCERTAINTY:
            if p[row] == SURGE:
                d = p[row + 2] * p[o_vpp + M1] * (-p[o_vpp + XU] * u + p[o_vpp + A23] * v * r)
            else:
                a_uv = p[o_vpp + A23] if p[row + 3] == 0.0 else p[o_vpp + A12]
                d = p[row + 2] * p[o_vpp + M3] * (-p[o_vpp + NR] * r + a_uv * u * v)
        else:
            continue
        if p[row] == SURGE:
            d1 += d
        else:
            d2 += d
    # the plant and its actuators (eq. 2, eq. 29)
    dX[0] = u * c - v * s
    dX[1] = u * s + v * c
    dX[2] = r
    dX[3] = p[o_vpp + M1] * (-p[o_vpp + XU] * u + p[o_vpp + A23] * v * r + T + d1)
    dX[4] = p[o_vpp + M2] * (-p[o_vpp + YV] * v - p[o_vpp + A13] * u * r)
    dX[5] = p[o_vpp + M3] * (-p[o_vpp + NR] * r + p[o_vpp + A12] * u * v + tau_r + d2)
    dX[6] = -c1 * T + sat(tau1, tau1_max)
    dX[7] = -c2 * tau_r + sat(tau2, tau2_max)


def build() -> Any:
    """The cfunc numbalsoda calls, ``(t, u, du, p)`` with C pointers (numbalsoda.lsoda_sig); it counts its
    evaluations in ``p[COUNT]``. Compiled here (cached on disk by numba)."""
    sig = types.void(types.double, types.CPointer(types.double), types.CPointer(types.double),
                     types.CPointer(types.double))

    @cfunc(sig, cache=True)
    def case2_cfunc(t, u, du, p):  # typed by sig
        data = carray(p, (int(p[LEN]),))
        data[COUNT] += 1.0
        case2_rhs(t, carray(u, (N_STATE,)), data, carray(du, (N_STATE,)))

    return case2_cfunc


class Peer:
    """Case 2 of ``ClosedLoop`` ``loop`` for LSODA: its packed array, the compiled cfunc and numbalsoda's ``lsoda``."""

    def __init__(self, lsoda: Callable[..., Any], loop: Any, kp_index: dict[str, int]) -> None:
        self.lsoda = lsoda
        self.loop = loop
        self.data = pack(loop, kp_index)
        self.fn = build()
        x0 = np.ascontiguousarray(loop.initial_state(), dtype=np.float64)
        lsoda(self.fn.address, x0, np.array([0.0, 1e-3]), data=self.data)  # numba compiles lsoda on its first call

    def rhs(self, t: float, X: np.ndarray, k: int) -> np.ndarray:
        """dX/dt on piece ``k`` by the compiled cfunc itself, called through its C address (as LSODA calls it)."""
        dptr = ctypes.POINTER(ctypes.c_double)
        x = np.ascontiguousarray(X, dtype=np.float64).copy()
        dx = np.empty(N_STATE)
        self.data[PIECE] = k
        self.fn.ctypes(t, x.ctypes.data_as(dptr), dx.ctypes.data_as(dptr), self.data.ctypes.data_as(dptr))
        return dx

    def check(self, x0: np.ndarray, n: int = 64, seed: int = 27) -> float:
        """Largest relative difference between the cfunc and auvctl's own RHS (``ClosedLoop.rhs``, pure Python) at
        ``n`` random states about ``x0`` (each component perturbed by a normal of scale 1 + |x0|: saturated
        commands included), at random times on every trajectory piece in turn; inf where either is not finite."""
        rng = np.random.default_rng(seed)
        table = self.loop.trajectory.table
        worst = 0.0
        for i in range(n):
            k = i % table.shape[0]
            t = float(rng.uniform(table[k, 1], table[k, 2]))
            X = x0 + rng.normal(size=x0.size) * (1.0 + np.abs(x0))
            dc, da = self.rhs(t, X, k), self.loop.rhs(t, X.copy(), k)
            if not (np.all(np.isfinite(dc)) and np.all(np.isfinite(da))):
                return math.inf
            den = np.maximum(np.abs(dc), np.abs(da))
            worst = max(worst, float(np.max(np.abs(dc - da)[den > 0] / den[den > 0], initial=0.0)))
        return worst

    def integrate(self, x0: np.ndarray, segments: list, t_log: np.ndarray, rtol: float,
                  atol: float) -> tuple[float, np.ndarray, int, str]:
        """(wall [s], states at ``t_log``, RHS evaluations, '' or why it failed) of LSODA at ``rtol``, ``atol`` over
        each segment (auvctl.engine.drivers.Segment: t0, t1, piece, log_index), restarted at every breakpoint as
        auvctl's integrators are; the wall time is the integration's alone."""
        data = self.data
        X_log = np.full((t_log.size, N_STATE), np.nan)
        x = np.ascontiguousarray(x0, dtype=np.float64).copy()
        data[COUNT] = 0.0
        address = self.fn.address
        start = time.perf_counter()
        for seg in segments:
            idx = np.asarray(seg.log_index, dtype=np.int64)
            ts = t_log[idx]
            inside = (ts > seg.t0) & (ts < seg.t1)
            t_eval = np.concatenate([[seg.t0], ts[inside], [seg.t1]])
            data[PIECE] = seg.piece
            usol, ok = self.lsoda(address, x, t_eval, data=data, rtol=rtol, atol=atol, mxstep=MXSTEP)
            if not ok or not np.all(np.isfinite(usol)):
                return (time.perf_counter() - start, X_log, int(data[COUNT]),
                        f"lsoda failed on [{seg.t0:g}, {seg.t1:g}] s")
            X_log[idx] = usol[np.where(ts <= seg.t0, 0, np.where(ts >= seg.t1, t_eval.size - 1, np.cumsum(inside)))]
            x = np.ascontiguousarray(usol[-1]).copy()
        return time.perf_counter() - start, X_log, int(data[COUNT]), ""
