"""Integrators and initialization for compiled systems."""
from .initialization import OperatingPoint, steady_state
from .simulate import SOLVERS, Event, simulate

__all__ = ["OperatingPoint", "steady_state", "SOLVERS", "Event", "simulate"]
