# expect: python_object_section.yaml:6:10: vehicle: the tag !!python/object:auvctl.physics.lumped.VehicleParams is not allowed
name: python_object_section
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
vehicle: !!python/object:auvctl.physics.lumped.VehicleParams {Xu: 1.0}
