# yaml-language-server: $schema=../schemas/scenario.json
# A REMUS 100 survey: four 200 m legs, 50 m apart, joined by half-circle U-turns, written as one
# lawnmower piece (docs/scenario.md#type-lawnmower-a-survey-pattern; `auvctl validate --explain` shows
# its 7 lines and arcs), in a constant 0.2 m/s current across the legs. Judge it by the path-following
# metrics (cross_track_*, along_track_*, docs/metrics.md) as well as by pos_err_*. Its controller is
# los_pid, the surveyor's integral LOS: with Table 3's gains (--controller neso_backstepping) the REMUS's
# rudder saturates 99.6 % of the run, it still tracks (cross-track RMS 2.8 m) but its metrics then move
# by up to 0.8 m between integrator tolerances rtol 1e-8 and 1e-9, too sensitive to ship as the default.
name: remus_lawnmower_current
description: >
  Lawnmower survey (4 legs of 200 m, 50 m spacing, U-turns of 25 m radius, 1.5 m/s, heading north)
  on a REMUS 100 plant in a constant 0.2 m/s current towards +y (across the legs); Case 1's
  disturbances; starts 2 m behind and to the left of the first leg.

integrator:
  method: rosenbrock       # compiled, L-stable (the observer is stiff); radau, bdf, rk4 for cross-checks

logging:
  interval: 0.05           # [s]

plant:
  vehicle: remus100        # Prestero (2001) coefficients: docs/vehicles.md; the controller designs on its
                           # lumped model at 1.5 m/s (auvctl vehicles; model: defaults to it)

current:                   # earth frame: across the legs, with them on the turns
  type: constant
  speed: 0.2               # [m/s]
  direction: 90 deg        # towards +y (east)

actuator:                  # as remus_case1.yaml: |T| <= 10.125 N, |tau_r| <= 4.83 N m
  c1: 0.2
  c2: 0.2
  tau1_max: 2.025
  tau2_max: 0.9660397409788616

guidance:                  # Proposition 1; kx, ky above the current's 0.2 m/s (the lint: eq. 5 corrects at most kx, ky)
  kx: 0.5
  ky: 0.5
  u_min: 0.05

initial_state:             # 2 m behind and to the left (west) of the first leg's start
  x: -2.0
  y: -2.0
  psi: 0 deg
  u: 1.0

trajectory:
  pieces:
    - {type: lawnmower, origin: [0, 0], heading: 0 deg, leg_length: 200, spacing: 50, legs: 4, speed: 1.5}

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
  name: los_pid            # integral LOS guidance with PID autopilots (docs/controllers.md#los_pid)
  gains: {Delta: 5.0, sigma: 0.25}   # its defaults; sigma = 0 is plain LOS

controllers:               # gains used when this scenario is run with another controller (auvctl compare)
  smc:
    gains: {kr: 0.7, eta1: 0.5, phi1: 0.05, lam1: 1.0, eta2: 0.1, phi2: 0.05, lam2: 1.0, kT: 2.0}
  # neso_backstepping and no_neso: their defaults, Table 3
