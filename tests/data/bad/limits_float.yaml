# expect: limits_float.yaml:6:29: limits.max_implied_steps: Input should be a valid integer, not 1000000000.0
name: limits_float
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
limits: {max_implied_steps: 1.0e9}
