# expect: logging_interval_tiny.yaml:7:13: logging.interval: the logging interval 1e-07 s asks for 1e+08 log samples over 10 s, more than the limit limits.max_samples = 500000
name: logging_interval_tiny
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
logging:
  interval: 1.0e-7
