# expect: controllers_section_bad_gain.yaml:8:19: controllers.smc.gains.phi1: Input should be greater than 0
name: controllers_section_bad_gain
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
controllers:
  smc:
    gains: {phi1: 0.0}
