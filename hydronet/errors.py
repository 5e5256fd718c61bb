"""Exceptions raised by hydronet; each names the component, port or parameter at fault."""
from __future__ import annotations

__all__ = [
    "HydronetError", "ModelError", "ParameterError", "ConnectionError_",
    "StructureError", "HighIndexError", "InitializationError", "SolverError",
]


class HydronetError(Exception):
    """Base class of every hydronet error."""


class ModelError(HydronetError):
    """A component or circuit is declared wrongly (unbalanced, bad name, bad equation)."""


class ParameterError(HydronetError, ValueError):
    """A parameter value is outside its physical range, or a parameter path is unknown."""


class ConnectionError_(HydronetError):
    """Ports that cannot be connected (different kinds, foreign components)."""


class StructureError(HydronetError):
    """The flattened equations are structurally singular (over- or under-determined)."""

    def __init__(self, message: str, over: dict | None = None, under: dict | None = None):
        super().__init__(message)
        #: component path -> equations (text) in the over-determined part
        self.over = over or {}
        #: component path -> variable paths in the under-determined part
        self.under = under or {}


class HighIndexError(StructureError):
    """The DAE has index > 1 and hydronet does not reduce this case."""


class InitializationError(HydronetError):
    """The initialization problem is over-fixed, under-fixed or has no solution."""


class SolverError(HydronetError):
    """An integrator failed; carries the time reached and the state there."""

    def __init__(self, message: str, t: float, state: dict[str, float]):
        super().__init__(message)
        self.t = t
        self.state = state
