# expect: piece_missing_type.yaml:5:7: trajectory.pieces.0: the key 'type' is missing (one of: line, arc, bezier, waypoints, lawnmower)
name: piece_missing_type
trajectory:
  pieces:
    - {start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
