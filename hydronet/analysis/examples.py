"""Reference circuits with known analytic behaviour, for the analyses' tests, docs and benchmarks.

Each ``*_circuit()`` function returns a new :class:`hydronet.Circuit` (so it can also be sent to a
worker process as a factory). The few components the library does not have (yet) are defined here
as ordinary user components on top of the public ``Component`` API:

* :class:`FeedbackPiston` -- a pressure acting on a spool face: force ``-A_F*p`` on the flange,
  displacement flow ``A_F*ds/dt`` into the hydraulic node;
* :class:`FlowGainEdge` -- an idealized linear valve edge ``q = q0 + K_x*s`` (flow gain K_x);
* :class:`SpoolEdge` -- a control edge: orifice whose area opens with the spool position
  (rectangular notch ``A = b*max(s - s0, 0)`` smoothed, plus a leakage area);
* :class:`FluidInertance` -- the inertance of a fluid column, ``L*dq/dt = p_a - p_b`` (thesis
  section 1, "usually neglected");
* :class:`CubicConductance` -- a "negative resistance" ``q = -g1*dp + g3*dp^3`` (van der Pol).
"""
from __future__ import annotations

import math
from typing import Iterable

from ..circuit import Circuit
from ..components import (ConstantForce, Damper, Fixed, Fluid, FlowSource, Force, LaminarResistance, Mass,
                          Orifice, PressureSource, Sine, Spring, Tank, Volume)
from ..core import Component, Eq, Flange, HydraulicPort, Parameter, Variable, der, positive_part, reg_root

__all__ = ["FeedbackPiston", "FlowGainEdge", "SpoolEdge", "FluidInertance", "CubicConductance",
           "mass_spring_damper_circuit", "leaky_volume_circuit", "fold_circuit", "feedback_loop_circuit",
           "feedback_loop_characteristic", "feedback_loop_critical_damping",
           "pressure_valve_circuit", "van_der_pol_circuit", "VDP_PERIOD_MU1", "VDP_AMPLITUDE_MU1", "orifice_chain"]

#: Period of the van der Pol oscillator x'' - mu (1 - x^2) x' + x = 0 for mu = 1, in units of 1/omega0.
VDP_PERIOD_MU1 = 6.663286859
#: Its amplitude (maximum of x on the limit cycle) for mu = 1.
VDP_AMPLITUDE_MU1 = 2.008619860


class FeedbackPiston(Component):
    """Pressure feedback face of a spool: force ``-A_F*p`` on the flange, flow ``A_F*ds/dt`` out.

    A positive displacement ``s`` of the flange pushes fluid out of the port (into the node).

    Parameters
    ----------
    A_F : float
        Feedback area [m^2], > 0, default 5e-5.
    """

    port = HydraulicPort("chamber")
    flange = Flange("spool")
    A_F = Parameter(5e-5, "m^2", positive=True, description="feedback area")

    def equations(self) -> Iterable[Eq]:
        # the force on what hangs at the flange is -flange.f (flow-sum convention)
        return [Eq(self.flange.f, self.A_F * self.port.p),
                Eq(self.port.q, -self.A_F * der(self.flange.s))]


class FlowGainEdge(Component):
    """Linearized valve edge delivering ``q0 + K_x*s`` [m^3/s] into its port; no spool force.

    Parameters
    ----------
    K_x : float
        Flow gain [m^3/(s m)], default 0.1.
    q0 : float
        Flow at ``s = 0`` [m^3/s], default 1e-5.
    """

    port = HydraulicPort("outlet")
    flange = Flange("spool")
    K_x = Parameter(0.1, "m^3/(s*m)", description="flow gain")
    q0 = Parameter(1e-5, "m^3/s", description="flow at zero opening")

    def equations(self) -> Iterable[Eq]:
        return [Eq(-self.port.q, self.q0 + self.K_x * self.flange.s), Eq(self.flange.f, 0.0)]


class SpoolEdge(Component):
    """Control edge a -> b opened by the spool: ``q = gamma_F*A(s)*reg_root(dp, dp_t)``.

    ``A(s) = b_edge*positive_part(s - s0, eps) + A_leak`` (rectangular notch of width ``b_edge``,
    thesis section 2.2 ideal law, rounded over ``eps``, plus a constant leakage area).

    Parameters
    ----------
    b_edge : float
        Edge width [m], default pi*0.01 (full circumference of a 10 mm spool).
    s0 : float
        Spool position where the edge opens [m], default 0.
    eps : float
        Rounding width of the opening [m], > 0, default 1e-6.
    A_leak : float
        Leakage area [m^2], > 0, default 1e-9.
    """

    uses_fluid = True
    a = HydraulicPort("inlet")
    b = HydraulicPort("outlet")
    flange = Flange("spool")
    b_edge = Parameter(math.pi * 0.01, "m", positive=True, description="edge width")
    s0 = Parameter(0.0, "m", description="opening position")
    eps = Parameter(1e-6, "m", positive=True, description="rounding of the opening")
    A_leak = Parameter(1e-9, "m^2", positive=True, description="leakage area")

    def equations(self) -> Iterable[Eq]:
        fl = self.fluid
        area = self.b_edge * positive_part(self.flange.s - self.s0, self.eps) + self.A_leak
        dp = self.a.p - self.b.p
        return [Eq(self.a.q, fl.gamma() * area * reg_root(dp, fl.transition_pressure(self.A_leak + 1e-8))),
                Eq(self.a.q + self.b.q, 0.0), Eq(self.flange.f, 0.0)]


class FluidInertance(Component):
    """Fluid column a -> b with inertance ``L = rho*l/A``: ``L*dq/dt = p_a - p_b``.

    Parameters
    ----------
    L : float
        Inertance [kg/m^4] (= Pa s^2/m^3), > 0, default 1e9.
    """

    a = HydraulicPort("inlet")
    b = HydraulicPort("outlet")
    L = Parameter(1e9, "kg/m^4", positive=True, description="inertance")
    q = Variable(0.0, nominal=1e-6, unit="m^3/s", description="flow a -> b")

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.L * der(self.q), self.a.p - self.b.p), Eq(self.a.q, self.q), Eq(self.a.q + self.b.q, 0.0)]


class CubicConductance(Component):
    """Active element with a cubic characteristic ``q = -g1*dp + g3*dp^3`` (a -> b).

    For small ``dp`` it feeds energy in (negative conductance), for large ``dp`` it dissipates: the
    hydraulic analogue of the van der Pol oscillator's nonlinear resistor.

    Parameters
    ----------
    g1 : float
        Negative small-signal conductance [m^3/(s Pa)], default 1e-12.
    g3 : float
        Cubic coefficient [m^3/(s Pa^3)], >= 0, default 1e-23.
    """

    a = HydraulicPort("inlet")
    b = HydraulicPort("outlet")
    g1 = Parameter(1e-12, "m^3/(s*Pa)", description="negative conductance")
    g3 = Parameter(1e-23, "m^3/(s*Pa^3)", bounds=(0.0, None), description="cubic coefficient")

    def equations(self) -> Iterable[Eq]:
        dp = self.a.p - self.b.p
        return [Eq(self.a.q, -self.g1 * dp + self.g3 * dp ** 3), Eq(self.a.q + self.b.q, 0.0)]


# --------------------------------------------------------------------------------------------
# circuits


def mass_spring_damper_circuit(m: float = 1.0, c: float = 1e4, d: float = 20.0, *, sine: bool = False) -> Circuit:
    """Mass on a spring and a damper to ground, pushed by a force.

    Eigenvalues ``(-d +- sqrt(d^2 - 4 m c))/(2 m)``. The force is the external input ``force.u``;
    with ``sine=True`` it comes from a ``Sine`` block ``sine`` (amplitude 0 by default) instead.
    """
    ckt = Circuit("mass_spring_damper")
    fix = ckt.add("fix", Fixed())
    spring = ckt.add("spring", Spring(c=c))
    damper = ckt.add("damper", Damper(d=d))
    mass = ckt.add("mass", Mass(m=m))
    force = ckt.add("force", Force())
    ckt.connect(fix.flange, spring.a, damper.a)
    ckt.connect(spring.b, damper.b, mass.a)
    ckt.connect(mass.b, force.flange)
    if sine:
        src = ckt.add("sine", Sine(amplitude=0.0, f=10.0))
        ckt.connect(src.y, force.u)
    return ckt


def leaky_volume_circuit(V: float = 1e-4, G: float = 1e-11, p_tank: float = 1e5, *, sine: bool = False,
                         q0: float = 1e-4) -> Circuit:
    """Volume fed by a controlled flow source (input ``src.u``), laminar leak ``G`` to a tank.

    One state ``vol.port.p``; eigenvalue ``-G*E(p)/V`` with ``E(p) = E0 + Kp*p`` at the operating
    pressure (the hydraulic RC circuit). With ``sine=True`` the source follows a ``Sine`` block
    ``sine`` (offset ``q0``, amplitude 0 by default).
    """
    from ..components import ControlledFlowSource
    ckt = Circuit("leaky_volume")
    src = ckt.add("src", ControlledFlowSource())
    vol = ckt.add("vol", Volume(V=V))
    leak = ckt.add("leak", LaminarResistance(G=G))
    tank = ckt.add("tank", Tank(p=p_tank))
    ckt.connect(src.port, vol.port, leak.a)
    ckt.connect(leak.b, tank.port)
    if sine:
        sig = ckt.add("sine", Sine(amplitude=0.0, f=1.0, offset=q0))
        ckt.connect(sig.y, src.u)
    return ckt


def fold_circuit(g1: float = 1e-11, p_ref: float = 1e5, V: float = 1e-4, p_tank: float = 1e5) -> Circuit:
    """Flow source ``src.q`` into a volume drained by a cubic conductance to a tank: the steady
    pressure is S-shaped in the flow, with folds at ``dp = -+p_ref``, ``q = +-(2/3)*g1*p_ref``
    (``Kp = 0``). On a branch, the eigenvalue is ``-(dq/dp)*E0/V`` with ``dq/dp = -g1 + 3*g3*dp^2``.
    """
    # an abstract S-curve whose lower branch lies below vacuum: no gas release, so the modulus is E0 there
    ckt = Circuit("fold", fluid=Fluid(Kp=0.0, air_release=0.0))
    src = ckt.add("src", FlowSource(q=0.0))
    vol = ckt.add("vol", Volume(V=V, p0=p_tank))
    drain = ckt.add("drain", CubicConductance(g1=g1, g3=g1 / (3 * p_ref ** 2)))
    tank = ckt.add("tank", Tank(p=p_tank))
    ckt.connect(src.port, vol.port, drain.a)
    ckt.connect(drain.b, tank.port)
    return ckt


def feedback_loop_circuit(m: float = 0.015, c: float = 16000.0, d: float = 20.0, A_F: float = 5e-5,
                          V: float = 1e-5, K_x: float = 0.1, G: float = 1e-11) -> Circuit:
    """Linear pressure-feedback loop: spool (m, c, d) with a flow-gain edge into a volume whose
    pressure pushes the spool back through a feedback area; laminar load ``G`` to a tank.

    The fluid has ``Kp = 0`` (constant bulk modulus ``E0``), so the model is linear and its
    characteristic polynomial is :func:`feedback_loop_characteristic`.
    """
    ckt = Circuit("feedback_loop", fluid=Fluid(Kp=0.0, air_release=0.0))  # linear: constant E0, no gas release
    fix = ckt.add("fix", Fixed())
    spring = ckt.add("spring", Spring(c=c))
    damper = ckt.add("damper", Damper(d=d))
    spool = ckt.add("spool", Mass(m=m))
    piston = ckt.add("piston", FeedbackPiston(A_F=A_F))
    edge = ckt.add("edge", FlowGainEdge(K_x=K_x))
    vol = ckt.add("vol", Volume(V=V))
    load = ckt.add("load", LaminarResistance(G=G))
    tank = ckt.add("tank", Tank(p=0.0))
    ckt.connect(fix.flange, spring.a, damper.a)
    ckt.connect(spring.b, damper.b, spool.a)
    ckt.connect(spool.b, piston.flange, edge.flange)
    ckt.connect(edge.port, piston.port, vol.port, load.a)
    ckt.connect(load.b, tank.port)
    return ckt


def feedback_loop_characteristic(m: float, c: float, d: float, A_F: float, V: float, K_x: float, G: float,
                                 E: float = 1.65e9) -> list[float]:
    """Coefficients (highest power first) of the feedback loop's characteristic polynomial.

    ``(m s^2 + d s + c)(C s + G) + A_F (K_x + A_F s) = 0`` with ``C = V/E``.
    """
    C = V / E
    return [m * C, m * G + d * C, d * G + c * C + A_F ** 2, c * G + A_F * K_x]


def feedback_loop_critical_damping(m: float, c: float, A_F: float, V: float, K_x: float, G: float,
                                   E: float = 1.65e9) -> float:
    """Damping [N s/m] at which the feedback loop loses stability (Hurwitz ``a2*a1 = a3*a0``).

    ``(m G + d C)(d G + c C + A_F^2) = m C (c G + A_F K_x)`` solved for ``d >= 0`` (NaN when the
    loop is stable for every ``d >= 0``). With ``G = 0`` this is the thesis' criterion
    ``d (c + E A_F^2/V) = m A_F E K_x / V``.
    """
    C = V / E
    k = c * C + A_F ** 2
    qa, qb, qc = C * G, C * k + m * G * G, m * G * k - m * C * (c * G + A_F * K_x)
    if qa == 0:
        d = -qc / qb
    else:
        d = (-qb + math.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
    return d if d >= 0 else float("nan")


def pressure_valve_circuit(m: float = 0.015, c: float = 16000.0, d: float = 2.0, A_F: float = 5e-5,
                           F: float = 100.0, V: float = 1e-5, p_supply: float = 50e5,
                           A_load: float = 1e-6, b_edge: float = 2e-3) -> Circuit:
    """Direct-operated pressure reducing valve (a stiff, nonlinear 3-state circuit).

    A spool (mass ``m``, spring ``c`` to ground, damper ``d``) is pushed open by a constant force
    ``F`` (preload or solenoid) and closed by the controlled pressure on the feedback area
    ``A_F``. Its edge ``edge`` meters flow from the supply into the consumer volume ``vol``, which
    drains through the load orifice ``load`` to the tank. Equilibrium pressure ~ ``F/A_F``.
    The edge width ``b_edge`` [m] sets the flow gain (2 mm: a notch; pi*D: a full edge).
    """
    ckt = Circuit("pressure_valve")
    fix = ckt.add("fix", Fixed())
    spring = ckt.add("spring", Spring(c=c))
    damper = ckt.add("damper", Damper(d=d))
    spool = ckt.add("spool", Mass(m=m))
    preload = ckt.add("preload", ConstantForce(F=F))
    piston = ckt.add("piston", FeedbackPiston(A_F=A_F))
    supply = ckt.add("supply", PressureSource(p=p_supply))
    edge = ckt.add("edge", SpoolEdge(b_edge=b_edge))
    vol = ckt.add("vol", Volume(V=V, p0=F / A_F))
    load = ckt.add("load", Orifice(A=A_load))
    tank = ckt.add("tank", Tank())
    ckt.connect(fix.flange, spring.a, damper.a)
    ckt.connect(spring.b, damper.b, spool.a)
    ckt.connect(spool.b, piston.flange, edge.flange, preload.flange)
    ckt.connect(supply.port, edge.a)
    ckt.connect(edge.b, piston.port, vol.port, load.a)
    ckt.connect(load.b, tank.port)
    return ckt


def van_der_pol_circuit(f0: float = 10.0, mu: float = 1.0, p_ref: float = 1e5, V: float = 1e-4,
                        p_tank: float = 50e5) -> Circuit:
    """Hydraulic van der Pol oscillator: a volume, a fluid inertance to a tank, and a cubic
    negative conductance to the same tank.

    With ``C = V/E0`` (``Kp = 0``), ``L = 1/((2 pi f0)^2 C)``, ``g1 = mu*sqrt(C/L)`` and
    ``g3 = g1/(3 p_ref^2)`` the pressure deviation ``X = (p - p_tank)/p_ref`` obeys
    ``X'' - mu (1 - X^2) X' + X = 0`` in the time ``2 pi f0 t``: for ``mu = 1`` the limit cycle has
    the period ``VDP_PERIOD_MU1/(2 pi f0)`` and the amplitude ``VDP_AMPLITUDE_MU1*p_ref``.
    """
    fluid = Fluid(Kp=0.0, air_release=0.0)  # linear: constant E0, no gas release
    C = V / 1.65e9
    w0 = 2 * math.pi * f0
    L = 1.0 / (w0 * w0 * C)
    g1 = mu * math.sqrt(C / L)
    ckt = Circuit("van_der_pol", fluid=fluid)
    vol = ckt.add("vol", Volume(V=V, p0=p_tank + 0.1 * p_ref))
    line = ckt.add("line", FluidInertance(L=L))
    active = ckt.add("active", CubicConductance(g1=g1, g3=g1 / (3 * p_ref ** 2)))
    tank = ckt.add("tank", Tank(p=p_tank))
    ckt.connect(vol.port, line.a, active.a)
    ckt.connect(line.b, active.b, tank.port)
    return ckt


def orifice_chain(n: int, *, q: float = 1e-4, V: float = 1e-5, A: float = 4e-6) -> Circuit:
    """Flow source ``q`` [m^3/s] -> ``n`` volumes ``V`` [m^3] in a row, each drained through an
    orifice of area ``A`` [m^2] into the next, the last into a 1 bar tank: ``n`` states, the
    scaling and speed benchmark circuit (tridiagonal Jacobian)."""
    c = Circuit(f"chain{n}")
    prev = c.add("src", FlowSource(q=q)).port
    for i in range(n):
        v = c.add(f"v{i}", Volume(V=V))
        o = c.add(f"o{i}", Orifice(A=A))
        c.connect(prev, v.port, o.a)
        prev = o.b
    c.connect(prev, c.add("tank", Tank(p=1e5)).port)
    return c
