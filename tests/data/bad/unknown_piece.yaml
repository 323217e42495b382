# expect: unknown_piece.yaml:5:7: trajectory.pieces.0: Input tag 'spiral' found using 'type' does not match any of the expected tags
name: unknown_piece
trajectory:
  pieces:
    - {type: spiral, start: [0.0, 0.0], duration: 10.0}
