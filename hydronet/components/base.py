"""Partial bases shared by several component families (Modelica's ``partial`` models)."""
from __future__ import annotations

from typing import Iterable

from ..core import Component, Eq, Flange, HydraulicPort

__all__ = ["HydraulicTwoPort", "FlangeTwoPort"]


class HydraulicTwoPort(Component):
    """Two hydraulic ports with no storage: flow ``q = a.q = -b.q`` from ``a`` to ``b``.

    Subclasses add one equation relating ``self.flow()`` to ``self.dp()`` in ``flow_equation()``.
    """

    partial = True
    uses_fluid = True
    a = HydraulicPort("inlet (positive flow enters here)")
    b = HydraulicPort("outlet")

    def dp(self):
        """Pressure drop a -> b [Pa]."""
        return self.a.p - self.b.p

    def flow(self):
        """Volume flow a -> b [m^3/s]."""
        return self.a.q

    def flow_equation(self) -> Eq:
        """The flow law of the concrete two-port (abstract: every subclass defines it)."""
        raise NotImplementedError(f"{type(self).__name__} must define flow_equation()")

    def equations(self) -> Iterable[Eq]:
        return [self.flow_equation(), Eq(self.a.q + self.b.q, 0)]


class FlangeTwoPort(Component):
    """Two flanges with a compliant element between them: tension ``f = b.f = -a.f`` (it pulls what
    hangs at b back toward a, as in Modelica), stretch ``s_b - s_a``."""

    partial = True
    a = Flange("flange a")
    b = Flange("flange b")

    def stretch(self):
        """Relative displacement s_b - s_a [m]."""
        return self.b.s - self.a.s

    def force_equation(self) -> Eq:
        """The force law of the concrete element (abstract: every subclass defines it)."""
        raise NotImplementedError(f"{type(self).__name__} must define force_equation()")

    def equations(self) -> Iterable[Eq]:
        # b.f is the force the element exerts on what is connected at b, with the sign of the port
        return [self.force_equation(), Eq(self.a.f + self.b.f, 0)]
