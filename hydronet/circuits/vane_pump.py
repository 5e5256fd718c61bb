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

Components (all from :mod:`hydronet.components`):

* :class:`~hydronet.components.VariableDisplacementVanePump` with ``stroke=-1`` (``pump``), so that
  the ring coordinate is the actuator stroke ``x_S`` (``e = e_max - x_S``); the cam ring body is the
  ``Mass`` ``ring`` on its flange with spring, damper and stops (the separate parts keep the
  actuator chamber, the line force and the variable paths composable; ``VaneCamRing`` is the
  bundled equivalent).
* :class:`~hydronet.components.RegulatorValve` (``regulator``): the pressure-measuring spool, the
  line pressure on ``A_F`` against the spring, rest stop at ``x = 0``, land centred at ``x = l_R``
  (component parameters ``m, d, c, F0, A_F, l_R`` = settings ``m_R, d_R, k_R, F_R0, A_R, l_R``).
* :class:`~hydronet.components.PressureForce` (``line_force``): the line pressure on ``A_S2``
  without displacing fluid (the reference's ``-A_S2*p_1`` term).
"""
from __future__ import annotations

import math

from ..circuit import Circuit
from ..components import (ConstantForce, Damper, EndStop, Fixed, Fluid, Mass, Orifice, PistonVolume, PressureForce,
                          RegulatorValve, Spring, Step, Tank, VariableDisplacementVanePump, VariableOrifice, Volume)
from ..errors import ParameterError
from ..util import suggest
from .registry import register

__all__ = ["vane_pump", "vane_pump_system", "VANE_PUMP_DEFAULTS",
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
    pump = c.add("pump", VariableDisplacementVanePump(stroke=-1, n=v["n"], b=v["b"], R=v["R"], z=v["z"], e0=v["e_max"],
                                                      delta=v["delta"], alpha=v["alpha"], C_leak=v["C_leak"]))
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
        geometry=geometry, leakage=leakage, m=v["m_R"], d=v["d_R"], c=v["k_R"], F0=v["F_R0"], A_F=v["A_R"],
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
