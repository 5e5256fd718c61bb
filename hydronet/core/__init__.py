"""Core modelling layer: declarations, ports, components, expression helpers."""
import casadi as _ca

# numpy functions on symbols (``np.tanh(self.x)`` in equations) dispatch to CasADi, as CasADi 3.7
# did; CasADi 3.8 still does but warns on every first use (its issue 2959). Keep that behaviour,
# which components written with numpy rely on, without the warning.
if hasattr(_ca, "GlobalOptions") and hasattr(_ca.GlobalOptions, "setNumpyMode"):
    _ca.GlobalOptions.setNumpyMode(-1)

from .component import Binding, Component, Eq, Require
from .declarations import Parameter, Variable, VariableInfo
from .ports import Flange, HydraulicPort, Port, RealInput, RealOutput, RotationalFlange
from .sampled import HELD_PREFIX, SampledBlock, sampled_block_class
from .smooth import positive_part, reg_root, smooth_abs, smooth_max, smooth_min, smooth_sign, smooth_step
from .symbols import der, time

__all__ = ["Binding", "Component", "Eq", "Require", "Parameter", "Variable", "VariableInfo", "Flange", "RotationalFlange", "HydraulicPort",
           "Port", "SampledBlock", "sampled_block_class", "HELD_PREFIX", "RealInput", "RealOutput", "der", "time", "reg_root", "smooth_abs", "smooth_max",
           "smooth_min", "smooth_sign", "smooth_step", "positive_part"]
