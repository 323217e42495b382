# expect: bezier_overflow.yaml:6:7: trajectory.pieces.1: numbers too large: the piece's times, angles or positions overflow
name: bezier_overflow
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
    - {type: bezier, control1: [1.0e+308, 0.0], control2: [-1.0e+308, 0.0], end: [20.0, 10.0], duration: 1.0e-300}
