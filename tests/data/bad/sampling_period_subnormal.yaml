# expect: sampling_period_subnormal.yaml:6:20: sampling.period: the sampling period 4.94066e-324 s asks for inf controller updates over 10 s, more than the limit limits.max_implied_steps = 1000000000
name: sampling_period_subnormal
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
sampling: {period: 5.0e-324}
