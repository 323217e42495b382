"""Scenario, sweep and tune files: the strict YAML dialect, the validated models, --set overrides,
located errors, tuned overlays, the JSON Schema.
"""
