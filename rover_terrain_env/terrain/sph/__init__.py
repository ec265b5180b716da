"""The SPH physics of the CRM soil: smoothing kernels, the right-hand side, the stress update, the
boundary extrapolation and the body wrench (docs/terrain.md).
"""
