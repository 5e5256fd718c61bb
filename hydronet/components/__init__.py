"""Component library. One module per family; everything public is re-exported here."""
from .base import FlangeTwoPort, HydraulicTwoPort
from .fluid import Fluid
from .hydraulic import LaminarResistance, Orifice, Volume
from .mechanics import ConstantForce, Damper, Fixed, Force, Mass, Spring
from .signals import Add, Constant, Gain, Ramp, Sine, Step, Table
from .sources import ControlledFlowSource, ControlledPressureSource, FlowSource, PressureSource, Tank

__all__ = ["FlangeTwoPort", "HydraulicTwoPort", "Fluid", "LaminarResistance", "Orifice", "Volume",
           "ConstantForce", "Damper", "Fixed", "Force", "Mass", "Spring", "ControlledFlowSource",
           "ControlledPressureSource", "FlowSource", "PressureSource", "Tank", "Add", "Constant", "Gain", "Ramp", "Sine", "Step", "Table"]
