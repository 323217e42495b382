# expect: smc_negative_gain.yaml:8:17: controller.gains.eta1: Input should be greater than or equal to 0
name: smc_negative_gain
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
controller:
  name: smc
  gains: {eta1: -0.5}
