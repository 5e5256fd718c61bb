"""Hydraulic sensors: ideal pressure and flow measurement as signals."""
from __future__ import annotations

from typing import Iterable

from ..core import Component, Eq, HydraulicPort, RealOutput
from .base import HydraulicTwoPort

__all__ = ["PressureSensor", "FlowSensor"]


class PressureSensor(Component):
    """Ideal pressure sensor: ``p = port.p`` [Pa], no flow.

    Ports
    -----
    port : HydraulicPort
        Measuring point.
    p : RealOutput
        Absolute pressure [Pa].
    """

    port = HydraulicPort("measuring point")
    p = RealOutput("pressure [Pa]", unit="Pa", nominal=1e5)

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.port.q, 0), Eq(self.p, self.port.p)]


class FlowSensor(HydraulicTwoPort):
    """Ideal flow sensor in a line: ``q = a.q`` [m^3/s] (a -> b), no pressure drop.

    With no pressure drop, a flow sensor between two volumes joins them directly (the compiler
    merges their pressure states); put it next to a resistance where that matters.

    Ports
    -----
    a, b : HydraulicPort
        Flow positive from a to b.
    q : RealOutput
        Measured flow [m^3/s].
    """

    uses_fluid = False
    q = RealOutput("flow a -> b [m^3/s]", unit="m^3/s", nominal=1e-4)

    def flow_equation(self) -> Eq:
        return Eq(self.a.p, self.b.p)

    def equations(self) -> Iterable[Eq]:
        return [*super().equations(), Eq(self.q, self.flow())]
