# expect: position_jump.yaml:6:7: trajectory.pieces.1: position jumps by 5 m at t = 10 s
name: position_jump
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
    - {type: line, start: [10.0, 5.0], velocity: [1.0, 0.0], duration: 10.0}
