# expect: reference_controllers_key_refused.yaml:7:16: controllers.my_ctl:SPEC.name: controller 'my_ctl:SPEC' is a module:attribute reference
name: reference_controllers_key_refused
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
controllers:
  my_ctl:SPEC: {gains: {k1: 2.0}}
