# expect: huge_trajectory_duration.yaml:2:1: logging.interval: the logging interval 0.05 s asks for 2e+301 log samples over 1e+300 s, more than the limit limits.max_samples = 500000
name: huge_trajectory_duration
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [0.0, 0.0], duration: 1.0e+300}
