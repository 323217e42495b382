# yaml-language-server: $schema=../schemas/scenario.json
# A straight line at the REMUS 100's cruise speed across a constant current: the case for integral LOS.
# Plain LOS (controllers.los_pid.gains.sigma = 0) holds a steady cross-track offset Delta tan(crab angle);
# ILOS removes it (tests/controllers/test_los_pid.py; docs/controllers.md#los_pid).
name: remus_current_los
description: >
  Straight line xt = 1.5 t, yt = 0 for 400 s on a REMUS 100 plant in a constant 0.2 m/s current
  towards +y (across the path); Case 1's disturbances; 2 m behind and to the right of the start.
duration: 400.0            # [s]

integrator:
  method: rosenbrock       # compiled, L-stable (the observer is stiff); radau, bdf, rk4 for cross-checks
  # rtol, atol: the defaults, chosen by the accuracy study (results/accuracy/README.md)

logging:
  interval: 0.05           # [s]

plant:
  vehicle: remus100        # Prestero (2001) coefficients: docs/vehicles.md; the controller designs on its
                           # lumped model at 1.5 m/s (auvctl vehicles; model: defaults to it)

current:                   # earth frame: 0.2 m/s towards +y, i.e. across the path (crab angle asin(0.2/1.51))
  type: constant
  speed: 0.2               # [m/s]
  direction: 1.5707963267948966   # [rad]

actuator:                  # as remus_case1.yaml: |T| <= 10.125 N, |tau_r| <= 4.83 N m
  c1: 0.2
  c2: 0.2
  tau1_max: 2.025
  tau2_max: 0.9660397409788616

guidance:                  # Proposition 1, Table 3 (used by neso_backstepping, no_neso and smc)
  kx: 0.1
  ky: 0.1
  u_min: 0.05

initial_state:             # 2 m behind and to the right of the reference start (0, 0)
  x: -2.0
  y: -2.0
  psi: 0.0
  u: 1.0

trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.5, 0.0], duration: 400.0}   # xt = 1.5 t, yt = 0

disturbances:              # Case 1's
  surge:
    - {type: constant, value: 0.2}
    - {type: sinusoid, amplitude: 0.3, omega: 0.05}
    - {type: model_uncertainty, fraction: 0.2}
  yaw:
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
  smc:
    gains: {kr: 0.7, eta1: 0.5, phi1: 0.05, lam1: 1.0, eta2: 0.1, phi2: 0.05, lam2: 1.0, kT: 2.0}
  los_pid:                 # its defaults (docs/controllers.md#los_pid); sigma = 0 is plain LOS
    gains: {Delta: 5.0, sigma: 0.25}
