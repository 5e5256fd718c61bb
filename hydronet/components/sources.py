"""Ideal hydraulic sources and the tank."""
from __future__ import annotations

from typing import Iterable

from ..core import Component, Eq, HydraulicPort, Parameter, RealInput

__all__ = ["PressureSource", "FlowSource", "Tank", "ControlledPressureSource", "ControlledFlowSource"]


class PressureSource(Component):
    """Ideal pressure source: ``port.p = p`` whatever the flow.

    Parameters
    ----------
    p : float
        Pressure [Pa] (absolute), default 1e5.
    """

    port = HydraulicPort("connection")
    p = Parameter(1e5, "Pa", description="imposed pressure")

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.port.p, self.p)]


class Tank(PressureSource):
    """Reservoir at constant pressure; the flow into it is ``port.q``.

    Parameters
    ----------
    p : float
        Tank pressure [Pa] (absolute), default 1e5.
    """


class FlowSource(Component):
    """Ideal flow source delivering ``q`` [m^3/s] out of its port into the circuit.

    Parameters
    ----------
    q : float
        Delivered flow [m^3/s], default 1e-4.
    """

    port = HydraulicPort("outlet")
    q = Parameter(1e-4, "m^3/s", description="delivered flow")

    def equations(self) -> Iterable[Eq]:
        # port.q is positive into the source, so delivery is -port.q
        return [Eq(-self.port.q, self.q)]


class ControlledPressureSource(Component):
    """Pressure source following a signal: ``port.p = u`` [Pa]."""

    port = HydraulicPort("connection")
    u = RealInput("imposed pressure [Pa]", unit="Pa", nominal=1e5)

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.port.p, self.u)]


class ControlledFlowSource(Component):
    """Flow source following a signal: delivers ``u`` [m^3/s]."""

    port = HydraulicPort("outlet")
    u = RealInput("delivered flow [m^3/s]", unit="m^3/s", nominal=1e-4)

    def equations(self) -> Iterable[Eq]:
        return [Eq(-self.port.q, self.u)]
