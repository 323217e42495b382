"""The REMUS 100 plant (auvctl.vehicles.remus100): forces checked by hand against Prestero's published
combined coefficients, steady speed against the thrust-drag balance, the rudder limit, numba, the
lumped nominal model and the mismatch; the ``fossen2021`` preset against Fossen's PythonVehicleSimulator
(tests/data/pvs_remus100_horizontal.csv, 12 states) and its cross-flow strip sum by hand."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from auvctl.core.partials import mismatched
from auvctl.physics.lumped import PLANT_STATES, ActuatorParams, VehicleParams
from auvctl.vehicles import remus100 as rm
from auvctl.vehicles.base import PLANT_JACOBIAN_COLUMNS
from auvctl.vehicles.remus100 import (
    Remus100Params,
    remus100_actuators,
    remus100_apply_mismatch,
    remus100_crossflow_Y_vv,
    remus100_jacobian,
    remus100_nominal,
    remus100_rhs,
    remus100_thrust_limit,
    remus100_yaw_limit,
)
from tests.paths import DATA

AP = ActuatorParams().to_array()
PVS_CSV = DATA / "pvs_remus100_horizontal.csv"  # its source: the .md beside it
PVS_ROWS = [{k: float(x) for k, x in row.items()} for row in csv.DictReader(PVS_CSV.open())]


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
                "delta_max": rm.DELTA_MAX, "T_max": rm.T_MAX, "added_mass_coriolis": rm.CA_ON,
                "linear_fade": rm.FADE, "sway_in_speed": rm.SWAY_IN_SPEED, "X_uudd": rm.XUUDD, "crossflow_cf": rm.CF,
                "hull_length": rm.HULL_L, "crossflow_strips": rm.N_STRIPS, "T_max_slope": rm.T_SLOPE}
    assert {n: names.index(n) for n in names} == expected
    vp = Remus100Params().to_array()  # the one packer, StrictModel.to_array
    assert vp.shape == (rm.N_PARAMS,) and vp.dtype == np.float64
    assert (vp[rm.MASS], vp[rm.NUUDR], vp[rm.T_MAX], vp[rm.CA_ON]) == (30.48, -6.15, 10.125, 1.0)  # Prestero
    # Prestero's set keeps every term of Fossen's model off: no fading, u^2 only, no rudder drag or strip sum
    assert (vp[rm.FADE], vp[rm.SWAY_IN_SPEED], vp[rm.XUUDD], vp[rm.CF], vp[rm.T_SLOPE]) == (0, 0, 0, 0, 0)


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


def test_compiles_with_numba_and_agrees_with_python(monkeypatch):
    import numba  # a dependency of auvctl, never absent: no skip

    import auvctl.vehicles.remus100 as module  # its callees compiled, as the engine's binding does
    for callee in ("planar_kinematics", "remus100_speed_terms", "remus100_accelerations"):
        monkeypatch.setattr(module, callee, numba.njit(cache=False)(getattr(module, callee)))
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


@pytest.mark.parametrize("preset", ["prestero2001", "fossen2021", "prestero, no C_A, faded linear damping"])
def test_jacobian_by_hand_is_central_differences_of_the_rhs_on_every_branch(preset):
    """``remus100_jacobian`` against central differences of ``remus100_rhs`` (``core.partials``, as check_vehicle
    holds it) at random states of both presets, with every side of every clip met: the thrust passed, clipped at
    -T_max, at the forward limit while it falls with speed and where it has fallen to 0; the rudder's moment
    passed and clipped on either side (the limit moving with u and v); the strip sum, the fading and U_s^2 on
    Fossen's preset, the mass block's sway-yaw coupling and C_A on Prestero's."""
    p = {"prestero2001": Remus100Params(), "fossen2021": Remus100Params.fossen2021(),
         "prestero, no C_A, faded linear damping": Remus100Params(added_mass_coriolis=0.0, X_u=-2.0, Y_v=-5.0,
                                                                  N_r=-3.0, linear_fade=1.5)}[preset]
    vp, ap = p.to_array(), remus100_actuators(p).to_array()
    rng = np.random.default_rng(11)
    branches = set()
    for _ in range(120):
        u = rng.uniform(-0.5, 5.5)
        v, r = rng.normal(0.0, 0.4), rng.normal(0.0, 0.4)
        speed = math.hypot(u, v)
        forward = p.T_max - p.T_max_slope * speed
        T = rng.uniform(-1.5, 1.5) * p.T_max
        n_lim = remus100_yaw_limit(p, u, v)
        tau_r = rng.uniform(-1.5, 1.5) * n_lim
        xp = np.array([rng.normal(0, 20), rng.normal(0, 20), rng.uniform(-3, 3), u, v, r, T, tau_r])
        inputs = np.array([rng.normal(0, 2) * ap[2], rng.normal(0, 2) * ap[3], rng.normal(), rng.normal(0, 0.3)])
        thrust = ("clipped at -T_max" if T < -p.T_max else "passed" if T <= max(forward, 0.0)
                  else "at the falling forward limit" if forward > 0.0 else "at a forward limit of 0")
        rudder = "passed" if abs(tau_r) <= n_lim else "clipped"
        branches |= {f"thrust {thrust}", f"rudder {rudder}{'' if rudder == 'passed' else ' ' + str(tau_r > 0)}"}

        def f(z: np.ndarray) -> np.ndarray:
            out = np.zeros(8)
            remus100_rhs(z[:8].copy(), z[8], z[9], z[10], z[11], vp, ap, out)
            return out

        jp = np.zeros((8, len(PLANT_JACOBIAN_COLUMNS)))
        remus100_jacobian(xp.copy(), *inputs, vp, ap, jp)
        assert not mismatched(jp, PLANT_STATES, PLANT_JACOBIAN_COLUMNS, f, np.concatenate([xp, inputs]))
    expected = {"thrust passed", "thrust clipped at -T_max", "thrust at the falling forward limit", "rudder passed",
                "rudder clipped True", "rudder clipped False"}
    if p.T_max_slope > 0:
        expected.add("thrust at a forward limit of 0")
    assert expected <= branches, expected - branches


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


@pytest.mark.parametrize("p", [Remus100Params(), Remus100Params.fossen2021()], ids=["prestero", "fossen"])
def test_nominal_matches_the_plant_slopes_at_cruise(p):
    """Lumped eq. (2) with nominal() has the plant's Jacobian in u (straight run at U0) where it can."""
    U0, h = 1.5, 1e-6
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
    f = Remus100Params.fossen2021()
    g = remus100_apply_mismatch(f, 0.0, -0.3)
    assert g.crossflow_cf == pytest.approx(0.7 * f.crossflow_cf)  # the strip sum is hull damping too
    assert (g.linear_fade, g.X_uudd, g.T_max_slope) == (f.linear_fade, f.X_uudd, f.T_max_slope)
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
    # the mass matrix' diagonal as the oracle's README gives it
    assert (f.m - f.X_udot, f.m - f.Y_vdot, f.Iz - f.N_rdot) == pytest.approx((31.8683, 60.467, 7.454), abs=1e-3)
    assert f.X_uu == pytest.approx(-0.5 * 1026 * 0.42 * math.pi * 0.095 ** 2)
    assert (f.X_u, f.Y_v, f.N_r) == pytest.approx((-31.8683 / 20, -60.467 / 20, -7.454), abs=1e-4)
    assert f.added_mass_coriolis == 0.0 and f.delta_max == pytest.approx(math.radians(15.0))
    assert f.crossflow_cf == pytest.approx(0.5 * 1026 * 0.19 * 1.1977)  # 116.74 kg/m^2
    assert f.X_uudd == f.Y_uudr == pytest.approx(-0.5 * 1026 * 0.0133 * 0.5)  # rudder drag and lift: one factor
    # straight run at constant thrust: u settles where T balances the axial drag and the faded linear damping
    x = rk4_settle(f, [0, 0, 0, 1.0, 0, 0, 10.0, 0.0], 2.0, 0.0, ActuatorParams().to_array(), 60.0, 0.05)
    u = x[3]
    assert 10.0 + f.X_uu * u * u + f.X_u * math.exp(-3.0 * u) * u == pytest.approx(0.0, abs=1e-6)
    assert u == pytest.approx(1.2766, abs=1e-4)  # sqrt(10 / 6.109) = 1.2794 without the faded linear term
    # the faded sway damping leaves a small lumped Yv; v_ref adds the strip sum's pure-sway slope
    assert remus100_nominal(f).Yv == pytest.approx(-f.Y_v * math.exp(-4.5))  # 0.034 kg/s at 1.5 m/s
    h = 1e-7  # it is the plant's sway slope at a straight run (diagonal mass, no lift; v|v| has zero slope)
    dv = (rhs(f, [0, 0, 0, 1.5, h, 0, 0, 0])[4] - rhs(f, [0, 0, 0, 1.5, -h, 0, 0, 0])[4]) / (2 * h)
    assert dv == pytest.approx(-remus100_nominal(f).Yv / (f.m - f.Y_vdot), rel=1e-3)
    assert remus100_crossflow_Y_vv(f) == pytest.approx(-f.crossflow_cf * 1.6 * 1.05)  # -196.1 kg/m
    assert remus100_nominal(f, v_ref=0.05).Yv == pytest.approx(
        -f.Y_v * math.exp(-4.5) + 8 / (3 * math.pi) * f.crossflow_cf * 1.6 * 1.05 * 0.05)


def pvs_inputs(p: Remus100Params, row: dict) -> list[float]:
    """The plant state at an oracle row: its (u, v, r), its thrust, and the rudder moment of its angle."""
    u, v, r = row["u_mps"], row["v_mps"], row["r_radps"]
    tau_r = p.N_uudr * (u * u + v * v) * math.radians(row["rudder_deg"])  # N_uudr U_rh^2 delta_r
    return [0.0, 0.0, 0.0, u, v, r, row["thrust_N"], tau_r]


@pytest.mark.parametrize("row", PVS_ROWS, ids=[f"row{i + 1}" for i in range(len(PVS_ROWS))])
def test_fossen_preset_against_python_vehicle_simulator(row):
    """Fed PVS's thrust (the clip lifted) and rudder angle, the preset's u', v', r' are PVS's within 2 %,
    or 1e-4 where PVS's is near zero (issue 16); the rudder's forces are its X, Y, N columns."""
    p = Remus100Params.fossen2021().model_copy(update={"T_max": 1e6})
    acc = rhs(p, pvs_inputs(p, row))[3:6]
    ref = np.array([row["udot_mps2"], row["vdot_mps2"], row["rdot_radps2"]])
    for name, got, want in zip(("u_dot", "v_dot", "r_dot"), acc, ref, strict=True):
        assert abs(got - want) <= max(0.02 * abs(want), 1e-4), f"{name}: {got:.6g} vs PVS {want:.6g}"
    # in fact the model is PVS's, up to the oracle's 6 printed digits
    np.testing.assert_allclose(acc, ref, rtol=2e-4, atol=5e-6)
    u, v, delta = row["u_mps"], row["v_mps"], math.radians(row["rudder_deg"])
    assert p.X_uudd * (u * u + v * v) * delta ** 2 == pytest.approx(row["rudder_X_N"], abs=1e-5)
    assert p.Y_uudr * (u * u + v * v) * delta == pytest.approx(row["rudder_Y_N"], abs=1e-5)
    assert p.N_uudr * (u * u + v * v) * delta == pytest.approx(row["rudder_N_Nm"], abs=1e-5)


@pytest.mark.parametrize("row", PVS_ROWS, ids=[f"row{i + 1}" for i in range(len(PVS_ROWS))])
def test_pvs_thrust_column_is_the_k_t_map_of_the_preset_limit(row):
    """The thrust column is 0.9 rho D^4 (K_T0 n^2 + (K_Tmax - K_T0)/J_max (0.944 U / D) n) (PVS, t = 0.1,
    D = 0.14 m); at the rpm limit 1525 rpm that is the preset's forward limit T_max - T_max_slope U."""
    n, speed = row["prop_rpm"] / 60.0, math.hypot(row["u_mps"], row["v_mps"])
    k_t = 0.4566 + (0.1798 - 0.4566) / 0.6632 * (0.944 * speed / (0.14 * n))
    assert 0.9 * 1026 * 0.14 ** 4 * k_t * n * n == pytest.approx(row["thrust_N"], abs=5e-4)
    if row["prop_rpm"] == 1525:
        assert remus100_thrust_limit(Remus100Params.fossen2021(), speed) == pytest.approx(row["thrust_N"], abs=5e-4)


def test_fossen_limits_thrust_rudder_and_rudder_drag():
    """Forward thrust falls with speed, reverse does not; the rudder caps at 15 deg of u^2 + v^2 and drags."""
    f = Remus100Params.fossen2021()
    assert f.T_max == pytest.approx(0.9 * 1026 * 0.14 ** 4 * 0.4566 * (1525 / 60) ** 2)  # 104.6 N at rest
    assert remus100_thrust_limit(f, 2.5) == pytest.approx(41.20, abs=0.01)  # > the 38.2 N drag at 2.5 m/s
    assert remus100_thrust_limit(f, 10.0) == 0.0
    u, v = 1.5, 0.1
    base = [0, 0, 0, u, v, 0.0]
    fwd = rhs(f, [*base, 500.0, 0.0])[3]
    assert fwd == pytest.approx(rhs(f, [*base, remus100_thrust_limit(f, math.hypot(u, v)), 0.0])[3], rel=1e-12)
    assert rhs(f, [*base, -500.0, 0.0])[3] == pytest.approx(rhs(f, [*base, -f.T_max, 0.0])[3], rel=1e-12)
    cap = remus100_yaw_limit(f, u, v)
    assert cap == pytest.approx(abs(f.N_uudr) * math.radians(15.0) * (u * u + v * v))
    np.testing.assert_allclose(rhs(f, [*base, 0.0, cap])[:6], rhs(f, [*base, 0.0, 30.0 * cap])[:6], rtol=1e-12)
    # the rudder's drag at full angle: X_uudd U^2 delta_max^2, 0.53 N at 1.5 m/s (0.94 N at 20 deg)
    drag = (rhs(f, [0, 0, 0, u, 0, 0, 0.0, remus100_yaw_limit(f, u)])[3] - rhs(f, [0, 0, 0, u, 0, 0, 0.0, 0.0])[3])
    assert drag * (f.m - f.X_udot) == pytest.approx(f.X_uudd * u * u * math.radians(15.0) ** 2, rel=1e-9)
    assert drag * (f.m - f.X_udot) == pytest.approx(-0.526, abs=5e-4)


def crossflow(p: Remus100Params, v: float, r: float, u: float = 1.5) -> tuple[float, float]:
    """The cross-flow force and moment in the plant at (u, v, r): the mass-weighted change of (v', r') when
    the strip sum is switched off (the preset's mass matrix is diagonal)."""
    assert p.Y_rdot == p.N_vdot == 0.0
    on = rhs(p, [0, 0, 0, u, v, r, 0.0, 0.0])
    off = rhs(p.model_copy(update={"crossflow_cf": 0.0}), [0, 0, 0, u, v, r, 0.0, 0.0])
    return (p.m - p.Y_vdot) * (on[4] - off[4]), (p.Iz - p.N_rdot) * (on[5] - off[5])


def test_crossflow_strip_sum_by_hand():
    """PVS's 21-point sum at (u, v, r) = (1.5, 0.1, -0.1), where v + x r > 0 over the whole hull, so
    |w| w = v^2 + 2 v r x + r^2 x^2 and the sums over x_k = 0.08 k (k = -10..10, dx = 0.08 m) are
    sum 1 = 21, sum x^2 = 0.0064 * 770 = 4.928 m^2, sum |x|^3 = 0.000512 * 6050 = 3.0976 m^3."""
    f = Remus100Params.fossen2021()
    cf, dx, v, r = f.crossflow_cf, 0.08, 0.1, -0.1
    y, n = crossflow(f, v, r)
    assert y == pytest.approx(-cf * dx * (21 * v * v + 4.928 * r * r), rel=1e-12)  # -2.4215 N
    assert n == pytest.approx(-cf * dx * 2 * v * r * 4.928, rel=1e-12)  # 0.9205 N m, all from the cross term
    assert n == pytest.approx(0.9205, abs=1e-4)
    # split into v|v| and r|r| parts, the sum's N_rr = -cf dx sum |x|^3 = -28.93 gives only 0.2893 N m:
    # the cross term left out by a split is 0.6312 N m (the old preset's split, N_rr = -15.3, gave 0.153)
    n_rr_strip = -cf * dx * 3.0976
    assert n_rr_strip == pytest.approx(-28.93, abs=0.01)
    assert n_rr_strip * r * abs(r) == pytest.approx(0.2893, abs=1e-4)
    assert n - n_rr_strip * r * abs(r) == pytest.approx(0.6312, abs=1e-4)
    # pure sway: the sum spans 1.05 L, the effective Y_vv of remus100_crossflow_Y_vv
    assert crossflow(f, 0.2, 0.0)[0] == pytest.approx(remus100_crossflow_Y_vv(f) * 0.04, rel=1e-12)


def exact_crossflow(cf: float, length: float, v: float, r: float) -> tuple[float, float]:
    """The strip integral -cf int_{-a}^{a} (1, x) |v + x r| (v + x r) dx in closed form (a = L/2, r != 0):
    antiderivatives |w|^3 / (3 r) and x |w|^3 / (3 r) - w^3 |w| / (12 r^2), w = v + x r."""
    a = length / 2

    def force(x: float) -> float:
        return abs(v + x * r) ** 3 / (3 * r)

    def moment(x: float) -> float:
        w = v + x * r
        return x * abs(w) ** 3 / (3 * r) - w ** 3 * abs(w) / (12 * r * r)

    return -cf * (force(a) - force(-a)), -cf * (moment(a) - moment(-a))


def test_crossflow_strip_sum_converges_to_the_exact_integral():
    """Many strips: the sum tends to the strip integral, also where v + x r changes sign along the hull;
    PVS's 20 strips give 15 % more moment than the integral at (0.1, -0.1) (0.920 vs 0.797 N m)."""
    f = Remus100Params.fossen2021()
    a = f.hull_length / 2
    y_ex, n_ex = exact_crossflow(f.crossflow_cf, f.hull_length, 0.1, -0.1)
    assert n_ex == pytest.approx(-f.crossflow_cf * 4 * a ** 3 / 3 * 0.1 * -0.1, rel=1e-12)  # |v| > a |r|
    assert n_ex == pytest.approx(0.7969, abs=1e-4)
    assert -f.crossflow_cf * a ** 4 / 2 == pytest.approx(-23.91, abs=0.01)  # the integral's N_rr: -cf (L/2)^4 / 2
    fine = f.model_copy(update={"crossflow_strips": 1000})
    for v, r in ((0.1, -0.1), (0.05, 0.2), (-0.02, 0.3), (0.2, 0.0)):  # the middle two cross zero on the hull
        y, n = crossflow(fine, v, r)
        if r == 0.0:
            y_ex, n_ex = -f.crossflow_cf * f.hull_length * v * abs(v), 0.0
        else:
            y_ex, n_ex = exact_crossflow(f.crossflow_cf, f.hull_length, v, r)
        assert y == pytest.approx(y_ex, rel=2e-3)
        assert n == pytest.approx(n_ex, rel=4e-3, abs=1e-12)


def test_actuators_helper_and_validation():
    p = Remus100Params()
    a = remus100_actuators(p, c1=0.5, c2=0.25, u_ref=2.0)
    assert a.tau1_max / a.c1 == pytest.approx(p.T_max)
    assert a.tau2_max / a.c2 == pytest.approx(remus100_yaw_limit(p, 2.0))
    with pytest.raises(ValueError):
        Remus100Params(m=1.0, Y_vdot=0.0, Iz=0.1, N_rdot=0.0, Y_rdot=2.0, N_vdot=2.0)
    with pytest.raises(ValueError):
        Remus100Params(N_uudr=0.0)
