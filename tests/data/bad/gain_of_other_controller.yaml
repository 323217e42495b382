# expect: gain_of_other_controller.yaml:8:11: controller.gains.k11: unknown key
name: gain_of_other_controller
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
controller:
  name: no_neso
  gains: {k11: 100.0}
