# expect: negative_duration.yaml:3:11: duration: Input should be greater than 0
name: negative_duration
duration: -5.0
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
