# expect: wrong_type.yaml:8:9: controller.gains.k1: Input should be a valid number
name: wrong_type
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
controller:
  gains:
    k1: fast
