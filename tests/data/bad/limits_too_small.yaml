# expect: limits_too_small.yaml:2:1: logging.interval: the logging interval 0.05 s asks for 201 log samples over 10 s, more than the limit limits.max_samples = 200
name: limits_too_small
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
limits: {max_samples: 200}
