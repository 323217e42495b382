# expect: logging_interval_longer_than_duration.yaml:6:21: logging.interval: the logging interval 20 s is longer than the duration 10 s
name: logging_interval_longer_than_duration
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
logging: {interval: 20.0}
