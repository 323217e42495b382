# expect: negative_gain.yaml:8:9: controller.gains.k1: Input should be greater than 0
name: negative_gain
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
controller:
  gains:
    k1: -1.0
