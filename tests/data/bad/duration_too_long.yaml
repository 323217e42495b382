# expect: duration_too_long.yaml:3:11: duration: duration 50 s exceeds the trajectory's length 10 s
name: duration_too_long
duration: 50.0
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
