"""1-D translational mechanics: masses, springs, dampers, fixed points, forces.

Sign convention: a flange force ``f`` is positive INTO the component; position ``s`` is positive
in the common axis direction.
"""
from __future__ import annotations

from typing import Iterable

from ..core import Component, Eq, Flange, Parameter, RealInput, Variable, der
from .base import FlangeTwoPort

__all__ = ["Mass", "Spring", "Damper", "Fixed", "Force", "ConstantForce"]


class Mass(Component):
    """Rigid sliding mass: ``m*dv/dt = a.f + b.f``, ``ds/dt = v``, both flanges at ``s``.

    Parameters
    ----------
    m : float
        Mass [kg], > 0, default 1.
    s0, v0 : float, optional
        Initial position [m] and velocity [m/s] (starts of ``a.s`` and ``v``).
    """

    prefer_states = ("a.s", "v")
    a = Flange("left flange")
    b = Flange("right flange")
    m = Parameter(1.0, "kg", positive=True, description="mass")
    v = Variable(0.0, nominal=1.0, unit="m/s", description="velocity")

    def __init__(self, s0: float | None = None, v0: float | None = None, **kwargs) -> None:
        super().__init__(**kwargs)
        if s0 is not None:
            self.set_start("a.s", s0)
        if v0 is not None:
            self.set_start("v", v0)

    def equations(self) -> Iterable[Eq]:
        return [Eq(der(self.a.s), self.v),
                Eq(self.m * der(self.v), self.a.f + self.b.f),
                Eq(self.b.s, self.a.s)]


class Spring(FlangeTwoPort):
    """Linear spring ``f = c*(s_b - s_a - s_rel0) + F0`` (``F0``: preload at the free length).

    Parameters
    ----------
    c : float
        Stiffness [N/m], > 0, default 1e4.
    s_rel0 : float
        Unstretched length [m], default 0.
    F0 : float
        Preload [N] at zero stretch, default 0.
    """

    c = Parameter(1e4, "N/m", positive=True, description="stiffness")
    s_rel0 = Parameter(0.0, "m", description="unstretched length")
    F0 = Parameter(0.0, "N", description="preload")

    def force_equation(self) -> Eq:
        # tension: the spring pulls what hangs at b back toward a, so b.f = +tension (Modelica sign)
        return Eq(self.b.f, self.c * (self.stretch() - self.s_rel0) + self.F0)


class Damper(FlangeTwoPort):
    """Linear viscous damper ``f = d*(v_b - v_a)``.

    Parameters
    ----------
    d : float
        Damping coefficient [N s/m], >= 0, default 100.
    """

    d = Parameter(100.0, "N*s/m", bounds=(0.0, None), description="damping coefficient")

    def force_equation(self) -> Eq:
        return Eq(self.b.f, self.d * der(self.stretch()))


class Fixed(Component):
    """Fixed point (housing, wall).

    Parameters
    ----------
    s0 : float
        Position [m], default 0.
    """

    flange = Flange("fixed flange")
    s0 = Parameter(0.0, "m", description="position")

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.flange.s, self.s0)]


class ConstantForce(Component):
    """Constant force pushing the connected flange in the positive direction.

    Parameters
    ----------
    F : float
        Force [N], default 0.
    """

    flange = Flange("driven flange")
    F = Parameter(0.0, "N", description="force")

    def equations(self) -> Iterable[Eq]:
        # the force on the connected component is -flange.f (flow sum at the node)
        return [Eq(-self.flange.f, self.F)]


class Force(Component):
    """Force from a signal ``u`` [N] pushing the connected flange in the positive direction."""

    flange = Flange("driven flange")
    u = RealInput("force [N]", unit="N")

    def equations(self) -> Iterable[Eq]:
        return [Eq(-self.flange.f, self.u)]
