# yaml-language-server: $schema=../schemas/scenario.json
# Li et al. (2023), Case 1's path, disturbances and Table 3 gains, on a REMUS 100 plant instead of the
# paper's Table 2 vehicle. The paths are not scaled: their speeds (1-1.6 m/s) and radii (50-100 m) are
# within the REMUS's range (docs/vehicles.md). Results: results/realism/README.md.
name: remus_case1
description: >
  Case 1 of Li et al. (2023): xt = 100 sin(0.01 t), yt = 100 cos(0.01 t) for one lap (628 s),
  on a REMUS 100 plant (Prestero 2001) with the REMUS's actuator limits, starting at u = 1 m/s;
  NESO-based command-filtered backstepping designed on the REMUS's lumped model, Table 3 gains.
duration: 628.0            # [s] as in the paper (one lap is 2 pi / 0.01 = 628.3 s)

integrator:
  method: rosenbrock       # compiled, L-stable (the observer is stiff); radau, bdf, rk4 for cross-checks
  # rtol, atol: the defaults, chosen by the accuracy study (results/accuracy/README.md)

logging:
  interval: 0.05           # [s]

plant:
  vehicle: remus100        # Prestero (2001) coefficients: docs/vehicles.md; the controller designs on its
                           # lumped model at 1.5 m/s (auvctl vehicles; model: defaults to it)

actuator:                  # eq. (29) with the REMUS's limits: |T| <= 10.125 N (its drag at 2.5 m/s) and
  c1: 0.2                  # |tau_r| <= 4.83 N m, the rudder's moment at the 1.5 m/s cruise speed
  c2: 0.2                  # (the plant also clips tau_r to 2.15 u^2 N m, the rudder at other speeds)
  tau1_max: 2.025
  tau2_max: 0.9660397409788616

guidance:                  # Proposition 1, Table 3
  kx: 0.1
  ky: 0.1
  u_min: 0.05

initial_state:             # 2 m behind and below the reference start (0, 100)
  x: -2.0
  y: 98.0
  psi: 0.0
  u: 1.0                  # the paper's 0.5 m/s would leave the rudder 0.54 N m

trajectory:
  pieces:
    # x = 100 cos(theta), y = 100 sin(theta), theta = pi/2 - 0.01 t  (= 100 sin(0.01 t), 100 cos(0.01 t))
    - type: arc
      centre: [0.0, 0.0]
      radius: 100.0
      phase: 1.5707963267948966
      rate: -0.01
      duration: 628.0

disturbances:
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
