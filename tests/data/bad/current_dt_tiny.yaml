# expect: current_dt_tiny.yaml:9:7: current.dt: the current's grid of 1e-08 s asks for 1e+09 grid points over 10 s, more than the limit limits.max_grid_points = 2000000
name: current_dt_tiny
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
current:
  type: gauss_markov
  speed: 0.2
  dt: 1.0e-8
