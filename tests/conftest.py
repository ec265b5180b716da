"""Test-wide settings: headless plotting and the CPU backend for Taichi."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("ROVER_CRM_ARCH", "cpu")
