# expect: reference_missing_module.yaml:7:9: controller.name: controller 'no_such_module_xyz:SPEC' is a module:attribute reference: importing it runs the code of module 'no_such_module_xyz', which needs an opt-in (--allow-plugins
name: reference_missing_module
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
controller:
  name: no_such_module_xyz:SPEC
