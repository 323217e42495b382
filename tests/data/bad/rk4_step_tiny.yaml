# expect: rk4_step_tiny.yaml:8:9: integrator.step: the fixed step 1e-300 s asks for 1e+301 steps over 10 s, more than the limit limits.max_implied_steps = 1000000000
name: rk4_step_tiny
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
integrator:
  method: rk4
  step: 1.0e-300
