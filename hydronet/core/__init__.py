"""Core modelling layer: declarations, ports, components, expression helpers."""
from .component import Binding, Component, Eq, Require
from .declarations import Parameter, Variable, VariableInfo
from .ports import Flange, HydraulicPort, Port, RealInput, RealOutput, RotationalFlange
from .sampled import HELD_PREFIX, SampledBlock, sampled_block_class
from .smooth import positive_part, reg_root, smooth_abs, smooth_max, smooth_min, smooth_sign, smooth_step
from .symbols import der, time

__all__ = ["Binding", "Component", "Eq", "Require", "Parameter", "Variable", "VariableInfo", "Flange", "RotationalFlange", "HydraulicPort",
           "Port", "SampledBlock", "sampled_block_class", "HELD_PREFIX", "RealInput", "RealOutput", "der", "time", "reg_root", "smooth_abs", "smooth_max",
           "smooth_min", "smooth_sign", "smooth_step", "positive_part"]
