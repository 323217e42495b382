# yaml-language-server: $schema=../../schemas/scenario.json
# Training scenario 2 of results/tuned: paper_case2 with another start (x -6, y 44, psi 0.2) and
# disturbance sinusoids (surge 0.6 N phase 1.0, yaw 0.2 N m phase 2.0). Made by
#   auvctl.load_scenario('scenarios/paper_case2.yaml', [those overrides]).to_yaml()
name: train_case2_b
description: 'Case 2 of Li et al. (2023), continuous in position (the printed y offsets
  of the two arcs dropped); velocity jumps at t = 50, 100, 250, 300 s. Case 1''s disturbances.

  '
duration: 400.0
integrator:
  method: rosenbrock
  # rtol, atol: the defaults, as in paper_case2.yaml (results/accuracy/README.md)
  max_step: null
  step: 0.0005
  max_steps: 10000000
  compiled: true
logging:
  interval: 0.05
sampling:
  period: null
  substeps: 1
vehicle:
  M1: 0.25
  M2: 0.2
  M3: 0.2
  Xu: 20.0
  Yv: 45.0
  Nr: 30.0
  a12: 20.0
  a13: 40.0
  a23: 60.0
plant:
  vehicle: paper
  params: null
  mismatch:
    mass: 0.0
    damping: 0.0
model: null
current:
  type: none
  speed: 0.0
  direction: 0.0
  mu_speed: 0.01
  sigma_speed: 0.01
  speed_max: 1.0
  mu_direction: 0.01
  sigma_direction: 0.005
  dt: 1.0
  seed: 0
sensors:
  position: 0.0
  heading: 0.0
  heading_bias_walk: 0.0
  velocity: 0.0
  yaw_rate: 0.0
  dt: 0.1
  seed: 0
actuator:
  c1: 0.2
  c2: 0.2
  tau1_max: 10.0
  tau2_max: 2.0
guidance:
  kx: 0.1
  ky: 0.1
  u_min: 0.05
initial_state:
  x: -6.0
  y: 44.0
  psi: 0.2
  u: 0.5
  v: 0.0
  r: 0.0
  T: 0.0
  tau_r: 0.0
trajectory:
  pieces:
  - type: line
    velocity:
    - 1.0
    - 1.0
    duration: 50.0
    start:
    - 0.0
    - 50.0
  - type: line
    velocity:
    - 1.0
    - 0.0
    duration: 50.0
    start: null
  - type: arc
    centre:
    - 100.0
    - 0.0
    radius: 100.0
    phase: 1.5707963267948966
    rate: -0.015707963267948967
    duration: 100.0
  - type: arc
    centre:
    - 250.0
    - 0.0
    radius: 50.0
    phase: -3.141592653589793
    rate: 0.031415926535897934
    duration: 50.0
  - type: line
    velocity:
    - 1.5
    - 0.0
    duration: 50.0
    start: null
  - type: line
    velocity:
    - 1.0
    - 1.0
    duration: 100.0
    start: null
  allow_jumps: false
  allow_kinks: true  # the Case-2 path turns sharply at its joins
disturbances:
  surge:
  - type: constant
    value: 0.2
  - type: sinusoid
    amplitude: 0.6
    omega: 0.05
    phase: 1.0
  - type: model_uncertainty
    fraction: 0.2
    coupling: a23
  yaw:
  - type: constant
    value: 0.2
  - type: sinusoid
    amplitude: 0.2
    omega: 0.05
    phase: 2.0
  - type: model_uncertainty
    fraction: 0.2
    coupling: a23
controller:
  name: neso_backstepping
  gains:
    xi: 0.9
    wn: 20.0
    H_M: 1000.0
    H_R: 500.0
    kr: 0.7
    k1: 10.0
    k2: 0.1
    k3: 10.0
    k4: 20.0
    k5: 0.1
    g: 40.0
    kth: 100.0
    k11: 100.0
    k12: 200.0
    k21: 100.0
    k22: 400.0
  options:
    beta_dot_in_rs: false
    implicit_d_term: false
    neso1_m1_scaling: true
controllers:
  smc:
    name: smc
    gains:
      kr: 0.7
      eta1: 0.5
      phi1: 0.05
      lam1: 1.0
      eta2: 0.1
      phi2: 0.05
      lam2: 1.0
      kT: 2.0
    options: {}
