# expect: bezier_first_no_start.yaml:5:7: trajectory.pieces.0: the first piece must give its start position
name: bezier_first_no_start
trajectory:
  pieces:
    - {type: bezier, control1: [3.0, 0.0], control2: [10.0, 3.0], end: [10.0, 10.0], duration: 10.0}
