"""Hydraulic capacitances and resistances (reference section 1)."""
from __future__ import annotations

from typing import Iterable

from ..core import Component, Eq, HydraulicPort, Parameter, der, reg_root
from .base import HydraulicTwoPort

__all__ = ["Volume", "Orifice", "LaminarResistance"]


class Volume(Component):
    """Fixed volume with pressure-dependent bulk modulus (capacitance, thesis section 1).

    ``V/E(p) * dp/dt = port.q`` with ``E(p) = E0 + Kp*p`` from the fluid.

    Ports
    -----
    port : HydraulicPort
        The volume's connection; its pressure is the volume pressure (a state).

    Parameters
    ----------
    V : float
        Volume [m^3], > 0, default 1e-4.
    p0 : float, optional
        Initial pressure [Pa] (start of ``port.p``); default 1e5.
    """

    uses_fluid = True
    prefer_states = ("port.p",)
    port = HydraulicPort("connection", start=1e5)
    V = Parameter(1e-4, "m^3", positive=True, description="volume")

    def __init__(self, p0: float | None = None, **kwargs) -> None:
        super().__init__(**kwargs)
        if p0 is not None:
            self.set_start("port.p", p0)

    def equations(self) -> Iterable[Eq]:
        p = self.port.p
        return [Eq(self.V / self.fluid.bulk_modulus(p) * der(p), self.port.q)]


class Orifice(HydraulicTwoPort):
    """Sharp-edged orifice with a laminar transition at zero pressure drop (thesis section 1).

    ``q = gamma_F*A*reg_root(dp, dp_t)``, ``reg_root(dp, dp_t) = dp/(dp^2+dp_t^2)^(1/4)``; ``dp_t``
    is where the Reynolds number reaches the fluid's ``Re_crit`` (see ``Fluid.transition_pressure``).
    The flow reverses with the pressure drop and has a finite slope at ``dp = 0``.

    Ports
    -----
    a, b : HydraulicPort
        Flow ``q`` is positive from a to b.

    Parameters
    ----------
    A : float
        Flow area [m^2], > 0, default 1e-6.
    """

    A = Parameter(1e-6, "m^2", positive=True, description="flow area")

    def flow_equation(self) -> Eq:
        fl = self.fluid
        return Eq(self.flow(), fl.gamma() * self.A * reg_root(self.dp(), fl.transition_pressure(self.A)))


class LaminarResistance(HydraulicTwoPort):
    """Linear hydraulic resistance ``q = G*(p_a - p_b)``.

    Parameters
    ----------
    G : float
        Conductance [m^3/(s Pa)], > 0, default 1e-11.
    """

    G = Parameter(1e-11, "m^3/(s*Pa)", positive=True, description="hydraulic conductance")
    uses_fluid = False

    def flow_equation(self) -> Eq:
        return Eq(self.flow(), self.G * self.dp())
