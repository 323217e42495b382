# yaml-language-server: $schema=../../../../schemas/scenario.json
# auv-track-v1 case AUVT1-remus-turn-saturation: rudder and thrust near saturation
# Frozen with the suite (a change is a new suite version); the case's page: ../cases/AUVT1-remus-turn-saturation.md
name: AUVT1-remus-turn-saturation
description: >
  2.0 m/s (thrust near its limit) with a full R = 12 m circle (rudder near its limit) between two lines, REMUS 100.
duration: 107.69911184307752

integrator: {method: rosenbrock}   # the defaults' tolerances (results/accuracy)

logging: {interval: 0.1}   # [s] the suite's convention for every case

plant:
  vehicle: remus100        # Prestero (2001); the controller designs on its lumped model at 1.5 m/s

actuator:                  # eq. (29) with the REMUS's limits: |T| <= 10.125 N, |tau_r| <= 4.83 N m
  {c1: 0.2, c2: 0.2, tau1_max: 2.025, tau2_max: 0.9660397409788616}

guidance: {kx: 0.1, ky: 0.1, u_min: 0.05}   # Proposition 1, Table 3

initial_state: {x: -2.0, y: -2.0, psi: 0.0, u: 2.0}   # 2 m behind and to the right of the start

trajectory:                # 40 s along +x at 2.0 m/s, a full tight circle R = 12 m, 30 s along +x again
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [2.0, 0.0], duration: 40.0}
    - {type: arc, centre: [80.0, 12.0], radius: 12.0, phase: -1.5707963267948966, rate: 0.16666666666666666, duration: 37.69911184307752}
    - {type: line, velocity: [2.0, 0.0], duration: 30.0}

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
