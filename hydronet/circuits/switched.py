"""The switched linear system of the thesis introduction (reference section 3 [T]).

Two stable linear systems x' = A1 x and x' = A2 x, switched by the quadrant of the state: with A1
in quadrants 1 and 3 and A2 in 2 and 4 the switched system is stable; with the assignment swapped
it is unstable. Stability of a switched system is not the stability of its parts.
"""
from __future__ import annotations

from typing import Iterable

import casadi as ca

from ..circuit import Circuit
from ..core import Component, Eq, Parameter, Require, Variable, der
from .registry import register

__all__ = ["SwitchedLinear", "switched_system"]

A1 = ((-1.0, 10.0), (-100.0, -1.0))
A2 = ((-1.0, 100.0), (-10.0, -1.0))


class SwitchedLinear(Component):
    """``x' = A1 x`` where ``law*x1*x2 >= 0``, else ``x' = A2 x`` (thesis introduction).

    Parameters
    ----------
    law : float
        +1: A1 in quadrants 1 and 3 (stable switching); -1: swapped (unstable switching).
    """

    x1 = Variable(1.0, fixed=True, description="first state")
    x2 = Variable(0.0, fixed=True, description="second state")
    law = Parameter(1.0, bounds=(-1.0, 1.0), description="+1: A1 in quadrants 1, 3; -1: swapped")

    def constraints(self) -> list[Require]:
        return [Require(ca.fabs(self.law) == 1, "law", "must be +1 or -1, got {law!r}")]

    def equations(self) -> Iterable[Eq]:
        use_a1 = self.law * self.x1 * self.x2 >= 0
        f1 = [A1[0][0] * self.x1 + A1[0][1] * self.x2, A1[1][0] * self.x1 + A1[1][1] * self.x2]
        f2 = [A2[0][0] * self.x1 + A2[0][1] * self.x2, A2[1][0] * self.x1 + A2[1][1] * self.x2]
        return [Eq(der(self.x1), ca.if_else(use_a1, f1[0], f2[0])),
                Eq(der(self.x2), ca.if_else(use_a1, f1[1], f2[1]))]


@register("switched_system", "piecewise linear system of the thesis introduction (law=+1 stable, -1 unstable)")
def switched_system(law: float = 1.0) -> Circuit:
    """Switched linear system; ``law=+1`` switches stably, ``law=-1`` unstably (reference section 3)."""
    c = Circuit("switched_system", description=__doc__)
    c.add("sys", SwitchedLinear(law=law))
    c.metadata.update(t_end=1.0, plot=["sys.x1", "sys.x2"], csv=["sys.x1", "sys.x2"], n_points=2001)
    return c
