"""Overlap compensation of the transmission's servo valve: the law's design edge (overlap as an
offset) inverted through the real valve's edge laws, as chapter 8 does with its
:class:`~hydronet.circuits.vane_pump_servo_loop.EdgeSelector` (thesis chapters 8-9, reference
sections 2.1, 2.2, 8 and 9 [R]: the thesis text of chapter 9 is not available; the single-law
form for the transmission is reconstructed).

The transmission's law is designed on the ideal edge :class:`~hydronet.circuits.vane_pump_servo.ActiveEdge`
(``Q_V = gamma_F*pi*D*(x - u)*root(p_1 - p_S)``, affine in the spool position ``x`` with the
overlap ``u`` as an offset, continued linearly through the overlap). The real three-way valve
passes only leakage inside its overlap (the dead band ``|y| < u``, where the flow gain
``dQ/dy`` and with it the decoupling matrix's servo column almost vanish) and vents through its
other edge with another pressure drop. :class:`OverlapInverse` takes the law's ``x`` and sets
the real spool position ``y`` at which the real valve passes the flow the ideal edge would::

    q_PS(y) - q_ST(y) = gamma_F*pi*D*(x - u)*root(p_1 - p_S)

with the thesis' edge laws (:func:`~hydronet.components.edge_laws.rectangular_flow`, truncated
cone open, laminar gap and orifice covered, both edges). With the leakage model the left side is
strictly increasing in ``y`` (each edge's covered length changes with ``y``), so ``y`` is unique;
the compiler solves it by Newton's method (one tear variable). Inside the dead band only the
leakage gain is left: a small demanded flow moves ``y`` across the band quickly, which the
jump of the slope at the closing point makes a stiff but continuous map. With ideal edges
(``leakage=False``) the left side is flat inside the band and the inverse is not defined for
small demands: refused (``ParameterError``).
"""
from __future__ import annotations

import math
from typing import Any, Iterable

from .vane_pump_servo import servo_chamber_flow
from ..core import Component, Eq, HydraulicPort, Parameter, RealInput, RealOutput, reg_root
from ..errors import ParameterError

__all__ = ["OverlapInverse"]


class OverlapInverse(Component):
    """Real spool position that makes the three-way servo valve pass the ideal edge's flow
    (module docstring; reference 2.1, 2.2, section 8 [R]).

    Ports
    -----
    x : RealInput
        Spool position the law demands of its ideal edge [m] (the overlap ``u`` is its offset:
        ``x = u`` asks for zero flow).
    y : RealOutput
        Spool position command of the real valve [m].
    P, A, T : HydraulicPort
        Pressure taps on the valve's supply (line), consumer (actuator chamber) and tank; no flow.

    Parameters
    ----------
    u : float
        Overlap of both edges [m], >= 0, default 5e-5.
    D : float
        Spool diameter [m], > 0, default 6e-3 (``b = pi*D``).
    dr : float
        Radial clearance [m], > 0, default 2e-6.
    dp_t : float
        Transition pressure of the regularized roots [Pa], > 0, default 1e3.

    Other Parameters
    ----------------
    leakage : bool
        Constructor option, default True; must be True (the ideal edges' flow is not invertible
        inside the overlap).

    Raises
    ------
    ParameterError
        ``leakage`` not True.
    """

    uses_fluid = True
    x = RealInput("spool position demanded of the ideal edge [m]", unit="m", nominal=1e-4)
    y = RealOutput("spool position command of the real valve [m]", unit="m", nominal=1e-5)
    P = HydraulicPort("supply pressure tap (line)")
    A = HydraulicPort("consumer pressure tap (actuator chamber)")
    T = HydraulicPort("tank pressure tap")
    u = Parameter(5e-5, "m", bounds=(0.0, None), description="overlap of the servo edges")
    D = Parameter(6e-3, "m", positive=True, description="spool diameter")
    dr = Parameter(2e-6, "m", positive=True, description="radial clearance of the spool")
    dp_t = Parameter(1e3, "Pa", positive=True, description="transition pressure of the regularized roots")

    def __init__(self, *, leakage: bool = True, **kwargs: Any) -> None:
        if leakage is not True:
            raise ParameterError(f"OverlapInverse: leakage must be True (got {leakage!r}): with ideal edges the "
                                 f"valve passes no flow anywhere inside its overlap, so no spool position gives a "
                                 f"small demanded flow; use the leakage model")
        super().__init__(**kwargs)

    def equations(self) -> Iterable[Eq]:
        fl = self.fluid
        p_1, p_S, p_T = self.P.p, self.A.p, self.T.p
        q_dem = fl.gamma() * math.pi * self.D * (self.x - self.u) * reg_root(p_1 - p_S, self.dp_t)
        q_real = servo_chamber_flow(self.y, p_1, p_S, p_T, D=self.D, u=self.u, gamma_F=fl.gamma(), dr=self.dr,
                                    eta=fl.viscosity(), dp_t=self.dp_t)
        return [Eq(q_real, q_dem), Eq(self.P.q, 0), Eq(self.A.q, 0), Eq(self.T.q, 0)]
