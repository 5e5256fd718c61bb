"""The translatory variable displacement vane pump, alone and with its passive regulator valve
(thesis chapters 5 and 6; reference sections 6 and 7).

Two registered circuits:

``vane_pump``
    The pump alone: the cam ring (with the actuator, one mass [F]) on its spring and damper between
    two end stops, the displacement ``V_g(e) = 4*b*R*e*z*sin(pi/z)`` of the eccentricity
    ``e = e_max - x_S``, delivery into the line volume drained by a load orifice. The only force
    that moves the ring is the pressure on its inner surface over the delivery arc, whose stroke
    component ``2*(p_1 - p_T)*b*R*cos(delta)*sin(alpha)`` (port plate rotated by ``alpha``) pushes
    towards smaller eccentricity: a directly pressure-compensated pump.
``vane_pump_system``
    The pump with the actuator chamber (area ``A_S1``, pressure ``p_S``) against the line pressure
    on ``A_S2`` and the passive regulator valve: a spool (``m_R, d_R, k_R, F_R0``) measuring the
    line pressure on ``A_R``; its land feeds the actuator chamber from the line (edge 1 -> S) or
    drains it to tank (edge S -> T). Six states ``(x_S, x_S', x_R, x_R', p_1, p_S)`` [F].

Coordinates and equations (reference section 7 [R]; pressures relative to the tank ``p_T`` in the
forces, the spring chambers being vented)::

    m_R*x_R'' + d_R*x_R' + k_R*x_R + F_R0 = A_R*(p_1 - p_T) + F_stop,R              (7.1)
    m_PS*x_S'' + d_PS*x_S' + k_S*x_S + F_S0 = A_S1*(p_S - p_T) - A_S2*(p_1 - p_T)
                                              + F_pump(p_1) + F_stop,S              (7.2)
    V_1/E(p_1)*p_1' = n*V_g(e(x_S)) - q_leak(p_1, eta) - q_load(p_1) - Q_1S - A_R*x_R'
                      [+ A_S2*x_S']                                                 (7.3)
    (V_S0 + A_S1*x_S)/E(p_S)*p_S' = Q_1S - Q_ST - A_S1*x_S'                         (7.4)

with ``e(x_S) = e_max - x_S`` (the spring holds the ring at full eccentricity ``x_S = 0``; the
chamber pressure strokes it back to ``e = 0`` at ``x_S = e_max``), ``F_pump = 2*(p_1 - p_T)*b*R*
cos(delta)*sin(alpha)`` (reference section 6), ``q_leak = C_leak*(p_1 - p_T)/eta`` and the
regulator edges at the land coordinate ``x_R - l_R``: ``Q_1S`` opens for ``x_R > l_R + u``,
``Q_ST`` for ``x_R < l_R - u`` (triangular notches of Table 2.1 with the thesis' leakage model,
reference 2.1/2.3 [R]). The regulator spool rests on its stop ``x_R = 0`` (held there by the
preload ``F_R0``) until the line pressure reaches the cracking pressure ``F_R0/A_R`` = 5.8 bar;
it regulates near ``p_1 - p_T = (F_R0 + k_R*l_R)/A_R``, the *system pressure*, set by the
regulator channel length ``l_R`` (Table 6.2 range 8.2 .. 11.4 mm: 32.0 .. 42.3 bar).

Two deviations from the reference's equations, both optional or small:

* ``-A_R*x_R'`` in (7.3): the regulator's measuring chamber fills from the line (and its spring
  chamber empties to tank), so that the valve conserves volume; at most ~1 % of the pump flow.
* ``[+A_S2*x_S']`` in (7.3): with ``line_displacement=True`` the line side of the actuator is a
  moving boundary of the line volume (``V_1 = V_10 - A_S2*x_S``), which it physically is when
  that side is connected to the line. The reference (and the default) leaves it out: the line
  pressure only pushes on ``A_S2``. The term feeds fluid into the line while the ring strokes
  towards zero displacement, a positive feedback that lowers the damping of the cam ring mode
  and lets large relaxation cycles coexist with the stable equilibrium (see the tests and
  ``examples/vane_pump_stability.py``).

Sources of the values are tagged as in ``docs``: Table 6.2 of the thesis [F]; reconstructed [R];
thesis text [T] (Table 2.1 clearance, the bulk modulus law).

Circuit-local components (documented here because the component library has no equivalent):

* :class:`StrokedVanePump` -- :class:`~hydronet.components.VariableDisplacementVanePump` with the
  ring coordinate reversed (``e = e0 - x_S``), so that ``x_S`` is the actuator stroke of the
  thesis; the library pump has ``e = e0 + s``.
* :class:`RegulatorValve` -- a pressure-measuring spool (pressure against the spring, a rest stop
  at ``x = 0`` and the land centred at ``x = l_R``); the library's ``SpoolBody`` and
  ``PressureControlValve`` have the feedback pressure acting *with* the spring and the land at
  ``x = 0``. The edge flows reuse the library's edge geometries (``edges.GEOMETRIES``).
* :class:`PressureForce` -- a pressure acting on a flange without displacing fluid (the
  reference's ``-A_S2*p_1`` term); the library's ``PistonVolume`` always carries its volume.
"""
from __future__ import annotations

import math
from typing import Any, Iterable

from ..circuit import Circuit
from ..components import (ConstantForce, Damper, EndStop, Fixed, Fluid, Mass, Orifice, PistonVolume, Spring, Step,
                          Tank, VariableDisplacementVanePump, VariableOrifice, Volume)
from ..components.edges import GEOMETRIES
from ..components.mechanics_extra import contact_damping, contact_force, contact_stiffness
from ..components.valves import SpoolValve3Way
from ..core import Component, Eq, Flange, HydraulicPort, Parameter, Variable, der
from ..errors import ParameterError
from ..util import suggest
from .registry import register

__all__ = ["vane_pump", "vane_pump_system", "StrokedVanePump", "RegulatorValve", "PressureForce", "VANE_PUMP_DEFAULTS",
           "VANE_PUMP_SYSTEM_DEFAULTS", "cracking_pressure", "system_pressure", "natural_frequency",
           "damping_ratio", "displacement", "ring_stroke_force", "regulated_start"]


# --------------------------------------------------------------------------------------------
# closed-form relations (used by the factories' documentation and by the tests)


def displacement(b: float, R: float, e: float, z: float) -> float:
    """Displacement per revolution [m^3] (reference section 6 [R]): ``4*b*R*e*z*sin(pi/z)``.

    Parameters
    ----------
    b, R, e : float
        Ring width, cam ring radius and eccentricity [m].
    z : float
        Number of vanes.
    """
    return 4.0 * b * R * e * z * math.sin(math.pi / z)


def ring_stroke_force(dp: float, b: float, R: float, delta: float, alpha: float) -> float:
    """Stroke component of the pressure force on the cam ring [N], towards smaller eccentricity
    (+x_S), reference section 6 [R]: ``2*dp*b*R*cos(delta)*sin(alpha)``.

    It is the stroke component of ``dp*b*R*[sin th2 - sin th1, cos th1 - cos th2]`` for the delivery
    arc ``th1 = delta + alpha .. th2 = pi - delta + alpha`` (angles from the stroke axis).

    Parameters
    ----------
    dp : float
        Delivery minus suction pressure [Pa].
    b, R : float
        Ring width and radius [m].
    delta : float
        Angle from the stroke axis to the ends of the delivery arc [rad].
    alpha : float
        Port plate rotation [rad].
    """
    return 2.0 * dp * b * R * math.cos(delta) * math.sin(alpha)


def cracking_pressure(F_R0: float, A_R: float) -> float:
    """Line pressure (above tank) at which the regulator spool leaves its rest stop [Pa]: ``F_R0/A_R``."""
    return F_R0 / A_R


def system_pressure(F_R0: float, k_R: float, l_R: float, A_R: float) -> float:
    """Line pressure (above tank) that centres the regulator land at ``x_R = l_R`` [Pa]:
    ``(F_R0 + k_R*l_R)/A_R`` (static balance of eq. 7.1)."""
    return (F_R0 + k_R * l_R) / A_R


def natural_frequency(m: float, k: float) -> float:
    """Undamped natural frequency ``sqrt(k/m)/(2*pi)`` [Hz] of a mass ``m`` [kg] on a spring ``k`` [N/m]."""
    return math.sqrt(k / m) / (2.0 * math.pi)


def damping_ratio(m: float, k: float, d: float) -> float:
    """Damping ratio ``d/(2*sqrt(k*m))`` [-] of a mass-spring-damper."""
    return d / (2.0 * math.sqrt(k * m))


def regulated_start(**overrides: float) -> dict[str, float]:
    """Start guesses near the regulated equilibrium of ``vane_pump_system`` (for ``steady_state``).

    The line at the system pressure ``p_T + (F_R0 + k_R*l_R)/A_R``, the chamber at the pressure
    that balances the ring (``A_S1*(p_S - p_T) ~ A_S2*(p_1 - p_T)``), the regulator land centred
    (``x_R = l_R``) and the ring at half stroke.

    Parameters
    ----------
    **overrides : float
        Keys of ``VANE_PUMP_SYSTEM_DEFAULTS`` that differ from the defaults (as passed to the factory).

    Returns
    -------
    dict of str to float
        ``{state path: value}`` for ``start=``.
    """
    v = _values("regulated_start", VANE_PUMP_SYSTEM_DEFAULTS, overrides)
    dp1 = system_pressure(v["F_R0"], v["k_R"], v["l_R"], v["A_R"])
    return {"line.port.p": v["p_T"] + dp1, "chamber.port.p": v["p_T"] + v["A_S2"] / v["A_S1"] * dp1,
            "regulator.x": v["l_R"], "ring.a.s": 0.5 * v["e_max"]}


# --------------------------------------------------------------------------------------------
# circuit-local components


class StrokedVanePump(VariableDisplacementVanePump):
    """Translatory vane pump whose flange position is the actuator stroke ``x_S`` (reference section 6 [R]).

    Circuit-local variant of :class:`~hydronet.components.VariableDisplacementVanePump`: the
    eccentricity *decreases* with the flange position, ``e = e0 - x_S`` (``e0``: the full
    eccentricity at ``x_S = 0``), so that the ring force on the flange is
    ``+2*(p_out - p_in)*b*R*cos(delta)*sin(alpha)`` along +x_S (towards smaller eccentricity for
    ``alpha > 0``). Delivered flow ``q = n*4*b*R*e*z*sin(pi/z) - C_leak*(p_out - p_in)/eta``.

    Ports
    -----
    inlet, outlet : HydraulicPort
        Suction and delivery.
    flange : Flange
        Cam ring (with the actuator); position ``x_S`` [m].

    Parameters
    ----------
    b, R, z, e0, delta, alpha, n, C_leak : float
        As for :class:`~hydronet.components.VariableDisplacementVanePump`; ``e0`` is the
        eccentricity at ``x_S = 0`` [m].
    """

    def eccentricity(self) -> Any:
        return self.e0 - self.flange.s

    def equations(self) -> Iterable[Eq]:
        # ring_force() is along +e, i.e. along -x_S; -flange.f is the force on the ring body
        return [*self.pump_equations(), Eq(-self.flange.f, -self.ring_force())]


class RegulatorValve(SpoolValve3Way):
    """Passive pressure regulator of the vane pump (reference section 7 [R]).

    A spool measures the line pressure ``P.p`` on the area ``A_R`` against a preloaded spring
    (spring chamber vented to ``T``)::

        m*x'' + d*x' + k*x + F0 = A_R*(P.p - T.p) + F_stop(x, x')                    (7.1)

    It rests on the stop ``x = 0`` (preload ``F0``) below the cracking pressure ``F0/A_R`` and is
    stopped again at ``x = l_R + h_max``. Its land, centred at ``x = l_R`` (the regulator channel
    length), connects the actuator chamber ``A`` to the line ``P`` (edge 1 -> S, open for
    ``x - l_R > u_PA``) or to tank ``T`` (edge S -> T, open for ``x - l_R < -u_AT``), with the flow
    laws of the chosen edge geometry (reference 2.2-2.5) and, by default, the thesis leakage.
    ``h_max`` must leave the notches room to open fully (``h_max - u_PA > b4``), or the regulator
    saturates on its upper stop while the pump still delivers into the line.
    Port flows: ``P.q = q_PA + A_R*x'`` (the measuring chamber fills from the line),
    ``A.q = q_AT - q_PA``, ``T.q = -q_AT - A_R*x'`` (the spring chamber empties to tank).

    Ports
    -----
    P, A, T : HydraulicPort
        Line (measured pressure and supply edge), actuator chamber, tank.

    Parameters
    ----------
    m : float
        Spool mass [kg], > 0, default 0.015 (Table 6.2 [F]).
    d : float
        Viscous damping [N s/m], >= 0, default 20 (Table 6.2 [F]).
    k : float
        Spring stiffness [N/m], > 0, default 16000 (Table 6.2 [F]).
    F0 : float
        Spring preload at the rest stop [N], default 29 (Table 6.2 [F]).
    A_R : float
        Measuring area [m^2], > 0, default 5e-5 (Table 6.2 [F]).
    l_R : float
        Spool travel from the rest stop to the centre of the land [m], > 0, default 0.0082
        (Table 6.2 "regulator channel length" [F], read as this travel [R]).
    u_PA, u_AT : float
        Overlaps of the edges 1 -> S and S -> T [m], >= 0, default 2.4e-4 (Table 6.2 range [F]).
    h_max : float
        Travel beyond the land centre to the upper stop [m], > u_PA, default 3e-3 [R].
    f_stop, zeta_stop, eps_stop : float
        Contact frequency [Hz] (2000), damping ratio (0.7) and smoothing width [m] (1e-6) of the
        stops (penalty contact of :mod:`hydronet.components.mechanics_extra`).
    D, dr, ecc, dp_t, ... : float
        Edge geometry as for :class:`~hydronet.components.SpoolValve3Way`; defaults here: bore
        ``D = sqrt(4*A_R/pi)`` = 7.98 mm [R]; clearance ``dr = 15e-6`` m, notches ``n_N = 4``,
        ``a4 = b4 = 2e-3`` m (Table 2.1 [T]).

    Other Parameters
    ----------------
    geometry : {"rectangular", "triangular", "circular"}
        Constructor option, default "triangular" [R] (the thesis finds the rectangular edge the
        least stable, reference section 4).
    leakage : bool
        Constructor option, default True.
    x, v : float
        Variables (states): spool position ``x_R`` [m] and velocity [m/s].
    q_PA, q_AT : float
        Variables: the edge flows ``Q_1S`` and ``Q_ST`` [m^3/s].
    """

    options = {"geometry": GEOMETRIES}
    defaults = {"geometry": "triangular"}
    prefer_states = ("x", "v")
    m = Parameter(0.015, "kg", positive=True, description="spool mass")
    d = Parameter(20.0, "N*s/m", bounds=(0.0, None), description="viscous damping")
    k = Parameter(16000.0, "N/m", positive=True, description="spring stiffness")
    F0 = Parameter(29.0, "N", description="spring preload at the rest stop x = 0")
    A_R = Parameter(5e-5, "m^2", positive=True, description="measuring area (line pressure pushes +x)")
    l_R = Parameter(0.0082, "m", positive=True, description="travel from the rest stop to the land centre")
    u_PA = Parameter(2.4e-4, "m", bounds=(0.0, None), description="overlap of the edge line -> chamber")
    u_AT = Parameter(2.4e-4, "m", bounds=(0.0, None), description="overlap of the edge chamber -> tank")
    h_max = Parameter(3e-3, "m", positive=True, description="travel beyond the land centre to the upper stop")
    D = Parameter(math.sqrt(4 * 5e-5 / math.pi), "m", positive=True, description="bore diameter")
    f_stop = Parameter(2000.0, "Hz", positive=True, description="contact frequency on the stops")
    zeta_stop = Parameter(0.7, "1", bounds=(0.0, None), description="damping ratio in contact")
    eps_stop = Parameter(1e-6, "m", positive=True, description="contact smoothing width")
    x = Variable(0.0, nominal=1e-2, unit="m", description="spool position x_R")
    v = Variable(0.0, nominal=0.1, unit="m/s", description="spool velocity")

    def spool_position(self) -> Any:
        """Coordinate of the land, ``x_R - l_R`` [m] (0: land centred on the channel)."""
        return self.x - self.l_R

    def stop_force(self) -> Any:
        """Force of the rest stop (x = 0) and the upper stop (x = l_R + h_max) on the spool [N]."""
        k = contact_stiffness(self.m, self.f_stop)
        dc = contact_damping(self.m, self.f_stop, self.zeta_stop)
        rest = contact_force(-self.x, -self.v, k, dc, self.eps_stop)
        upper = contact_force(self.x - self.l_R - self.h_max, self.v, k, dc, self.eps_stop)
        return rest - upper

    def measuring_force(self) -> Any:
        """Line pressure force on the measuring area, ``A_R*(P.p - T.p)`` [N] (+x)."""
        return self.A_R * (self.P.p - self.T.p)

    def check(self, values: dict[str, float]) -> None:
        super().check(values)
        if values["u_PA"] >= values["h_max"]:
            self.refuse("h_max", f"travel {values['h_max']!r} m beyond the land centre does not exceed the "
                                 f"overlap u_PA = {values['u_PA']!r} m: the edge line -> chamber can never open")
        if values["u_AT"] >= values["l_R"]:
            self.refuse("u_AT", f"overlap {values['u_AT']!r} m is not less than l_R = {values['l_R']!r} m: "
                                "the chamber would never drain to tank")
        if values["eps_stop"] > 0.1 * values["l_R"]:
            self.refuse("eps_stop", f"smoothing width {values['eps_stop']!r} m is more than a tenth of l_R")

    def equations(self) -> Iterable[Eq]:
        s = self.spool_position()
        P, A, T = self.P, self.A, self.T
        force = self.measuring_force() - self.F0 - self.k * self.x - self.d * self.v + self.stop_force()
        return [Eq(self.q_PA, self.edge_flow(s, P.p, A.p, self.u_PA, 1)),
                Eq(self.q_AT, self.edge_flow(s, A.p, T.p, self.u_AT, -1)),
                Eq(P.q, self.q_PA + self.A_R * self.v),
                Eq(A.q, self.q_AT - self.q_PA),
                Eq(T.q, -self.q_AT - self.A_R * self.v),
                Eq(der(self.x), self.v),
                Eq(self.m * der(self.v), force)]


class PressureForce(Component):
    """A pressure pushing on a flange through an area, without displacing fluid (reference section 7 [R]).

    Force on the body ``direction*A*port.p`` along +s (absolute pressure, as
    :class:`~hydronet.components.PistonVolume`), ``port.q = 0``. It is the reference's ``-A_S2*p_1``
    term of eq. (7.2) when the line equation (7.3) leaves out the displacement ``A_S2*x_S'``; a
    :class:`~hydronet.components.PistonVolume` on the line gives the mass-conserving alternative.

    Ports
    -----
    port : HydraulicPort
        Where the pressure is taken (no flow).
    flange : Flange
        The body pushed.

    Parameters
    ----------
    A : float
        Area [m^2], > 0, default 1e-4.

    Other Parameters
    ----------------
    direction : {1, -1}
        Constructor option: +1 the pressure pushes +s, -1 (default) it pushes -s.
    """

    port = HydraulicPort("pressure tap (no flow)")
    flange = Flange("pushed body")
    A = Parameter(1e-4, "m^2", positive=True, description="area")

    def __init__(self, *, direction: int = -1, **kwargs: Any) -> None:
        if direction not in (1, -1):
            raise ParameterError(f"PressureForce: direction must be +1 or -1, got {direction!r}")
        self.direction = direction
        super().__init__(**kwargs)

    def equations(self) -> Iterable[Eq]:
        # -flange.f is the force on the connected body (node sum)
        return [Eq(self.port.q, 0), Eq(-self.flange.f, self.direction * self.A * self.port.p)]


# --------------------------------------------------------------------------------------------
# defaults

_RPM = 1.0 / 60.0

#: parameters shared by both circuits: (value, unit, source)
_PUMP = {
    "n": (2000 * _RPM, "1/s", "shaft speed 2000 rpm, an engine speed in the middle of the range [R]"),
    "b": (0.016, "m", "ring width [R] (automotive transmission pump, ~24 cm^3/rev at full stroke)"),
    "R": (0.035, "m", "cam ring radius [R]"),
    "z": (10.0, "1", "number of vanes [R]"),
    "e_max": (3.5e-3, "m", "full eccentricity = actuator stroke, Table 6.2 l_S (actuator channel length) [F], "
                           "read as the stroke [R]"),
    "delta": (0.3, "rad", "angle from the stroke axis to the ends of the delivery arc [R]"),
    "alpha": (0.0117, "rad", "port plate rotation [R]: the ring force equals F_S0 at 20 bar"),
    "C_leak": (1e-13, "m^3", "laminar pump leakage, 1.9 l/min at 31 bar with eta = 0.01 Pa s [R]"),
    "m_PS": (0.32, "kg", "pump ring + actuator mass, Table 6.2 [F]"),
    "d_PS": (10.0, "N*s/m", "pump ring damping, Table 6.2 [F]"),
    "k_S": (5000.0, "N/m", "actuator spring stiffness, Table 6.2 [F]"),
    "F_S0": (25.0, "N", "actuator spring preload at full eccentricity, Table 6.2 [F]"),
    "V_10": (1e-3, "m^3", "line base volume, Table 6.2 [F]"),
    "p_T": (1e5, "Pa", "tank pressure [R]"),
    "eta": (0.01, "Pa*s", "viscosity, Table 2.1 [T] (ATF near 80 degC)"),
}

#: the pump alone (``vane_pump``): value, unit, source
VANE_PUMP_DEFAULTS = {
    **_PUMP,
    "A_load0": (2e-5, "m^2", "load orifice area before the step: ~47 l/min at 19 bar, below the "
                             "compensation onset [R]"),
    "A_load1": (6e-6, "m^2", "load orifice area after the step: ~18 l/min at 29 bar, inside the "
                             "compensation range [R]"),
    "t_step": (0.05, "s", "time of the load step [R]"),
}

#: the pump with its regulator (``vane_pump_system``): value, unit, source
VANE_PUMP_SYSTEM_DEFAULTS = {
    **_PUMP,
    "m_R": (0.015, "kg", "regulator valve mass, Table 6.2 [F]"),
    "d_R": (20.0, "N*s/m", "regulator valve damping, Table 6.2 [F]"),
    "k_R": (16000.0, "N/m", "regulator spring stiffness, Table 6.2 [F]"),
    "F_R0": (29.0, "N", "regulator spring preload, Table 6.2 [F]"),
    "A_R": (5e-5, "m^2", "regulator piston area, Table 6.2 [F]"),
    "l_R": (0.0082, "m", "regulator channel length, Table 6.2 range 0.0082 .. 0.0114 [F]; travel from the "
                         "rest stop to the land centre [R]"),
    "u": (2.4e-4, "m", "overlap of both regulator edges, Table 6.2 range 1.2e-4 .. 4.8e-4 [F]"),
    "h_max": (3e-3, "m", "regulator travel beyond the land centre to its upper stop (the notches, b4 = 2 mm, "
                         "open fully before it) [R]"),
    "dr": (15e-6, "m", "radial clearance of the regulator spool, Table 2.1 [T]"),
    "a4": (2e-3, "m", "regulator notch width at its base, Table 2.1 [T]"),
    "b4": (2e-3, "m", "regulator notch length, Table 2.1 [T]"),
    "n_N": (4.0, "1", "number of regulator notches, Table 2.1 [I]"),
    "A_S1": (math.pi / 4 * 0.05 ** 2, "m^2", "actuator chamber area, Table 6.2 [F]"),
    "A_S2": (0.7 * math.pi / 4 * 0.05 ** 2, "m^2", "actuator area on the line pressure, Table 6.2 [F]"),
    "V_S0": (1e-4, "m^3", "actuator base volume, Table 6.2 [F]"),
    "A_load0": (6e-6, "m^2", "load orifice area before the step (~19 l/min at 33 bar) [R]"),
    "A_load1": (2e-6, "m^2", "load orifice area after the step (~6 l/min: the consumer closes partly) [R]"),
    "t_step": (0.05, "s", "time of the load step [R]"),
}


def _values(name: str, table: dict, overrides: dict) -> dict[str, float]:
    unknown = set(overrides) - set(table)
    if unknown:
        key = sorted(unknown)[0]
        raise ParameterError(f"{name}: unknown setting '{key}'{suggest(key, table)}")
    return {k: float(overrides.get(k, d[0])) for k, d in table.items()}


def _ring(c: Circuit, v: dict[str, float]):
    """Pump, cam ring mass, actuator spring, damper and end stops (x_S in [0, e_max]); returns (pump, ring)."""
    pump = c.add("pump", StrokedVanePump(n=v["n"], b=v["b"], R=v["R"], z=v["z"], e0=v["e_max"], delta=v["delta"],
                                         alpha=v["alpha"], C_leak=v["C_leak"]))
    ring = c.add("ring", Mass(m=v["m_PS"]))
    housing = c.add("housing", Fixed())
    spring = c.add("ring_spring", Spring(c=v["k_S"], F0=v["F_S0"]))
    damper = c.add("ring_damper", Damper(d=v["d_PS"]))
    stops = c.add("ring_stops", EndStop(m=v["m_PS"], x_min=0.0, x_max=v["e_max"]))
    c.connect(housing.flange, spring.a, damper.a)
    c.connect(ring.a, spring.b, damper.b, stops.flange, pump.flange)
    return pump, ring


def _load(c: Circuit, v: dict[str, float], load: str, where, tank):
    if load == "step":
        orifice = c.add("load", VariableOrifice())
        step = c.add("load_area", Step(offset=v["A_load0"], height=v["A_load1"] - v["A_load0"], t0=v["t_step"]))
        c.connect(step.y, orifice.A)
    elif load == "orifice":
        orifice = c.add("load", Orifice(A=v["A_load0"]))
    else:
        raise ParameterError(f"load must be 'step' or 'orifice', got {load!r}")
    c.connect(where, orifice.a)
    c.connect(orifice.b, tank)
    return orifice


@register("vane_pump", "translatory variable displacement vane pump (direct pressure compensation), line volume, "
                       "load step")
def vane_pump(load: str = "step", **overrides: float) -> Circuit:
    """The translatory variable displacement vane pump alone (thesis chapter 5, reference section 6 [R]).

    States: ring position ``x_S`` (``ring.a.s``, the actuator stroke; ``e = e_max - x_S``), its
    velocity ``ring.v`` and the line pressure ``p_1`` (``line.port.p``)::

        m_PS*x_S'' + d_PS*x_S' + k_S*x_S + F_S0 = 2*(p_1 - p_T)*b*R*cos(delta)*sin(alpha) + F_stop
        V_10/E(p_1)*p_1' = n*4*b*R*(e_max - x_S)*z*sin(pi/z) - C_leak*(p_1 - p_T)/eta - q_load(p_1)

    The ring sits on its stop at full eccentricity up to the pressure where the ring force reaches
    the preload, ``F_S0/(2*b*R*cos(delta)*sin(alpha))`` ~ 20 bar, and reaches zero displacement at
    ``(F_S0 + k_S*e_max)/(...)`` ~ 34 bar: between them the pump is pressure compensated.

    With the Table 6.2 ring (``d_PS`` = 10 N s/m) this direct compensation is *unstable*: the
    third-order characteristic polynomial ``m*C*s^3 + (m*G + d*C)*s^2 + (k*C + d*G)*s + k*G +
    K_F*K_q`` (``C = V_10/E``, ``G`` the load and leakage conductance, ``K_F = 2*b*R*cos(delta)*
    sin(alpha)``, ``K_q = n*4*b*R*z*sin(pi/z)``) fails the Hurwitz test by a factor ~10, the ring
    mode (~37 Hz) grows at 50..90 1/s. Default scenario: the pump fills the line at full
    displacement from rest (load ``A_load0``, 19 bar, below the onset); at ``t_step`` the load
    closes to ``A_load1`` and the ring hunts across its stroke. A dashpot (``d_PS`` ~ 400 N s/m)
    makes it stable; the regulator valve of ``vane_pump_system`` is the thesis' remedy.

    Parameters
    ----------
    load : {"step", "orifice"}
        "step": a load orifice whose area steps from ``A_load0`` to ``A_load1`` at ``t_step``
        (``VariableOrifice`` ``load`` driven by the ``Step`` ``load_area``); "orifice": a fixed
        orifice ``load`` of area ``A_load0`` (for steady states and linearization).
    **overrides : float
        Any key of ``VANE_PUMP_DEFAULTS`` (values in SI units).

    Returns
    -------
    Circuit
        Components ``tank``, ``pump``, ``ring``, ``ring_spring``, ``ring_damper``, ``ring_stops``,
        ``housing``, ``line``, ``load`` (and ``load_area``).
    """
    v = _values("vane_pump", VANE_PUMP_DEFAULTS, overrides)
    c = Circuit("vane_pump", fluid=Fluid(eta=v["eta"]), description=__doc__)
    tank = c.add("tank", Tank(p=v["p_T"]))
    pump, ring = _ring(c, v)
    line = c.add("line", Volume(V=v["V_10"], p0=v["p_T"]))
    c.connect(tank.port, pump.inlet)
    _load(c, v, load, line.port, tank.port)
    c.connect(pump.outlet, line.port)
    c.metadata.update(t_end=0.15, n_points=1501, solver="cvodes",
                      plot=["line.port.p", "ring.a.s"],
                      csv=["line.port.p", "ring.a.s", "ring.v", "pump.outlet.q", "load.a.q"],
                      sources={k: d[2] for k, d in VANE_PUMP_DEFAULTS.items()})
    return c


@register("vane_pump_system", "vane pump with its passive regulator valve (6 states, Table 6.2), load step")
def vane_pump_system(load: str = "step", geometry: str = "triangular", leakage: bool = True,
                     line_displacement: bool = False, **overrides: float) -> Circuit:
    """Translatory vane pump with the passive regulator valve (thesis chapter 6, reference section 7).

    Six states (``x_S, x_S', x_R, x_R', p_1, p_S``) [F] = (``ring.a.s``, ``ring.v``,
    ``regulator.x``, ``regulator.v``, ``line.port.p``, ``chamber.port.p``); equations (7.1)-(7.4)
    of the module docstring. Default scenario: the pump starts at rest with the volumes at tank
    pressure, the line pressure rises to the system pressure (33.4 bar absolute with the defaults)
    set by the regulator, and at ``t_step`` the load orifice closes from ~19 to ~6 l/min, so that
    the ring strokes towards smaller displacement.

    Parameters
    ----------
    load : {"step", "orifice"}
        Load orifice with an area step (``A_load0`` -> ``A_load1`` at ``t_step``) or fixed at
        ``A_load0`` (for steady states, continuation and stability maps: parameter ``load.A``).
    geometry : {"triangular", "rectangular", "circular"}
        Regulator edge geometry (default triangular notches of Table 2.1 [R]; bore D from A_R).
    leakage : bool
        Thesis leakage model on the regulator edges (default True; without it every spool
        position inside the overlap is an equilibrium at zero chamber flow).
    line_displacement : bool
        False (default, the reference's eq. 7.3): the line pressure pushes on ``A_S2`` without
        displacing fluid (:class:`PressureForce` ``line_force``, ``line`` a rigid ``Volume``
        ``V_10``). True: ``line`` is a :class:`~hydronet.components.PistonVolume`
        ``V_10 - A_S2*x_S`` on the ring, adding ``+A_S2*x_S'`` to eq. 7.3 (mass-conserving).
    **overrides : float
        Any key of ``VANE_PUMP_SYSTEM_DEFAULTS`` (SI units).

    Returns
    -------
    Circuit
        Components ``tank``, ``pump``, ``ring``, ``ring_spring``, ``ring_damper``, ``ring_stops``,
        ``housing``, ``vent``, ``line``, ``chamber`` (PistonVolume on A_S1), ``regulator``,
        ``load`` (and ``load_area``; ``line_force`` unless ``line_displacement``).

    Notes
    -----
    The force of the tank pressure on the vented annulus ``A_S1 - A_S2``, ``-(A_S1 - A_S2)*p_T``,
    is the constant force ``vent``, so that the ring sees pressures relative to tank; it is set
    from the factory's values (rebuild the circuit to change ``A_S1``, ``A_S2`` or ``p_T`` rather
    than overriding the components' parameters).
    """
    v = _values("vane_pump_system", VANE_PUMP_SYSTEM_DEFAULTS, overrides)
    if not isinstance(line_displacement, bool):
        raise ParameterError(f"vane_pump_system: line_displacement must be True or False, got {line_displacement!r}")
    c = Circuit("vane_pump_system", fluid=Fluid(eta=v["eta"]), description=__doc__)
    tank = c.add("tank", Tank(p=v["p_T"]))
    pump, ring = _ring(c, v)
    if line_displacement:
        line = c.add("line", PistonVolume(V0=v["V_10"], A=v["A_S2"], direction=-1, p0=v["p_T"]))
        c.connect(ring.a, line.flange)
    else:
        line = c.add("line", Volume(V=v["V_10"], p0=v["p_T"]))
        push = c.add("line_force", PressureForce(A=v["A_S2"], direction=-1))
        c.connect(ring.a, push.flange)
        c.connect(line.port, push.port)
    chamber = c.add("chamber", PistonVolume(V0=v["V_S0"], A=v["A_S1"], direction=1, p0=v["p_T"]))
    vent = c.add("vent", ConstantForce(F=-(v["A_S1"] - v["A_S2"]) * v["p_T"]))
    edge = {"triangular": dict(a4=v["a4"], b4=v["b4"], n_N=v["n_N"]), "circular": dict(n_N=v["n_N"])}.get(geometry, {})
    reg = c.add("regulator", RegulatorValve(
        geometry=geometry, leakage=leakage, m=v["m_R"], d=v["d_R"], k=v["k_R"], F0=v["F_R0"], A_R=v["A_R"],
        l_R=v["l_R"], u_PA=v["u"], u_AT=v["u"], h_max=v["h_max"], dr=v["dr"],
        D=math.sqrt(4.0 * v["A_R"] / math.pi), **edge))
    c.connect(ring.a, chamber.flange, vent.flange)
    c.connect(tank.port, pump.inlet, reg.T)
    c.connect(pump.outlet, line.port, reg.P)
    c.connect(reg.A, chamber.port)
    _load(c, v, load, line.port, tank.port)
    c.metadata.update(t_end=0.2, n_points=2001, solver="cvodes",
                      plot=["line.port.p", "chamber.port.p", "ring.a.s", "regulator.x"],
                      csv=["line.port.p", "chamber.port.p", "ring.a.s", "ring.v", "regulator.x", "regulator.v",
                           "regulator.q_PA", "regulator.q_AT", "pump.outlet.q", "load.a.q"],
                      sources={k: d[2] for k, d in VANE_PUMP_SYSTEM_DEFAULTS.items()})
    return c
