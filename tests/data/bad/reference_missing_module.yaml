# expect: reference_missing_module.yaml:7:9: controller.name: unknown controller 'no_such_module_xyz:SPEC' (cannot import module 'no_such_module_xyz'
name: reference_missing_module
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
controller:
  name: no_such_module_xyz:SPEC
