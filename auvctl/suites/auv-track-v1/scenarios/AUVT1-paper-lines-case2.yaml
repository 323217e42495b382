# yaml-language-server: $schema=../../../../schemas/scenario.json
# auv-track-v1 case AUVT1-paper-lines-case2: Li et al. (2023) Case 2, the reproduction (deterministic)
# Frozen with the suite (a change is a new suite version); the case's page: ../cases/AUVT1-paper-lines-case2.md
name: AUVT1-paper-lines-case2
description: >
  Case 2 of Li et al. (2023), continuous in position (the printed y offsets of the two arcs
  dropped); velocity jumps at t = 50, 100, 250, 300 s. Case 1's disturbances.
duration: 400.0            # [s]

integrator:
  method: rosenbrock       # compiled, L-stable (the observer is stiff); radau, bdf, rk4 for cross-checks
  # rtol, atol: the defaults, chosen by the accuracy study (results/accuracy/README.md)

logging:
  interval: 0.1            # [s] the suite's convention

vehicle:                   # Table 2, as printed
  M1: 0.25
  M2: 0.2
  M3: 0.2
  Xu: 20.0
  Yv: 45.0
  Nr: 30.0
  a12: 20.0
  a13: 40.0
  a23: 60.0

actuator:                  # eq. (29); the paper gives no limits
  c1: 0.2
  c2: 0.2
  tau1_max: 10.0           # [N/s]   -> |T| <= 50 N
  tau2_max: 2.0            # [N m/s] -> |tau_r| <= 10 N m

guidance:                  # Proposition 1, Table 3
  kx: 0.1
  ky: 0.1
  u_min: 0.05

initial_state:             # 2 m behind and below the reference start (0, 50)
  x: -2.0
  y: 48.0
  psi: 0.0
  u: 0.5

trajectory:
  # The printed Case-2 constants jump by 100-250 m; dropping the y offsets of pieces 3 and 4 makes
  # the path continuous in position. Velocity still jumps at t = 50, 100, 250 and 300 s.
  allow_kinks: true        # the paper's Case-2 path turns sharply (heading kinks) at those joins
  pieces:
    - {type: line, start: [0.0, 50.0], velocity: [1.0, 1.0], duration: 50.0}   # xt = t, yt = t + 50
    - {type: line, velocity: [1.0, 0.0], duration: 50.0}                       # xt = t, yt = 100
    # xt = 100 sin((t-100) pi/200) + 100, yt = 100 cos((t-100) pi/200): theta = pi/2 - (t-100) pi/200
    - {type: arc, centre: [100.0, 0.0], radius: 100.0, phase: 1.5707963267948966, rate: -0.015707963267948967, duration: 100.0}
    # xt = 50 sin((t-250) pi/100) + 250, yt = -50 cos((t-250) pi/100): theta = -pi + (t-200) pi/100
    - {type: arc, centre: [250.0, 0.0], radius: 50.0, phase: -3.141592653589793, rate: 0.031415926535897934, duration: 50.0}
    - {type: line, velocity: [1.5, 0.0], duration: 50.0}                       # xt = 250 + 1.5 (t-250), yt = -50
    - {type: line, velocity: [1.0, 1.0], duration: 100.0}                      # xt = 25 + t, yt = t - 350

disturbances:              # Case 2 states none: Case 1's are used
  surge:                   # d1 = 0.2 + 0.3 sin(0.05 t) + 0.2 M1(-Xu u + a23 v r)
    - {type: constant, value: 0.2}
    - {type: sinusoid, amplitude: 0.3, omega: 0.05}
    - {type: model_uncertainty, fraction: 0.2}
  yaw:                     # d2 = 0.2 + 0.1 sin(0.05 t) + 0.2 M3(-Nr r + a23 u v), a23 as printed
    - {type: constant, value: 0.2}
    - {type: sinusoid, amplitude: 0.1, omega: 0.05}
    - {type: model_uncertainty, fraction: 0.2, coupling: a23}

controller:
  name: neso_backstepping
  gains:                   # Table 3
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
    xi: 0.9
    wn: 20.0
    H_M: 1000.0
    H_R: 500.0
  options:                 # the reconstruction's defaults (docs/scenario.md)
    beta_dot_in_rs: false
    implicit_d_term: false
    neso1_m1_scaling: true

controllers:               # gains used when this scenario is run with another controller (auvctl compare)
  smc:                     # this project's sliding-mode baseline (docs/controllers.md); the paper prints none
    gains: {kr: 0.7, eta1: 0.5, phi1: 0.05, lam1: 1.0, eta2: 0.1, phi2: 0.05, lam2: 1.0, kT: 2.0}
  # no_neso takes the backstepping gains and options of `controller` above (they share names)
