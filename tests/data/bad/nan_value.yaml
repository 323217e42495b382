# expect: nan_value.yaml:4:7: vehicle.Xu: Input should be a finite number
name: nan_value
vehicle:
  Xu: .nan
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
