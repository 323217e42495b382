# expect: bad_option_type.yaml:8:21: controller.options.beta_dot_in_rs: Input should be a valid boolean
name: bad_option_type
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
controller:
  options:
    beta_dot_in_rs: maybe
