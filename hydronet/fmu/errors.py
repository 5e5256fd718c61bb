"""Exceptions of the FMU layer; all derive from :class:`hydronet.errors.HydronetError`."""
from __future__ import annotations

from ..errors import HydronetError

__all__ = ["FMUError", "NotAnFMUError", "PlatformError", "VariableNameError", "UnsupportedFeatureError",
           "BuildError", "FMUFileError"]


class FMUError(HydronetError):
    """Base class of the errors raised by :mod:`hydronet.fmu`."""


class NotAnFMUError(FMUError, ValueError):
    """The file is not an FMU (not a ZIP archive, or no ``modelDescription.xml`` inside)."""


class PlatformError(FMUError):
    """The FMU has no binary for this platform (and no sources to build one)."""


class VariableNameError(FMUError, KeyError):
    """A variable name does not exist in the model or in the FMU; the message suggests close names."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class UnsupportedFeatureError(FMUError):
    """The model uses a feature the FMU exporter cannot translate; the message names the component."""


class BuildError(FMUError):
    """Compiling the generated C code failed; carries the compiler output."""

    def __init__(self, message: str, output: str = ""):
        super().__init__(message + (f"\n{output}" if output else ""))
        self.output = output


class FMUFileError(FMUError, OSError):
    """An FMU file cannot be written or read where asked (a folder in the way, no permission, a full
    disk); the message names the path and the fix. Also an :class:`OSError`."""

    def __str__(self) -> str:  # OSError would format (errno, strerror)
        return str(self.args[0]) if self.args else ""
