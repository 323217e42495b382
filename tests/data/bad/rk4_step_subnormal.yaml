# expect: rk4_step_subnormal.yaml:6:33: integrator.step: the fixed step 4.94066e-324 s asks for inf steps over 10 s, more than the limit limits.max_implied_steps = 1000000000
name: rk4_step_subnormal
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
integrator: {method: rk4, step: 5.0e-324}
