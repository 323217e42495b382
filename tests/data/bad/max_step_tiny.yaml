# expect: max_step_tiny.yaml:8:13: integrator.max_step: the largest step 1e-12 s asks for 1e+13 steps over 10 s, more than the limit limits.max_implied_steps = 1000000000
name: max_step_tiny
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
integrator:
  method: radau
  max_step: 1.0e-12
