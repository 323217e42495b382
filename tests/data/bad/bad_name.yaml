# expect: bad_name.yaml:2:7: name: String should match pattern
name: my run/1
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
