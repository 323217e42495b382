# yaml-language-server: $schema=../../../../schemas/scenario.json
# auv-track-v1 case AUVT1-remus-circle-noise: a circle with noisy measurements
# Frozen with the suite (a change is a new suite version); the case's page: ../cases/AUVT1-remus-circle-noise.md
name: AUVT1-remus-circle-noise
description: >
  Circle R = 30 m at 1.5 m/s for 80 s, REMUS 100, the controller seeing noisy position, heading, velocities and yaw rate.
duration: 80.0

integrator: {method: rosenbrock}   # the defaults' tolerances (results/accuracy)

logging: {interval: 0.1}   # [s] the suite's convention for every case

plant:
  vehicle: remus100        # Prestero (2001); the controller designs on its lumped model at 1.5 m/s

actuator:                  # eq. (29) with the REMUS's limits: |T| <= 10.125 N, |tau_r| <= 4.83 N m
  {c1: 0.2, c2: 0.2, tau1_max: 2.025, tau2_max: 0.9660397409788616}

guidance: {kx: 0.1, ky: 0.1, u_min: 0.05}   # Proposition 1, Table 3

sensors:                   # USBL fix, compass with a drifting bias, DVL, gyro (as scenarios/remus_current_noise.yaml)
  {position: 0.5, heading: 0.005, heading_bias_walk: 0.0005, velocity: 0.01, yaw_rate: 0.002, dt: 0.1, seed: 0}

initial_state: {x: -2.0, y: -2.0, psi: 0.0, u: 1.5}   # 2 m behind and to the right of the start

trajectory:                # counter-clockwise circle R = 30 m at 1.5 m/s (rate U/R)
  pieces:
    - {type: arc, centre: [0.0, 30.0], radius: 30.0, phase: -1.5707963267948966, rate: 0.05, duration: 80.0}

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
