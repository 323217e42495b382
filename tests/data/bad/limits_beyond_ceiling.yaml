# expect: limits_beyond_ceiling.yaml:7:20: limits.max_grid_points: Input should be less than or equal to 9007199254740992
name: limits_beyond_ceiling
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
limits:
  max_grid_points: 100000000000000000000
