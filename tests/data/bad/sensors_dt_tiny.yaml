# expect: sensors_dt_tiny.yaml:8:7: sensors.dt: the noise grid of 1e-08 s asks for 1e+09 grid points over 10 s, more than the limit limits.max_grid_points = 2000000
name: sensors_dt_tiny
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
sensors:
  position: 0.1
  dt: 1.0e-8
