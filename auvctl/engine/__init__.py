"""The numerical core: the closed loop's right-hand side, the integrator kernels, binding and compiling
them, driving them in chunks (see docs/architecture.md).
"""
