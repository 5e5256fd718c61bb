"""hydronet: equation-based simulation of hydraulic circuits.

Compose components into a :class:`Circuit`, :func:`compile` it into a :class:`System`, and
:func:`simulate` it with stiff solvers. See the README for sign conventions.
"""
from . import circuits, components, errors
from . import control
from .circuit import Circuit
from .compiler import compile
from .ensemble import Ensemble, simulate_many
from .core import (Component, Eq, Flange, HydraulicPort, Parameter, RealInput, RealOutput, Require, RotationalFlange,
                   Variable, der, time)
from .result import Result
from .solvers import Event, OperatingPoint, simulate, steady_state
from .system import System
from . import estimation

__all__ = ["Circuit", "Component", "Eq", "Flange", "RotationalFlange", "HydraulicPort", "Parameter", "RealInput", "RealOutput",
           "Require", "Variable", "der", "time", "compile", "System", "simulate", "simulate_many", "Ensemble", "steady_state", "Result", "Event", "OperatingPoint", "components", "circuits", "errors"]
__version__ = "0.1.0"
