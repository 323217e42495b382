# expect: limits_unknown_key.yaml:6:10: limits.max_sample: unknown key
name: limits_unknown_key
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
limits: {max_sample: 1000}
