# expect: typo_key.yaml:8:3: controller.gainz: unknown key
name: typo_key
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
controller:
  name: neso_backstepping
  gainz: {k1: 5.0}
