# yaml-language-server: $schema=../../../../schemas/scenario.json
# auv-track-v1 case AUVT1-remus-lawnmower-gmcurrent: a lawnmower survey in a Gauss-Markov current
# Frozen with the suite (a change is a new suite version); the case's page: ../cases/AUVT1-remus-lawnmower-gmcurrent.md
name: AUVT1-remus-lawnmower-gmcurrent
description: >
  Three 80 m legs 20 m apart joined by semicircles (R = 10 m), 1.5 m/s, REMUS 100, a Gauss-Markov current of about 0.15 m/s.
duration: 201.88790204786392

integrator: {method: rosenbrock}   # the defaults' tolerances (results/accuracy)

logging: {interval: 0.1}   # [s] the suite's convention for every case

plant:
  vehicle: remus100        # Prestero (2001); the controller designs on its lumped model at 1.5 m/s

actuator:                  # eq. (29) with the REMUS's limits: |T| <= 10.125 N, |tau_r| <= 4.83 N m
  {c1: 0.2, c2: 0.2, tau1_max: 2.025, tau2_max: 0.9660397409788616}

guidance: {kx: 0.1, ky: 0.1, u_min: 0.05}   # Proposition 1, Table 3

current:                   # Gauss-Markov speed and direction (Fossen 2021, ocean-current models); seed and direction per seed
  {type: gauss_markov, speed: 0.15, direction: 0.0, mu_speed: 0.01, sigma_speed: 0.01, speed_max: 0.3,
   mu_direction: 0.01, sigma_direction: 0.005, dt: 1.0, seed: 0}

initial_state: {x: -2.0, y: -2.0, psi: 0.0, u: 1.5}   # 2 m behind and to the right of the start

trajectory:                # lawnmower: 3 legs of 80 m, 20 m apart, joined by semicircle turns R = 10 m (spacing / 2), 1.5 m/s
  pieces:
    - {type: lawnmower, origin: [0.0, 0.0], heading: 0.0, leg_length: 80.0, spacing: 20.0, legs: 3, speed: 1.5}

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
