"""Exceptions raised by hydronet; each names the component, port or parameter at fault.

Every class derives from :class:`HydronetError` and also from the builtin exception a caller
would catch without knowing hydronet (``ValueError`` for bad values and declarations,
``KeyError`` for unknown paths, ``RuntimeError`` for failed solves, ``OSError`` for files), as
python-control does. :class:`HydronetWarning` is the category of every warning hydronet issues
(a ``UserWarning``, so ``warnings.simplefilter("error", hn.errors.HydronetWarning)`` turns them
into errors).
"""
from __future__ import annotations

__all__ = [
    "HydronetError", "ModelError", "ParameterError", "ConnectionError_",
    "StructureError", "HighIndexError", "InitializationError", "SolverError", "UnknownPathError",
    "FileError", "HydronetWarning",
]


class HydronetError(Exception):
    """Base class of every hydronet error."""


class ModelError(HydronetError, ValueError):
    """A component or circuit is declared wrongly (unbalanced, bad name, bad equation)."""


class ParameterError(HydronetError, ValueError):
    """A parameter value is outside its physical range, or a parameter path is unknown."""


class ConnectionError_(HydronetError, ValueError):
    """Ports that cannot be connected (different kinds, foreign components)."""


class StructureError(HydronetError, ValueError):
    """The flattened equations are structurally singular (over- or under-determined)."""

    def __init__(self, message: str, over: dict | None = None, under: dict | None = None):
        super().__init__(message)
        #: component path -> equations (text) in the over-determined part
        self.over = over or {}
        #: component path -> variable paths in the under-determined part
        self.under = under or {}


class HighIndexError(StructureError):
    """The DAE has index > 1 and hydronet does not reduce this case."""


class InitializationError(HydronetError, RuntimeError):
    """The initialization problem is over-fixed, under-fixed or has no solution."""


class SolverError(HydronetError, RuntimeError):
    """An integrator failed; carries the time reached and the state there."""

    def __init__(self, message: str, t: float, state: dict[str, float]):
        super().__init__(message)
        self.t = t
        self.state = state


class UnknownPathError(HydronetError, KeyError):
    """A variable, parameter or input path that the system does not have; close names are suggested."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class FileError(HydronetError, OSError):
    """A file cannot be read or written (a directory where a file is expected, no permission);
    the message names the path and what to do. ``errno``/``filename`` are those of the OS error."""

    def __str__(self) -> str:  # OSError would format (errno, strerror)
        return str(self.args[0]) if self.args else ""


class HydronetWarning(UserWarning):
    """Something suspicious that does not stop the computation (a linearization away from an
    equilibrium, a tolerance too loose for the states' scale); the message names the path."""
