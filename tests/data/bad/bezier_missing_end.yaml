# expect: bezier_missing_end.yaml:6:7: trajectory.pieces.1.end: Field required
name: bezier_missing_end
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
    - {type: bezier, control1: [13.0, 0.0], control2: [20.0, 3.0], duration: 10.0}
