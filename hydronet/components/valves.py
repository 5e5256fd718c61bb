"""Valves: spool body, three-way spool valve, direct-acting pressure control valve (reference section 4),
pressure regulator valve (reference section 7), check and relief valves.

The spool valves are single components built from the edge geometries of
:mod:`hydronet.components.edges` (one flow law per edge, reference 2.5), so that one component knows
both overlaps and the stroke and can refuse a valve that can never open.

Sign convention of the spool valves: the supply edge P -> A opens with +x (at ``x = u_PA``), the
tank edge A -> T with -x (at ``x = -u_AT``); between them both are covered (overlap). The
feedback pressure of ``SpoolBody`` and ``PressureControlValve`` pushes *with* the spring (towards
-x, closing P -> A: a reducing valve); that of ``RegulatorValve`` pushes *against* it (towards +x,
opening P -> A as the pressure rises).
"""
from __future__ import annotations

import math
from typing import Any, Iterable

from ..core import Component, Eq, Flange, HydraulicPort, Parameter, RealInput, Require, Variable, der
from . import edge_laws
from .base import HydraulicTwoPort
from .edges import GEOMETRIES, POSITIONS, Configurable, leakage_flag
from .mechanics_extra import StopParameters, contact_damping, contact_force, contact_stiffness, smooth_unit_step

__all__ = ["SpoolBody", "SpoolValve3Way", "PressureControlValve", "RegulatorValve", "CheckValve", "ReliefValve"]


# --------------------------------------------------------------------------------------------
# spool dynamics (shared by SpoolBody, PressureControlValve and RegulatorValve)


class SpoolSpring:
    """Mixin: spool mass with spring, preload, viscous damping and a feedback area.

    The class it is mixed into gives the stops, ``stop_force(x, v)`` (force along +x [N]).

    ``m*v' = F_applied + feedback_sign*A_F*dp_F - F0 - c*x - d*v + F_stop(x, v)``, ``x' = v``: the
    spring (preload ``F0`` at ``x = 0``) pushes towards -x, the feedback pressure ``dp_F`` on ``A_F``
    with it (``feedback_sign = -1``) or against it (``+1``).
    """

    #: -1: the feedback pressure pushes towards -x (with the spring); +1: towards +x
    feedback_sign = -1
    m = Parameter(0.01, "kg", positive=True, description="spool mass")
    d = Parameter(10.0, "N*s/m", bounds=(0.0, None), description="viscous damping")
    c = Parameter(5000.0, "N/m", bounds=(0.0, None), description="spring stiffness")
    F0 = Parameter(20.0, "N", description="spring preload at x = 0 (pushes towards -x)")
    A_F = Parameter(5e-5, "m^2", bounds=(0.0, None), description="feedback area (pressure pushes towards -x)")

    def stop_mass(self) -> Any:
        return self.m

    def feedback_force(self, dp_feedback: Any) -> Any:
        """Force of the feedback pressure on the spool along +x [N]."""
        return self.feedback_sign * self.A_F * dp_feedback

    def spool_equations(self, x: Any, v: Any, f_applied: Any, dp_feedback: Any) -> list[Eq]:
        force = (f_applied + self.feedback_force(dp_feedback) - self.F0 - self.c * x - self.d * v
                 + self.stop_force(x, v))
        return [Eq(der(x), v), Eq(self.m * der(v), force)]


class SpoolDynamics(SpoolSpring, StopParameters):
    """Mixin: :class:`SpoolSpring` with two smooth end stops at ``x_min`` and ``x_max``; the feedback
    pressure pushes towards -x (with the spring)."""


class SpoolBody(SpoolDynamics, Component):
    """Valve spool: mass, spring with preload, viscous damping, smooth end stops, feedback pressure.

    ``m*v' = flange.f - A_F*(feedback.p - p_back) - F0 - c*x - d*v + F_stop(x, v)``, ``x' = v``,
    ``x = flange.s``; the feedback chamber takes ``feedback.q = -A_F*v`` (it grows as the spool moves
    towards -x). The spring chamber behind the spool is at the constant ``p_back`` [R].

    Ports
    -----
    flange : Flange
        The spool; drives the edges (their flanges) and takes external forces (a solenoid ``Force``).
    feedback : HydraulicPort
        Feedback chamber on area ``A_F``; connect it to the controlled pressure (a volume or source).

    Parameters
    ----------
    m : float
        Spool mass [kg], > 0, default 0.01.
    d : float
        Viscous damping [N s/m], >= 0, default 10.
    c : float
        Spring stiffness [N/m], >= 0, default 5000.
    F0 : float
        Spring preload at x = 0 [N] (towards -x), default 20.
    A_F : float
        Feedback area [m^2], >= 0, default 5e-5.
    p_back : float
        Pressure behind the spool (spring chamber) [Pa], default 1e5.
    x_min, x_max : float
        End stops [m], defaults -1e-3, 1e-3.
    f_stop, zeta_stop, eps_stop : float
        Contact frequency [Hz] (2000), damping ratio (0.7), smoothing width [m] (1e-6) of the stops.

    Other Parameters
    ----------------
    v : float
        Variable: spool velocity [m/s] (a state, with ``flange.s``).
    """

    prefer_states = ("flange.s", "v")
    flange = Flange("spool")
    feedback = HydraulicPort("feedback chamber")
    p_back = Parameter(1e5, "Pa", description="pressure in the spring chamber")
    v = Variable(0.0, nominal=0.1, unit="m/s", description="spool velocity")

    def constraints(self) -> list[Require]:
        return self.stop_constraints()

    def equations(self) -> Iterable[Eq]:
        x = self.flange.s
        return [*self.spool_equations(x, self.v, self.flange.f, self.feedback.p - self.p_back),
                Eq(self.feedback.q, -self.A_F * self.v)]


# --------------------------------------------------------------------------------------------
# three-way spool valve and the pressure control valve


class SpoolValve3Way(Configurable, Component):
    """Three-way spool valve P-A-T from two control edges of one geometry (reference 2.2-2.5, section 4).

    ``q_PA = edge(x, p_P, p_A; u_PA, +1)`` opens for ``x > u_PA``; ``q_AT = edge(x, p_A, p_T; u_AT, -1)``
    opens for ``x < -u_AT``; each edge is the thesis law of the chosen geometry at its opening
    coordinate, with flow reversal (regularized over ``dp_t``) and, by default, leakage. Port flows:
    ``P.q = q_PA``, ``A.q = q_AT - q_PA``, ``T.q = -q_AT``. No flow forces (as in the thesis). For
    edges of different geometries, connect two edge components instead.

    Ports
    -----
    P, A, T : HydraulicPort
        Supply, consumer, tank.
    flange : Flange
        With ``position="flange"`` (default): the spool, position = displacement x [m]; no force.
    x : RealInput
        With ``position="signal"``: spool displacement [m].

    Parameters
    ----------
    u_PA, u_AT : float
        Overlaps of the supply and tank edges [m], >= 0, default 5e-4 each (Table 2.1).
    D, a4, b4, n_N, r : float
        Geometry of the chosen notch type, as for :class:`RectangularEdge`, :class:`TriangularEdge`,
        :class:`CircularEdge` (Table 2.1 defaults).
    dr, ecc, dp_t : float
        Radial clearance [m] (15e-6), eccentricity [m] (0), transition pressure [Pa] (1e3).

    Other Parameters
    ----------------
    geometry : {"rectangular", "triangular", "circular"}
        Constructor option, default "rectangular".
    position : {"flange", "signal"}
        Constructor option, default "flange".
    leakage : bool
        Constructor option, default True (thesis leakage model on both edges).
    q_PA, q_AT : float
        Variables: flows P -> A and A -> T [m^3/s].
    """

    options = {"geometry": GEOMETRIES, "position": POSITIONS}
    defaults = {"geometry": "rectangular", "position": "flange"}
    uses_fluid = True
    P = HydraulicPort("supply")
    A = HydraulicPort("consumer")
    T = HydraulicPort("tank")
    u_PA = Parameter(5e-4, "m", bounds=(0.0, None), description="overlap of the supply edge P -> A")
    u_AT = Parameter(5e-4, "m", bounds=(0.0, None), description="overlap of the tank edge A -> T")
    q_PA = Variable(0.0, nominal=1e-4, unit="m^3/s", description="flow P -> A")
    q_AT = Variable(0.0, nominal=1e-4, unit="m^3/s", description="flow A -> T")

    def __init__(self, *, leakage: bool = True, **kwargs: Any) -> None:
        self.leakage = leakage_flag(type(self).__name__, leakage)
        super().__init__(**kwargs)

    def chamber_flows(self) -> tuple[Any, Any, Any]:
        """Extra flows into the valve at P, A and T from spool chambers (none here)."""
        return 0.0, 0.0, 0.0

    def constraints(self) -> list[Require]:
        return self.geometry_constraints()

    def equations(self) -> Iterable[Eq]:
        x = self.spool_position()
        P, A, T = self.P, self.A, self.T
        qp, qa, qt = self.chamber_flows()
        return [Eq(self.q_PA, self.edge_flow(x, P.p, A.p, self.u_PA, 1)),
                Eq(self.q_AT, self.edge_flow(x, A.p, T.p, self.u_AT, -1)),
                Eq(P.q, self.q_PA + qp),
                Eq(A.q, self.q_AT - self.q_PA + qa),
                Eq(T.q, -self.q_AT + qt),
                *self.position_equations()]


class SolenoidSignal:
    """Solenoid force from a signal input ``F_M`` [N]."""

    solenoid = "signal"
    F_M = RealInput("solenoid force [N]", unit="N", nominal=10.0)

    def solenoid_force(self) -> Any:
        return self.F_M.value


class SolenoidParameter:
    """Constant solenoid force, parameter ``F_M`` [N]."""

    solenoid = "parameter"
    F_M = Parameter(0.0, "N", description="solenoid force (towards +x, opens P -> A)")

    def solenoid_force(self) -> Any:
        return self.F_M


class PressureControlValve(SpoolDynamics, SpoolValve3Way):
    """Direct-acting pressure control valve (reducing valve), reference section 4 [R].

    A three-way spool valve (see :class:`SpoolValve3Way`) whose spool carries the spring, the
    solenoid and the feedback of the controlled pressure ``p_A`` on area ``A_F``:

        m*x'' + d*x' + c*x = F_M - A_F*(p_A - p_T) - F0 + F_stop(x, x')

    The solenoid force ``F_M`` opens the supply edge (+x); the controlled pressure and the spring
    preload push the spool back towards the tank edge, so that in equilibrium
    ``p_A - p_T ~ (F_M - F0 - c*x)/A_F``. With ``F_M = 0`` the spool rests on ``x_min`` with A
    connected to T. This is the reference's ``m*x_r'' + d*x_r' + c*x_r = A_F*p - F_M + F0`` with
    ``x_r = -x`` (supply opening with -x_r). The feedback chamber (on A) and the spring chamber (on T,
    same area) make the spool a displacement: ``A.q`` gets ``-A_F*x'``, ``T.q`` gets ``+A_F*x'``, the
    ``-A_F*x'`` term of the reference's pressure equation. The consumer volume and the load are
    separate components at ``A``.

    Ports
    -----
    P, A, T : HydraulicPort
        Supply, controlled pressure (consumer), tank.
    F_M : RealInput
        With ``solenoid="signal"`` (default): solenoid force [N].

    Parameters
    ----------
    F_M : float
        With ``solenoid="parameter"``: constant solenoid force [N], default 0.
    m, d, c, F0, A_F : float
        Spool mass [kg] (0.01), damping [N s/m] (10), spring stiffness [N/m] (5000), preload [N] (20),
        feedback area [m^2] (5e-5).
    x_min, x_max : float
        End stops [m], defaults -1e-3, 1e-3; the supply edge must open before ``x_max``
        (``u_PA < x_max``), the tank edge before ``x_min`` (``u_AT < -x_min``).
    f_stop, zeta_stop, eps_stop : float
        Stop contact frequency [Hz] (2000), damping ratio (0.7), smoothing width [m] (1e-6).
    u_PA, u_AT, D, a4, b4, n_N, r, dr, ecc, dp_t : float
        Edges, as for :class:`SpoolValve3Way`.

    Other Parameters
    ----------------
    geometry : {"rectangular", "triangular", "circular"}
        Constructor option, default "triangular" (the reference finds the rectangular edge unstable
        for nearly all pressure differences).
    solenoid : {"signal", "parameter"}
        Constructor option, default "signal".
    leakage : bool
        Constructor option, default True.
    x, v : float
        Variables (states): spool position [m] and velocity [m/s].
    q_PA, q_AT : float
        Variables: edge flows [m^3/s].
    """

    options = {"geometry": GEOMETRIES, "solenoid": {"signal": SolenoidSignal, "parameter": SolenoidParameter}}
    defaults = {"geometry": "triangular", "solenoid": "signal"}
    prefer_states = ("x", "v")
    x = Variable(0.0, nominal=1e-3, unit="m", description="spool position")
    v = Variable(0.0, nominal=0.1, unit="m/s", description="spool velocity")

    def spool_position(self) -> Any:
        return self.x

    def position_equations(self) -> list[Eq]:
        return self.spool_equations(self.x, self.v, self.solenoid_force(), self.A.p - self.T.p)

    def chamber_flows(self) -> tuple[Any, Any, Any]:
        return 0.0, -self.A_F * self.v, self.A_F * self.v

    def constraints(self) -> list[Require]:
        return [*super().constraints(), *self.stop_constraints(),
                Require(self.u_PA < self.x_max, "u_PA", "overlap {u_PA!r} m is not less than the stroke "
                        "x_max = {x_max!r} m: the supply edge can never open"),
                Require(self.u_AT < -self.x_min, "u_AT", "overlap {u_AT!r} m is not less than the stroke "
                        "-x_min = {-x_min!r} m: the tank edge can never open", show={"-x_min": -self.x_min})]


class RegulatorValve(SpoolSpring, SpoolValve3Way):
    """Pressure regulator valve: the measured pressure opens the supply edge against the spring
    (reference section 7 [R], the vane pump's passive regulator).

    A three-way spool valve (see :class:`SpoolValve3Way`) whose spool measures the supply pressure
    ``P.p`` on the area ``A_F`` against a preloaded spring (spring chamber vented to ``T``)::

        m*x'' + d*x' + c*x + F0 = A_F*(P.p - T.p) + F_stop(x, x')                    (7.1)

    It rests on the stop ``x = 0`` (preload ``F0``) below the cracking pressure ``F0/A_F`` and is
    stopped again at ``x = l_R + h_max``. Its land, centred at ``x = l_R`` (the regulator channel
    length), connects ``A`` to the supply ``P`` (edge P -> A, open for ``x - l_R > u_PA``) or to
    tank ``T`` (edge A -> T, open for ``x - l_R < -u_AT``), with the flow laws of the chosen edge
    geometry (reference 2.2-2.5) and, by default, the thesis leakage. In equilibrium on the land
    ``P.p - T.p = (F0 + c*x)/A_F``: the valve regulates ``P`` near ``(F0 + c*l_R)/A_F`` by
    feeding (or draining) an actuator chamber at ``A`` that reduces the supply (the vane pump's
    stroke piston). Unlike :class:`PressureControlValve` (the controlled pressure ``A`` pushes
    *with* the spring and closes its supply edge), a rising pressure opens P -> A.
    Port flows: ``P.q = q_PA + A_F*x'`` (the measuring chamber fills from the supply),
    ``A.q = q_AT - q_PA``, ``T.q = -q_AT - A_F*x'`` (the spring chamber empties to tank).

    Ports
    -----
    P, A, T : HydraulicPort
        Supply (measured pressure), actuator chamber (controlled consumer), tank.

    Parameters
    ----------
    m : float
        Spool mass [kg], > 0, default 0.015 (Table 6.2 [F]).
    d : float
        Viscous damping [N s/m], >= 0, default 20 (Table 6.2 [F]).
    c : float
        Spring stiffness [N/m], >= 0, default 16000 (Table 6.2 [F]).
    F0 : float
        Spring preload at the rest stop ``x = 0`` [N], default 29 (Table 6.2 [F]).
    A_F : float
        Measuring area [m^2], >= 0, default 5e-5 (Table 6.2 [F]); the pressure pushes towards +x.
    l_R : float
        Spool travel from the rest stop to the centre of the land [m], > 0, default 0.0082
        (Table 6.2 "regulator channel length" [F], read as this travel [R]).
    h_max : float
        Travel beyond the land centre to the upper stop [m], > u_PA, default 3e-3 [R]; it must leave
        the notches room to open fully, or the valve saturates on its stop.
    u_PA, u_AT : float
        Overlaps of the edges P -> A and A -> T [m], >= 0, default 2.4e-4 (Table 6.2 range [F]);
        ``u_AT < l_R``.
    f_stop, zeta_stop, eps_stop : float
        Contact frequency [Hz] (2000), damping ratio (0.7) and smoothing width [m] (1e-6, at most a
        tenth of ``l_R``) of the stops (penalty contact of :mod:`hydronet.components.mechanics_extra`).
    D, a4, b4, n_N, r, dr, ecc, dp_t : float
        Edge geometry as for :class:`SpoolValve3Way` (Table 2.1 defaults [T]); the bore defaults
        to ``D = sqrt(4*A_F/pi)`` = 7.98 mm [R].

    Other Parameters
    ----------------
    geometry : {"rectangular", "triangular", "circular"}
        Constructor option, default "triangular" [R] (the thesis finds the rectangular edge the
        least stable, reference section 4).
    leakage : bool
        Constructor option, default True.
    x, v : float
        Variables (states): spool position [m] and velocity [m/s].
    q_PA, q_AT : float
        Variables: edge flows [m^3/s].
    """

    options = {"geometry": GEOMETRIES}
    defaults = {"geometry": "triangular"}
    prefer_states = ("x", "v")
    feedback_sign = 1
    m = Parameter(0.015, "kg", positive=True, description="spool mass")
    d = Parameter(20.0, "N*s/m", bounds=(0.0, None), description="viscous damping")
    c = Parameter(16000.0, "N/m", bounds=(0.0, None), description="spring stiffness")
    F0 = Parameter(29.0, "N", description="spring preload at the rest stop x = 0 (pushes towards -x)")
    A_F = Parameter(5e-5, "m^2", bounds=(0.0, None), description="measuring area (pressure pushes towards +x)")
    l_R = Parameter(0.0082, "m", positive=True, description="travel from the rest stop to the land centre")
    h_max = Parameter(3e-3, "m", positive=True, description="travel beyond the land centre to the upper stop")
    u_PA = Parameter(2.4e-4, "m", bounds=(0.0, None), description="overlap of the edge P -> A")
    u_AT = Parameter(2.4e-4, "m", bounds=(0.0, None), description="overlap of the edge A -> T")
    D = Parameter(math.sqrt(4 * 5e-5 / math.pi), "m", positive=True, description="bore diameter")
    f_stop = Parameter(2000.0, "Hz", positive=True, description="contact frequency on the stops")
    zeta_stop = Parameter(0.7, "1", bounds=(0.0, None), description="damping ratio in contact")
    eps_stop = Parameter(1e-6, "m", positive=True, description="contact smoothing width")
    x = Variable(0.0, nominal=1e-2, unit="m", description="spool position")
    v = Variable(0.0, nominal=0.1, unit="m/s", description="spool velocity")

    def spool_position(self) -> Any:
        """Coordinate of the land, ``x - l_R`` [m] (0: land centred on the channel)."""
        return self.x - self.l_R

    def stop_force(self, x: Any, v: Any) -> Any:
        """Force of the rest stop (``x = 0``) and the upper stop (``x = l_R + h_max``) along +x [N]."""
        m = self.stop_mass()
        k = contact_stiffness(m, self.f_stop)
        dc = contact_damping(m, self.f_stop, self.zeta_stop)
        rest = contact_force(-x, -v, k, dc, self.eps_stop)
        upper = contact_force(x - self.l_R - self.h_max, v, k, dc, self.eps_stop)
        return rest - upper

    def position_equations(self) -> list[Eq]:
        return self.spool_equations(self.x, self.v, 0.0, self.P.p - self.T.p)

    def chamber_flows(self) -> tuple[Any, Any, Any]:
        return self.A_F * self.v, 0.0, -self.A_F * self.v

    def constraints(self) -> list[Require]:
        return [*super().constraints(),
                Require(self.u_PA < self.h_max, "h_max", "travel {h_max!r} m beyond the land centre does not "
                        "exceed the overlap u_PA = {u_PA!r} m: the edge P -> A can never open"),
                Require(self.u_AT < self.l_R, "u_AT", "overlap {u_AT!r} m is not less than l_R = {l_R!r} m: "
                        "the edge A -> T can never open"),
                Require(self.eps_stop <= 0.1 * self.l_R, "eps_stop",
                        "smoothing width {eps_stop!r} m is more than a tenth of l_R")]


# --------------------------------------------------------------------------------------------
# pressure-opened valves


_POPPET_MODEL = """

    Spring-loaded poppet in quasi-static force balance [R]: closed up to ``p_crack``, fully open
    ``dp_open`` above it. ``A = A_leak + A_max*step(dp)`` with the C1 step rising from 0 at
    ``dp = p_crack`` to 1 at ``dp = p_crack + dp_open`` (cubic ``t^2*(3 - 2t)``);
    ``q = gamma_F*A*reg_root(dp, dp_t(A))`` with the fluid's transition pressure of the area.
    A poppet of seat area ``A_s``, preload ``F_0``, stiffness ``k``, stroke ``h`` and seat diameter
    ``d_s`` has ``p_crack = F_0/A_s``, ``dp_open = k*h/A_s``, ``A_max = pi*d_s*h``."""


class _PressureOpenedValve(HydraulicTwoPort):
    __doc__ = "Valve opened by its pressure difference." + _POPPET_MODEL

    partial = True
    p_crack = Parameter(1e5, "Pa", bounds=(0.0, None), description="cracking pressure difference")
    dp_open = Parameter(1e5, "Pa", positive=True, description="pressure rise from cracking to full opening")
    A_max = Parameter(1e-5, "m^2", positive=True, description="flow area when fully open")
    A_leak = Parameter(1e-12, "m^2", positive=True, description="leakage area when closed")

    def opening(self) -> Any:
        """Opening fraction in [0, 1]."""
        half = 0.5 * self.dp_open
        return smooth_unit_step(self.dp() - self.p_crack - half, half)

    def area(self) -> Any:
        return self.A_leak + self.A_max * self.opening()

    def flow_equation(self) -> Eq:
        fl, area = self.fluid, self.area()
        return Eq(self.flow(), edge_laws.orifice_flow(area, self.a.p, self.b.p, gamma_F=fl.gamma(),
                                                      dp_t=fl.transition_pressure(area)))


_PRESSURE_VALVE_DOC = """

    Ports
    -----
    a, b : HydraulicPort
        Inlet and outlet; the valve opens with ``p_a - p_b``; reverse flow only through ``A_leak``.

    Parameters
    ----------
    p_crack : float
        Cracking pressure difference [Pa], >= 0, default {p_crack:g}.
    dp_open : float
        Pressure rise from cracking to full opening [Pa], > 0, default {dp_open:g}.
    A_max : float
        Fully open flow area [m^2], > 0, default {A_max:g}.
    A_leak : float
        Leakage area when closed [m^2], > 0, default 1e-12.
"""


class CheckValve(_PressureOpenedValve):
    __doc__ = ("Spring-loaded check valve: lets flow pass from a to b above a small cracking pressure [R]."
               + _POPPET_MODEL
               + _PRESSURE_VALVE_DOC.format(p_crack=0.3e5, dp_open=0.5e5, A_max=1e-5))
    p_crack = Parameter(0.3e5, "Pa", bounds=(0.0, None), description="cracking pressure difference")
    dp_open = Parameter(0.5e5, "Pa", positive=True, description="pressure rise from cracking to full opening")


class ReliefValve(_PressureOpenedValve):
    __doc__ = ("Spring-loaded pressure relief valve: limits ``p_a - p_b`` to about ``p_crack`` [R]."
               + _POPPET_MODEL
               + _PRESSURE_VALVE_DOC.format(p_crack=100e5, dp_open=10e5, A_max=1e-5))
    p_crack = Parameter(100e5, "Pa", bounds=(0.0, None), description="cracking pressure difference")
    dp_open = Parameter(10e5, "Pa", positive=True, description="pressure rise from cracking to full opening")
