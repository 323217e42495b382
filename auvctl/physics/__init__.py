"""The paper's equations in numba's subset: the lumped model, guidance, observers, filters, saturation,
trajectory pieces, disturbance terms, currents, sensors.
"""
