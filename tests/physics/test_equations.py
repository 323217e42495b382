"""Equation-level checks of the numerical core against values worked out by hand from the paper's equations.

Every expected value below is written out as arithmetic on literal numbers for a chosen state,
following the formulas of the paper as reconstructed, signs restored (docs/scenario.md, "Reconstruction
choices"). Table 2 / Table 3 values:
M1=0.25, M2=0.2, M3=0.2, Xu=20, Yv=45, Nr=30, a12=20, a13=40, a23=60; c1=c2=0.2,
|tau1|<=10, |tau2|<=2; kx=ky=0.1, umin=0.05; kr=0.7, k1=10, k2=0.1, k3=10, k4=20, k5=0.1;
g=40, kth=100, k11=100, k12=200, k21=100, k22=400; xi=0.9, wn=20, H_M=1000, H_R=500.
Where the default parameters coincide (M2 = M3, c1 = c2) a second parameter set with distinct
values is used so that a swapped index cannot pass.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvctl.controllers.neso_backstepping import (
    NESO_BACKSTEPPING,
    NO_NESO,
    SIGNALS,
    STATES_BS,
    STATES_NESO,
    BacksteppingGains,
    BacksteppingOptions,
    NesoBacksteppingGains,
    NesoBacksteppingOptions,
    implicit_tau,
    neso_backstepping_rhs,
    no_neso_rhs,
)
from auvctl.physics.command_filter import command_filter_rhs
from auvctl.physics.disturbances import DisturbanceSpec, disturbance_eval
from auvctl.physics.guidance import GUIDANCE_SIGNALS, GuidanceParams, guidance_eval
from auvctl.physics.lumped import PLANT_STATES, ActuatorParams, VehicleParams
from auvctl.physics.neso import NesoParams, neso1_rhs, neso2_rhs, neso_poles
from auvctl.physics.saturation import sat, smooth_sat
from auvctl.vehicles.paper import plant_rhs

REL = 1e-12
ABS = 1e-12


def approx(x, rel=REL, abs=ABS):
    return pytest.approx(x, rel=rel, abs=abs)


def table2():
    return VehicleParams().to_array()


def actuators():
    return ActuatorParams().to_array()


def guidance_params():
    return GuidanceParams().to_array()


# A parameter set with all-distinct values (catches swapped indices where Table 2 repeats values).
DISTINCT_VEHICLE = dict(M1=0.3, M2=0.15, M3=0.4, Xu=12.0, Yv=30.0, Nr=25.0, a12=18.0, a13=35.0, a23=50.0)
DISTINCT_ACTUATOR = dict(c1=0.25, c2=0.35, tau1_max=8.0, tau2_max=3.0)


# ---------------------------------------------------------------------------------------------
# Plant, eqs. (1)-(2) and actuators eq. (29)


def _plant(xp, tau1, tau2, d1, d2, vp=None, ap=None):
    dxp = np.full(8, np.nan)
    plant_rhs(np.array(xp, dtype=float), tau1, tau2, d1, d2,
              table2() if vp is None else vp, actuators() if ap is None else ap, dxp)
    return dxp


def test_plant_state_order():
    assert PLANT_STATES == ("x", "y", "psi", "u", "v", "r", "T", "tau_r")


def test_plant_rhs_table2_unsaturated():
    # x=1, y=2, psi=0.3, u=1.2, v=0.1, r=0.05, T=5, tau_r=1; tau1=3, tau2=-1; d1=0.4, d2=-0.2
    xp = [1.0, 2.0, 0.3, 1.2, 0.1, 0.05, 5.0, 1.0]
    dxp = _plant(xp, 3.0, -1.0, 0.4, -0.2)
    c, s = math.cos(0.3), math.sin(0.3)
    assert dxp[0] == approx(1.2 * c - 0.1 * s)  # x' = u cos psi - v sin psi
    assert dxp[1] == approx(1.2 * s + 0.1 * c)  # y' = u sin psi + v cos psi
    assert dxp[2] == approx(0.05)  # psi' = r
    # u' = M1(-Xu u + a23 v r + T + d1) = 0.25 (-24 + 0.3 + 5 + 0.4) = 0.25 (-18.3)
    assert dxp[3] == approx(-4.575)
    # v' = M2(-Yv v - a13 u r) = 0.2 (-4.5 - 2.4)
    assert dxp[4] == approx(-1.38)
    # r' = M3(-Nr r + a12 u v + tau_r + d2) = 0.2 (-1.5 + 2.4 + 1 - 0.2)
    assert dxp[5] == approx(0.34)
    # T' = -c1 T + sat(tau1) = -1 + 3 ; tau_r' = -c2 tau_r + sat(tau2) = -0.2 - 1
    assert dxp[6] == approx(2.0)
    assert dxp[7] == approx(-1.2)


@pytest.mark.parametrize(
    "tau1, tau2, dT, dtau_r",
    [
        (25.0, 7.0, -1.0 + 10.0, -0.2 + 2.0),  # both saturated high: sat = +10, +2
        (-25.0, -7.0, -1.0 - 10.0, -0.2 - 2.0),  # both saturated low: sat = -10, -2
        (10.0, -2.0, -1.0 + 10.0, -0.2 - 2.0),  # exactly at the limits
        (9.5, 1.9, -1.0 + 9.5, -0.2 + 1.9),  # just inside
    ],
)
def test_plant_rhs_actuator_saturation(tau1, tau2, dT, dtau_r):
    xp = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 5.0, 1.0]
    dxp = _plant(xp, tau1, tau2, 0.0, 0.0)
    assert dxp[6] == approx(dT)
    assert dxp[7] == approx(dtau_r)
    # the saturation acts on the actuator input only, not on the forces already in the plant:
    assert dxp[3] == approx(0.25 * (-20.0 * 1.0 + 5.0))
    assert dxp[5] == approx(0.2 * 1.0)


def test_plant_rhs_distinct_parameters():
    vp = VehicleParams(**DISTINCT_VEHICLE).to_array()
    ap = ActuatorParams(**DISTINCT_ACTUATOR).to_array()
    # psi = pi/6: cos = sqrt(3)/2, sin = 1/2
    xp = [0.0, 0.0, math.pi / 6, 2.0, -0.4, 0.3, 6.0, -2.0]
    dxp = _plant(xp, 20.0, -0.5, 1.0, 0.5, vp, ap)
    assert dxp[0] == approx(2.0 * math.sqrt(3) / 2 + 0.4 * 0.5)
    assert dxp[1] == approx(2.0 * 0.5 - 0.4 * math.sqrt(3) / 2)
    assert dxp[2] == approx(0.3)
    # u' = 0.3 (-12*2 + 50*(-0.4)*0.3 + 6 + 1) = 0.3 (-24 - 6 + 7) = 0.3 * -23
    assert dxp[3] == approx(-6.9)
    # v' = 0.15 (-30*(-0.4) - 35*2*0.3) = 0.15 (12 - 21)
    assert dxp[4] == approx(-1.35)
    # r' = 0.4 (-25*0.3 + 18*2*(-0.4) - 2 + 0.5) = 0.4 (-7.5 - 14.4 - 1.5)
    assert dxp[5] == approx(0.4 * -23.4)
    # T' = -0.25*6 + sat(20, 8) = -1.5 + 8 ; tau_r' = -0.35*(-2) + sat(-0.5, 3) = 0.7 - 0.5
    assert dxp[6] == approx(6.5)
    assert dxp[7] == approx(0.2)


# ---------------------------------------------------------------------------------------------
# Saturation (eq. 19) and smooth saturation H_M (eq. 20)


@pytest.mark.parametrize(
    "z, limit, expected",
    [(3.0, 2.0, 2.0), (-3.0, 2.0, -2.0), (1.5, 2.0, 1.5), (-1.5, 2.0, -1.5), (2.0, 2.0, 2.0),
     (-2.0, 2.0, -2.0), (0.0, 2.0, 0.0), (1e6, 10.0, 10.0)],
)
def test_sat(z, limit, expected):
    assert sat(z, limit) == expected


def test_smooth_sat_values():
    # H_M(z) = M tanh(z / M); tanh(0.5) = 0.46211715726000974, tanh(5) = 0.9999092042625951
    assert smooth_sat(1.0, 2.0) == approx(2.0 * 0.46211715726000974)
    assert smooth_sat(-1.0, 2.0) == approx(-2.0 * 0.46211715726000974)
    assert smooth_sat(10.0, 2.0) == approx(2.0 * 0.9999092042625951)
    assert smooth_sat(0.0, 5.0) == 0.0
    # slope 1 at the origin: H_M(z) ~ z for |z| << M
    assert smooth_sat(1e-3, 1000.0) == approx(1e-3, rel=1e-10)
    # bounded by M
    assert abs(smooth_sat(1e4, 3.0)) <= 3.0
    assert smooth_sat(1e4, 3.0) == approx(3.0)


# ---------------------------------------------------------------------------------------------
# Command integral filter, eq. (23)


def test_command_filter_linear_region():
    # alpha = 3, zeta1 = 1, zeta2 = 0.5, xi = 0.9, wn = 20, H_M = 1000, H_R = 500
    # 2 xi wn = 36, wn^2 / (2 xi wn) = 400/36
    hm = 1000.0 * math.tanh(3.0 / 1000.0)
    rate_cmd = 400.0 / 36.0 * (hm - 1.0)
    expected2 = 36.0 * (500.0 * math.tanh(rate_cmd / 500.0) - 0.5)
    d1, d2 = command_filter_rhs(3.0, 1.0, 0.5, 0.9, 20.0, 1000.0, 500.0)
    assert d1 == 0.5  # zeta1' = zeta2
    assert d2 == approx(expected2)
    # in the linear region this is the 2nd-order filter wn^2 (alpha - zeta1) - 2 xi wn zeta2
    assert d2 == pytest.approx(400.0 * 2.0 - 36.0 * 0.5, rel=1e-3)


def test_command_filter_saturated_amplitude_and_rate():
    # H_M = 2, H_R = 1: alpha = 10 is clipped to 2 tanh(5); the rate command ~11.1 is clipped to ~1
    hm = 2.0 * math.tanh(5.0)
    rate_cmd = 400.0 / 36.0 * (hm - 1.0)
    expected2 = 36.0 * (1.0 * math.tanh(rate_cmd / 1.0) - 0.5)
    d1, d2 = command_filter_rhs(10.0, 1.0, 0.5, 0.9, 20.0, 2.0, 1.0)
    assert d1 == 0.5
    assert d2 == approx(expected2)
    assert d2 == pytest.approx(36.0 * (1.0 - 0.5), rel=1e-6)
    # at rest on its input the filter does not move
    assert command_filter_rhs(0.0, 0.0, 0.0, 0.9, 20.0, 1000.0, 500.0) == (0.0, 0.0)


def test_command_filter_distinct_xi_wn():
    # xi = 0.5, wn = 4: 2 xi wn = 4, wn^2/(2 xi wn) = 4; alpha = 2, zeta1 = 0.5, zeta2 = -1
    d1, d2 = command_filter_rhs(2.0, 0.5, -1.0, 0.5, 4.0, 1000.0, 500.0)
    hm = 1000.0 * math.tanh(2.0 / 1000.0)
    expected2 = 4.0 * (500.0 * math.tanh(4.0 * (hm - 0.5) / 500.0) + 1.0)
    assert d1 == -1.0
    assert d2 == approx(expected2)


# ---------------------------------------------------------------------------------------------
# Guidance, Proposition 1 (eqs. 3-8)

G = {name: i for i, name in enumerate(GUIDANCE_SIGNALS)}


def _guidance(xp, ref, gp=None, vp=None):
    out = np.full(len(GUIDANCE_SIGNALS), np.nan)
    guidance_eval(np.array(xp, dtype=float), np.array(ref, dtype=float),
                  guidance_params() if gp is None else gp, table2() if vp is None else vp, out)
    return {name: out[i] for name, i in G.items()}


def test_guidance_general_state():
    # x=1, y=-0.5, psi=0.2, u=1.1, v=0.1, r=0.02; ref (0, 0), ref' (1, 0.5), ref'' (0.02, -0.01)
    xp = [1.0, -0.5, 0.2, 1.1, 0.1, 0.02, 0.0, 0.0]
    ref = [0.0, 0.0, 1.0, 0.5, 0.02, -0.01]
    g = _guidance(xp, ref)
    c, s = math.cos(0.2), math.sin(0.2)
    xe, ye = 1.0, -0.5
    xe_dot = 1.1 * c - 0.1 * s - 1.0  # x' - xt'
    ye_dot = 1.1 * s + 0.1 * c - 0.5
    xd = -0.1 * math.tanh(1.0) + 1.0  # -kx tanh(xe) + xt'
    yd = -0.1 * math.tanh(-0.5) + 0.5
    xdd = -0.1 * (1.0 - math.tanh(1.0) ** 2) * xe_dot + 0.02
    ydd = -0.1 * (1.0 - math.tanh(-0.5) ** 2) * ye_dot - 0.01
    v_dot = 0.2 * (-45.0 * 0.1 - 40.0 * 1.1 * 0.02)  # model sway: = -1.076
    assert v_dot == pytest.approx(-1.076)
    u_d = math.sqrt(xd**2 + yd**2 - 0.1**2)
    u_d_dot = (xd * xdd + yd * ydd - 0.1 * v_dot) / u_d
    gamma_d = math.atan2(yd, xd)
    gamma_d_dot = (xd * ydd - yd * xdd) / (xd**2 + yd**2)
    beta = math.atan2(0.1, 1.1)
    assert g["xe"] == approx(xe)
    assert g["ye"] == approx(ye)
    assert g["pos_err"] == approx(math.sqrt(1.25))
    assert g["u_d"] == approx(u_d)
    assert g["u_d_dot"] == approx(u_d_dot)
    assert g["gamma_d"] == approx(gamma_d)
    assert g["gamma_d_dot"] == approx(gamma_d_dot)
    assert g["beta"] == approx(beta)
    assert g["gamma_e"] == approx(0.2 + beta - gamma_d)
    assert g["u_e"] == approx(1.1 - u_d)


def test_guidance_simple_state_literals():
    # On the line (xt', yt') = (1, 0), vehicle at the reference with psi = v = r = 0, u = 0.8:
    # xd' = 1, yd' = 0, xe' = -0.2, xd'' = -0.1 * 1 * (-0.2) = 0.02 -> u_d = 1, u_d' = 0.02,
    # gamma_d = 0, gamma_d' = (1*0 - 0*0.02)/1 = 0, gamma_e = 0, u_e = -0.2.
    g = _guidance([3.0, 4.0, 0.0, 0.8, 0.0, 0.0, 0.0, 0.0], [3.0, 4.0, 1.0, 0.0, 0.0, 0.0])
    assert g["u_d"] == approx(1.0)
    assert g["u_d_dot"] == approx(0.02)
    assert g["gamma_d"] == approx(0.0)
    assert g["gamma_d_dot"] == approx(0.0)
    assert g["gamma_e"] == approx(0.0)
    assert g["beta"] == approx(0.0)
    assert g["u_e"] == approx(-0.2)


def test_guidance_u_min_floor():
    # ref' = (0.03, 0.03), on the reference, v = 0.02: xd'^2 + yd'^2 - v^2 = 0.0018 - 0.0004
    # = 0.0014 < umin^2 = 0.0025 -> u_d = umin = 0.05 and u_d' = 0 although ref'' != 0.
    xp = [0.0, 0.0, 0.1, 0.3, 0.02, 0.01, 0.0, 0.0]
    ref = [0.0, 0.0, 0.03, 0.03, 0.5, -0.4]
    g = _guidance(xp, ref)
    assert g["u_d"] == 0.05
    assert g["u_d_dot"] == 0.0
    assert g["u_e"] == approx(0.3 - 0.05)
    assert g["gamma_d"] == approx(math.pi / 4)
    # gamma_d' still follows from the derivatives: xe' = 0.3 cos 0.1 - 0.02 sin 0.1 - 0.03, ...
    xe_dot = 0.3 * math.cos(0.1) - 0.02 * math.sin(0.1) - 0.03
    ye_dot = 0.3 * math.sin(0.1) + 0.02 * math.cos(0.1) - 0.03
    xdd = -0.1 * xe_dot + 0.5
    ydd = -0.1 * ye_dot - 0.4
    assert g["gamma_d_dot"] == approx((0.03 * ydd - 0.03 * xdd) / 0.0018)
    # and just above the floor the analytic branch is used (u_d' != 0)
    g2 = _guidance([0.0, 0.0, 0.1, 0.3, 0.0, 0.01, 0.0, 0.0], [0.0, 0.0, 0.04, 0.03, 0.5, -0.4])
    assert g2["u_d"] == approx(0.05)  # sqrt(0.0016 + 0.0009) = 0.05 exactly at the floor
    g3 = _guidance([0.0, 0.0, 0.1, 0.3, 0.0, 0.01, 0.0, 0.0], [0.0, 0.0, 0.06, 0.03, 0.5, -0.4])
    assert g3["u_d"] == approx(math.sqrt(0.0045))
    assert g3["u_d_dot"] != 0.0


def test_guidance_gamma_e_wraps():
    # psi = 3, v = 0 (beta = 0), ref' = (-1, -0.1) on the reference: gamma_d = atan2(-0.1, -1)
    # psi - gamma_d = 6.0419 > pi -> wrapped by -2 pi
    g = _guidance([0.0, 0.0, 3.0, 1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, -0.1, 0.0, 0.0])
    gamma_d = math.atan2(-0.1, -1.0)
    assert g["gamma_d"] == approx(gamma_d)
    assert g["gamma_e"] == approx(3.0 - gamma_d - 2.0 * math.pi)
    assert -math.pi <= g["gamma_e"] < math.pi


def test_guidance_derivatives_match_finite_differences():
    # u_d' and gamma_d' are the time derivatives along the motion: x' from eq. (1), v' from the model
    # (u, psi, r do not enter u_d and gamma_d), the reference moving with its derivatives.
    vp = table2()
    xp = np.array([1.0, -0.5, 0.2, 1.1, 0.1, 0.02, 0.0, 0.0])
    ref = np.array([0.0, 0.0, 1.0, 0.5, 0.02, -0.01])
    dxp = _plant(xp, 0.0, 0.0, 0.0, 0.0)
    dref = np.array([ref[2], ref[3], ref[4], ref[5], 0.0, 0.0])
    dxp_dir = np.zeros(8)
    dxp_dir[[0, 1, 4]] = dxp[[0, 1, 4]]
    h = 1e-5
    gp_ = _guidance(xp + h * dxp_dir, ref + h * dref, vp=vp)
    gm_ = _guidance(xp - h * dxp_dir, ref - h * dref, vp=vp)
    g0 = _guidance(xp, ref, vp=vp)
    assert g0["u_d_dot"] == pytest.approx((gp_["u_d"] - gm_["u_d"]) / (2 * h), rel=1e-7, abs=1e-9)
    assert g0["gamma_d_dot"] == pytest.approx((gp_["gamma_d"] - gm_["gamma_d"]) / (2 * h), rel=1e-7, abs=1e-9)


# ---------------------------------------------------------------------------------------------
# NESO, eqs. (10)-(13)


def test_neso1_rhs_with_m1_scaling():
    # x11^ = 0.1002, u_e = 0.1 -> x~11 = 2e-4; g kth x~11 = 40*100*2e-4 = 0.8
    # x12^ = 0.8, M1(-Xu u + a23 v r + T) = -1.2, u_d' = 0.05
    d11, d12 = neso1_rhs(0.1002, 0.8, 0.1, -1.2, 0.05, 0.25, 40.0, 100.0, 100.0, 200.0, True)
    # x11^' = M1 x12^ - g k11 x~11 + f - u_d' = 0.2 - 0.8 - 1.2 - 0.05
    assert d11 == pytest.approx(-1.85, rel=1e-9)
    # x12^' = -g k12 tanh(g kth x~11) = -8000 tanh(0.8); tanh(0.8) = 0.664036770267849
    assert d12 == pytest.approx(-8000.0 * 0.664036770267849, rel=1e-9)


def test_neso1_rhs_as_printed_without_m1():
    d11, d12 = neso1_rhs(0.1002, 0.8, 0.1, -1.2, 0.05, 0.25, 40.0, 100.0, 100.0, 200.0, False)
    # x11^' = x12^ - g k11 x~11 + f - u_d' = 0.8 - 0.8 - 1.2 - 0.05
    assert d11 == pytest.approx(-1.25, rel=1e-9)
    assert d12 == pytest.approx(-8000.0 * 0.664036770267849, rel=1e-9)


def test_neso1_error_sign():
    # estimate below the measurement (x~11 < 0): the disturbance estimate must grow
    _, d12 = neso1_rhs(0.0999, 0.0, 0.1, 0.0, 0.0, 0.25, 40.0, 100.0, 100.0, 200.0, True)
    assert d12 == pytest.approx(8000.0 * math.tanh(0.4), rel=1e-9)


def test_neso2_rhs():
    # x21^ = 0.0503, r = 0.05 -> x~21 = 3e-4, g kth x~21 = 1.2; x22^ = 0.4; M3(a12 u v + tau_r) = 0.5
    d21, d22 = neso2_rhs(0.0503, 0.4, 0.05, 0.5, 0.2, 30.0, 40.0, 100.0, 100.0, 400.0)
    # x21^' = -M3 Nr x21^ + M3 x22^ + 0.5 - g k21 x~21 = -0.3018 + 0.08 + 0.5 - 1.2
    assert d21 == pytest.approx(-0.9218, rel=1e-9)
    # x22^' = -g k22 tanh(1.2) = -16000 * 0.8336546070121552
    assert d22 == pytest.approx(-16000.0 * 0.8336546070121552, rel=1e-9)


def test_neso2_rhs_distinct_m3_nr():
    # M3 = 0.5, Nr = 4, g = 2, kth = 3, k21 = 5, k22 = 7: x~21 = 0.1 - 0.2 = -0.1
    d21, d22 = neso2_rhs(0.1, -1.0, 0.2, 0.3, 0.5, 4.0, 2.0, 3.0, 5.0, 7.0)
    # -0.5*4*0.1 + 0.5*(-1) + 0.3 - 2*5*(-0.1) = -0.2 - 0.5 + 0.3 + 1.0
    assert d21 == pytest.approx(0.6, rel=1e-12)
    # -2*7*tanh(2*3*(-0.1)) = 14 tanh(0.6)
    assert d22 == pytest.approx(14.0 * math.tanh(0.6), rel=1e-12)


def test_neso_poles():
    poles = neso_poles(NesoParams())
    # NESO1: s^2 + g k11 s + M1 g^2 k12 kth = s^2 + 4000 s + 8e6 -> -2000 +/- 2000j
    # NESO2: s^2 + (M3 Nr + g k21) s + M3 g^2 k22 kth = s^2 + 4006 s + 1.28e7
    #        -> -2003 +/- sqrt(1.28e7 - 2003^2) j = -2003 +/- 2964.4j
    w2 = math.sqrt(1.28e7 - 2003.0**2)
    assert w2 == pytest.approx(2964.455, abs=1e-3)
    expected = sorted([complex(-2000, 2000), complex(-2000, -2000), complex(-2003, w2), complex(-2003, -w2)],
                      key=lambda z: (z.real, z.imag))
    got = sorted(poles.tolist(), key=lambda z: (round(z.real, 6), z.imag))
    assert len(got) == 4
    for z, e in zip(got, expected, strict=False):
        assert z.real == pytest.approx(e.real, rel=1e-9)
        assert z.imag == pytest.approx(e.imag, rel=1e-9)
    assert np.all(np.real(poles) < 0)


# ---------------------------------------------------------------------------------------------
# Disturbances


def _dist(t, xp, surge=(), yaw=(), vp=None):
    table = DisturbanceSpec.model_validate({"surge": list(surge), "yaw": list(yaw)}).to_table()
    return disturbance_eval(t, np.array(xp, dtype=float), table, table2() if vp is None else vp)


XP_D = [0.0, 0.0, 0.0, 1.2, 0.1, 0.05, 3.0, 1.0]  # u = 1.2, v = 0.1, r = 0.05


def test_disturbance_none():
    assert _dist(3.0, XP_D) == (0.0, 0.0)


def test_disturbance_constant():
    assert _dist(3.0, XP_D, surge=[{"type": "constant", "value": 1.5}]) == (1.5, 0.0)
    assert _dist(3.0, XP_D, yaw=[{"type": "constant", "value": -0.3}]) == (0.0, -0.3)


def test_disturbance_step_before_and_after():
    step = [{"type": "step", "value": 2.0, "time": 10.0}]
    assert _dist(9.999, XP_D, surge=step) == (0.0, 0.0)
    assert _dist(10.0, XP_D, surge=step) == (2.0, 0.0)
    assert _dist(50.0, XP_D, surge=step) == (2.0, 0.0)
    assert _dist(5.0, XP_D, yaw=step) == (0.0, 0.0)
    assert _dist(15.0, XP_D, yaw=step) == (0.0, 2.0)


def test_disturbance_sinusoid():
    sin = [{"type": "sinusoid", "amplitude": 0.3, "omega": 0.05, "phase": 0.2}]
    d1, d2 = _dist(7.0, XP_D, surge=sin)
    assert d1 == approx(0.3 * math.sin(0.05 * 7.0 + 0.2))
    assert d2 == 0.0
    d1, d2 = _dist(7.0, XP_D, yaw=[{"type": "sinusoid", "amplitude": 0.1, "omega": 0.05}])
    assert d1 == 0.0
    assert d2 == approx(0.1 * math.sin(0.35))


def test_disturbance_model_uncertainty_surge():
    d1, d2 = _dist(0.0, XP_D, surge=[{"type": "model_uncertainty", "fraction": 0.2}])
    # 0.2 M1 (-Xu u + a23 v r) = 0.2 * 0.25 * (-24 + 0.3) = -1.185
    assert d1 == approx(-1.185)
    assert d2 == 0.0


def test_disturbance_model_uncertainty_yaw_couplings():
    mu23 = [{"type": "model_uncertainty", "fraction": 0.2, "coupling": "a23"}]
    mu12 = [{"type": "model_uncertainty", "fraction": 0.2, "coupling": "a12"}]
    # a23 (as printed): 0.2 M3 (-Nr r + a23 u v) = 0.2 * 0.2 * (-1.5 + 60*1.2*0.1) = 0.04 * 5.7
    assert _dist(0.0, XP_D, yaw=mu23) == (0.0, approx(0.228))
    # a12: 0.2 * 0.2 * (-1.5 + 20*1.2*0.1) = 0.04 * 0.9
    assert _dist(0.0, XP_D, yaw=mu12) == (0.0, approx(0.036))
    # default coupling is a23
    assert _dist(0.0, XP_D, yaw=[{"type": "model_uncertainty", "fraction": 0.2}]) == (0.0, approx(0.228))


def test_disturbance_model_uncertainty_uses_given_model():
    vp = VehicleParams(**DISTINCT_VEHICLE).to_array()
    d1, d2 = _dist(0.0, XP_D, surge=[{"type": "model_uncertainty", "fraction": 0.5}],
                   yaw=[{"type": "model_uncertainty", "fraction": 0.5, "coupling": "a12"}], vp=vp)
    # 0.5 * 0.3 * (-12*1.2 + 50*0.1*0.05) ; 0.5 * 0.4 * (-25*0.05 + 18*1.2*0.1)
    assert d1 == approx(0.15 * (-14.4 + 0.25))
    assert d2 == approx(0.2 * (-1.25 + 2.16))


def test_disturbance_case1_sum():
    surge = [{"type": "constant", "value": 0.2}, {"type": "sinusoid", "amplitude": 0.3, "omega": 0.05},
             {"type": "model_uncertainty", "fraction": 0.2}]
    yaw = [{"type": "constant", "value": 0.2}, {"type": "sinusoid", "amplitude": 0.1, "omega": 0.05},
           {"type": "model_uncertainty", "fraction": 0.2, "coupling": "a23"}]
    d1, d2 = _dist(20.0, XP_D, surge=surge, yaw=yaw)
    assert d1 == approx(0.2 + 0.3 * math.sin(1.0) - 1.185)
    assert d2 == approx(0.2 + 0.1 * math.sin(1.0) + 0.228)


# ---------------------------------------------------------------------------------------------
# Implicit (M - 1) D term, eqs. (38), (57)


def test_implicit_tau_unsaturated():
    assert implicit_tau(3.0, 0.25, 10.0) == 3.0
    assert implicit_tau(-10.0, 0.25, 10.0) == -10.0


def test_implicit_tau_saturated_both_signs():
    # m tau = a + (m - 1) sign(a) limit: (12 - 0.75*10) / 0.25 = 18 ; (-12 + 7.5)/0.25 = -18
    assert implicit_tau(12.0, 0.25, 10.0) == approx(18.0)
    assert implicit_tau(-12.0, 0.25, 10.0) == approx(-18.0)
    # check it solves tau = a + (m - 1)(sat(tau) - tau): 18 = 12 + (-0.75)(10 - 18)
    assert 12.0 + (0.25 - 1.0) * (10.0 - 18.0) == approx(18.0)
    # M3 = 0.2, limit 2: (3 - 0.8*2) / 0.2 = 7
    assert implicit_tau(3.0, 0.2, 2.0) == approx(7.0)


@settings(max_examples=200, deadline=None)
@given(
    a=st.floats(-1e3, 1e3, allow_nan=False),
    m=st.floats(0.01, 5.0),
    limit=st.floats(0.1, 100.0),
)
def test_implicit_tau_properties(a, m, limit):
    tau = implicit_tau(a, m, limit)
    assert sat(tau, limit) == pytest.approx(sat(a, limit), rel=1e-12, abs=1e-12)
    # tau solves the implicit equation
    assert tau == pytest.approx(a + (m - 1.0) * (sat(tau, limit) - tau), rel=1e-9, abs=1e-9)


# ---------------------------------------------------------------------------------------------
# The backstepping law (eqs. 29-57) through the controllers' right-hand sides

S = {name: i for i, name in enumerate(SIGNALS)}
# Observer states by position (x^11, d^1 = x^12, x^21, d^2 = x^22), whatever they are named.
X11, D1S, X21, D2S = STATES_NESO


def _run(rhs, spec, gains, options, xp, ref, xc_named, vp=None, ap=None, gp=None):
    kp = spec.pack(gains, options)
    xc = np.array([xc_named[n] for n in spec.states], dtype=float)
    cmd = np.full(2, np.nan)
    dxc = np.full(len(spec.states), np.nan)
    sig = np.full(len(SIGNALS), np.nan)
    rhs(0.0, np.array(xp, dtype=float), np.array(ref, dtype=float),
        table2() if vp is None else vp, actuators() if ap is None else ap,
        guidance_params() if gp is None else gp, kp, xc, cmd, dxc, sig)
    return cmd, dict(zip(spec.states, dxc, strict=False)), {n: sig[i] for n, i in S.items()}


def run_neso(xp, ref, xc_named, options=None, gains=None, **kw):
    return _run(neso_backstepping_rhs, NESO_BACKSTEPPING, gains or NesoBacksteppingGains(),
                options or NesoBacksteppingOptions(), xp, ref, xc_named, **kw)


def run_no_neso(xp, ref, xc_named, options=None, gains=None, **kw):
    return _run(no_neso_rhs, NO_NESO, gains or BacksteppingGains(), options or BacksteppingOptions(),
                xp, ref, xc_named, **kw)


# Simple state: straight reference along x at 1 m/s through the origin, vehicle at (0, -1)
# (xe = 0, ye = -1), psi = 0, u = 0.8, v = 0, r = 0, T = 4, tau_r = 0.5.
XP0 = [0.0, -1.0, 0.0, 0.8, 0.0, 0.0, 4.0, 0.5]
REF0 = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
XC0 = {
    X11: -0.2, D1S: 0.4, X21: 0.001, D2S: 0.1,
    "alpha1c": 5.0, "alpha1c_dot": 0.3, "alpha2c": 0.02, "alpha2c_dot": -0.01,
    "alpha3c": 0.6, "alpha3c_dot": 0.05,
    "xi1": 0.01, "xi2": -0.2, "xi3": 0.005, "xi4": -0.003, "xi5": 0.04,
}


def _hand_simple_state(d1h, d2h, xc=XC0):
    """Both loops at XP0/REF0 by hand, Table 2 / Table 3 values (the reconstructed equations)."""
    h = {}
    # Guidance: xd' = 1 - 0.1 tanh(0) = 1, yd' = 0 - 0.1 tanh(-1) = 0.1 tanh(1)
    yd = 0.1 * math.tanh(1.0)
    # xe' = 0.8 - 1 = -0.2, ye' = 0 -> xd'' = -0.1 (1 - 0)(-0.2) = 0.02, yd'' = 0; v = v' = 0
    speed2 = 1.0 + yd**2
    h["u_d"] = math.sqrt(speed2)
    h["u_d_dot"] = (1.0 * 0.02 + yd * 0.0 - 0.0) / h["u_d"]
    h["gamma_d"] = math.atan2(yd, 1.0)
    h["gamma_d_dot"] = (1.0 * 0.0 - yd * 0.02) / speed2
    h["gamma_e"] = 0.0 + 0.0 - h["gamma_d"]
    u_e = 0.8 - h["u_d"]
    h["u_e"] = u_e
    # Surge loop: f_u = 0.25 (-20*0.8 + 0) = -4
    f_u = -4.0
    h["alpha1co"] = (-10.0 * u_e - f_u - 0.25 * d1h + h["u_d_dot"]) / 0.25
    h["z1"] = 4.0 - xc["alpha1c"]
    v1 = u_e - xc["xi1"]
    h["tau1"] = 0.2 * 4.0 - 0.1 * h["z1"] + xc["alpha1c_dot"] - 0.25 * v1
    h["D1"] = sat(h["tau1"], 10.0) - h["tau1"]
    h["xi1'"] = -10.0 * xc["xi1"] + 0.25 * (xc["alpha1c"] - h["alpha1co"]) + 0.25 * xc["xi2"]
    h["xi2'"] = -0.1 * xc["xi2"] + h["D1"]
    # Yaw loop
    h["r_s"] = -0.7 * h["gamma_e"] + h["gamma_d_dot"]
    h["v_s"] = -40.0 * 0.8 * h["r_s"] / 45.0
    h["v_c"] = 0.0 - h["v_s"]
    h["r_c"] = 0.0 - h["r_s"]
    g_r = -0.2 * 40.0 * 0.8  # = -6.4 ; g_v = -0.2 * 45 = -9
    h["alpha2co"] = -(10.0 - 9.0) * h["v_c"] / g_r
    h["z2"] = h["r_c"] - xc["alpha2c"]
    v3 = h["v_c"] - xc["xi3"]
    f_r = 0.2 * (-30.0 * 0.0 + 20.0 * 0.8 * 0.0)  # = 0
    h["alpha3co"] = (-20.0 * h["z2"] - f_r - 0.2 * d2h + xc["alpha2c_dot"] - g_r * v3) / 0.2
    h["z3"] = 0.5 - xc["alpha3c"]
    v4 = h["z2"] - xc["xi4"]
    h["tau2"] = 0.2 * 0.5 - 0.1 * h["z3"] + xc["alpha3c_dot"] - 0.2 * v4
    h["D2"] = sat(h["tau2"], 2.0) - h["tau2"]
    h["xi3'"] = -10.0 * xc["xi3"] + g_r * (xc["alpha2c"] - h["alpha2co"]) + g_r * xc["xi4"]
    h["xi4'"] = -20.0 * xc["xi4"] + 0.2 * (xc["alpha3c"] - h["alpha3co"]) + 0.2 * xc["xi5"]
    h["xi5'"] = -0.1 * xc["xi5"] + h["D2"]
    # Filters, eq. (23): zeta2' = 36 (500 tanh(400/36 (1000 tanh(alpha/1000) - zeta1) / 500) - zeta2)
    for a, name in ((h["alpha1co"], "alpha1c"), (h["alpha2co"], "alpha2c"), (h["alpha3co"], "alpha3c")):
        rate = 400.0 / 36.0 * (1000.0 * math.tanh(a / 1000.0) - xc[name])
        h[name + "'"] = xc[name + "_dot"]
        h[name + "_dot'"] = 36.0 * (500.0 * math.tanh(rate / 500.0) - xc[name + "_dot"])
    return h


def test_hand_state_sanity():
    # the chosen numbers, computed once more in plain figures: u_d = sqrt(1 + 0.0058) ~ 1.0029
    h = _hand_simple_state(0.4, 0.1)
    assert h["u_d"] == pytest.approx(1.0028959, abs=1e-6)
    assert h["u_d_dot"] == pytest.approx(0.02 / 1.0028959, abs=1e-6)
    assert h["gamma_d"] == pytest.approx(0.0760127, abs=1e-6)  # atan(0.0761594)
    assert h["gamma_d_dot"] == pytest.approx(-0.0015144, abs=1e-6)  # -0.0761594*0.02/1.0058
    assert h["r_s"] == pytest.approx(0.7 * 0.0760127 - 0.0015144, abs=1e-6)
    # v_s = -(40*0.8/45) r_s, v_c = -v_s, alpha2co = -(10 - 9) v_c / (-6.4) = (32/45) r_s / 6.4
    assert h["alpha2co"] == pytest.approx(32.0 / 45.0 * h["r_s"] / 6.4, rel=1e-12)
    assert abs(h["tau1"]) < 10.0 and abs(h["tau2"]) < 2.0  # unsaturated state


def _check_law(cmd, dxc, sig, h):
    for name in ("u_d", "u_d_dot", "gamma_d", "gamma_d_dot", "gamma_e", "u_e", "r_s", "v_s", "v_c", "r_c",
                 "alpha1co", "alpha2co", "alpha3co", "z1", "z2", "z3", "tau1", "tau2", "D1", "D2"):
        assert sig[name] == pytest.approx(h[name], rel=1e-10, abs=1e-12), name
    assert cmd[0] == pytest.approx(h["tau1"], rel=1e-10, abs=1e-12)
    assert cmd[1] == pytest.approx(h["tau2"], rel=1e-10, abs=1e-12)
    for name in ("xi1", "xi2", "xi3", "xi4", "xi5", "alpha1c", "alpha1c_dot", "alpha2c", "alpha2c_dot",
                 "alpha3c", "alpha3c_dot"):
        assert dxc[name] == pytest.approx(h[name + "'"], rel=1e-10, abs=1e-12), name


def test_neso_backstepping_law_by_hand():
    cmd, dxc, sig = run_neso(XP0, REF0, XC0)
    h = _hand_simple_state(d1h=0.4, d2h=0.1)
    _check_law(cmd, dxc, sig, h)
    assert "d1_hat" not in S and "d2_hat" not in S  # the estimates are states (XC0), not signals


def test_no_neso_law_by_hand():
    xc = {k: v for k, v in XC0.items() if k in STATES_BS}
    cmd, dxc, sig = run_no_neso(XP0, REF0, xc)
    h = _hand_simple_state(d1h=0.0, d2h=0.0)
    _check_law(cmd, dxc, sig, h)
    assert "d1_hat" not in NO_NESO.states and "d2_hat" not in NO_NESO.states  # no observer, no estimates


def test_neso_backstepping_saturated_commands():
    # alpha1c' = 30 drives tau1 above 10; alpha3c' = -5 drives tau2 below -2: D1, D2 != 0
    xc = dict(XC0, alpha1c_dot=30.0, alpha3c_dot=-5.0)
    cmd, dxc, sig = run_neso(XP0, REF0, xc)
    h = _hand_simple_state(0.4, 0.1, xc)
    assert h["tau1"] > 10.0 and h["tau2"] < -2.0
    _check_law(cmd, dxc, sig, h)
    assert sig["D1"] == pytest.approx(10.0 - h["tau1"], rel=1e-12)
    assert sig["D2"] == pytest.approx(-2.0 - h["tau2"], rel=1e-12)
    # the command is logged unsaturated; the plant's saturation applies the limit
    assert cmd[0] > 10.0 and cmd[1] < -2.0


def test_neso_backstepping_implicit_d_term_option():
    xc = dict(XC0, alpha1c_dot=30.0, alpha3c_dot=-5.0)
    opts = NesoBacksteppingOptions(implicit_d_term=True)
    cmd, dxc, sig = run_neso(XP0, REF0, xc, options=opts)
    h = _hand_simple_state(0.4, 0.1, xc)
    # tau = (a + (M - 1) sign(a) limit) / M with M1 = 0.25 (tau1), M3 = 0.2 (tau2)
    tau1 = (h["tau1"] + (0.25 - 1.0) * 10.0) / 0.25
    tau2 = (h["tau2"] - (0.2 - 1.0) * 2.0) / 0.2
    assert cmd[0] == pytest.approx(tau1, rel=1e-12)
    assert cmd[1] == pytest.approx(tau2, rel=1e-12)
    assert sig["D1"] == pytest.approx(10.0 - tau1, rel=1e-12)
    assert dxc["xi2"] == pytest.approx(-0.1 * xc["xi2"] + 10.0 - tau1, rel=1e-12)
    assert dxc["xi5"] == pytest.approx(-0.1 * xc["xi5"] - 2.0 - tau2, rel=1e-12)
    # unsaturated the option changes nothing
    cmd_u, _, _ = run_neso(XP0, REF0, XC0, options=opts)
    cmd_d, _, _ = run_neso(XP0, REF0, XC0)
    assert cmd_u[0] == cmd_d[0] and cmd_u[1] == cmd_d[1]


def test_beta_dot_in_rs_option():
    # v = 0, r = 0.05: v' = M2(-Yv*0 - a13*0.8*0.05) = 0.2 * -1.6 = -0.32;
    # beta' = (u v' - v u') / (u^2 + v^2) = -0.32 / 0.8 = -0.4 ; printed r_s has "- beta'": +0.4
    xp = [0.0, -1.0, 0.0, 0.8, 0.0, 0.05, 4.0, 0.5]
    _, _, sig_off = run_neso(xp, REF0, XC0)
    _, _, sig_on = run_neso(xp, REF0, XC0, options=NesoBacksteppingOptions(beta_dot_in_rs=True))
    assert sig_on["r_s"] - sig_off["r_s"] == pytest.approx(0.4, rel=1e-10)
    assert sig_on["v_s"] == pytest.approx(-40.0 * 0.8 * sig_on["r_s"] / 45.0, rel=1e-12)


def test_g_r_guard_at_small_surge():
    # u = 0.01 < umin: g_r = -M2 a13 umin = -0.2*40*0.05 = -0.4 in alpha2co = -(k3 + g_v) v_c / g_r
    xp = [0.0, -1.0, 0.0, 0.01, 0.0, 0.0, 4.0, 0.5]
    _, _, sig = run_neso(xp, REF0, XC0)
    assert sig["v_s"] == pytest.approx(-40.0 * 0.01 * sig["r_s"] / 45.0, rel=1e-12)  # v_s uses u itself
    assert sig["alpha2co"] == pytest.approx(-(10.0 - 9.0) * sig["v_c"] / -0.4, rel=1e-12)


def test_backstepping_distinct_parameters():
    # Distinct vehicle, actuator, guidance and gains (no two alike), general state: written with the
    # symbols of the paper's equations so that every coefficient appears in its own place.
    M1, M2, M3, Xu, Yv, Nr, a12, a13, a23 = 0.3, 0.15, 0.4, 12.0, 30.0, 25.0, 18.0, 35.0, 50.0
    c1, c2, L1, L2 = 0.25, 0.35, 8.0, 3.0
    kx, ky, umin = 0.2, 0.3, 0.07
    kr, k1, k2, k3, k4, k5 = 0.6, 8.0, 0.15, 12.0, 15.0, 0.2
    fxi, wn, HM, HR = 0.8, 15.0, 900.0, 400.0
    gains = NesoBacksteppingGains(kr=kr, k1=k1, k2=k2, k3=k3, k4=k4, k5=k5, xi=fxi, wn=wn, H_M=HM, H_R=HR)
    vp = VehicleParams(**DISTINCT_VEHICLE).to_array()
    ap = ActuatorParams(**DISTINCT_ACTUATOR).to_array()
    gp = GuidanceParams(kx=kx, ky=ky, u_min=umin).to_array()
    x, y, psi, u, v, r, T, tau_r = 2.0, 1.0, 0.4, 1.3, -0.05, 0.03, 6.0, -1.5
    ref = [1.5, 1.2, 0.9, 0.6, 0.01, -0.02]
    xc = dict(XC0)
    cmd, dxc, sig = run_neso([x, y, psi, u, v, r, T, tau_r], ref, xc, gains=gains, vp=vp, ap=ap, gp=gp)
    d1h, d2h = xc[D1S], xc[D2S]
    # guidance
    xe, ye = x - 1.5, y - 1.2
    xe_dot = u * math.cos(psi) - v * math.sin(psi) - 0.9
    ye_dot = u * math.sin(psi) + v * math.cos(psi) - 0.6
    xd = -kx * math.tanh(xe) + 0.9
    yd = -ky * math.tanh(ye) + 0.6
    xdd = -kx * (1 - math.tanh(xe) ** 2) * xe_dot + 0.01
    ydd = -ky * (1 - math.tanh(ye) ** 2) * ye_dot - 0.02
    v_dot = M2 * (-Yv * v - a13 * u * r)
    u_d = math.sqrt(xd**2 + yd**2 - v**2)
    u_d_dot = (xd * xdd + yd * ydd - v * v_dot) / u_d
    gamma_d = math.atan2(yd, xd)
    gamma_d_dot = (xd * ydd - yd * xdd) / (xd**2 + yd**2)
    gamma_e = psi + math.atan2(v, u) - gamma_d
    u_e = u - u_d
    # surge
    f_u = M1 * (-Xu * u + a23 * v * r)
    alpha1co = (-k1 * u_e - f_u - M1 * d1h + u_d_dot) / M1
    z1 = T - xc["alpha1c"]
    tau1 = c1 * T - k2 * z1 + xc["alpha1c_dot"] - M1 * (u_e - xc["xi1"])
    D1 = sat(tau1, L1) - tau1
    # yaw
    r_s = -kr * gamma_e + gamma_d_dot
    v_s = -a13 * u * r_s / Yv
    v_c, r_c = v - v_s, r - r_s
    g_v, g_r = -M2 * Yv, -M2 * a13 * u
    alpha2co = -(k3 + g_v) * v_c / g_r
    z2 = r_c - xc["alpha2c"]
    f_r = M3 * (-Nr * r + a12 * u * v)
    alpha3co = (-k4 * z2 - f_r - M3 * d2h + xc["alpha2c_dot"] - g_r * (v_c - xc["xi3"])) / M3
    z3 = tau_r - xc["alpha3c"]
    tau2 = c2 * tau_r - k5 * z3 + xc["alpha3c_dot"] - M3 * (z2 - xc["xi4"])
    D2 = sat(tau2, L2) - tau2
    expected = dict(u_d=u_d, u_d_dot=u_d_dot, gamma_d=gamma_d, gamma_d_dot=gamma_d_dot, gamma_e=gamma_e,
                    u_e=u_e, alpha1co=alpha1co, alpha2co=alpha2co, alpha3co=alpha3co, r_s=r_s, v_s=v_s,
                    z1=z1, z2=z2, z3=z3, tau1=tau1, tau2=tau2, D1=D1, D2=D2)
    for name, val in expected.items():
        assert sig[name] == pytest.approx(val, rel=1e-10, abs=1e-12), name
    assert dxc["xi1"] == pytest.approx(-k1 * xc["xi1"] + M1 * (xc["alpha1c"] - alpha1co) + M1 * xc["xi2"], rel=1e-10)
    assert dxc["xi2"] == pytest.approx(-k2 * xc["xi2"] + D1, rel=1e-10)
    assert dxc["xi3"] == pytest.approx(-k3 * xc["xi3"] + g_r * (xc["alpha2c"] - alpha2co) + g_r * xc["xi4"], rel=1e-10)
    assert dxc["xi4"] == pytest.approx(-k4 * xc["xi4"] + M3 * (xc["alpha3c"] - alpha3co) + M3 * xc["xi5"], rel=1e-10)
    assert dxc["xi5"] == pytest.approx(-k5 * xc["xi5"] + D2, rel=1e-10)
    two = 2 * fxi * wn
    for a, name in ((alpha1co, "alpha1c"), (alpha2co, "alpha2c"), (alpha3co, "alpha3c")):
        rate = wn**2 / two * (HM * math.tanh(a / HM) - xc[name])
        assert dxc[name] == xc[name + "_dot"]
        assert dxc[name + "_dot"] == pytest.approx(two * (HR * math.tanh(rate / HR) - xc[name + "_dot"]), rel=1e-10)
    # observers with these parameters (defaults of Table 3 for the NESO gains)
    x11t = xc[X11] - u_e
    assert dxc[X11] == pytest.approx(
        M1 * d1h - 40 * 100 * x11t + M1 * (-Xu * u + a23 * v * r + T) - u_d_dot, rel=1e-10)
    x21t = xc[X21] - r
    assert dxc[X21] == pytest.approx(
        -M3 * Nr * xc[X21] + M3 * d2h + M3 * (a12 * u * v + tau_r) - 40 * 100 * x21t, rel=1e-10)
    assert dxc[D1S] == pytest.approx(-40 * 200 * math.tanh(40 * 100 * x11t), rel=1e-10)
    assert dxc[D2S] == pytest.approx(-40 * 400 * math.tanh(40 * 100 * x21t), rel=1e-10)


def test_no_neso_equals_neso_with_zero_estimates():
    xp = [2.0, 1.0, 0.4, 1.3, -0.05, 0.03, 6.0, -1.5]
    ref = [1.5, 1.2, 0.9, 0.6, 0.01, -0.02]
    xc = dict(XC0, **{D1S: 0.0, D2S: 0.0})
    cmd_n, dxc_n, sig_n = run_neso(xp, ref, xc)
    cmd_b, dxc_b, sig_b = run_no_neso(xp, ref, {k: xc[k] for k in STATES_BS})
    assert cmd_n[0] == cmd_b[0] and cmd_n[1] == cmd_b[1]
    for name in STATES_BS:
        assert dxc_n[name] == dxc_b[name], name
    for name in SIGNALS:
        assert sig_n[name] == sig_b[name], name
    # and the estimates do matter: nonzero estimates change both commands (via alpha1co / alpha3co)
    xc2 = dict(xc, **{D1S: 0.4, D2S: 0.1})
    _, dxc_2, sig_2 = run_neso(xp, ref, xc2)
    assert sig_2["alpha1co"] == pytest.approx(sig_b["alpha1co"] - 0.4, rel=1e-12)  # - M1 d1^ / M1
    assert sig_2["alpha3co"] == pytest.approx(sig_b["alpha3co"] - 0.1, rel=1e-12)  # - M3 d2^ / M3


def test_neso_state_layout():
    """The controller states as logged (controller/NAME), written out: the observer's first."""
    backstepping = ("alpha1c", "alpha1c_dot", "alpha2c", "alpha2c_dot", "alpha3c", "alpha3c_dot",
                    "xi1", "xi2", "xi3", "xi4", "xi5")
    assert NESO_BACKSTEPPING.states == ("x11_hat", "d1_hat", "x21_hat", "d2_hat", *backstepping)
    assert NO_NESO.states == backstepping


@pytest.mark.parametrize("m1_scaling", [True, False])
def test_observer_derivatives_in_controller_match_neso_rhs(m1_scaling):
    xp = [2.0, 1.0, 0.4, 1.3, -0.05, 0.03, 6.0, -1.5]
    ref = [1.5, 1.2, 0.9, 0.6, 0.01, -0.02]
    # errors small enough that tanh is not saturated (g kth x~ ~ 0.4)
    g0 = _guidance(xp, ref)
    xc = dict(XC0, **{X11: g0["u_e"] + 1e-4, X21: 0.03 - 0.5e-4})
    gains = NesoBacksteppingGains()
    opts = NesoBacksteppingOptions(neso1_m1_scaling=m1_scaling)
    _, dxc, sig = run_neso(xp, ref, xc, gains=gains, options=opts)
    u, v, r, T, tau_r = 1.3, -0.05, 0.03, 6.0, -1.5
    e1 = neso1_rhs(xc[X11], xc[D1S], sig["u_e"], 0.25 * (-20 * u + 60 * v * r + T),
                   sig["u_d_dot"], 0.25, 40.0, 100.0, 100.0, 200.0, m1_scaling)
    e2 = neso2_rhs(xc[X21], xc[D2S], r, 0.2 * (20 * u * v + tau_r), 0.2, 30.0,
                   40.0, 100.0, 100.0, 400.0)
    assert (dxc[X11], dxc[D1S]) == (approx(e1[0]), approx(e1[1]))
    assert (dxc[X21], dxc[D2S]) == (approx(e2[0]), approx(e2[1]))
    # by hand: x11^' = gain x12^ - 4000 x~11 + M1(...) - u_d' with x~11 = 1e-4
    gain = 0.25 if m1_scaling else 1.0
    hand = gain * 0.4 - 4000 * 1e-4 + 0.25 * (-26.0 - 0.09 + 6.0) - g0["u_d_dot"]
    assert dxc[X11] == pytest.approx(hand, rel=1e-8)
    # x21^' = -6 x21^ + 0.2*0.1 + 0.2 (20*1.3*(-0.05) - 1.5) - 4000*(-0.5e-4)
    hand2 = -6.0 * (0.03 - 0.5e-4) + 0.02 + 0.2 * (-1.3 - 1.5) + 0.2
    assert dxc[X21] == pytest.approx(hand2, rel=1e-8)
    assert dxc[D2S] == pytest.approx(-16000.0 * math.tanh(-0.2), rel=1e-8)
