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

from .accumulators import Accumulator
from .actuators import Clutch
from .edges import CircularEdge, RectangularEdge, TriangularEdge
from .lines import Inductance, Line
from .mechanics_extra import EndStop, ForceSensor, PositionSensor, VelocitySensor
from .pumps import FixedDisplacementPump, VariableDisplacementVanePump
from .resistances import AnnularGap, Leakage, Throttle, VariableOrifice
from .sensors import FlowSensor, PressureSensor
from .valves import CheckValve, PressureControlValve, ReliefValve, SpoolBody, SpoolValve3Way
from .volumes import PistonVolume

__all__ += ["Accumulator", "Line"]
__all__ += ["Clutch", "CircularEdge", "RectangularEdge", "TriangularEdge", "Inductance", "EndStop", "ForceSensor",
            "PositionSensor", "VelocitySensor", "FixedDisplacementPump", "VariableDisplacementVanePump",
            "AnnularGap", "Leakage", "Throttle", "VariableOrifice", "FlowSensor", "PressureSensor", "CheckValve",
            "PressureControlValve", "ReliefValve", "SpoolBody", "SpoolValve3Way", "PistonVolume"]

from .control import PI, Feedback, FirstOrder, Integrator, LimPI

__all__ += ["Integrator", "FirstOrder", "Feedback", "PI", "LimPI"]

from .mechanics_extra import PressureForce
from .pumps import VaneCamRing
from .valves import RegulatorValve

__all__ += ["PressureForce", "VaneCamRing", "RegulatorValve"]

from .directional import DirectionalValve32, DirectionalValve42, DirectionalValve43, ProportionalValve43, ServoValve43
from .pressure_valves import (CounterbalanceValve, FlowControlValve, PilotOperatedCheckValve, PressureReducingValve,
                              ShuttleValve, rated_area)

__all__ += ["DirectionalValve32", "DirectionalValve42", "DirectionalValve43", "ProportionalValve43", "ServoValve43",
            "CounterbalanceValve", "FlowControlValve", "PilotOperatedCheckValve", "PressureReducingValve",
            "ShuttleValve", "rated_area"]

from .cylinders import Cylinder
from .friction import Friction
from .mechanics_extra import StoppedMass
from .motors import HydraulicMotor, ShaftPump
from .rotational import (AngleSensor, ConstantSpeed, ConstantTorque, FixedRotation, Inertia, RotationalDamper,
                         RotationalFriction, RotationalSpring, SpeedSensor, Torque, TorqueSensor)

__all__ += ["Cylinder", "Friction", "StoppedMass", "HydraulicMotor", "ShaftPump", "AngleSensor", "ConstantSpeed",
            "ConstantTorque", "FixedRotation", "Inertia", "RotationalDamper", "RotationalFriction", "RotationalSpring",
            "SpeedSensor", "Torque", "TorqueSensor"]
