# yaml-language-server: $schema=../../../../schemas/scenario.json
# auv-track-v1 case AUVT1-remus-circle-mismatch: model mismatch: design on Prestero's REMUS 100, fly Fossen's
# Frozen with the suite (a change is a new suite version); the case's page: ../cases/AUVT1-remus-circle-mismatch.md
name: AUVT1-remus-circle-mismatch
description: >
  Circle R = 30 m at 1.2 m/s for 120 s; the plant is Fossen's REMUS 100, the controller's model Prestero's.
duration: 120.0

integrator: {method: rosenbrock}   # the defaults' tolerances (results/accuracy)

logging: {interval: 0.1}   # [s] the suite's convention for every case

plant:                     # flown: Fossen's spheroid REMUS 100 (Handbook 2021 Sec. 8.4.2), Remus100Params.fossen2021()
  vehicle: remus100
  params:
    {m: 31.029384975800248, Iz: 4.027769316783752, X_udot: -0.8389085933377654, Y_vdot: -29.437636615737272,
     Y_rdot: 0.0, N_vdot: 0.0, N_rdot: -3.426210114723614, X_u: -1.593414678456901, Y_v: -3.023351079576876,
     N_r: -7.453979431507366, X_uu: -6.108910167110672, Y_vv: 0.0, Y_rr: 0.0, N_vv: 0.0, N_rr: 0.0,
     Y_uv_lift: 0.0, Y_ur_lift: 0.0, N_uv_lift: 0.0, N_ur_lift: 0.0, Y_uudr: -3.41145, N_uudr: 2.7291600000000003,
     delta_max: 0.2617993877991494, T_max: 104.63454898659003, added_mass_coriolis: 0.0, linear_fade: 3.0,
     sway_in_speed: 1.0, X_uudd: -3.41145, crossflow_cf: 116.739819, hull_length: 1.6, T_max_slope: 25.37383626568879}

model:                     # designed on: Prestero's set's lumped model at 1.5 m/s (remus100_nominal(Remus100Params()))
  {M1: 0.03183699458771092, M2: 0.01515610791148833, M3: 0.12004801920768307, Xu: 4.86, Yv: 42.900000000000006,
   Nr: 3.0, a12: -34.57, a13: 31.41, a23: 65.98}

actuator:                  # the flown vehicle's: |T| <= 25 N (Fossen's drag at 1.65 m/s), |tau_r| <= 1.03 N m (its rudder at 1.2 m/s)
  {c1: 0.2, c2: 0.2, tau1_max: 5.0, tau2_max: 0.20577381615530688}

guidance: {kx: 0.1, ky: 0.1, u_min: 0.05}   # Proposition 1, Table 3

initial_state: {x: -2.0, y: -2.0, psi: 0.0, u: 1.2}   # 2 m behind and to the right of the start

trajectory:                # counter-clockwise circle R = 30 m at 1.2 m/s (rate U/R)
  pieces:
    - {type: arc, centre: [0.0, 30.0], radius: 30.0, phase: -1.5707963267948966, rate: 0.04, duration: 120.0}

disturbances:              # Case 1's (Li et al. 2023): external terms plus 20 % model uncertainty
  surge:
    - {type: constant, value: 0.2}
    - {type: sinusoid, amplitude: 0.3, omega: 0.05, phase: 0.0}
    - {type: model_uncertainty, fraction: 0.2}
  yaw:
    - {type: constant, value: 0.2}
    - {type: sinusoid, amplitude: 0.1, omega: 0.05, phase: 0.0}
    - {type: model_uncertainty, fraction: 0.2, coupling: a23}

controller:
  name: neso_backstepping
  gains:                   # Table 3 (Li et al. 2023)
    {kr: 0.7, k1: 10.0, k2: 0.1, k3: 10.0, k4: 20.0, k5: 0.1, g: 40.0, kth: 100.0, k11: 100.0, k12: 200.0,
     k21: 100.0, k22: 400.0, xi: 0.9, wn: 20.0, H_M: 1000.0, H_R: 500.0}
  options: {beta_dot_in_rs: false, implicit_d_term: false, neso1_m1_scaling: true}

controllers:               # the other built-ins' shipped gains (no_neso shares the backstepping gains above)
  smc:
    gains: {kr: 0.7, eta1: 0.5, phi1: 0.05, lam1: 1.0, eta2: 0.1, phi2: 0.05, lam2: 1.0, kT: 2.0}
  los_pid:
    gains: {Delta: 5.0, sigma: 0.25}
