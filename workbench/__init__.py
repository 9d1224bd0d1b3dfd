"""Beam workbench: rebuild, simulate, verify and stress-test Fei's adaptive vibration control."""

__version__ = "0.1.0"
