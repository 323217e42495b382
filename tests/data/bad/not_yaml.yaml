# expect: not_yaml.yaml:5:1: not valid YAML
name: not_yaml
trajectory:
  pieces: [ {type: line
