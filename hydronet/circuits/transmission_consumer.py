"""The secondary consumer of the transmission with its orifice area as a slowly varying state: the
design-model component that lets an observer estimate the consumer's real area from a flow sensor
(thesis chapter 9, reference section 9 [R]: the thesis text of the chapter is not available;
the treatment of the area as an unknown, slowly varying extra state is reconstructed).

Why a state. The law of :mod:`hydronet.circuits.transmission` controls the secondary flow
``q_sec = gamma_F*A*sqrt(p_1 - p_T)``. With the area ``A`` a fixed parameter of the law's model,
the law infers ``q_sec`` from the line pressure through the *nominal* orifice law, so a consumer
whose real area is 20 % larger takes 20 % more flow than the law believes (a steady error of
the controlled output itself, which no load estimate in a pressure balance can remove). With
the area a state ``a`` of the design model (``a' ~ 0``) the output
``h_q(x) = gamma_F*a*root(p_1 - p_T)`` is affine in ``a``; a flow sensor on the consumer measures
``q_sec``, and :class:`~hydronet.control.disturbance.DisturbanceObserver` /
:class:`~hydronet.control.disturbance.PIObserver` estimate ``a`` from the output mismatch
``q_sec - h_q(x, a_hat)`` (an *output channel*), which makes the tracking of the measured flow
offset-free whatever the real area.
"""
from __future__ import annotations

from typing import Iterable

from ..components.base import HydraulicTwoPort
from ..core import Eq, Parameter, Variable, der, reg_root

__all__ = ["EstimatedOrifice", "AREA_STATE"]

#: path of the area state of the design model's consumer (component ``secondary``)
AREA_STATE = "secondary.area"


class EstimatedOrifice(HydraulicTwoPort):
    """Sharp-edged orifice whose flow area is a slowly varying state (reference section 1 for the
    orifice law; the area state is [R])::

        q = gamma_F*area*reg_root(p_a - p_b, dp_t(A)),     tau*area' = A - area

    ``reg_root(dp, dp_t) = dp/(dp^2 + dp_t^2)^(1/4)`` as in :class:`~hydronet.components.Orifice`,
    with the transition pressure ``dp_t`` of the *nominal* area ``A`` (so that ``q`` is exactly
    affine in the state ``area``: ``dq/d area = gamma_F*reg_root``). With a large ``tau`` (the
    design model) ``area`` is a constant whose value an observer estimates; with a small one it
    follows a changed ``A`` (a clogging filter, a consumer switched on).

    Ports
    -----
    a, b : HydraulicPort
        Flow ``q`` positive from a to b.

    Parameters
    ----------
    A : float
        Nominal (set) flow area [m^2], > 0, default 1e-6.
    tau : float
        Time constant of the area [s], > 0, default 1e6 (a constant area).

    Other Parameters
    ----------------
    area : Variable (state)
        Flow area [m^2], nominal 1e-5, start 1e-6 (set it to ``A``: ``set_start("area", A)``).
    """

    A = Parameter(1e-6, "m^2", positive=True, description="nominal (set) flow area")
    tau = Parameter(1e6, "s", positive=True, description="time constant of the area")
    area = Variable(1e-6, nominal=1e-5, unit="m^2", description="flow area (slowly varying state)")

    def flow_equation(self) -> Eq:
        fl = self.fluid
        return Eq(self.flow(), fl.gamma() * self.area * reg_root(self.dp(), fl.transition_pressure(self.A)))

    def equations(self) -> Iterable[Eq]:
        return [*super().equations(), Eq(der(self.area), (self.A - self.area) / self.tau)]
