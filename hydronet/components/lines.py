"""Fluid lines: the inertance of a fluid column (reference section 1)."""
from __future__ import annotations

from typing import Iterable

from ..core import Eq, Parameter, Variable, der
from .base import HydraulicTwoPort

__all__ = ["Inductance"]


class Inductance(HydraulicTwoPort):
    """Inertia of a fluid column (reference section 1 [T]): ``L*dq/dt = p_a - p_b``, ``L = rho*l/A``.

    The flow ``q`` (a -> b) is a state; no storage, no friction (put a resistance in series for it).
    The thesis usually neglects this term; it matters for long lines and fast valves.

    Ports
    -----
    a, b : HydraulicPort
        Flow positive from a to b.

    Parameters
    ----------
    l : float
        Column length [m], > 0, default 1.
    A : float
        Flow cross-section [m^2], > 0, default 1e-4.

    Other Parameters
    ----------------
    q : float
        Variable: flow a -> b [m^3/s], start 0.
    """

    prefer_states = ("q",)
    l = Parameter(1.0, "m", positive=True, description="column length")  # noqa: E741 - reference name
    A = Parameter(1e-4, "m^2", positive=True, description="flow cross-section")
    q = Variable(0.0, nominal=1e-4, unit="m^3/s", description="flow a -> b")

    def inductance(self):
        """Hydraulic inductance rho*l/A [kg/m^4]."""
        return self.fluid.rho * self.l / self.A

    def flow_equation(self) -> Eq:
        return Eq(self.inductance() * der(self.q), self.dp())

    def equations(self) -> Iterable[Eq]:
        return [*super().equations(), Eq(self.q, self.flow())]
