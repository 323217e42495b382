# expect: sampling_period_tiny.yaml:7:11: sampling.period: the sampling period 1e-300 s asks for 1e+301 controller updates over 10 s, more than the limit limits.max_implied_steps = 1000000000
name: sampling_period_tiny
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
sampling:
  period: 1.0e-300
