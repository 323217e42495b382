# expect: sampled_plant_step_tiny.yaml:7:20: integrator.step: the plant's step 1e-12 s asks for 1e+13 steps over 10 s, more than the limit limits.max_implied_steps = 1000000000
name: sampled_plant_step_tiny
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
sampling: {period: 0.01}
integrator: {step: 1.0e-12}
