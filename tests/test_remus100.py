"""The REMUS 100 plant (auvctl.vehicles.remus100): forces checked by hand against Prestero's published
combined coefficients, steady speed against the thrust-drag balance, the rudder limit, numba, the
lumped nominal model and the mismatch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvctl.physics.lumped import ActuatorParams, VehicleParams
from auvctl.vehicles import remus100 as rm
from auvctl.vehicles.remus100 import (
    Remus100Params,
    remus100_actuators,
    remus100_apply_mismatch,
    remus100_nominal,
    remus100_rhs,
    remus100_yaw_limit,
)

AP = ActuatorParams().to_array()


def rhs(p: Remus100Params, xp, tau1=0.0, tau2=0.0, d1=0.0, d2=0.0, ap=AP) -> np.ndarray:
    out = np.zeros(8)
    remus100_rhs(np.asarray(xp, dtype=float), tau1, tau2, d1, d2, p.to_array(), ap, out)
    return out


def rk4_settle(p: Remus100Params, xp, tau1, tau2, ap, t_end: float, dt: float) -> np.ndarray:
    """Fixed-step RK4 with constant commands (the test's own integrator)."""
    vp, x = p.to_array(), np.asarray(xp, dtype=float)
    k = [np.zeros(8) for _ in range(4)]
    for _ in range(int(round(t_end / dt))):
        remus100_rhs(x, tau1, tau2, 0.0, 0.0, vp, ap, k[0])
        remus100_rhs(x + 0.5 * dt * k[0], tau1, tau2, 0.0, 0.0, vp, ap, k[1])
        remus100_rhs(x + 0.5 * dt * k[1], tau1, tau2, 0.0, 0.0, vp, ap, k[2])
        remus100_rhs(x + dt * k[2], tau1, tau2, 0.0, 0.0, vp, ap, k[3])
        x = x + dt / 6.0 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
    return x


def test_index_constants_follow_field_order():
    names = list(Remus100Params.model_fields)
    assert len(names) == rm.N_PARAMS
    expected = {"m": rm.MASS, "Iz": rm.IZ, "X_udot": rm.XUD, "Y_vdot": rm.YVD, "Y_rdot": rm.YRD, "N_vdot": rm.NVD,
                "N_rdot": rm.NRD, "X_u": rm.XU, "Y_v": rm.YV, "N_r": rm.NR, "X_uu": rm.XUU, "Y_vv": rm.YVV,
                "Y_rr": rm.YRR, "N_vv": rm.NVV, "N_rr": rm.NRR, "Y_uv_lift": rm.YUVL, "Y_ur_lift": rm.YURL,
                "N_uv_lift": rm.NUVL, "N_ur_lift": rm.NURL, "Y_uudr": rm.YUUDR, "N_uudr": rm.NUUDR,
                "delta_max": rm.DELTA_MAX, "T_max": rm.T_MAX, "added_mass_coriolis": rm.CA_ON}
    assert {n: names.index(n) for n in names} == expected
    vp = Remus100Params().to_array()  # the one packer, StrictModel.to_array
    assert vp.shape == (rm.N_PARAMS,) and vp.dtype == np.float64
    assert (vp[rm.MASS], vp[rm.NUUDR], vp[rm.T_MAX], vp[rm.CA_ON]) == (30.48, -6.15, 10.125, 1.0)  # Prestero


def test_combined_coefficients_reproduce_prestero_table_b1():
    """Added-mass parts computed from the added masses + lift parts = the thesis' combined values."""
    p = Remus100Params()
    assert -p.Y_vdot == pytest.approx(35.5)  # X_vr
    assert -p.Y_rdot == pytest.approx(-1.93)  # X_rr
    assert p.X_udot + p.Y_ur_lift == pytest.approx(5.22)  # Y_ur = Y_ura + Y_urf
    assert (p.Y_vdot - p.X_udot) + p.N_uv_lift == pytest.approx(-24.0, abs=0.06)  # N_uv = N_uva + N_uvb + N_uvf
    assert p.Y_rdot + p.N_ur_lift == pytest.approx(-2.0)  # N_ur = N_ura + N_urf
    assert p.N_uudr / p.Y_uudr == pytest.approx(-0.638, abs=1e-3)  # the fins' x position [m]


def test_forces_by_hand_at_a_given_state():
    """Prestero's equations in his own combined form (thesis App. C; numbers typed in), solved with
    numpy, against the module's C_RB + C_A + lift split and hand-written Cramer's rule."""
    u, v, r, psi, T, tau_r, d1, d2 = 1.5, 0.1, 0.05, 0.3, 3.0, 1.0, 0.1, 0.05
    m, Iz = 30.48, 3.45
    delta = tau_r / (-6.15 * u * u)  # rudder angle that makes tau_r [rad]; within 20 deg
    assert abs(delta) < math.radians(20.0)
    X = -1.62 * u * abs(u) + (35.5 + m) * v * r + (-1.93) * r * r + T + d1
    Y = (-131.0 * v * abs(v) + 0.632 * r * abs(r) - 28.6 * u * v + (5.22 - m) * u * r
         + 9.64 * u * u * delta)
    Nuv = -35.5 + 0.93 + 4.47 + 6.15  # N_uva + N_uvb + N_uvf
    N = (-3.18 * v * abs(v) - 94.0 * r * abs(r) + Nuv * u * v + (1.93 - 3.93) * u * r
         - 6.15 * u * u * delta + d2)
    mass = np.array([[m + 0.93, 0.0, 0.0], [0.0, m + 35.5, -1.93], [0.0, -1.93, Iz + 4.88]])
    acc = np.linalg.solve(mass, [X, Y, N])
    # the numbers once, for the reader: X = -3.645 + 0.3299 - 0.0048 + 3.1 N,
    # Y = -1.31 + 0.0016 - 4.29 - 1.8945 - 1.5675 N, N = -0.0318 - 0.235 - 3.5925 - 0.15 + 1.0 + 0.05 N m
    assert (X, Y, N) == pytest.approx((-0.219925, -9.060400, -2.959300), abs=1e-6)

    d = rhs(Remus100Params(), [0.0, 0.0, psi, u, v, r, T, tau_r], d1=d1, d2=d2)
    assert d[0] == pytest.approx(u * math.cos(psi) - v * math.sin(psi), abs=1e-15)
    assert d[1] == pytest.approx(u * math.sin(psi) + v * math.cos(psi), abs=1e-15)
    assert d[2] == r
    assert d[3:6] == pytest.approx(acc, rel=1e-12, abs=1e-14)


def test_actuator_rows_as_in_the_paper():
    ap = ActuatorParams(c1=0.3, c2=0.4, tau1_max=2.0, tau2_max=1.0).to_array()
    d = rhs(Remus100Params(), [0, 0, 0, 1.0, 0, 0, 3.0, 0.5], tau1=5.0, tau2=-0.2, ap=ap)
    assert d[6] == pytest.approx(-0.3 * 3.0 + 2.0)  # sat(5) = 2
    assert d[7] == pytest.approx(-0.4 * 0.5 - 0.2)


def test_steady_surge_speed_balances_thrust_and_drag():
    """Constant T (actuator at rest: tau1 = c1 T): u -> sqrt(T / -X_uu); Prestero's X_prop = 3.86 N gives 1.54 m/s."""
    p = Remus100Params()
    ap = ActuatorParams(c1=0.2).to_array()
    T = 3.86
    x = rk4_settle(p, [0, 0, 0, 0.5, 0, 0, T, 0.0], 0.2 * T, 0.0, ap, t_end=150.0, dt=0.05)
    assert x[3] == pytest.approx(math.sqrt(T / 1.62), rel=1e-6)
    assert x[4] == 0.0 and x[5] == 0.0
    # above the limit the thrust is clipped: the top speed is 2.5 m/s
    big = 50.0
    x = rk4_settle(p, [0, 0, 0, 2.0, 0, 0, big, 0.0], 0.2 * big, 0.0, ap, t_end=150.0, dt=0.05)
    assert x[3] == pytest.approx(2.5, rel=1e-6)


def test_rudder_moment_is_capped_by_speed_and_vanishes_at_rest():
    p = Remus100Params()
    u = 0.4
    cap = 6.15 * math.radians(20.0) * u * u
    assert remus100_yaw_limit(p, u) == pytest.approx(cap)
    at_cap = rhs(p, [0, 0, 0, u, 0, 0, 0, cap])[:6]  # rows 0-5: the actuator row 7 sees the state itself
    beyond = rhs(p, [0, 0, 0, u, 0, 0, 0, 40.0 * cap])[:6]
    below = rhs(p, [0, 0, 0, u, 0, 0, 0, 0.5 * cap])[:6]
    assert np.array_equal(at_cap, beyond)
    assert np.array_equal(rhs(p, [0, 0, 0, u, 0, 0, 0, -cap])[:6], rhs(p, [0, 0, 0, u, 0, 0, 0, -40.0 * cap])[:6])
    assert below[5] == pytest.approx(0.5 * at_cap[5], rel=1e-12)  # linear below the cap (v = r = 0)
    # the moment comes with the rudder's side force (Y_uudr / N_uudr) tau_r
    det = (p.m - p.Y_vdot) * (p.Iz - p.N_rdot) - p.Y_rdot * p.N_vdot
    y_r = 9.64 / -6.15 * cap
    assert at_cap[4] == pytest.approx(((p.Iz - p.N_rdot) * y_r + p.Y_rdot * cap) / det, rel=1e-12)
    assert at_cap[5] == pytest.approx(((p.m - p.Y_vdot) * cap + p.N_vdot * y_r) / det, rel=1e-12)
    assert at_cap[4] < 0 < at_cap[5]  # the tail is pushed to port, the nose turns to starboard
    # at rest the rudder does nothing, whatever the actuator state
    assert np.array_equal(rhs(p, [0, 0, 0, 0.0, 0, 0, 0, 5.0])[:6], np.zeros(6))


def test_compiles_with_numba_and_agrees_with_python():
    import numba  # a dependency of auvctl, never absent: no skip

    fast = numba.njit(cache=False)(remus100_rhs)
    rng = np.random.default_rng(7)
    for p in (Remus100Params(), Remus100Params.fossen2021()):
        vp = p.to_array()
        for _ in range(50):
            xp = rng.normal(size=8) * [10, 10, 3, 1.5, 0.3, 0.3, 15, 8]
            args = (rng.normal() * 5, rng.normal() * 3, rng.normal(), rng.normal() * 0.2)
            slow_out, fast_out = np.zeros(8), np.zeros(8)
            remus100_rhs(xp, *args, vp, AP, slow_out)
            fast(xp, *args, vp, AP, fast_out)
            np.testing.assert_allclose(fast_out, slow_out, rtol=1e-12, atol=1e-12)


def test_nominal_by_hand_for_prestero():
    p = Remus100Params()
    n = remus100_nominal(p)  # U0 = 1.5 m/s, tangent drag
    assert isinstance(n, VehicleParams)
    assert n.M1 == pytest.approx(1 / (30.48 + 0.93))
    assert n.M2 == pytest.approx(1 / (30.48 + 35.5))
    assert n.M3 == pytest.approx(1 / (3.45 + 4.88))
    assert n.Xu == pytest.approx(2 * 1.62 * 1.5)  # 4.86 kg/s
    assert n.Yv == pytest.approx(28.6 * 1.5)  # 42.9 kg/s
    assert n.Nr == pytest.approx(2.0 * 1.5)  # -(N_ura + N_urf) U0 = 3.0 kg m^2/s
    assert n.a12 == pytest.approx(-35.5 + 0.93)  # Y_vdot - X_udot: the Munk moment
    assert n.a13 == pytest.approx(30.48 + 0.93)  # m - X_udot
    assert n.a23 == pytest.approx(30.48 + 35.5)  # m - Y_vdot
    assert remus100_nominal(p, U0=1.0, drag="secant").Xu == pytest.approx(1.62)
    folded = remus100_nominal(p, lift_in_coupling=True)
    assert folded.a13 == pytest.approx(30.48 - 5.22)  # m - Y_ur
    assert folded.a12 == pytest.approx(-35.5 + 0.93 + 10.62)  # the whole N_uv
    with pytest.raises(ValueError):
        remus100_nominal(p, drag="quadratic")


def test_nominal_matches_the_plant_slopes_at_cruise():
    """Lumped eq. (2) with nominal() has the plant's Jacobian in u (straight run at U0) where it can."""
    p, U0, h = Remus100Params(), 1.5, 1e-6
    n = remus100_nominal(p, U0)
    base = [0, 0, 0, U0, 0, 0, 0, 0]
    du = (rhs(p, [0, 0, 0, U0 + h, 0, 0, 0, 0])[3] - rhs(p, [0, 0, 0, U0 - h, 0, 0, 0, 0])[3]) / (2 * h)
    assert du == pytest.approx(-n.M1 * n.Xu, rel=1e-6)
    assert rhs(p, base)[4] == 0.0


def test_mismatch():
    p = Remus100Params()
    assert remus100_apply_mismatch(p, 0.0, 0.0) == p
    q = remus100_apply_mismatch(p, 0.2, -0.3)
    assert (q.m, q.Iz) == pytest.approx((30.48 * 1.2, 3.45 * 1.2))
    assert (q.X_udot, q.Y_vdot, q.N_rdot, q.Y_rdot) == (p.X_udot, p.Y_vdot, p.N_rdot, p.Y_rdot)
    for k in ("X_uu", "Y_vv", "Y_rr", "N_vv", "N_rr", "Y_uv_lift", "Y_ur_lift", "N_uv_lift", "N_ur_lift"):
        assert getattr(q, k) == pytest.approx(0.7 * getattr(p, k))
    assert (q.Y_uudr, q.N_uudr, q.delta_max, q.T_max) == (p.Y_uudr, p.N_uudr, p.delta_max, p.T_max)
    with pytest.raises(ValueError):
        remus100_apply_mismatch(p, -1.0, 0.0)


def test_published_prestero_set_is_directionally_unstable():
    """A documented property of the published numbers: the linear sway-yaw dynamics at 1.5 m/s have a
    pole near +1 1/s (the Munk moment N_uva = -34.6 outweighs the fins), so a controller must hold course."""
    m, U = 30.48, 1.5
    mass = np.array([[m + 35.5, -1.93], [-1.93, 3.45 + 4.88]])
    lin = np.array([[-28.6 * U, (5.22 - m) * U], [-23.95 * U, -2.0 * U]])
    poles = np.linalg.eigvals(np.linalg.solve(mass, lin))
    assert max(poles.real) == pytest.approx(0.994, abs=0.01)


def test_fossen_preset():
    f = Remus100Params.fossen2021()
    assert f.m == pytest.approx(4 / 3 * math.pi * 1026 * 0.8 * 0.095 ** 2)  # 31.03 kg spheroid
    # Lamb's k-factors near L/D = 8.42 (Lamb's table: L/D 8: 0.029, 0.945, 0.840; L/D 10: 0.021, 0.962, 0.877)
    assert -f.X_udot / f.m == pytest.approx(0.0273, abs=0.001)
    assert -f.Y_vdot / f.m == pytest.approx(0.948, abs=0.002)
    assert -f.N_rdot / f.Iz == pytest.approx(0.848, abs=0.004)
    assert f.X_uu == pytest.approx(-0.5 * 1026 * 0.42 * math.pi * 0.095 ** 2)
    assert f.added_mass_coriolis == 0.0
    x = rk4_settle(f, [0, 0, 0, 1.0, 0, 0, 10.0, 0.0], 2.0, 0.0, ActuatorParams().to_array(), 60.0, 0.05)
    assert x[3] == pytest.approx(math.sqrt(10.0 / -f.X_uu), rel=1e-3)
    with pytest.raises(ValueError, match="v_ref"):
        remus100_nominal(f)  # no sway lift: the lumped Yv would be 0
    assert remus100_nominal(f, v_ref=0.05).Yv == pytest.approx(8 / (3 * math.pi) * -f.Y_vv * 0.05)


def test_actuators_helper_and_validation():
    p = Remus100Params()
    a = remus100_actuators(p, c1=0.5, c2=0.25, u_ref=2.0)
    assert a.tau1_max / a.c1 == pytest.approx(p.T_max)
    assert a.tau2_max / a.c2 == pytest.approx(remus100_yaw_limit(p, 2.0))
    with pytest.raises(ValueError):
        Remus100Params(m=1.0, Y_vdot=0.0, Iz=0.1, N_rdot=0.0, Y_rdot=2.0, N_vdot=2.0)
    with pytest.raises(ValueError):
        Remus100Params(N_uudr=0.0)
