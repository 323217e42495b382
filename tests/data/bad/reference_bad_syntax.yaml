# expect: reference_bad_syntax.yaml:7:9: controller.name: unknown controller '../evil:SPEC' (a reference must look like module:attribute, each a dotted Python name)
name: reference_bad_syntax
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
controller:
  name: ../evil:SPEC
