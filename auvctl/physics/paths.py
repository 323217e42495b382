"""Path-following errors: where the vehicle is relative to the PATH, not to the moving reference point.

At time t the current piece is the one the reference is on (``Trajectory.piece_indices``: the later one
at a join). The vehicle's position p is projected onto that piece: q is the piece's point nearest to p
(a line's foot of the perpendicular; on an arc, the radial point on the revolution nearest the
reference; on a Bezier curve, a dense search refined by Newton steps), clamped to the piece's ends,
where the piece is taken to go on along its end tangent. With T the unit tangent at q (the direction
of travel) and N = (-T_y, T_x) the normal to its right (starboard, with x north and y east):

    cross-track  e = (p - q) . N                         [m], positive right of the path
    along-track  s = (s(t) - s(q)) - (p - q) . T          [m], positive behind the reference

where s(.) is the arc length along the piece, s(t) that of the reference point. On a line
e = (p - x0) . N = -(x - x0) sin(chi) + (y - y0) cos(chi), the sign of Fossen's LOS cross-track error
(Handbook of Marine Craft Hydrodynamics and Motion Control, 2021, ch. 12), and s = |v| tau - (p - x0) . T,
the lag behind the reference (Fossen's along-track distance is the progress, (p - x0) . T). A piece that
stands still has no direction: e is the distance to it, s = 0.
"""

from __future__ import annotations

import math

import numpy as np

from auvctl.physics.guidance import wrap_angle
from auvctl.physics.trajectory import ARC, BEZIER, LINE, STILL, Trajectory

BEZIER_SAMPLES = 129  # points of the dense search for the nearest point on a Bezier piece
NEWTON_STEPS = 6  # refinements of that search (quadratic: from a 1/128 grid to machine precision)
GAUSS_NODES, GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(16)  # arc length of a Bezier piece between two points


def path_errors(traj: Trajectory, t: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cross-track and along-track errors [m] of positions (x, y) [m] at times t [s] against ``traj``'s path."""
    t, x, y = (np.asarray(a, dtype=np.float64) for a in (t, x, y))
    cross = np.full(t.shape, np.nan)
    along = np.full(t.shape, np.nan)
    pieces = traj.piece_indices(t)
    for k in np.unique(pieces):
        m = pieces == k
        row = traj.table[k]
        tau = t[m] - row[1]
        if row[0] == LINE:
            cross[m], along[m] = _line(row, tau, x[m], y[m])
        elif row[0] == ARC:
            cross[m], along[m] = _arc(row, tau, x[m], y[m])
        elif row[0] == BEZIER:
            cross[m], along[m] = _bezier(row, tau, x[m], y[m])
    return cross, along


def _split(qx: np.ndarray, qy: np.ndarray, tx: np.ndarray, ty: np.ndarray, x: np.ndarray, y: np.ndarray,
           lag: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(e, s) from the nearest point q, the unit tangent T there and the arc-length lag s(t) - s(q)."""
    dx, dy = x - qx, y - qy
    return -ty * dx + tx * dy, lag - (tx * dx + ty * dy)


def _line(row: np.ndarray, tau: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A line x0 + v tau: its own extension is the line, so no clamping changes e or s."""
    x0, y0, vx, vy = row[3], row[4], row[5], row[6]
    speed = math.hypot(vx, vy)
    if speed <= STILL:
        return np.hypot(x - x0, y - y0), np.zeros_like(x)
    tx, ty = vx / speed, vy / speed
    return _split(np.full_like(x, x0), np.full_like(x, y0), tx, ty, x, y, speed * tau)


def _arc(row: np.ndarray, tau: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An arc centre + R (cos theta, sin theta), theta = phase + w tau: the radial point on the revolution
    nearest the reference's theta, clamped to the swept range."""
    cx, cy, radius, phase, w = row[3], row[4], row[5], row[6], row[7]
    if abs(w) * radius <= STILL:
        qx, qy = cx + radius * math.cos(phase), cy + radius * math.sin(phase)
        return np.hypot(x - qx, y - qy), np.zeros_like(x)
    theta_ref = phase + w * tau
    theta = theta_ref + wrap_angle(np.arctan2(y - cy, x - cx) - theta_ref)  # elementwise on arrays
    tau_q = np.clip((theta - phase) / w, 0.0, row[2] - row[1])
    theta = phase + w * tau_q
    c, s, sign = np.cos(theta), np.sin(theta), math.copysign(1.0, w)
    return _split(cx + radius * c, cy + radius * s, -sign * s, sign * c, x, y, radius * abs(w) * (tau - tau_q))


def _bezier_points(row: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, ...]:
    """B(s), B'(s) and B''(s) (derivatives in s) of the Bezier piece ``row``, each as (x, y) arrays."""
    p = row[3:11].reshape(4, 2)
    u = 1.0 - s
    b = [u**3, 3 * u * u * s, 3 * u * s * s, s**3]
    d = [3 * u * u, 6 * u * s, 3 * s * s]
    a = [6 * u, 6 * s]
    pos = [sum(b[i] * p[i, j] for i in range(4)) for j in (0, 1)]
    vel = [sum(d[i] * (p[i + 1, j] - p[i, j]) for i in range(3)) for j in (0, 1)]
    acc = [sum(a[i] * (p[i + 2, j] - 2 * p[i + 1, j] + p[i, j]) for i in range(2)) for j in (0, 1)]
    return tuple(np.asarray(v, dtype=np.float64) for v in (*pos, *vel, *acc))


def _bezier_length(row: np.ndarray, s0: np.ndarray, s1: np.ndarray) -> np.ndarray:
    """Signed arc length from parameter s0 to s1 (Gauss-Legendre on |B'(s)|) [m]."""
    half, mid = 0.5 * (s1 - s0), 0.5 * (s1 + s0)
    nodes = mid[:, None] + half[:, None] * GAUSS_NODES[None, :]
    _, _, dx, dy, _, _ = _bezier_points(row, nodes)
    return half * (np.hypot(dx, dy) @ GAUSS_WEIGHTS)


def _bezier(row: np.ndarray, tau: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A Bezier piece: the nearest of BEZIER_SAMPLES parameters, refined by Newton steps on (B - p) . B' = 0."""
    grid = np.linspace(0.0, 1.0, BEZIER_SAMPLES)
    gx, gy, _, _, _, _ = _bezier_points(row, grid)
    s = grid[np.argmin((gx[None, :] - x[:, None]) ** 2 + (gy[None, :] - y[:, None]) ** 2, axis=1)]
    for _ in range(NEWTON_STEPS):
        bx, by, dx, dy, ax, ay = _bezier_points(row, s)
        f = (bx - x) * dx + (by - y) * dy
        df = dx * dx + dy * dy + (bx - x) * ax + (by - y) * ay
        step = np.where(df > 0.0, f / np.where(df > 0.0, df, 1.0), 0.0)  # a maximum's side: stay on the grid point
        s = np.clip(s - step, 0.0, 1.0)
    bx, by, dx, dy, _, _ = _bezier_points(row, s)
    norm = np.hypot(dx, dy)
    still = norm <= STILL
    norm = np.where(still, 1.0, norm)
    s_ref = np.clip(tau / (row[2] - row[1]), 0.0, 1.0)
    cross, along = _split(bx, by, dx / norm, dy / norm, x, y, _bezier_length(row, s, s_ref))
    return np.where(still, np.hypot(x - bx, y - by), cross), np.where(still, 0.0, along)
