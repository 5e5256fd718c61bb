"""FMU export, checking and comparison.

* :func:`export` -- a compiled system (or circuit) as a standalone C FMU, FMI 2.0 or 3.0,
  Model Exchange and Co-Simulation.
* :func:`check_model_description` -- hydronet's structural checks of a ``modelDescription.xml``.
* :func:`compare` -- simulate a model natively and as an FMU and report the differences.
* :class:`FMUBlock` -- a Co-Simulation FMU used as a block of a circuit.
* :class:`FMUComponent` -- a Model Exchange FMU inside a circuit's DAE (its states join the circuit's).
"""
from .errors import (BuildError, FMUError, FMUFileError, NotAnFMUError, PlatformError, UnsupportedFeatureError,
                     VariableNameError)
from .block import FMUBlock, FMUPort
from .component import FMUComponent
from .check import check_model_description
from .compare import Comparison, VariableError, compare
from .export import export, last_export_info

__all__ = ["FMUBlock", "FMUComponent", "FMUPort", "export", "last_export_info", "check_model_description", "compare", "Comparison", "VariableError", "FMUError", "NotAnFMUError", "PlatformError", "VariableNameError",
           "UnsupportedFeatureError", "BuildError", "FMUFileError"]
