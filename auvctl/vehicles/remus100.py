"""REMUS 100 in the horizontal plane (surge, sway, yaw) from published coefficients.

Default set: Prestero (2001), "Verification of a six-degree of freedom simulation model for the REMUS
autonomous underwater vehicle", MIT/WHOI MS thesis: the measured vehicle (m = 30.48 kg, Iz = 3.45 kg m^2)
with explicit dimensional coefficients (his appendix Tables B.1 and C.2-C.10). Second set:
``Remus100Params.fossen2021()``, the spheroid-based model of Fossen's Handbook (2021, Sec. 8.4.2) as
coded in MSS ``VESSELS/remus100.m``, reduced to the same constant-coefficient form. docs/vehicles.md
lists every number with its source.

Equations (SNAME notation, body axes at the centre of buoyancy, x_g = y_g = 0):

    M nu' + C_RB(nu) nu + C_A(nu) nu = tau_hydro + tau,          nu = (u, v, r)
    M = [[m - X_udot, 0, 0], [0, m - Y_vdot, -Y_rdot], [0, -N_vdot, Iz - N_rdot]]

C_RB, C_A as in Fossen (2021, eqs. 6.x; Prestero's "added mass cross terms" X_vr = -Y_vdot, X_rr = -Y_rdot,
Y_ura = X_udot, N_uva = Y_vdot - X_udot (Munk moment), N_ura = Y_rdot). tau_hydro holds the linear,
quadratic (cross-flow) and lift terms; tau = (T + d1, Y_rudder, tau_r + d2) with the actuator states T, tau_r
clipped to the thrust and rudder limits. The rudder cannot make a pure moment: the yaw moment
tau_r = N_uudr u^2 delta_r comes with the side force Y_uudr u^2 delta_r = (Y_uudr / N_uudr) tau_r, and
|tau_r| <= |N_uudr| delta_max u^2. The first-order actuators of eq. (29) are kept (rows 6, 7).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field, model_validator

from auvctl.core.strict import StrictModel
from auvctl.physics.lumped import ActuatorParams, VehicleParams
from auvctl.vehicles.base import VehicleSpec

_P = "Prestero (2001) thesis"
_MSS = "MSS VESSELS/remus100.m (rev. 2024-02-13)"


class Remus100Params(StrictModel):
    """Dimensional coefficients of the REMUS 100 horizontal-plane model (SI units; Prestero 2001 by default).

    Hydrodynamic derivatives follow SNAME signs: a damping term like X_uu u|u| opposes motion when X_uu < 0.
    The lift fields hold only the lift parts (body + fins); the added-mass parts of Prestero's combined
    Y_ur, N_uv, N_ur are computed from the added masses (C_A), so mass mismatch and damping mismatch act
    on the right physics.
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
        f"rudder angle limit [rad] (20 deg); {_MSS}, max_ui (30 deg in its 2022 revision); no value "
        f"confirmed in {_P}"))
    T_max: float = Field(10.125, gt=0, description=(
        "propeller thrust limit |T| [N]: the drag -X_uu u_max^2 at the REMUS 100 top speed u_max = 2.5 m/s "
        f"({_MSS} header: 2.5 m/s at 1525 rpm); {_P} Table C.9: X_prop = 3.86 N at cruise (1.54 m/s)"))
    added_mass_coriolis: float = Field(1.0, ge=0, le=1, description=(
        "weight of the added-mass Coriolis and Munk terms C_A(nu) nu [-]: 1 keeps them (Prestero); "
        f"0 drops them, as {_MSS} does"))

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
        """Fossen's spheroid-based REMUS 100 (Handbook 2021 Sec. 8.4.2; MSS remus100.m, rev. 2024-02-13) in
        this constant-coefficient form: spheroid mass and Lamb's added masses, parasitic drag Cd = 0.42,
        strip-theory cross-flow drag, no sideslip lift, no C_A terms, yaw damping (Iz + A66)/T6 (T6 = 1 s).

        Approximations (docs/vehicles.md): the cross-flow strip integral is split into v|v| and r|r|
        parts; the low-speed linear surge/sway damping (faded by exp(-3 U)) is left out; the rudder
        force uses u^2 for U_rh^2; thrust is limited by the drag at 2.5 m/s rather than by rpm.
        """
        rho, length, diam = 1026.0, 1.6, 0.19  # MSS: rho, L_auv, D_auv
        a, b = length / 2, diam / 2  # spheroid semi-axes
        mass = 4.0 / 3.0 * math.pi * rho * a * b * b  # MSS spheroid.m
        iz = mass * (a * a + b * b) / 5.0
        e = math.sqrt(1.0 - (b / a) ** 2)  # eccentricity; Lamb's k-factors (Lamb 1932; Fossen 2021 Sec. 8.4.2)
        log_e = math.log((1 + e) / (1 - e))
        alpha0 = 2.0 * (1 - e * e) / e ** 3 * (0.5 * log_e - e)
        beta0 = 1.0 / e ** 2 - (1 - e * e) / (2 * e ** 3) * log_e
        k1 = alpha0 / (2 - alpha0)
        k2 = beta0 / (2 - beta0)
        k_prime = e ** 4 * (beta0 - alpha0) / ((2 - e * e) * (2 * e * e - (2 - e * e) * (beta0 - alpha0)))
        cd_axial = 0.42  # Allen et al. (2000) via MSS
        cd_2d = 1.1977  # Hoerner's 2D cross-flow coefficient at B/2T = 0.5 (MSS Hoerner table, interpolated)
        cf = 0.5 * rho * diam * cd_2d
        cl_rudder, area_rudder, x_rudder = 0.5, 2 * 0.00665, -a  # MSS CL_delta_r, A_r = 2 S_fin, x_r
        y_rudder = -0.5 * rho * area_rudder * cl_rudder  # MSS Y_r = -0.5 rho U^2 A_r CL delta_r
        x_uu = -0.5 * rho * cd_axial * math.pi * b * b
        return cls(
            m=mass, Iz=iz, X_udot=-k1 * mass, Y_vdot=-k2 * mass, Y_rdot=0.0, N_vdot=0.0, N_rdot=-k_prime * iz,
            X_u=0.0, Y_v=0.0, N_r=-(iz + k_prime * iz) / 1.0,  # MSS T6 = 1 s, not faded in rev. 2024-02-13
            X_uu=x_uu, Y_vv=-cf * length, Y_rr=0.0, N_vv=0.0, N_rr=-cf * 2.0 * a ** 5 / 5.0,
            Y_uv_lift=0.0, Y_ur_lift=0.0, N_uv_lift=0.0, N_ur_lift=0.0,  # MSS lift acts in the vertical plane only
            Y_uudr=y_rudder, N_uudr=x_rudder * y_rudder, delta_max=math.radians(20.0),
            T_max=-x_uu * 2.5 ** 2, added_mass_coriolis=0.0,
        )


# Indices into the packed parameter array (``Remus100Params.to_array``: field order).
(MASS, IZ, XUD, YVD, YRD, NVD, NRD, XU, YV, NR, XUU, YVV, YRR, NVV, NRR,
 YUVL, YURL, NUVL, NURL, YUUDR, NUUDR, DELTA_MAX, T_MAX, CA_ON) = range(24)
N_PARAMS = 24
# Indices into the packed actuator parameter array (order of auvctl.physics.lumped.ActuatorParams' fields).
C1, C2, TAU1_MAX, TAU2_MAX = range(4)


def remus100_yaw_limit(params: Remus100Params, u: float) -> float:
    """Largest yaw moment the rudder can make at surge speed u [m/s]: |N_uudr| delta_max u^2 [N m]."""
    return abs(params.N_uudr) * params.delta_max * u * u


def remus100_rhs(
    xp: np.ndarray, tau1: float, tau2: float, d1: float, d2: float,
    vp: np.ndarray, ap: np.ndarray, dxp: np.ndarray,
) -> None:
    """Write d/dt of the plant state ``xp`` (x, y, psi, u, v, r, T, tau_r) into ``dxp``; numba's subset."""
    psi = xp[2]
    u = xp[3]
    v = xp[4]
    r = xp[5]
    T = xp[6]
    tau_r = xp[7]
    c = math.cos(psi)
    s = math.sin(psi)
    dxp[0] = u * c - v * s  # eq. (1)
    dxp[1] = u * s + v * c
    dxp[2] = r

    m = vp[MASS]
    xud = vp[XUD]
    yvd = vp[YVD]
    yrd = vp[YRD]
    ca = vp[CA_ON]
    # actuator limits: thrust |T| <= T_max [N]; rudder moment |tau_r| <= |N_uudr| delta_max u^2 [N m]
    t_lim = vp[T_MAX]
    t_app = min(max(T, -t_lim), t_lim)
    n_lim = abs(vp[NUUDR]) * vp[DELTA_MAX] * u * u
    n_app = min(max(tau_r, -n_lim), n_lim)
    y_rud = vp[YUUDR] / vp[NUUDR] * n_app  # side force of the same rudder angle [N]

    # forces [N] and moment [N m]: rigid-body Coriolis, added-mass Coriolis/Munk (C_A), damping, lift
    X = (m * v * r + ca * (-yvd * v * r - yrd * r * r)  # Prestero X_vr = -Y_vdot, X_rr = -Y_rdot
         + vp[XU] * u + vp[XUU] * u * abs(u) + t_app + d1)
    Y = (-m * u * r + ca * xud * u * r  # Prestero Y_ura = X_udot
         + vp[YV] * v + vp[YVV] * v * abs(v) + vp[YRR] * r * abs(r)
         + vp[YUVL] * u * v + vp[YURL] * u * r + y_rud)
    N = (ca * ((yvd - xud) * u * v + yrd * u * r)  # Munk moment N_uva = Y_vdot - X_udot; N_ura = Y_rdot
         + vp[NR] * r + vp[NVV] * v * abs(v) + vp[NRR] * r * abs(r)
         + vp[NUVL] * u * v + vp[NURL] * u * r + n_app + d2)

    # M nu' = (X, Y, N): surge alone, the sway-yaw 2x2 block by Cramer's rule
    dxp[3] = X / (m - xud)
    a11 = m - yvd
    a12 = -yrd
    a21 = -vp[NVD]
    a22 = vp[IZ] - vp[NRD]
    det = a11 * a22 - a12 * a21
    dxp[4] = (a22 * Y - a12 * N) / det
    dxp[5] = (a11 * N - a21 * Y) / det

    lim1 = ap[TAU1_MAX]
    lim2 = ap[TAU2_MAX]
    dxp[6] = -ap[C1] * T + min(max(tau1, -lim1), lim1)  # eq. (29), sat of eq. (19)
    dxp[7] = -ap[C2] * tau_r + min(max(tau2, -lim2), lim2)


def remus100_nominal(
    params: Remus100Params, U0: float = 1.5, drag: str = "tangent", lift_in_coupling: bool = False,
    v_ref: float = 0.0,
) -> VehicleParams:
    """The paper's lumped model (eq. 2) of this REMUS, linearised at cruise speed U0 [m/s].

    M1..M3 and a12, a13, a23 follow the paper's definitions (M1 = 1/(m - X_udot), a12 = Y_vdot - X_udot,
    a13 = m - X_udot, a23 = m - Y_vdot). Xu, Yv, Nr are positive damping coefficients (eq. 2 has -Xu u):
    Xu = -(X_u + 2 X_uu U0) ("tangent", the slope at U0) or -(X_u + X_uu U0) ("secant", the drag at U0),
    Yv = -(Y_v + Y_uv U0), Nr = -(N_r + N_ur U0) with the combined (lift + added mass) Y_uv, N_ur.
    ``lift_in_coupling`` also folds the lift parts of the u r (sway) and u v (yaw) terms into a13, a12.
    ``v_ref`` > 0 [m/s] adds the describing-function slope -(8 / 3 pi) Y_vv v_ref of the sway cross-flow
    drag (needed where the hull has no sway lift, as in ``fossen2021``).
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
    slope = 2.0 if drag == "tangent" else 1.0
    xu = -(p.X_u + slope * p.X_uu * U0)
    yv = -(p.Y_v + p.Y_uv_lift * U0) - 8.0 / (3.0 * math.pi) * p.Y_vv * v_ref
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


_DAMPING_FIELDS = ("X_u", "Y_v", "N_r", "X_uu", "Y_vv", "Y_rr", "N_vv", "N_rr",
                   "Y_uv_lift", "Y_ur_lift", "N_uv_lift", "N_ur_lift")


def remus100_apply_mismatch(params: Remus100Params, mass: float, damping: float) -> Remus100Params:
    """The plant with rigid-body mass and inertia (m, Iz) times (1 + mass) and every damping and lift
    coefficient of the hull times (1 + damping); added masses, rudder and thrust data are kept."""
    if mass <= -1 or damping <= -1:
        raise ValueError("mass and damping must be > -1 (relative changes)")
    fm, fd = 1.0 + mass, 1.0 + damping
    changes = {"m": params.m * fm, "Iz": params.Iz * fm}
    changes.update({k: getattr(params, k) * fd for k in _DAMPING_FIELDS})
    return Remus100Params(**{**params.model_dump(), **changes})


def remus100_actuators(params: Remus100Params, c1: float = 0.2, c2: float = 0.2, u_ref: float = 2.5) -> ActuatorParams:
    """Actuator parameters (eq. 29) whose steady limits tau_i_max / c_i match this vehicle's: the thrust
    limit T_max and the rudder's yaw moment at u_ref [m/s] (the paper's c1 = c2 = 0.2 by default)."""
    return ActuatorParams(c1=c1, c2=c2, tau1_max=c1 * params.T_max, tau2_max=c2 * remus100_yaw_limit(params, u_ref))


REMUS100 = VehicleSpec(
    name="remus100",
    description="REMUS 100 AUV, surge/sway/yaw, Prestero (2001); speed-dependent rudder limit (docs/vehicles.md)",
    version="1.0",
    params=Remus100Params,
    rhs=remus100_rhs,
    nominal=remus100_nominal,  # linearised at the 1.5 m/s cruise speed
    apply_mismatch=lambda params, mismatch: remus100_apply_mismatch(params, mismatch.mass, mismatch.damping),
)
