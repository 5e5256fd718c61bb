"""Pressure and flow valves beyond the check and relief valves: pressure reducing valve,
pilot-operated check valve, counterbalance valve, pressure-compensated 2-way flow control valve and
shuttle valve.

All are **static** [R]: the closing element (poppet, spool or ball) is taken in quasi-static force
balance, so its opening is an algebraic function of a control pressure, saturated smoothly with the
C1 step of :func:`hydronet.components.mechanics_extra.smooth_unit_step` (exactly 0 and 1 outside its
band), as :class:`~hydronet.components.valves.CheckValve` and
:class:`~hydronet.components.valves.ReliefValve` do; every flow path is the sharp-edged orifice of
:func:`hydronet.components.edge_laws.orifice_flow` with the fluid's transition pressure of its area,
``q = gamma*(A_leak + A_max*y)*reg_root(dp, dp_t(A))``. No spool mass, no damping, no pilot-chamber
volume: pilot ports take no flow. Cracking pressure, full-open pressure rise and full-open area are
the datasheet parameters (:func:`rated_area` turns a rated flow at a pressure drop into the area);
the 2-way flow control valve is rated by its controlled flow.

Ports are lower case ``a``, ``b`` (``c``) as on the other two-port valves; ``pilot`` is the pilot
(X) port. Pressures in the control balances are differences (a spring chamber or pilot-piston back
vented to a port or to ``p_ref``), never absolute.
"""
from __future__ import annotations

import math
from typing import Any, Iterable

from ..core import Component, Eq, HydraulicPort, Parameter, Require, Variable
from ..errors import ParameterError
from . import edge_laws
from .base import HydraulicTwoPort
from .mechanics_extra import smooth_ramp, smooth_unit_step
from .valves import _PressureOpenedValve

__all__ = ["PressureReducingValve", "PilotOperatedCheckValve", "CounterbalanceValve", "FlowControlValve",
           "ShuttleValve", "band_step", "rated_area"]


def rated_area(Q_nom: float, dp_nom: float, alpha_d: float = 0.6, rho: float = 850.0) -> float:
    """Full-open area [m^2] of a valve a datasheet rates at ``Q_nom`` [m^3/s] for the drop ``dp_nom`` [Pa].

    ``A = Q_nom/(alpha_d*sqrt(2*dp_nom/rho))``, the orifice law solved for the area (reference section 1);
    give it as ``A_max`` (or ``A_check``, ``A_comp``) of the valves here and of
    :class:`~hydronet.components.valves.ReliefValve` and :class:`~hydronet.components.valves.CheckValve`.

    Parameters
    ----------
    Q_nom : float
        Rated flow [m^3/s], > 0.
    dp_nom : float
        Pressure drop of the rating [Pa], > 0.
    alpha_d : float
        Discharge coefficient [-], in (0, 1], default 0.6 (the default fluid's).
    rho : float
        Density [kg/m^3], > 0, default 850 (the default fluid's).

    Raises
    ------
    ParameterError
        A value that is not a finite number in its range.
    """
    for name, value, ok, fix in (("Q_nom", Q_nom, lambda v: v > 0, "> 0, e.g. 20 l/min = 3.33e-4 m^3/s"),
                                 ("dp_nom", dp_nom, lambda v: v > 0, "> 0, e.g. 5 bar = 5e5 Pa"),
                                 ("alpha_d", alpha_d, lambda v: 0 < v <= 1, "in (0, 1], e.g. 0.6"),
                                 ("rho", rho, lambda v: v > 0, "> 0, e.g. 850 kg/m^3")):
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"rated_area: {name} must be a number, got {value!r}") from None
        if not (math.isfinite(number) and ok(number)):
            raise ParameterError(f"rated_area: {name} must be finite and {fix}; got {value!r}")
    return float(Q_nom) / (float(alpha_d) * math.sqrt(2.0 * float(dp_nom) / float(rho)))


def band_step(x: Any, start: Any, width: Any) -> Any:
    """C1 step from 0 at ``x = start`` to 1 at ``x = start + width`` (cubic in between) [-]."""
    half = 0.5 * width
    return smooth_unit_step(x - start - half, half)


def orifice(fluid: Any, area: Any, p_high: Any, p_low: Any) -> Any:
    """Sharp-edged orifice of ``area`` [m^2] with the fluid's flow factor and transition pressure [m^3/s]."""
    return edge_laws.orifice_flow(area, p_high, p_low, gamma_F=fluid.gamma(), dp_t=fluid.transition_pressure(area))


class PressureReducingValve(HydraulicTwoPort):
    """Direct-acting 2-way pressure reducing valve (normally open), static [R].

    The outlet pressure ``p_b`` (above the spring-chamber pressure ``p_ref``) pushes the spool
    closed against the spring; the opening falls from 1 at ``p_b - p_ref = p_set - dp_droop`` to 0
    at ``p_b - p_ref = p_set``::

        y = 1 - step(p_b - p_ref; p_set - dp_droop, dp_droop),
        q = gamma*(A_leak + A_max*y)*reg_root(p_a - p_b, dp_t)

    So for every outlet flow up to the full-open flow the outlet holds ``p_set - dp_droop <=
    p_b - p_ref <= p_set`` (the droop), while ``p_a`` exceeds it. Below the band it is an open
    orifice (flow reverses with the pressure drop); above ``p_set`` it is closed (``A_leak``).

    Ports
    -----
    a, b : HydraulicPort
        Inlet (supply) and reduced outlet; flow positive from a to b.

    Parameters
    ----------
    p_set : float
        Outlet pressure above ``p_ref`` at which the valve closes [Pa], > 0, default 30e5.
    dp_droop : float
        Pressure band from full opening to closing (the droop) [Pa], > 0, default 2e5; < p_set.
    A_max : float
        Full-open flow area [m^2], > 0, default 1e-5.
    A_leak : float
        Leakage area when closed [m^2], > 0, default 1e-12.
    p_ref : float
        Pressure of the spring chamber (drain) [Pa], default 1e5.
    """

    p_set = Parameter(30e5, "Pa", positive=True, description="outlet pressure (above p_ref) at which it closes")
    dp_droop = Parameter(2e5, "Pa", positive=True, description="band from full opening to closing")
    A_max = Parameter(1e-5, "m^2", positive=True, description="full-open flow area")
    A_leak = Parameter(1e-12, "m^2", positive=True, description="leakage area when closed")
    p_ref = Parameter(1e5, "Pa", description="spring chamber (drain) pressure")

    def constraints(self) -> list[Require]:
        return [Require(self.dp_droop < self.p_set, "dp_droop",
                        "droop {dp_droop!r} Pa is not below the set pressure p_set = {p_set!r} Pa")]

    def opening(self) -> Any:
        """Opening fraction in [0, 1]."""
        return 1.0 - band_step(self.b.p - self.p_ref, self.p_set - self.dp_droop, self.dp_droop)

    def flow_equation(self) -> Eq:
        return Eq(self.flow(), orifice(self.fluid, self.A_leak + self.A_max * self.opening(), self.a.p, self.b.p))


class PilotOperatedCheckValve(_PressureOpenedValve):
    __doc__ = ("Pilot-operated check valve: free flow a -> b above the cracking pressure; reverse flow b -> a "
               "only when piloted [R].\n\n"
               "    The pilot piston (area ``ratio`` times the seat area, its back vented to ``a``) can only "
               "push the poppet open, so\n    the poppet sees the control pressure\n\n"
               "        dp_c = (p_a - p_b) + ratio*ramp(p_pilot - p_a)\n\n"
               "    (``ramp``: C2 positive part over 0.1*dp_open) and opens by ``step(dp_c; p_crack, dp_open)``. "
               "Against a load\n    pressure ``p_b`` it opens at ``p_pilot - p_a = (p_b - p_a + p_crack)/ratio`` "
               "and is fully open ``dp_open/ratio`` higher.\n    The pilot port takes no flow (static)."
               + """

    The poppet is in quasi-static force balance, as in :class:`~hydronet.components.valves.CheckValve`:
    ``A = A_leak + A_max*y`` with the C1 step ``y`` (cubic ``t^2*(3 - 2t)``) rising from 0 at
    ``dp_c = p_crack`` to 1 at ``dp_c = p_crack + dp_open``, and ``q = gamma_F*A*reg_root(p_a - p_b,
    dp_t(A))`` with the fluid's transition pressure of the area, in either direction.

    Ports
    -----
    a, b : HydraulicPort
        Free-flow inlet and outlet (load side); flow positive from a to b.
    pilot : HydraulicPort
        Pilot port X (no flow); connect it (to tank for an unpiloted valve: a pilot port left
        open is refused as a closed node, as a sensor's).

    Parameters
    ----------
    p_crack : float
        Cracking control pressure [Pa], >= 0, default 0.3e5.
    dp_open : float
        Control pressure rise from cracking to full opening [Pa], > 0, default 0.5e5.
    ratio : float
        Pilot area ratio (pilot piston / seat area) [-], > 0, default 3 [R].
    A_max : float
        Full-open flow area [m^2], > 0, default 1e-5.
    A_leak : float
        Leakage area when closed [m^2], > 0, default 1e-12.
""")

    pilot = HydraulicPort("pilot port X (no flow)")
    p_crack = Parameter(0.3e5, "Pa", bounds=(0.0, None), description="cracking control pressure")
    dp_open = Parameter(0.5e5, "Pa", positive=True, description="rise from cracking to full opening")
    ratio = Parameter(3.0, "1", positive=True, description="pilot area ratio (pilot piston / seat)")

    def control_pressure(self) -> Any:
        """Opening pressure on the poppet [Pa]."""
        return self.a.p - self.b.p + self.ratio * smooth_ramp(self.pilot.p - self.a.p, 0.1 * self.dp_open)

    def opening(self) -> Any:
        return band_step(self.control_pressure(), self.p_crack, self.dp_open)

    def equations(self) -> Iterable[Eq]:
        return [*super().equations(), Eq(self.pilot.q, 0.0)]


class CounterbalanceValve(HydraulicTwoPort):
    """Counterbalance (overcentre) valve: a pilot-assisted relief path b -> a in parallel with a free-flow
    check a -> b, static [R].

    Relief path (load ``b`` to valve ``a``), opened by the load pressure and the pilot::

        dp_c = (p_b - p_a) + ratio*ramp(p_pilot - p_a),   y_r = step(dp_c; p_crack, dp_open)

    Check path (``a`` to ``b``), ``y_c = step(p_a - p_b; p_check, dp_check)``. The flow a -> b is
    ``q = orifice(A_leak + A_check*y_c, p_a, p_b) - orifice(A_leak + A_max*y_r, p_b, p_a)``. With the pilot
    at tank it holds a load up to ``p_b - p_a = p_crack``; a pilot pressure lowers that by ``ratio``
    times itself (``p_crack`` is set to about 1.3 times the highest load pressure). The pilot port
    takes no flow.

    Ports
    -----
    a, b : HydraulicPort
        Valve side and load (cylinder) side; flow positive from a to b.
    pilot : HydraulicPort
        Pilot port X (no flow); usually the opposite cylinder line; it must be connected.

    Parameters
    ----------
    p_crack : float
        Relief setting (cracking control pressure) [Pa], >= 0, default 100e5.
    dp_open : float
        Control pressure rise from cracking to full opening [Pa], > 0, default 10e5.
    ratio : float
        Pilot ratio [-], > 0, default 3 [R].
    A_max : float
        Full-open area of the relief path [m^2], > 0, default 1e-5.
    p_check, dp_check : float
        Cracking pressure [Pa] (>= 0, default 0.3e5) and opening band [Pa] (> 0, default 0.5e5) of the check.
    A_check : float
        Full-open area of the check path [m^2], > 0, default 1e-5.
    A_leak : float
        Leakage area of each closed path [m^2], > 0, default 1e-12.
    """

    pilot = HydraulicPort("pilot port X (no flow)")
    p_crack = Parameter(100e5, "Pa", bounds=(0.0, None), description="relief setting")
    dp_open = Parameter(10e5, "Pa", positive=True, description="rise from cracking to full opening")
    ratio = Parameter(3.0, "1", positive=True, description="pilot ratio")
    A_max = Parameter(1e-5, "m^2", positive=True, description="full-open area of the relief path")
    p_check = Parameter(0.3e5, "Pa", bounds=(0.0, None), description="cracking pressure of the check")
    dp_check = Parameter(0.5e5, "Pa", positive=True, description="opening band of the check")
    A_check = Parameter(1e-5, "m^2", positive=True, description="full-open area of the check path")
    A_leak = Parameter(1e-12, "m^2", positive=True, description="leakage area of each closed path")

    def control_pressure(self) -> Any:
        """Opening pressure of the relief path [Pa]."""
        return self.b.p - self.a.p + self.ratio * smooth_ramp(self.pilot.p - self.a.p, 0.1 * self.dp_open)

    def relief_flow(self) -> Any:
        """Flow b -> a through the relief path [m^3/s]."""
        y = band_step(self.control_pressure(), self.p_crack, self.dp_open)
        return orifice(self.fluid, self.A_leak + self.A_max * y, self.b.p, self.a.p)

    def check_flow(self) -> Any:
        """Flow a -> b through the check path [m^3/s]."""
        y = band_step(self.a.p - self.b.p, self.p_check, self.dp_check)
        return orifice(self.fluid, self.A_leak + self.A_check * y, self.a.p, self.b.p)

    def flow_equation(self) -> Eq:
        return Eq(self.flow(), self.check_flow() - self.relief_flow())

    def equations(self) -> Iterable[Eq]:
        return [*super().equations(), Eq(self.pilot.q, 0.0)]


class FlowControlValve(HydraulicTwoPort):
    """Pressure-compensated 2-way flow control valve: a compensator (normally open) in series with a
    metering orifice, static [R].

    The compensator spool balances the metering drop ``dp_m = p_m - p_b`` against its spring
    ``dp_comp`` and closes over the band ``dp_band``; the metering orifice is sized for ``Q_set`` at
    ``dp_comp``::

        y   = 1 - step(dp_m; dp_comp - dp_band/2, dp_band)
        q   = orifice(A_leak + A_comp*y, p_a -> p_m) = orifice(A_o, p_m -> p_b),
        A_o = Q_set/(gamma*sqrt(dp_comp))

    (``p_m``: the pressure between them, an algebraic variable). Once the compensator regulates
    (``p_a - p_b`` above the minimum drop ``dp_comp - dp_band/2 + (q/(gamma*(A_comp + A_leak)))^2``)
    the flow stays within ``Q_set*sqrt(1 -+ dp_band/(2*dp_comp))`` whatever the pressure drop
    (-2.1 %/+2.1 % with the defaults, minimum drop 6.5 bar at 10 l/min).
    Reverse flow passes through the open compensator and the orifice (no built-in check).

    Ports
    -----
    a, b : HydraulicPort
        Inlet and outlet; flow positive from a to b.

    Parameters
    ----------
    Q_set : float
        Controlled flow [m^3/s], > 0, default 1.667e-4 (10 l/min).
    dp_comp : float
        Compensator setting: the regulated metering drop [Pa], > 0, default 6e5 [R].
    dp_band : float
        Compensator band from full opening to closing [Pa], > 0, default 0.5e5; < 2*dp_comp.
    A_comp : float
        Full-open compensator area [m^2], > 0, default 2e-5.
    A_leak : float
        Leakage area of the closed compensator [m^2], > 0, default 1e-12.

    Other Parameters
    ----------------
    p_m : float
        Variable: pressure between compensator and metering orifice [Pa].
    """

    p_m = Variable(1e5, nominal=1e6, unit="Pa", description="pressure between compensator and metering orifice")
    Q_set = Parameter(10.0 / 60000.0, "m^3/s", positive=True, description="controlled flow")
    dp_comp = Parameter(6e5, "Pa", positive=True, description="compensator setting (metering drop)")
    dp_band = Parameter(0.5e5, "Pa", positive=True, description="compensator band")
    A_comp = Parameter(2e-5, "m^2", positive=True, description="full-open compensator area")
    A_leak = Parameter(1e-12, "m^2", positive=True, description="leakage area of the closed compensator")

    def constraints(self) -> list[Require]:
        return [Require(self.dp_band < 2.0 * self.dp_comp, "dp_band",
                        "band {dp_band!r} Pa is not below twice the setting dp_comp = {dp_comp!r} Pa")]

    def metering_area(self) -> Any:
        """Area of the metering orifice [m^2]."""
        return self.Q_set / (self.fluid.gamma() * self.dp_comp ** 0.5)

    def compensator_opening(self) -> Any:
        """Opening fraction of the compensator in [0, 1]."""
        return 1.0 - band_step(self.p_m - self.b.p, self.dp_comp - 0.5 * self.dp_band, self.dp_band)

    def flow_equation(self) -> Eq:
        return Eq(self.flow(), orifice(self.fluid, self.metering_area(), self.p_m, self.b.p))

    def equations(self) -> Iterable[Eq]:
        area = self.A_leak + self.A_comp * self.compensator_opening()
        return [*super().equations(), Eq(self.flow(), orifice(self.fluid, area, self.a.p, self.p_m))]


class ShuttleValve(Component):
    """Shuttle valve (OR element): the higher of the inlet pressures ``a`` and ``b`` reaches ``c``, static [R].

    The ball moves to the lower-pressure seat: ``s = step(p_a - p_b; -dp_switch/2, dp_switch)`` is 1
    with ``a`` connected (``b`` seated), 0 the other way round::

        q_a = orifice(A_leak + A_max*s, p_a -> p_c),   q_b = orifice(A_leak + A_max*(1 - s), p_b -> p_c)

    Ports
    -----
    a, b : HydraulicPort
        Inlets; flow positive into the valve.
    c : HydraulicPort
        Outlet; ``c.q = -(a.q + b.q)``.

    Parameters
    ----------
    A_max : float
        Full-open area of each inlet path [m^2], > 0, default 1e-5.
    A_leak : float
        Leakage area past the seated ball [m^2], > 0, default 1e-12.
    dp_switch : float
        Pressure difference over which the ball changes over [Pa], > 0, default 0.2e5.
    """

    uses_fluid = True
    a = HydraulicPort("inlet a")
    b = HydraulicPort("inlet b")
    c = HydraulicPort("outlet")
    A_max = Parameter(1e-5, "m^2", positive=True, description="full-open area of each inlet path")
    A_leak = Parameter(1e-12, "m^2", positive=True, description="leakage area past the seated ball")
    dp_switch = Parameter(0.2e5, "Pa", positive=True, description="change-over band of the ball")

    def position(self) -> Any:
        """Ball position: 1 with ``a`` connected to ``c``, 0 with ``b`` connected."""
        return band_step(self.a.p - self.b.p, -0.5 * self.dp_switch, self.dp_switch)

    def equations(self) -> Iterable[Eq]:
        s, fl = self.position(), self.fluid
        return [Eq(self.a.q, orifice(fl, self.A_leak + self.A_max * s, self.a.p, self.c.p)),
                Eq(self.b.q, orifice(fl, self.A_leak + self.A_max * (1.0 - s), self.b.p, self.c.p)),
                Eq(self.c.q, -(self.a.q + self.b.q))]
