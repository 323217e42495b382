# yaml-language-server: $schema=../schemas/scenario.json
# remus_case2.yaml in an ocean current, with the controller seeing noisy measurements (position, heading
# with a drifting bias, velocities) instead of the true state. Results: results/realism/README.md.
# SHIPPED FAILING, on purpose: with Table 3's guidance gains (kx = ky = 0.1 m/s) eq. (5) corrects at most
# 0.1 m/s against the 0.2 m/s current (the lint warns), so neso_backstepping drifts off to a 74.7 m final
# error while the run reports success, and the surge force saturates 97 % of the time (the high-gain
# observer, g = 40, turns the 0.5 m position noise into thrust demand). It is the case where Proposition
# 1's guidance cannot beat the current. --set guidance.kx=1.0 --set guidance.ky=1.0 holds it (final error
# 4.7 m, cross-track RMS 8.1 m) but that noisy, saturated run is chaotic in integration error (its final error
# moves metres between rtol 1e-8 and 1e-9), so it is not shipped; --controller los_pid tracks (0.34 m).
name: remus_current_noise
description: >
  remus_case2 (Case 2 of Li et al. 2023 on a REMUS 100 plant) in a Gauss-Markov ocean current of
  about 0.2 m/s towards +y, with the controller seeing noisy measurements (position, heading with
  a drifting bias, velocities, yaw rate) instead of the true state. Case 1's disturbances.
duration: 400.0            # [s]

integrator:
  method: rosenbrock       # compiled, L-stable (the observer is stiff); radau, bdf, rk4 for cross-checks
  # rtol, atol: the defaults, chosen by the accuracy study (results/accuracy/README.md)
  controller_rtol: 1.0e-3  # the controller's states (observer, command filters, compensators) to 1e-3 only:
  controller_atol: 1.0e-3  # the noise makes them jump at every sample, and resolving each jump to the plant's
                           # 1e-5, 1e-6 took 3.9x the steps (atol 1e-3 alone: 2.6x); the accuracy rule holds at
                           # every rung of the ladder (pos_err_max off by 0.84 m at the defaults, bound 2.27 m:
                           # tests/analysis/test_accuracy.py, results/accuracy/README.md)

logging:
  interval: 0.05           # [s]

plant:
  vehicle: remus100        # Prestero (2001) coefficients: docs/vehicles.md; the controller designs on its
                           # lumped model at 1.5 m/s (auvctl vehicles; model: defaults to it)

current:                   # earth frame; Gauss-Markov speed and direction around 0.2 m/s towards +y (Fossen)
  type: gauss_markov
  speed: 0.2               # [m/s]
  direction: 1.5707963267948966   # [rad]
  mu_speed: 0.01           # [1/s]
  sigma_speed: 0.01
  speed_max: 0.4           # [m/s]
  mu_direction: 0.01
  sigma_direction: 0.005
  seed: 7

sensors:                   # what the controller sees: the true state plus seeded noise (auvctl/physics/sensors.py)
  position: 0.5            # [m] std, x and y (a USBL / acoustic fix)
  heading: 0.005           # [rad] std (compass)
  heading_bias_walk: 0.0005  # [rad/sqrt(s)] random-walk intensity of the heading bias
  velocity: 0.01           # [m/s] std, u and v (DVL)
  yaw_rate: 0.002          # [rad/s] std (gyro)
  dt: 0.1                  # [s] the noise is drawn every 0.1 s and interpolated
  seed: 11

actuator:                  # eq. (29) with the REMUS's limits: |T| <= 10.125 N (its drag at 2.5 m/s) and
  c1: 0.2                  # |tau_r| <= 4.83 N m, the rudder's moment at the 1.5 m/s cruise speed
  c2: 0.2                  # (the plant also clips tau_r to 2.15 u^2 N m, the rudder at other speeds)
  tau1_max: 2.025
  tau2_max: 0.9660397409788616

guidance:                  # Proposition 1, Table 3: below the current (see the first lines)
  kx: 0.1
  ky: 0.1
  u_min: 0.05

initial_state:             # 2 m behind and below the reference start (0, 50)
  x: -2.0
  y: 48.0
  psi: 0.0
  u: 1.0                  # the paper's 0.5 m/s would leave the rudder 0.54 N m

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
