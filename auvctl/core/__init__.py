"""The bottom layer: user errors with located messages, run status and reasons, strict models and JSON,
the registry, signal slots.
"""
