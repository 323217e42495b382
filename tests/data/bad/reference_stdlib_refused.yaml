# expect: reference_stdlib_refused.yaml:7:9: controller.name: controller 'this:x' is a module:attribute reference: importing it runs the code of module 'this'
name: reference_stdlib_refused
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
controller:
  name: this:x
