# expect: bezier_control_short.yaml:6:55: trajectory.pieces.1.control2: too few items
name: bezier_control_short
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
    - {type: bezier, control1: [13.0, 0.0], control2: [20.0], end: [20.0, 10.0], duration: 10.0}
