"""Hydraulic resistances beyond the fixed orifice: variable orifice, laminar throttle, annular gap and
the thesis' generic leakage (reference sections 1 and 2.1). The flow laws come from ``edge_laws``."""
from __future__ import annotations

from typing import Any

import casadi as ca

from ..core import Eq, Parameter, RealInput, Require, positive_part
from . import edge_laws
from .base import HydraulicTwoPort

__all__ = ["VariableOrifice", "Throttle", "AnnularGap", "Leakage", "require_viscosity", "require_eccentricity"]


def require_viscosity(component: Any, parameter: str, why: str, unless: Any = None) -> Require:
    """A laminar model needs a fluid viscosity > 0 (for ``Component.constraints``).

    The condition reads the fluid's ``eta`` symbol, so an override ``params={"fluid.eta": 0}`` is
    refused too. ``unless`` is a condition under which the model is not used (``C_leak <= 0``).
    """
    ok = component.fluid.eta > 0
    if unless is not None:
        ok = ca.logic_or(unless, ok)
    return Require(ok, parameter, f"{why} needs a fluid viscosity > 0, but the fluid's eta = {{fluid_eta!r}} Pa s; "
                                  "give the fluid a viscosity (Fluid(eta=...))")


def require_eccentricity(component: Any) -> Require:
    """Eccentricity within the radial clearance, ``0 <= ecc <= dr``."""
    return Require(component.ecc <= component.dr, "ecc",
                   "eccentricity {ecc!r} m exceeds the radial clearance dr = {dr!r} m; it must lie in [0, dr]")


class VariableOrifice(HydraulicTwoPort):
    """Sharp-edged orifice whose area is a signal, safe at zero and negative area (reference section 1).

    ``q = gamma_F*A_eff*reg_root(dp, dp_t(A_eff))``, ``A_eff = A_leak + ramp(A)`` with the smooth
    positive part ``ramp(A) = (A + sqrt(A^2 + A_leak^2))/2``: the area never reaches zero, so the
    flow stays laminar (smooth) near ``dp = 0`` and a closed orifice still has a finite Jacobian.
    ``dp_t`` is the fluid's transition pressure for the current area.

    Ports
    -----
    a, b : HydraulicPort
        Flow positive from a to b.
    A : RealInput
        Commanded opening area [m^2]; values <= 0 close the orifice down to ``A_leak``.

    Parameters
    ----------
    A_leak : float
        Leakage area of the closed orifice [m^2], > 0, default 1e-12.
    """

    A = RealInput("opening area [m^2]", unit="m^2", nominal=1e-6)
    A_leak = Parameter(1e-12, "m^2", positive=True, description="leakage area when closed")

    def area(self) -> Any:
        """Effective flow area [m^2]."""
        return self.A_leak + positive_part(self.A.value, self.A_leak)

    def flow_equation(self) -> Eq:
        fl, area = self.fluid, self.area()
        return Eq(self.flow(), edge_laws.orifice_flow(area, self.a.p, self.b.p, gamma_F=fl.gamma(),
                                                      dp_t=fl.transition_pressure(area)))


class Throttle(HydraulicTwoPort):
    """Laminar throttle, Hagen-Poiseuille (reference section 1 [T]): ``q = pi*D^4/(128*eta*l)*dp``.

    ``eta`` is the fluid's viscosity at its temperature.

    Ports
    -----
    a, b : HydraulicPort
        Flow positive from a to b.

    Parameters
    ----------
    D : float
        Channel diameter [m], > 0, default 1e-3.
    l : float
        Channel length [m], > 0, default 0.01.
    """

    D = Parameter(1e-3, "m", positive=True, description="channel diameter")
    l = Parameter(0.01, "m", positive=True, description="channel length")  # noqa: E741 - thesis name

    def constraints(self) -> list[Require]:
        return [require_viscosity(self, "l", "a laminar throttle")]

    def flow_equation(self) -> Eq:
        return Eq(self.flow(), edge_laws.throttle_flow(self.a.p, self.b.p, D=self.D, l=self.l,
                                                       eta=self.fluid.viscosity()))


class AnnularGap(HydraulicTwoPort):
    """Laminar annular gap of a piston in its bore, with eccentricity (reference section 1 [T]).

    ``q = pi*D*dr^3/(12*eta*l)*(1 + 1.5*(ecc/dr)^2)*dp``.

    Ports
    -----
    a, b : HydraulicPort
        Flow positive from a to b.

    Parameters
    ----------
    D : float
        Piston diameter [m], > 0, default 0.01.
    dr : float
        Radial clearance [m], > 0, default 15e-6.
    l : float
        Gap length [m], > 0, default 0.01.
    ecc : float
        Eccentricity [m], 0 <= ecc <= dr, default 0 (centred).
    """

    D = Parameter(0.01, "m", positive=True, description="piston diameter")
    dr = Parameter(15e-6, "m", positive=True, description="radial clearance")
    l = Parameter(0.01, "m", positive=True, description="gap length")  # noqa: E741 - thesis name
    ecc = Parameter(0.0, "m", bounds=(0.0, None), description="eccentricity of the piston")

    def constraints(self) -> list[Require]:
        return [require_eccentricity(self), require_viscosity(self, "dr", "a laminar annular gap")]

    def flow_equation(self) -> Eq:
        return Eq(self.flow(), edge_laws.annular_gap_flow(self.a.p, self.b.p, D=self.D, dr=self.dr, l=self.l,
                                                          eta=self.fluid.viscosity(), ecc=self.ecc))


class Leakage(HydraulicTwoPort):
    """Generic leakage: laminar gap in series with a turbulent orifice, reference 2.1 (thesis eq. 2.1) [T].

    ``q = G*dp/(K*l_LL + sqrt((K*l_LL)^2 + G*|dp|))`` with ``G = (gamma_F*A_TL)^2``, ``A_TL = b_LL*dr``,
    ``K = 6*gamma_F^2*A_TL^2*eta/(b_LL*dr^3*(1 + 1.5*(ecc/dr)^2))``: the root of the quadratic
    ``dp = q^2/G + 2*K*l_LL/G*q`` written without the cancellation of ``-K*l_LL + sqrt(...)``
    (reference 2.1). Laminar (linear) near ``dp = 0`` for ``l_LL > 0``; for ``l_LL = 0`` the orifice part is
    regularized with the fluid's transition pressure of ``A_TL``.

    Ports
    -----
    a, b : HydraulicPort
        Flow positive from a to b.

    Parameters
    ----------
    l_LL : float
        Laminar gap length [m], >= 0, default 1e-3.
    b_LL : float
        Gap width [m], > 0, default pi*0.01 (circumference of a 10 mm bore).
    dr : float
        Gap height [m], > 0, default 15e-6.
    ecc : float
        Eccentricity [m] in [0, dr], default 0 (the thesis' centred spool).
    """

    l_LL = Parameter(1e-3, "m", bounds=(0.0, None), description="laminar gap length")
    b_LL = Parameter(0.0314159, "m", positive=True, description="gap width")
    dr = Parameter(15e-6, "m", positive=True, description="gap height")
    ecc = Parameter(0.0, "m", bounds=(0.0, None), description="eccentricity")

    def constraints(self) -> list[Require]:
        return [require_eccentricity(self), require_viscosity(self, "dr", "leakage through a laminar gap")]

    def flow_equation(self) -> Eq:
        fl = self.fluid
        q = edge_laws.leakage_flow(self.a.p, self.b.p, l_gap=self.l_LL, b_gap=self.b_LL, dr=self.dr,
                                   eta=fl.viscosity(), gamma_F=fl.gamma(), ecc=self.ecc,
                                   dp_t=fl.transition_pressure(self.b_LL * self.dr))
        return Eq(self.flow(), q)
