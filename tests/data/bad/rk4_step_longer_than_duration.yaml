# expect: rk4_step_longer_than_duration.yaml:8:9: integrator.step: the fixed step 10.5 s is longer than the duration 10 s
name: rk4_step_longer_than_duration
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
integrator:
  method: rk4
  step: 10.5
