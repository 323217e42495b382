# expect: unknown_controller.yaml:7:9: controller.name: unknown controller 'neso_backsteping'; did you mean 'neso_backstepping'?
name: unknown_controller
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
controller:
  name: neso_backsteping
