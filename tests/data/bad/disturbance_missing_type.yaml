# expect: disturbance_missing_type.yaml:8:7: disturbances.yaw.0: the key 'type' is missing (one of: constant, step, sinusoid, model_uncertainty)
name: disturbance_missing_type
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
disturbances:
  yaw:
    - {value: 1.0}
