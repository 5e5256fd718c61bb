"""Registered circuits (the thesis circuits and demos). ``names()`` lists them, ``get(name)`` builds one."""
from . import clutch_actuation, cylinder_drive, demo, pressure_control_valve, switched, transmission, vane_pump, vane_pump_servo, water_hammer  # noqa: F401  (registers)
from .registry import describe, get, names, register

__all__ = ["describe", "get", "names", "register"]
