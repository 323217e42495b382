# Case 2's first 5 s with the fault-injecting controller of faulty.py (tests/studies/test_sweep.py)
name: sweep_base
duration: 5.0
logging:
  interval: 0.1
initial_state:
  x: -2.0
  y: 48.0
  psi: 0.0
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
    amplitude: 0.3
    omega: 0.05
    phase: 0.0
  - type: model_uncertainty
    fraction: 0.2
    coupling: a23
  yaw:
  - type: constant
    value: 0.2
  - type: sinusoid
    amplitude: 0.1
    omega: 0.05
    phase: 0.0
  - type: model_uncertainty
    fraction: 0.2
    coupling: a23
controller:
  name: faulty:SPEC
