# expect: inf_initial.yaml:3:20: initial_state.x: Input should be a finite number
name: inf_initial
initial_state: {x: .inf}
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
