# expect: not_mapping.yaml:1:1: a scenario must be a YAML mapping
- just
- a list
