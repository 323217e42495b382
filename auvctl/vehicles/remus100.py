"""REMUS 100 in the horizontal plane (surge, sway, yaw) from published coefficients.

Default set: Prestero (2001), "Verification of a six-degree of freedom simulation model for the REMUS
autonomous underwater vehicle", MIT/WHOI MS thesis: the measured vehicle (m = 30.48 kg, Iz = 3.45 kg m^2)
with explicit dimensional coefficients (his appendix Tables B.1 and C.2-C.10). Second set:
``Remus100Params.fossen2021()``, the spheroid-based model of Fossen's Handbook (2021, Sec. 8.4.2) as
coded in PythonVehicleSimulator (``vehicles/remus100.py``, commit c717e07) and MSS ``VESSELS/remus100.m``,
reduced to 3 DOF and checked against PVS's accelerations (tests/vehicles/test_remus100.py). docs/vehicles.md lists
every number with its source.

Equations (SNAME notation, body axes at the centre of buoyancy, x_g = y_g = 0):

    M nu' + C_RB(nu) nu + C_A(nu) nu = tau_hydro + tau,          nu = (u, v, r)
    M = [[m - X_udot, 0, 0], [0, m - Y_vdot, -Y_rdot], [0, -N_vdot, Iz - N_rdot]]

C_RB, C_A as in Fossen (2021, eqs. 6.x; Prestero's "added mass cross terms" X_vr = -Y_vdot, X_rr = -Y_rdot,
Y_ura = X_udot, N_uva = Y_vdot - X_udot (Munk moment), N_ura = Y_rdot). tau_hydro holds the linear
(faded by exp(-c U) in surge and sway), quadratic, cross-flow (constant coefficients, or the strip sum
over the hull) and lift terms; tau = (T + X_rudder + d1, Y_rudder, tau_r + d2) with the actuator states
T, tau_r clipped to the thrust and rudder limits. With U_s^2 = u^2 + s v^2 (s = 0 Prestero, 1 PVS), the
rudder angle delta_r makes the yaw moment tau_r = N_uudr U_s^2 delta_r, the side force
(Y_uudr / N_uudr) tau_r and the drag X_uudd U_s^2 delta_r^2, and |tau_r| <= |N_uudr| delta_max U_s^2.
The first-order actuators of eq. (29) are kept (rows 6, 7).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field, model_validator

from auvctl.core.strict import StrictModel
from auvctl.physics.kinematics import planar_kinematics, planar_kinematics_jacobian
from auvctl.physics.lumped import ActuatorParams, VehicleParams
from auvctl.physics.saturation import sat_slope
from auvctl.vehicles.base import JP, VehicleSpec

_P = "Prestero (2001) thesis"
_MSS = "MSS VESSELS/remus100.m (rev. 2024-02-13)"
_PVS = "PythonVehicleSimulator vehicles/remus100.py (commit c717e07)"


class Remus100Params(StrictModel):
    """Dimensional coefficients of the REMUS 100 horizontal-plane model (SI units; Prestero 2001 by default).

    Hydrodynamic derivatives follow SNAME signs: a damping term like X_uu u|u| opposes motion when X_uu < 0.
    The lift fields hold only the lift parts (body + fins); the added-mass parts of Prestero's combined
    Y_ur, N_uv, N_ur are computed from the added masses (C_A), so mass mismatch and damping mismatch act
    on the right physics. The last seven fields hold the terms of Fossen's model (``fossen2021``) that
    constant coefficients cannot; their defaults switch them off, leaving Prestero's equations.
    """

    # rigid body and added mass (the mass matrix)
    m: float = Field(30.48, gt=0, description=f"mass [kg]; {_P} (30.48 kg = W/g, W = 299 N)")
    Iz: float = Field(3.45, gt=0, description=f"yaw moment of inertia about the CB [kg m^2]; {_P} (Izz)")
    X_udot: float = Field(-0.93, le=0, description=f"surge added mass [kg]; {_P} Table C.5 (X_udot = -9.30e-1)")
    Y_vdot: float = Field(-35.5, le=0, description=f"sway added mass [kg]; {_P} Table C.5 (Y_vdot = -3.55e1)")
    Y_rdot: float = Field(1.93, description=f"sway-yaw added mass [kg m/rad]; {_P} Table C.5 (Y_rdot = 1.93)")
    N_vdot: float = Field(1.93, description=f"yaw-sway added mass [kg m]; {_P} Table C.5 (N_vdot = 1.93)")
    N_rdot: float = Field(-4.88, le=0, description=f"yaw added inertia [kg m^2/rad]; {_P} Table C.5 (N_rdot = -4.88)")
    # linear damping (none in Prestero's model; SNAME sign: force X_u u)
    X_u: float = Field(0.0, le=0, description="linear surge damping [kg/s]; 0 in Prestero (no linear terms)")
    Y_v: float = Field(0.0, le=0, description="linear sway damping [kg/s]; 0 in Prestero (no linear terms)")
    N_r: float = Field(0.0, le=0, description="linear yaw damping [kg m^2/s]; 0 in Prestero (no linear terms)")
    # quadratic drag
    X_uu: float = Field(-1.62, lt=0, description=f"axial drag, force X_uu u|u| [kg/m]; {_P} (axial drag coefficient)")
    Y_vv: float = Field(-131.0, le=0, description=(
        f"sway cross-flow drag, Y_vv v|v| [kg/m]; {_P} Table C.2 prints -1.31e3 but Z_ww = -1.31e2 on an "
        "axisymmetric hull, and his cross-flow formula gives about -130: -131 (see prestero2001_as_printed)"))
    Y_rr: float = Field(0.632, description=f"sway cross-flow drag, Y_rr r|r| [kg m/rad^2]; {_P} Table C.2")
    N_vv: float = Field(-3.18, description=f"yaw cross-flow drag, N_vv v|v| [kg]; {_P} Table C.2")
    N_rr: float = Field(-94.0, le=0, description=f"yaw cross-flow drag, N_rr r|r| [kg m^2/rad^2]; {_P} Table C.2")
    # lift (body and fins), the added-mass parts left out
    Y_uv_lift: float = Field(-28.6, description=(
        f"sway lift, Y_uv u v [kg/m]; {_P} combined Y_uv (Table B.1, body and fin lift; no added-mass part)"))
    Y_ur_lift: float = Field(6.15, description=(
        f"sway fin lift, Y_urf u r [kg/rad]; {_P} Table C.10 (Y_urf); combined Y_ur = X_udot + Y_urf = 5.22"))
    N_uv_lift: float = Field(10.62, description=(
        f"yaw body + fin lift, u v [kg]; {_P} Tables C.4, C.10: N_uvb 4.47 + N_uvf 6.15; "
        "combined N_uv = (Y_vdot - X_udot) + 10.62 = -23.95 (Table B.1: -24.0)"))
    N_ur_lift: float = Field(-3.93, description=(
        f"yaw fin lift, N_urf u r [kg m/rad]; {_P} Table C.10 (N_urf); combined N_ur = Y_rdot + N_urf = -2.0"))
    # rudder and propeller
    Y_uudr: float = Field(9.64, description=f"rudder side force, Y_uudr u^2 delta_r [kg/(m rad)]; {_P} Table C.10")
    N_uudr: float = Field(-6.15, description=f"rudder yaw moment, N_uudr u^2 delta_r [kg/rad]; {_P} Table C.10")
    delta_max: float = Field(math.radians(20.0), gt=0, le=math.pi / 2, description=(
        f"rudder angle limit [rad] (20 deg); {_MSS}, max_ui (30 deg in its 2022 revision; {_PVS}: 15 deg "
        f"since February 2024); no value confirmed in {_P}"))
    T_max: float = Field(10.125, gt=0, description=(
        "propeller thrust limit |T| at rest [N] (forward: T_max - T_max_slope U): the drag -X_uu u_max^2 at the "
        f"REMUS 100 top speed u_max = 2.5 m/s ({_MSS} header: 2.5 m/s at 1525 rpm); {_P} Table C.9: "
        "X_prop = 3.86 N at cruise (1.54 m/s)"))
    added_mass_coriolis: float = Field(1.0, ge=0, le=1, description=(
        "weight of the added-mass Coriolis and Munk terms C_A(nu) nu [-]: 1 keeps them (Prestero); "
        f"0 drops them, as {_MSS} does"))
    # terms of Fossen's model that constant coefficients cannot hold; each is off (0) in Prestero's set
    linear_fade: float = Field(0.0, ge=0, description=(
        f"fading rate c of the linear surge and sway damping X_u e^(-c U) u, Y_v e^(-c U) v [s/m], U = (u^2 + "
        f"v^2)^(1/2); 0 (no fading; {_P} has no linear terms); {_PVS}: 3 s/m"))
    sway_in_speed: float = Field(0.0, ge=0, le=1, description=(
        "weight s of v^2 in the speed U_s^2 = u^2 + s v^2 of the axial drag X_uu U_s^2 sign(u) and of the "
        f"rudder (force, drag and limit) [-]; 0: u^2, as {_P} writes them; 1: u^2 + v^2, as {_PVS}"))
    X_uudd: float = Field(0.0, le=0, description=(
        f"rudder drag X_uudd U_s^2 delta_r^2 [kg/(m rad^2)]; 0 in {_P} (not modelled); "
        f"{_PVS}: -1/2 rho A_r CL_delta"))
    crossflow_cf: float = Field(0.0, ge=0, description=(
        "1/2 rho D Cd_2D of the cross-flow strip sum -cf dx sum_k (1, x_k) |v + x_k r| (v + x_k r) over the hull "
        f"[kg/m^2]; 0: no strip sum ({_P}'s cross-flow drag is Y_vv, Y_rr, N_vv, N_rr)"))
    hull_length: float = Field(1.33, gt=0, description=(
        f"hull length L of the strip sum, x_k from -L/2 to L/2 [m]; {_P}: 1.33 m (used only when crossflow_cf > 0)"))
    crossflow_strips: int = Field(20, ge=1, le=1000, description=(
        "n: the strip sum takes the n + 1 points x_k = -L/2 + k L/n, each of weight dx = L/n, so its sway part "
        f"spans (n + 1) L / n [-]; {_PVS} (lib/gnc.py crossFlowDrag): n = 20"))
    T_max_slope: float = Field(0.0, ge=0, description=(
        "fall of the forward thrust limit with speed, max(T_max - T_max_slope U, 0) [N s/m]; reverse thrust "
        f"stays -T_max; 0 in {_P}; {_PVS}: its K_T map at the rpm limit (1525 rpm)"))

    @model_validator(mode="after")
    def _invertible(self) -> Remus100Params:
        """The mass matrix must be positive definite and the rudder must act."""
        if self.m - self.X_udot <= 0:
            raise ValueError("m - X_udot must be > 0")
        a, d = self.m - self.Y_vdot, self.Iz - self.N_rdot
        if a <= 0 or d <= 0 or a * d - self.Y_rdot * self.N_vdot <= 0:
            raise ValueError("the sway-yaw mass block [[m - Y_vdot, -Y_rdot], [-N_vdot, Iz - N_rdot]] must be "
                             "positive definite")
        if self.N_uudr == 0.0:
            raise ValueError("N_uudr must be nonzero (the rudder is the only yaw actuator)")
        return self

    @classmethod
    def prestero2001_as_printed(cls) -> Remus100Params:
        """Prestero's coefficients with Y_vv = -1310 kg/m exactly as his table prints it."""
        return cls(Y_vv=-1310.0)

    @classmethod
    def fossen2021(cls) -> Remus100Params:
        """Fossen's spheroid-based REMUS 100 (Handbook 2021 Sec. 8.4.2) as PythonVehicleSimulator codes it
        (commit c717e07, reduced to 3 DOF): spheroid mass and Lamb's added masses, linear damping
        M_ii / T_i faded by exp(-3 U) in surge and sway, yaw damping (Iz + A66) / 1 s, axial drag Cd = 0.42
        on u^2 + v^2, PVS's 21-point cross-flow strip sum, rudder force and drag on u^2 + v^2 limited at
        15 deg, no sideslip lift, no C_A terms, the thrust limit of its propeller map at 1525 rpm.

        Left out (docs/vehicles.md): the sway-roll and surge-pitch couplings m z_g (roll and pitch are not
        modelled); the propeller's rpm dynamics (the plant takes the thrust T of eq. 29).
        """
        rho, length, diam = 1026.0, 1.6, 0.19  # PVS: rho, L, diam
        a, b = length / 2, diam / 2  # spheroid semi-axes
        mass = 4.0 / 3.0 * math.pi * rho * a * b * b  # PVS spheroid mass
        iz = mass * (a * a + b * b) / 5.0
        e = math.sqrt(1.0 - (b / a) ** 2)  # eccentricity; Lamb's k-factors (Lamb 1932; Fossen 2021 Sec. 8.4.2)
        log_e = math.log((1 + e) / (1 - e))
        alpha0 = 2.0 * (1 - e * e) / e ** 3 * (0.5 * log_e - e)
        beta0 = 1.0 / e ** 2 - (1 - e * e) / (2 * e ** 3) * log_e
        k1 = alpha0 / (2 - alpha0)
        k2 = beta0 / (2 - beta0)
        k_prime = e ** 4 * (beta0 - alpha0) / ((2 - e * e) * (2 * e * e - (2 - e * e) * (beta0 - alpha0)))
        m11, m22, m66 = mass * (1 + k1), mass * (1 + k2), iz * (1 + k_prime)  # the mass matrix' diagonal
        t_surge, t_sway, t_yaw = 20.0, 20.0, 1.0  # PVS low-speed damping time constants [s]
        cd_axial = 0.42  # Allen et al. (2000) via PVS
        cd_2d = 1.1977  # Hoerner's 2D cross-flow coefficient at B/2T = 0.5 (PVS Hoerner table, interpolated)
        cl_rudder, area_rudder, x_rudder = 0.5, 2 * 0.00665, -a  # PVS CL_delta_r, A_r, x_r
        y_rudder = -0.5 * rho * area_rudder * cl_rudder  # PVS Y_r = -0.5 rho U_rh^2 A_r CL delta_r (X_r: delta_r^2)
        x_uu = -0.5 * rho * cd_axial * math.pi * b * b
        # propeller (PVS, Allen et al. 2000): X = (1 - t) rho D^4 (K_T0 n^2 + (K_Tmax - K_T0)/J_max (0.944 U/D) n)
        d_prop, t_prop, kt0, kt_max, j_max, n_max = 0.14, 0.1, 0.4566, 0.1798, 0.6632, 1525.0 / 60.0
        thrust_unit = (1 - t_prop) * rho * d_prop ** 4
        return cls(
            m=mass, Iz=iz, X_udot=-k1 * mass, Y_vdot=-k2 * mass, Y_rdot=0.0, N_vdot=0.0, N_rdot=-k_prime * iz,
            X_u=-m11 / t_surge, Y_v=-m22 / t_sway, N_r=-m66 / t_yaw, linear_fade=3.0,  # yaw damping not faded
            X_uu=x_uu, sway_in_speed=1.0,
            Y_vv=0.0, Y_rr=0.0, N_vv=0.0, N_rr=0.0,  # all cross-flow drag is in the strip sum
            crossflow_cf=0.5 * rho * diam * cd_2d, hull_length=length, crossflow_strips=20,
            Y_uv_lift=0.0, Y_ur_lift=0.0, N_uv_lift=0.0, N_ur_lift=0.0,  # PVS lift acts in the vertical plane only
            Y_uudr=y_rudder, N_uudr=x_rudder * y_rudder, X_uudd=y_rudder, delta_max=math.radians(15.0),
            T_max=thrust_unit * kt0 * n_max ** 2,
            T_max_slope=thrust_unit * (kt0 - kt_max) / j_max * 0.944 / d_prop * n_max,
            added_mass_coriolis=0.0,
        )


# Indices into the packed parameter array (``Remus100Params.to_array``: field order).
(MASS, IZ, XUD, YVD, YRD, NVD, NRD, XU, YV, NR, XUU, YVV, YRR, NVV, NRR,
 YUVL, YURL, NUVL, NURL, YUUDR, NUUDR, DELTA_MAX, T_MAX, CA_ON,
 FADE, SWAY_IN_SPEED, XUUDD, CF, HULL_L, N_STRIPS, T_SLOPE) = range(31)
N_PARAMS = 31
# Indices into the packed actuator parameter array (order of auvctl.physics.lumped.ActuatorParams' fields).
C1, C2, TAU1_MAX, TAU2_MAX = range(4)


def remus100_yaw_limit(params: Remus100Params, u: float, v: float = 0.0) -> float:
    """Largest yaw moment the rudder can make at surge and sway speeds u, v [m/s]:
    |N_uudr| delta_max U_s^2 [N m], U_s^2 = u^2 + s v^2 (s = ``sway_in_speed``)."""
    return abs(params.N_uudr) * params.delta_max * (u * u + params.sway_in_speed * v * v)


def remus100_thrust_limit(params: Remus100Params, speed: float) -> float:
    """Largest forward thrust at speed U [m/s] through the water: max(T_max - T_max_slope U, 0) [N]."""
    return max(params.T_max - params.T_max_slope * speed, 0.0)


def remus100_crossflow_Y_vv(params: Remus100Params) -> float:
    """The pure-sway part of the cross-flow strip sum, an effective Y_vv v|v| [kg/m]: -cf (n + 1) L / n
    (PVS's 21 points of weight L/20 span 1.05 L)."""
    n = params.crossflow_strips
    return -params.crossflow_cf * params.hull_length * (n + 1) / n


def remus100_accelerations(vp: np.ndarray, X: float, Y: float, N: float) -> tuple[float, float, float]:
    """(u', v', r') [m/s^2, m/s^2, rad/s^2] = M^-1 (X, Y, N) for forces X, Y [N] and moment N [N m]: surge alone, the
    sway-yaw 2x2 block of the mass matrix by Cramer's rule (linear: the Jacobian maps its partials through it)."""
    m = vp[MASS]
    a11 = m - vp[YVD]
    a12 = -vp[YRD]
    a21 = -vp[NVD]
    a22 = vp[IZ] - vp[NRD]
    det = a11 * a22 - a12 * a21
    return X / (m - vp[XUD]), (a22 * Y - a12 * N) / det, (a11 * N - a21 * Y) / det


def remus100_speed_terms(vp: np.ndarray, u: float, v: float) -> tuple[float, float, float, float, float]:
    """What the REMUS's forces and actuator limits read of its speed through the water (surge u, sway v [m/s]):
    U [m/s], U_s^2 = u^2 + s v^2 of the axial drag and the rudder [m^2/s^2], the fading exp(-c U) of the linear
    surge and sway damping [-], the forward thrust limit before its floor at 0, T_max - T_max_slope U [N] (thrust:
    -T_max <= T <= max(that, 0)), and the rudder's moment limit |N_uudr| delta_max U_s^2 [N m]. One place for the
    right-hand side and its Jacobian, which must take the same side of each clip."""
    speed = math.sqrt(u * u + v * v)
    s_v = vp[SWAY_IN_SPEED]
    k_n = abs(vp[NUUDR]) * vp[DELTA_MAX]
    return (speed, u * u + s_v * v * v, math.exp(-vp[FADE] * speed), vp[T_MAX] - vp[T_SLOPE] * speed,
            k_n * u * u + k_n * s_v * v * v)


def remus100_rhs(
    xp: np.ndarray, tau1: float, tau2: float, d1: float, d2: float,
    vp: np.ndarray, ap: np.ndarray, dxp: np.ndarray,
) -> None:
    """Write d/dt of the plant state ``xp`` (x, y, psi, u, v, r, T, tau_r) into ``dxp``; numba's subset."""
    planar_kinematics(xp, dxp)  # eq. (1)
    u = xp[3]
    v = xp[4]
    r = xp[5]
    T = xp[6]
    tau_r = xp[7]

    m = vp[MASS]
    xud = vp[XUD]
    yvd = vp[YVD]
    yrd = vp[YRD]
    ca = vp[CA_ON]
    s_v = vp[SWAY_IN_SPEED]
    speed, us2, fade, forward, n_lim = remus100_speed_terms(vp, u, v)
    t_lim = vp[T_MAX]
    t_app = min(max(T, -t_lim), max(forward, 0.0))
    n_app = min(max(tau_r, -n_lim), n_lim)
    y_rud = vp[YUUDR] / vp[NUUDR] * n_app  # side force of the same rudder angle [N]
    delta = n_app / (vp[NUUDR] * us2) if us2 > 0.0 else 0.0  # the rudder angle [rad]
    x_rud = vp[XUUDD] * us2 * delta * delta  # rudder drag [N]

    # cross-flow strip sum over the hull (PVS crossFlowDrag): -cf dx sum_k (1, x_k) |v + x_k r| (v + x_k r)
    y_cf = 0.0
    n_cf = 0.0
    cf = vp[CF]
    if cf > 0.0:
        n_strips = int(vp[N_STRIPS])
        dx = vp[HULL_L] / n_strips
        for k in range(n_strips + 1):
            xk = -0.5 * vp[HULL_L] + k * dx
            w = v + xk * r
            y_cf += abs(w) * w
            n_cf += xk * abs(w) * w
        y_cf *= -cf * dx
        n_cf *= -cf * dx

    # forces [N] and moment [N m]: rigid-body Coriolis, added-mass Coriolis/Munk (C_A), damping, lift
    X = (m * v * r + ca * (-yvd * v * r - yrd * r * r)  # Prestero X_vr = -Y_vdot, X_rr = -Y_rdot
         + vp[XU] * fade * u
         + vp[XUU] * u * abs(u) + vp[XUU] * s_v * math.copysign(v * v, u)  # X_uu U_s^2 sign(u)
         + t_app + x_rud + d1)
    Y = (-m * u * r + ca * xud * u * r  # Prestero Y_ura = X_udot
         + vp[YV] * fade * v + vp[YVV] * v * abs(v) + vp[YRR] * r * abs(r) + y_cf
         + vp[YUVL] * u * v + vp[YURL] * u * r + y_rud)
    N = (ca * ((yvd - xud) * u * v + yrd * u * r)  # Munk moment N_uva = Y_vdot - X_udot; N_ura = Y_rdot
         + vp[NR] * r + vp[NVV] * v * abs(v) + vp[NRR] * r * abs(r) + n_cf
         + vp[NUVL] * u * v + vp[NURL] * u * r + n_app + d2)

    dxp[3], dxp[4], dxp[5] = remus100_accelerations(vp, X, Y, N)

    lim1 = ap[TAU1_MAX]
    lim2 = ap[TAU2_MAX]
    dxp[6] = -ap[C1] * T + min(max(tau1, -lim1), lim1)  # eq. (29), sat of eq. (19)
    dxp[7] = -ap[C2] * tau_r + min(max(tau2, -lim2), lim2)


def remus100_jacobian(
    xp: np.ndarray, tau1: float, tau2: float, d1: float, d2: float,
    vp: np.ndarray, ap: np.ndarray, jp: np.ndarray,
) -> None:
    """The partials of ``remus100_rhs`` over the plant state, tau1, tau2, d1, d2 (``JP``) into ``jp`` (zeroed), term
    by term of it: rows 3-5 first hold those of the forces X, Y, N, then M^-1 is applied. At a kink (a clip's
    edge, |.| at 0, U = 0) the side the rhs's own comparison takes."""
    planar_kinematics_jacobian(xp, jp)  # eq. (1)
    u = xp[3]
    v = xp[4]
    r = xp[5]
    T = xp[6]
    tau_r = xp[7]

    m = vp[MASS]
    xud = vp[XUD]
    yvd = vp[YVD]
    yrd = vp[YRD]
    ca = vp[CA_ON]
    s_v = vp[SWAY_IN_SPEED]
    speed, us2, fade, forward, n_lim = remus100_speed_terms(vp, u, v)  # the rhs's own: the same clip branches
    du_speed = u / speed if speed > 0.0 else 0.0  # dU/du, dU/dv
    dv_speed = v / speed if speed > 0.0 else 0.0
    du_fade = -vp[FADE] * fade * du_speed
    dv_fade = -vp[FADE] * fade * dv_speed
    # the thrust clip: T, -T_max, or the forward limit max(T_max - T_max_slope U, 0)
    t_lim = vp[T_MAX]
    upper = max(forward, 0.0)
    dT_app = du_tapp = dv_tapp = 0.0
    if max(T, -t_lim) > upper:  # the rhs's min takes the forward limit
        if forward > 0.0:
            du_tapp = -vp[T_SLOPE] * du_speed
            dv_tapp = -vp[T_SLOPE] * dv_speed
    elif T > -t_lim:
        dT_app = 1.0
    # the rudder's clip |tau_r| <= n_lim = k_n U_s^2, k_n = |N_uudr| delta_max
    k_n = abs(vp[NUUDR]) * vp[DELTA_MAX]
    n_app = min(max(tau_r, -n_lim), n_lim)
    dtr_napp = du_napp = dv_napp = 0.0
    if max(tau_r, -n_lim) > n_lim:
        du_napp = 2.0 * k_n * u
        dv_napp = 2.0 * k_n * s_v * v
    elif tau_r < -n_lim:
        du_napp = -2.0 * k_n * u
        dv_napp = -2.0 * k_n * s_v * v
    else:
        dtr_napp = 1.0
    ratio = vp[YUUDR] / vp[NUUDR]  # y_rud = ratio n_app
    # rudder drag x_rud = X_uudd us2 delta^2 = X_uudd n_app^2 / (N_uudr^2 us2)
    du_xrud = dv_xrud = dtr_xrud = 0.0
    if us2 > 0.0:
        q = vp[XUUDD] / (vp[NUUDR] * vp[NUUDR])
        g = 2.0 * q * n_app / us2  # d x_rud / d n_app
        w = -q * n_app * n_app / (us2 * us2)  # d x_rud / d us2
        du_xrud = g * du_napp + w * 2.0 * u
        dv_xrud = g * dv_napp + w * 2.0 * s_v * v
        dtr_xrud = g * dtr_napp
    # the cross-flow strip sum: d(|w| w)/dw = 2 |w|, w = v + x_k r
    dv_ycf = dr_ycf = dv_ncf = dr_ncf = 0.0
    cf = vp[CF]
    if cf > 0.0:
        n_strips = int(vp[N_STRIPS])
        dx = vp[HULL_L] / n_strips
        for k in range(n_strips + 1):
            xk = -0.5 * vp[HULL_L] + k * dx
            a = 2.0 * abs(v + xk * r)
            dv_ycf += a
            dr_ycf += xk * a
            dv_ncf += xk * a
            dr_ncf += xk * xk * a
        dv_ycf *= -cf * dx
        dr_ycf *= -cf * dx
        dv_ncf *= -cf * dx
        dr_ncf *= -cf * dx

    # X (row 3), Y (row 4), N (row 5), as remus100_rhs writes them
    sign_u = math.copysign(1.0, u)
    jp[3, JP.u] = vp[XU] * (fade + u * du_fade) + 2.0 * vp[XUU] * abs(u) + du_tapp + du_xrud
    jp[3, JP.v] = (m * r - ca * yvd * r + vp[XU] * u * dv_fade + 2.0 * vp[XUU] * s_v * sign_u * v + dv_tapp
                   + dv_xrud)
    jp[3, JP.r] = m * v + ca * (-yvd * v - 2.0 * yrd * r)
    jp[3, JP.T] = dT_app
    jp[3, JP.tau_r] = dtr_xrud
    jp[3, JP.d1] = 1.0
    jp[4, JP.u] = -m * r + ca * xud * r + vp[YV] * v * du_fade + vp[YUVL] * v + vp[YURL] * r + ratio * du_napp
    jp[4, JP.v] = (vp[YV] * (fade + v * dv_fade) + 2.0 * vp[YVV] * abs(v) + dv_ycf + vp[YUVL] * u
                   + ratio * dv_napp)
    jp[4, JP.r] = -m * u + ca * xud * u + 2.0 * vp[YRR] * abs(r) + dr_ycf + vp[YURL] * u
    jp[4, JP.tau_r] = ratio * dtr_napp
    jp[5, JP.u] = ca * ((yvd - xud) * v + yrd * r) + vp[NUVL] * v + vp[NURL] * r + du_napp
    jp[5, JP.v] = ca * (yvd - xud) * u + 2.0 * vp[NVV] * abs(v) + dv_ncf + vp[NUVL] * u + dv_napp
    jp[5, JP.r] = ca * yrd * u + vp[NR] + 2.0 * vp[NRR] * abs(r) + dr_ncf + vp[NURL] * u
    jp[5, JP.tau_r] = dtr_napp
    jp[5, JP.d2] = 1.0

    for j in range(jp.shape[1]):  # M nu' = (X, Y, N), linear: each column's partials through M^-1
        jp[3, j], jp[4, j], jp[5, j] = remus100_accelerations(vp, jp[3, j], jp[4, j], jp[5, j])

    jp[6, JP.T] = -ap[C1]  # eq. (29)
    jp[6, JP.tau1] = sat_slope(tau1, ap[TAU1_MAX])
    jp[7, JP.tau_r] = -ap[C2]
    jp[7, JP.tau2] = sat_slope(tau2, ap[TAU2_MAX])


def remus100_nominal(
    params: Remus100Params, U0: float = 1.5, drag: str = "tangent", lift_in_coupling: bool = False,
    v_ref: float = 0.0,
) -> VehicleParams:
    """The paper's lumped model (eq. 2) of this REMUS, linearised at cruise speed U0 [m/s].

    M1..M3 and a12, a13, a23 follow the paper's definitions (M1 = 1/(m - X_udot), a12 = Y_vdot - X_udot,
    a13 = m - X_udot, a23 = m - Y_vdot). Xu, Yv, Nr are positive damping coefficients (eq. 2 has -Xu u):
    with f = exp(-c U0) the fading of the linear damping (c = ``linear_fade``),
    Xu = -(X_u f (1 - c U0) + 2 X_uu U0) ("tangent", the slope at U0) or -(X_u f + X_uu U0) ("secant", the
    drag at U0), Yv = -(Y_v f + Y_uv U0), Nr = -(N_r + N_ur U0) with the combined (lift + added mass) Y_uv,
    N_ur. ``lift_in_coupling`` also folds the lift parts of the u r (sway) and u v (yaw) terms into a13, a12.
    ``v_ref`` > 0 [m/s] adds the describing-function slope -(8 / 3 pi) Y_vv v_ref of the sway cross-flow
    drag, Y_vv including the strip sum's pure-sway part (needed where the hull has no sway lift, as in
    ``fossen2021``, whose faded Y_v leaves Yv = 0.03 kg/s at 1.5 m/s).
    Not representable, left to the observer: v|v|, r|r| drag, the Y_rdot/N_vdot mass coupling, X_rr r^2,
    the rudder's side force, the speed-dependent rudder limit, and (tangent) the drag offset X_uu U0^2.
    """
    p = params
    if U0 <= 0:
        raise ValueError("U0 must be > 0")
    if drag not in ("tangent", "secant"):
        raise ValueError("drag must be 'tangent' or 'secant'")
    if v_ref < 0:
        raise ValueError("v_ref must be >= 0")
    ca = p.added_mass_coriolis
    fade = math.exp(-p.linear_fade * U0)
    if drag == "tangent":
        xu = -(p.X_u * fade * (1.0 - p.linear_fade * U0) + 2.0 * p.X_uu * U0)
    else:
        xu = -(p.X_u * fade + p.X_uu * U0)
    y_vv = p.Y_vv + remus100_crossflow_Y_vv(p)
    yv = -(p.Y_v * fade + p.Y_uv_lift * U0) - 8.0 / (3.0 * math.pi) * y_vv * v_ref
    nr = -(p.N_r + (ca * p.Y_rdot + p.N_ur_lift) * U0)
    if yv <= 0:
        raise ValueError(f"the lumped sway damping Yv = {yv:g} kg/s is not positive at U0 = {U0:g} m/s "
                         "(no sway lift): give v_ref > 0 to linearise the cross-flow drag")
    a12 = ca * (p.Y_vdot - p.X_udot) + 0.0  # + 0.0: no negative zero when ca = 0
    a13 = p.m - ca * p.X_udot
    a23 = p.m - ca * p.Y_vdot
    if lift_in_coupling:
        a12 += p.N_uv_lift
        a13 -= p.Y_ur_lift
    return VehicleParams(M1=1.0 / (p.m - p.X_udot), M2=1.0 / (p.m - p.Y_vdot), M3=1.0 / (p.Iz - p.N_rdot),
                         Xu=xu, Yv=yv, Nr=nr, a12=a12, a13=a13, a23=a23)


_DAMPING_FIELDS = ("X_u", "Y_v", "N_r", "X_uu", "Y_vv", "Y_rr", "N_vv", "N_rr", "crossflow_cf",
                   "Y_uv_lift", "Y_ur_lift", "N_uv_lift", "N_ur_lift")


def remus100_apply_mismatch(params: Remus100Params, mass: float, damping: float) -> Remus100Params:
    """The plant with rigid-body mass and inertia (m, Iz) times (1 + mass) and every damping and lift
    coefficient of the hull (the cross-flow strip sum's cf included) times (1 + damping); added masses, the
    fading rate, rudder and thrust data are kept."""
    if mass <= -1 or damping <= -1:
        raise ValueError("mass and damping must be > -1 (relative changes)")
    fm, fd = 1.0 + mass, 1.0 + damping
    changes = {"m": params.m * fm, "Iz": params.Iz * fm}
    changes.update({k: getattr(params, k) * fd for k in _DAMPING_FIELDS})
    return Remus100Params(**{**params.model_dump(), **changes})


def remus100_actuators(params: Remus100Params, c1: float = 0.2, c2: float = 0.2, u_ref: float = 2.5) -> ActuatorParams:
    """Actuator parameters (eq. 29) whose steady limits tau_i_max / c_i match this vehicle's: the forward
    thrust limit and the rudder's yaw moment at u_ref [m/s] (the paper's c1 = c2 = 0.2 by default)."""
    return ActuatorParams(c1=c1, c2=c2, tau1_max=c1 * remus100_thrust_limit(params, u_ref),
                          tau2_max=c2 * remus100_yaw_limit(params, u_ref))


REMUS100 = VehicleSpec(
    name="remus100",
    description="REMUS 100 AUV, surge/sway/yaw, Prestero (2001); speed-dependent rudder limit (docs/vehicles.md)",
    version="1.1",  # 1.1: the fossen2021 preset is PythonVehicleSimulator's physics (issue 16); Prestero unchanged
    params=Remus100Params,
    rhs=remus100_rhs,
    reads={  # remus100_rhs: surge alone (its rudder drag reads tau_r), sway and yaw coupled by the mass matrix
        "x": ("psi", "u", "v"), "y": ("psi", "u", "v"), "psi": ("r",),
        "u": ("u", "v", "r", "T", "tau_r", "d1"), "v": ("u", "v", "r", "tau_r", "d2"),
        "r": ("u", "v", "r", "tau_r", "d2"),
        "T": ("T", "tau1"), "tau_r": ("tau_r", "tau2"),
    },
    jacobian=remus100_jacobian,
    nominal=remus100_nominal,  # linearised at the 1.5 m/s cruise speed
    apply_mismatch=lambda params, mismatch: remus100_apply_mismatch(params, mismatch.mass, mismatch.damping),
)
