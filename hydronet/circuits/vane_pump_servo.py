"""The Table 6.2 vane pump with a servo valve on its actuator chamber: pump volume-flow control
(thesis chapter 8; reference sections 6-8 [R, consistent with F]).

The passive regulator of ``vane_pump_system`` is replaced by a three-way servo valve: its edge
P -> S pressurizes the actuator chamber from the pump (line) chamber, so the ring strokes towards
zero eccentricity and the flow *drops*; its edge S -> T vents the chamber to tank, the spring and
the line pressure on ``A_S2`` push the ring back and the flow *rises*. Equations (pressures
relative to tank in the forces)::

    m_PS*x_S'' + d_PS*x_S' + k_S*x_S + F_S0 = A_S1*(p_S - p_T) - A_S2*(p_1 - p_T)
                                              + F_pump(p_1) + F_stop,S               (8.1)
    V_10/E(p_1)*p_1' = n*V_g(e_max - x_S) - q_leak(p_1) - q_load(p_1) - Q_PS         (8.2)
    (V_S0 + A_S1*x_S)/E(p_S)*p_S' = Q_PS - Q_ST - A_S1*x_S'                          (8.3)
    [m_V*x_V'' + d_V*x_V' + k_V*x_V = F_M + F_stop,V]                                (8.4)

States ``x = (x_S, v_S, p_1, p_S)`` = (``ring.flange.s``, ``ring.v``, ``line.port.p``,
``chamber.port.p``); with valve dynamics also (``spool.flange.s``, ``spool.v``). The output is
the cam ring position ``x_S``: the delivered flow is ``n*V_g(e_max - x_S) - q_leak(p_1)``
(:func:`delivered_flow`).

Input and relative degree:

* ``valve_dynamics=False``: the input is the spool position ``x_V`` (``servo.x``, a RealInput
  left unconnected: a System input). ``x_V -> Q_V -> p_S' -> v_S' -> x_S'''``: relative degree
  3 with one internal state, ``p_1``. The edge laws are not affine in ``x_V`` (a root of the
  pressure drop, the truncated-cone area, leakage, a switch between the edges), so the design
  models ``edge="drop"`` and ``edge="rise"`` keep only the active edge with its ideal opening law,
  affine in the spool position with the overlap as an offset (reference section 8):

      drop:  Q_V =  gamma_F*pi*D_V*( x_V - u_V)*sqrt(p_1 - p_S)      (x_V > u_V)
      rise:  Q_V = -gamma_F*pi*D_V*(-x_V - u_V)*sqrt(p_S - p_T)      (x_V < -u_V)

  ``edge="both"`` (the default, the simulation plant) is the full valve: both rectangular edges
  with the thesis' leakage model (reference 2.1, 2.2) and flow reversal.
* ``valve_dynamics=True``: the spool (mass ``m_V``, centring spring ``k_V``, damping ``d_V``,
  stops at ``+-x_Vmax``) is driven by the solenoid force ``F_M`` (``solenoid.u``), which enters
  linearly: ``F_M -> v_V' -> x_V' -> ... -> x_S^(5)``, relative degree 5, six states; the full
  valve is the plant (the law may be designed on it directly).

Damping and scaling [R]. The ring sits on the oil column of the actuator chamber, hydraulic
stiffness ``k_h = E*A_S1^2/V_S`` = 6.4e7 N/m with the Table 6.2 chamber: a mass-on-oil-column
mode at ``sqrt(k_h/m_PS)/(2*pi)`` = 2.2 kHz (:func:`hydraulic_frequency`). With the Table 6.2
ring damping ``d_PS`` = 10 N s/m alone its damping ratio is ``d_PS/(2*sqrt(m_PS*k_h))`` = 0.001
(valve leakage adds ~1e-3): it would ring for seconds after any disturbance. Real actuators
get their damping there from a damping orifice in the chamber feed (here it would add a state and
raise the relative degree) or from the valve's flow-pressure coefficient (a critically lapped
valve: overlapped valves have almost none in the hold). The model therefore gives the actuator
piston a viscous damper ``d_act`` [R] (e.g. a piston with a laminar damping bore), chosen for a
damping ratio 0.2 of the column mode (``d_act`` = 1800 N s/m by default,
:func:`column_damping_ratio`); ``d_PS`` stays the Table 6.2 ring damping (the adaptive law's
parameter). The 19.9 Hz spring mode of the free ring does not exist with the chamber closed:
with the valve in its overlap the ring is held by the oil column. The ring velocity is scaled
by 0.02 m/s (:class:`ServoCamRing`) (the ring moves millimetres in tens of milliseconds).

Sources are tagged as in ``docs``: Table 6.2 of the thesis [F]; reconstructed [R]; thesis text
[T]. The servo valve's values are reconstructed: a 6 mm spool with full circumferential
(rectangular) edges, 50 um overlap, Table 2.1 clearance, +-1 mm stroke, ~150 Hz spool.
"""
from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..circuit import Circuit
from ..components import (ConstantForce, Damper, Fixed, Fluid, Force, Orifice, PistonVolume, PressureForce,
                          SpoolBody, SpoolValve3Way, Tank, VaneCamRing, Volume)
from ..components.base import HydraulicTwoPort
from ..components import edge_laws
from ..core import Component, Eq, Parameter, RealInput, Variable, reg_root
from ..errors import ParameterError
from .registry import register
from .vane_pump import VANE_PUMP_SYSTEM_DEFAULTS, _values, displacement

__all__ = ["servo_chamber_flow", "ServoEdgeLaws", "vane_pump_servo", "add_servo_pump", "ServoPumpParts", "VANE_PUMP_SERVO_DEFAULTS", "ServoCamRing", "ActiveEdge", "delivered_flow",
           "ring_position_for_flow", "hold_point", "hydraulic_frequency", "column_damping_ratio", "design_equilibrium",
           "EDGES", "SPOOL_INPUT", "SOLENOID_INPUT", "RING_POSITION", "LINE_PRESSURE", "CHAMBER_PRESSURE"]

#: paths of the circuit's signals (inputs, output, pressures)
SPOOL_INPUT = "servo.x"
SOLENOID_INPUT = "solenoid.u"
RING_POSITION = "ring.flange.s"
LINE_PRESSURE = "line.port.p"
CHAMBER_PRESSURE = "chamber.port.p"
EDGES = ("both", "drop", "rise", "ideal")

_SHARED = ("n", "b", "R", "z", "e_max", "delta", "alpha", "C_leak", "m_PS", "d_PS", "k_S", "F_S0", "V_10", "p_T",
           "eta", "A_S1", "A_S2", "V_S0")

#: defaults of ``vane_pump_servo``: value, unit, source
VANE_PUMP_SERVO_DEFAULTS = {
    **{k: VANE_PUMP_SYSTEM_DEFAULTS[k] for k in _SHARED},
    "d_act": (1800.0, "N*s/m", "viscous damping of the actuator piston (damping bore): damping ratio 0.2 of the "
                               "2.2 kHz oil-column mode [R]"),
    "q_start": (4e-4, "m^3/s", "delivered flow of the start point (ring held there, 24 l/min, half flow) [R]"),
    "dp_S0": (1e4, "Pa", "start of the chamber pressure above its balance, full valve only (edge='both'): the "
                         "default scenario rings the oil column down [R]"),
    "A_load": (1.4e-5, "m^2", "load orifice: 39 bar at full flow (48 l/min), 10 bar at half flow [R]"),
    "D_V": (6e-3, "m", "servo spool diameter, full circumferential (rectangular) edges [R]"),
    "u_V": (5e-5, "m", "overlap of both servo edges [R]"),
    "dr_V": (2e-6, "m", "radial clearance of the servo spool: a servo-valve fit (Table 2.1 has 15 um for the "
                         "regulator) [R]"),
    "dp_t": (1e3, "Pa", "transition pressure of the regularized edge root [R]"),
    "m_V": (0.01, "kg", "servo spool mass (with valve_dynamics) [R]"),
    "k_V": (9000.0, "N/m", "servo centring spring (with valve_dynamics): 151 Hz [R]"),
    "d_V": (13.0, "N*s/m", "servo spool damping (with valve_dynamics): damping ratio 0.69 [R]"),
    "x_Vmax": (1e-3, "m", "servo spool stroke to either stop [R]"),
}


def _gamma(rho: float = 850.0, alpha_d: float = 0.6) -> float:
    return alpha_d * math.sqrt(2.0 / rho)


# --------------------------------------------------------------------------------------------
# closed forms


def delivered_flow(x_S: float, p_1: float, **overrides: float) -> float:
    """Delivered pump flow [m^3/s] at ring position ``x_S`` [m] and line pressure ``p_1`` [Pa]:
    ``n*4*b*R*(e_max - x_S)*z*sin(pi/z) - C_leak*(p_1 - p_T)/eta`` (reference section 6 [R]).

    Parameters
    ----------
    x_S : float
        Ring position (actuator stroke) [m]; ``e = e_max - x_S``.
    p_1 : float
        Line pressure, absolute [Pa].
    **overrides : float
        Keys of ``VANE_PUMP_SERVO_DEFAULTS``.
    """
    v = _values("delivered_flow", VANE_PUMP_SERVO_DEFAULTS, overrides)
    return (v["n"] * displacement(v["b"], v["R"], v["e_max"] - x_S, v["z"])
            - v["C_leak"] * (p_1 - v["p_T"]) / v["eta"])


def _line_balance(x_S: float, v: dict[str, float]) -> float:
    """Line pressure [Pa] at which the pump flow at ``x_S`` leaves through leakage and the load orifice."""
    g = _gamma()
    kq = v["n"] * displacement(v["b"], v["R"], v["e_max"] - x_S, v["z"])
    c = v["C_leak"] / v["eta"]
    a = g * v["A_load"]
    # kq = c*dp + a*sqrt(dp): a quadratic in sqrt(dp)
    root = (-a + math.sqrt(a * a + 4.0 * c * kq)) / (2.0 * c)
    return v["p_T"] + root * root


def ring_position_for_flow(q: float, **overrides: float) -> float:
    """Ring position [m] at which the pump delivers ``q`` [m^3/s] into the load orifice in steady state.

    Solves ``delivered_flow(x_S, p_1) = gamma_F*A_load*sqrt(p_1 - p_T)`` with the line pressure
    ``p_1`` of that flow (bisection on ``x_S`` over the stroke).

    Raises
    ------
    ParameterError
        ``q`` outside what the pump delivers between full and zero eccentricity.
    """
    v = _values("ring_position_for_flow", VANE_PUMP_SERVO_DEFAULTS, overrides)
    g = _gamma()

    def load_flow(x: float) -> float:
        return g * v["A_load"] * math.sqrt(_line_balance(x, v) - v["p_T"])

    lo, hi = 0.0, v["e_max"]
    q_max, q_min = load_flow(lo), load_flow(hi)
    if not q_min < q < q_max:
        raise ParameterError(f"ring_position_for_flow: q = {q!r} m^3/s is outside what the pump delivers "
                             f"({q_min:.4g} .. {q_max:.4g} m^3/s); give a flow inside that range")
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if load_flow(mid) > q:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def hydraulic_frequency(x_S: float = 0.0, p_S: float = 1e6, **overrides: float) -> float:
    """Undamped frequency [Hz] of the ring on the oil column of the actuator chamber:
    ``sqrt(E(p_S)*A_S1^2/((V_S0 + A_S1*x_S)*m_PS))/(2*pi)`` (``E = E0 + Kp*p``, reference section 1)."""
    v = _values("hydraulic_frequency", VANE_PUMP_SERVO_DEFAULTS, overrides)
    E = 1.65e9 + 9.558 * p_S
    k_h = E * v["A_S1"] ** 2 / (v["V_S0"] + v["A_S1"] * x_S)
    return math.sqrt(k_h / v["m_PS"]) / (2.0 * math.pi)


def column_damping_ratio(x_S: float = 0.0, p_S: float = 1e6, **overrides: float) -> float:
    """Damping ratio [-] of the oil-column mode from the viscous damping alone:
    ``(d_PS + d_act)/(2*sqrt(m_PS*k_h))``, ``k_h = E*A_S1^2/V_S``."""
    v = _values("column_damping_ratio", VANE_PUMP_SERVO_DEFAULTS, overrides)
    w = 2.0 * math.pi * hydraulic_frequency(x_S, p_S, **overrides)
    return (v["d_PS"] + v["d_act"]) / (2.0 * v["m_PS"] * w)


def design_equilibrium(x_S: float, **overrides: float) -> dict[str, float]:
    """Closed-loop equilibrium with the ring held at ``x_S`` [m] (the point of the zero dynamics).

    The valve flow is zero, so the line takes the pump flow through leakage and the load
    (``p_1`` from (8.2)), the ring is at rest and the chamber pressure balances it (8.1).

    Returns
    -------
    dict of str to float
        ``{state path: value}`` for ``ring.flange.s``, ``ring.v``, ``line.port.p``, ``chamber.port.p``.
    """
    v = _values("design_equilibrium", VANE_PUMP_SERVO_DEFAULTS, overrides)
    p1 = _line_balance(x_S, v)
    dp1 = p1 - v["p_T"]
    f_pump = 2.0 * dp1 * v["b"] * v["R"] * math.cos(v["delta"]) * math.sin(v["alpha"])
    dps = (v["k_S"] * x_S + v["F_S0"] + v["A_S2"] * dp1 - f_pump) / v["A_S1"]
    return {RING_POSITION: x_S, "ring.v": 0.0, LINE_PRESSURE: p1, CHAMBER_PRESSURE: v["p_T"] + dps}


def hold_point(system: Any, q: float, *, params: dict[str, float] | None = None, **overrides: float) -> Any:
    """Operating point of the full-valve plant (``edge="both"``) with the ring held where the pump
    delivers ``q`` [m^3/s]: the spool position (or solenoid force) that holds it, and the states.

    The spool then sits inside its overlap where the leakage of the two covered edges balances:
    ``Q_PS = Q_ST`` with ``p_S`` balancing the ring (a pressure divider, reference 2.1). Found by
    Newton (``scipy.optimize.fsolve``) on the state derivatives with the ring position fixed and
    the input free, from :func:`design_equilibrium`, then polished by ``hydronet.steady_state``
    with that input.

    Parameters
    ----------
    system : System
        ``hydronet.compile(vane_pump_servo(...))`` with ``edge="both"``.
    q : float
        Delivered flow [m^3/s] (``ring_position_for_flow`` gives the ring position).
    params : dict, optional
        Parameter overrides of the compiled system (paths).
    **overrides : float
        The factory's settings the system was built with (for the closed forms).

    Returns
    -------
    OperatingPoint
        With the holding input in ``op.u``.

    Raises
    ------
    ParameterError
        A design model (no ``servo.x`` or ``solenoid.u`` input) or a flow outside the pump's range.
    InitializationError
        No hold found.
    """
    import scipy.optimize

    from ..errors import InitializationError
    from ..solvers.initialization import steady_state

    inputs = [path for path in (SPOOL_INPUT, SOLENOID_INPUT) if path in system.inputs]
    if not inputs or "servo.q_PA" not in system.outputs:
        raise ParameterError(f"hold_point: needs the full-valve plant (edge='both') with input {SPOOL_INPUT} or "
                             f"{SOLENOID_INPUT}; {system.name} has inputs {system.inputs}")
    v = _values("hold_point", VANE_PUMP_SERVO_DEFAULTS, overrides)
    x_S = ring_position_for_flow(q, **overrides)
    eq = design_equilibrium(x_S, **overrides)
    p = system.param_vector(params)
    states = list(system.states)
    i_ring = states.index(RING_POSITION)
    free = [i for i in range(len(states)) if i != i_ring]
    scale = np.array([max(abs(eq.get(states[i], 0.0)), 1e-3 if states[i].endswith(".s") else 1e-2)
                      for i in free] + [1e-5])
    x_base = np.array(system.x_start(params, eq), dtype=float)
    dyn = inputs[0] == SOLENOID_INPUT
    gain = v["k_V"] if dyn else 1.0
    rows = np.array([max(abs(n), 1e-12) for n in system.x_nominal])

    def residual(w: np.ndarray) -> np.ndarray:
        x = x_base.copy()
        x[free] = w[:-1] * scale[:-1]
        u = w[-1] * scale[-1] * gain
        return np.asarray(system.f_ode(0.0, x, [], p, [u]), dtype=float).ravel() / rows

    x_guess = x_base.copy()
    if dyn:
        x_guess[states.index("spool.flange.s")] = 0.5 * v["u_V"]
    w0 = np.concatenate([x_guess[free] / scale[:-1], [0.5 * v["u_V"] / scale[-1]]])
    w, _, ier, msg = scipy.optimize.fsolve(residual, w0, full_output=True, xtol=1e-12)
    if ier != 1:
        raise InitializationError(f"hold_point: no spool position holds the ring at x_S = {x_S:.6g} m "
                                  f"(q = {q!r} m^3/s): {msg}")
    x = x_base.copy()
    x[free] = w[:-1] * scale[:-1]
    u = float(w[-1] * scale[-1] * gain)
    return steady_state(system, params=params, inputs={inputs[0]: u}, guess=x)


# --------------------------------------------------------------------------------------------
# components of this circuit


class ServoCamRing(VaneCamRing):
    """:class:`~hydronet.components.VaneCamRing` with the ring velocity scaled for a ring that
    moves millimetres (``v`` nominal 0.02 m/s instead of 0.1; see the module docstring)."""

    v = Variable(0.0, nominal=0.02, unit="m/s", description="ring velocity")


class ActiveEdge(HydraulicTwoPort):
    """One open servo-valve edge with the ideal rectangular law, affine in the spool position: the
    design model of the drop and the rise flow laws (reference section 8 [R])::

        q = gamma_F*pi*D*(direction*x - u)*reg_root(p_a - p_b, dp_t)

    (flow from ``a`` to ``b``). It is the law of the active edge of
    :class:`~hydronet.components.SpoolValve3Way` past its overlap (reference 2.2 without the
    clearance ``dr``, which only matters within a few ``dr`` of the closing point) with the overlap
    ``u`` as an offset, continued linearly into the overlap; the other edge is closed. Use it to
    derive control laws (the spool position enters affinely), not as a valve: it is not closed
    inside its overlap.

    Ports
    -----
    a, b : HydraulicPort
        High- and low-pressure side of the open edge.
    x : RealInput
        Spool position [m].

    Parameters
    ----------
    D : float
        Spool diameter [m] (``b = pi*D``), > 0, default 6e-3.
    u : float
        Overlap [m], >= 0, default 5e-5.
    dp_t : float
        Transition pressure of the regularized root [Pa], > 0, default 1e3.

    Other Parameters
    ----------------
    direction : {1, -1}
        Constructor option: +1 opens with +x (the drop edge P -> S), -1 with -x (the rise edge S -> T).
    """

    x = RealInput("spool position [m]", unit="m", nominal=1e-4)
    D = Parameter(6e-3, "m", positive=True, description="spool diameter")
    u = Parameter(5e-5, "m", bounds=(0.0, None), description="overlap")
    dp_t = Parameter(1e3, "Pa", positive=True, description="transition pressure of the regularized root")

    def __init__(self, *, direction: int = 1, **kwargs: Any) -> None:
        if isinstance(direction, bool) or direction not in (1, -1):
            raise ParameterError(f"ActiveEdge: direction must be +1 or -1, got {direction!r}")
        self.direction = int(direction)
        super().__init__(**kwargs)

    def flow_equation(self) -> Eq:
        opening = self.direction * self.x - self.u
        return Eq(self.flow(), self.fluid.gamma() * math.pi * self.D * opening * reg_root(self.dp(), self.dp_t))


def servo_chamber_flow(x: Any, p_1: Any, p_S: Any, p_T: Any, *, D: Any, u: Any, gamma_F: Any, dr: Any, eta: Any,
                       dp_t: Any) -> Any:
    """Net flow into the actuation chamber through the real three-way servo valve [m^3/s]: the drop
    edge P -> S minus the rise edge S -> T, both with the thesis' rectangular edge law and leakage
    (truncated cone open, laminar gap and orifice covered; reference 2.2, 2.7 [R]).

    Parameters
    ----------
    x : float or casadi.SX
        Spool position [m] (+ opens P -> S past ``u``, - opens S -> T past ``-u``).
    p_1, p_S, p_T : float or casadi.SX
        Line, chamber and tank pressure [Pa].
    D, u, gamma_F, dr, eta, dp_t : float or casadi.SX
        Spool diameter [m], overlap [m], orifice coefficient [sqrt(m^3/kg)], radial clearance [m],
        viscosity [Pa s], transition pressure of the regularized root [Pa].
    """
    law = dict(d=D, u=u, gamma_F=gamma_F, leakage=True, dr=dr, eta=eta, dp_t=dp_t)
    return (edge_laws.rectangular_flow(x, p_1, p_S, direction=1, **law)
            - edge_laws.rectangular_flow(x, p_S, p_T, direction=-1, **law))


class ServoEdgeLaws(Component):
    """Base of the signal blocks that evaluate the real servo valve's edge laws
    (:func:`servo_chamber_flow`) at pressures they are fed: the valve geometry and fluid values as
    parameters (chapter 8's :class:`~hydronet.circuits.vane_pump_servo_loop.EdgeSelector`, the
    r = 5 loop's :class:`~hydronet.circuits.vane_pump_servo_valve.EquivalentOpening`).

    Parameters
    ----------
    u : float
        Overlap of both edges [m], >= 0, default 5e-5.
    D : float
        Spool diameter [m], > 0, default 6e-3.
    dr : float
        Radial clearance [m], > 0, default 2e-6.
    gamma_F : float
        Orifice coefficient [sqrt(m^3/kg)], > 0, default 0.029104.
    eta : float
        Viscosity [Pa s], > 0, default 0.01.
    p_T : float
        Tank pressure [Pa], default 1e5.
    dp_t : float
        Transition pressure of the regularized root [Pa], > 0, default 1e3.
    """

    partial = True
    u = Parameter(5e-5, "m", bounds=(0.0, None), description="overlap of the servo edges")
    D = Parameter(6e-3, "m", positive=True, description="spool diameter")
    dr = Parameter(2e-6, "m", positive=True, description="radial clearance of the spool")
    gamma_F = Parameter(0.6 * math.sqrt(2.0 / 850.0), "sqrt(m^3/kg)", positive=True, description="orifice coefficient")
    eta = Parameter(0.01, "Pa*s", positive=True, description="viscosity")
    p_T = Parameter(1e5, "Pa", description="tank pressure")
    dp_t = Parameter(1e3, "Pa", positive=True, description="transition pressure of the regularized root")

    def chamber_flow(self, x: Any, p_1: Any, p_S: Any) -> Any:
        """:func:`servo_chamber_flow` with this block's parameters [m^3/s]."""
        return servo_chamber_flow(x, p_1, p_S, self.p_T, D=self.D, u=self.u, gamma_F=self.gamma_F, dr=self.dr,
                                  eta=self.eta, dp_t=self.dp_t)


# --------------------------------------------------------------------------------------------
# the circuit


class ServoPumpParts(NamedTuple):
    """The components of :func:`add_servo_pump` a circuit wires on (the servo valve connects to
    ``line.port`` and ``chamber.port``; the start values go to all three)."""

    ring: ServoCamRing
    line: Volume
    chamber: PistonVolume


def add_servo_pump(c: Circuit, tank: Any, v: dict[str, float],
                   load: HydraulicTwoPort | None = None) -> ServoPumpParts:
    """Add the servo-valve vane pump without its servo valve to ``c``: equations (8.1)-(8.3) of the
    module docstring less the valve flow ``Q_PS - Q_ST`` (and the load ``q_load`` unless ``load``).

    Adds the components ``ring`` (:class:`ServoCamRing`), ``housing``, ``actuator_damper`` (the
    actuator damper ``d_act`` [R] between housing and ring), ``line`` (pump chamber volume
    ``V_10``), ``line_force`` (``-A_S2*p_1`` on the ring), ``chamber`` (actuator chamber ``V_S0 +
    A_S1*x_S``) and ``vent`` (the constant ``-(A_S1 - A_S2)*p_T`` that makes the two areas' forces
    gauge forces), and connects the ring's flange to the damper, both pressure areas and the vent,
    the ring's inlet to ``tank.port`` and its outlet to the line. With ``load`` also the component
    ``load`` from the line (``a``) to the tank (``b``). Start values are left to the caller.

    Parameters
    ----------
    c : Circuit
        The circuit the components are added to (names above must be free).
    tank : Tank
        The tank component the pump sucks from (its ``port``).
    v : dict of str to float
        Values by the keys of ``VANE_PUMP_SERVO_DEFAULTS`` (SI units; at least the ring, spring,
        line, chamber and area keys ``n, b, R, z, e_max, delta, alpha, C_leak, m_PS, d_PS, k_S,
        F_S0, d_act, V_10, p_T, A_S1, A_S2, V_S0``).
    load : HydraulicTwoPort, optional
        The consumer on the line (``vane_pump_servo``: the load orifice ``A_load``); default none.

    Returns
    -------
    ServoPumpParts
        ``(ring, line, chamber)``: the servo valve connects to ``line.port`` (P) and
        ``chamber.port`` (A).
    """
    ring = c.add("ring", ServoCamRing(n=v["n"], b=v["b"], R=v["R"], z=v["z"], e0=v["e_max"], delta=v["delta"],
                                      alpha=v["alpha"], C_leak=v["C_leak"], m=v["m_PS"], d=v["d_PS"], c=v["k_S"],
                                      F0=v["F_S0"]))
    housing = c.add("housing", Fixed())
    damper = c.add("actuator_damper", Damper(d=v["d_act"]))
    line = c.add("line", Volume(V=v["V_10"], p0=v["p_T"]))
    push = c.add("line_force", PressureForce(A=v["A_S2"], direction=-1))
    chamber = c.add("chamber", PistonVolume(V0=v["V_S0"], A=v["A_S1"], direction=1, p0=v["p_T"]))
    vent = c.add("vent", ConstantForce(F=-(v["A_S1"] - v["A_S2"]) * v["p_T"]))
    if load is not None:
        c.add("load", load)
    c.connect(housing.flange, damper.a)
    c.connect(ring.flange, damper.b, push.flange, chamber.flange, vent.flange)
    c.connect(tank.port, ring.inlet)
    if load is None:
        c.connect(ring.outlet, line.port, push.port)
    else:
        c.connect(ring.outlet, line.port, push.port, load.a)
        c.connect(load.b, tank.port)
    return ServoPumpParts(ring, line, chamber)


@register("vane_pump_servo", "vane pump (Table 6.2) whose actuation chamber is fed by a servo valve: flow control "
                             "plant, input spool position (relative degree 3) or solenoid force (5)")
def vane_pump_servo(valve_dynamics: bool = False, edge: str = "both", controller: str | None = None,
                    observer: str = "none", **overrides: float) -> Circuit:
    """The Table 6.2 vane pump with a servo valve on its actuator chamber (thesis chapter 8,
    reference section 8 [R]); see the module docstring for the equations.

    Start point: the ring held where the pump delivers ``q_start`` (24 l/min), the line and the
    chamber at the pressures that hold it there (:func:`design_equilibrium`); with the full valve
    the chamber starts ``dp_S0`` (0.1 bar) above its balance. Default scenario (0.1 s, spool
    centred, input 0): the oil column rings down within ~2 ms (2.2 kHz, damping ratio 0.2), then
    the ring creeps with the spool centred: both edges covered, their leakage divides the line
    pressure about evenly, less than the ``A_S2/A_S1`` = 0.7 that holds the ring, so it drifts
    slowly towards full eccentricity (its steady state: on the stop, full flow). The input is meant
    to be closed by a controller (:mod:`hydronet.circuits.vane_pump_servo_loop`).

    Parameters
    ----------
    valve_dynamics : bool
        False (default): the input is the spool position ``servo.x`` [m] (relative degree 3).
        True: the spool is a mass on its centring spring driven by the solenoid force
        ``solenoid.u`` [N] (relative degree 5); needs ``edge="both"``.
    edge : {"both", "drop", "rise", "ideal"}
        "both" (default): the full servo valve (both edges, leakage). "drop" / "rise": only the
        active edge P -> S / S -> T, affine in the spool position (:class:`ActiveEdge` ``servo``,
        input ``servo.x``), the design models of the separate drop and rise laws. "ideal": both
        ideal edges with one input each (``servo_drop.x``, ``servo_rise.x``; the observers' model).
        The last three need ``valve_dynamics=False``.
    controller : {None, "flc", "feedforward", "adaptive"}
        None (default): the open plant. Otherwise the closed flow loop of chapter 8 with that law
        and a flow-step scenario
        (:func:`~hydronet.circuits.vane_pump_servo_loop.flow_control_scenario`); needs
        ``edge="both"``.
    observer : {"none", "high_gain", "tracking", "luenberger", "two_output"}
        With ``controller``: the observer the law runs on (default "none": measured states).
    **overrides : float
        Any key of ``VANE_PUMP_SERVO_DEFAULTS`` (SI units).

    Returns
    -------
    Circuit
        Components ``tank``, ``ring`` (:class:`ServoCamRing`: pump, ring mass, spring, Table 6.2
        damper, stops), ``housing``, ``actuator_damper``, ``line``, ``line_force``, ``chamber``,
        ``vent``, ``load``, ``servo`` (``servo_drop`` and ``servo_rise`` with ``edge="ideal"``; and
        ``spool``, ``solenoid`` with valve dynamics).
    """
    if controller is not None:
        if edge != "both":
            raise ParameterError(f"vane_pump_servo: controller={controller!r} closes the loop around the full valve; "
                                 f"it needs edge='both', got edge={edge!r}")
        from .vane_pump_servo_loop import flow_control_scenario      # the loop builds this plant
        return flow_control_scenario(controller, observer, valve_dynamics=valve_dynamics, **overrides)
    if observer != "none":
        raise ParameterError(f"vane_pump_servo: observer={observer!r} needs a controller (controller='flc', "
                             f"'feedforward' or 'adaptive')")
    v = _values("vane_pump_servo", VANE_PUMP_SERVO_DEFAULTS, overrides)
    if not isinstance(valve_dynamics, bool):
        raise ParameterError(f"vane_pump_servo: valve_dynamics must be True or False, got {valve_dynamics!r}")
    if edge not in EDGES:
        raise ParameterError(f"vane_pump_servo: edge must be one of {', '.join(map(repr, EDGES))}, got {edge!r}")
    if valve_dynamics and edge != "both":
        raise ParameterError(f"vane_pump_servo: edge={edge!r} (an affine design edge) needs valve_dynamics=False; "
                             f"with valve dynamics the solenoid force enters affinely through the full valve "
                             f"(edge='both')")
    c = Circuit("vane_pump_servo", fluid=Fluid(eta=v["eta"]), description=__doc__)
    tank = c.add("tank", Tank(p=v["p_T"]))
    ring, line, chamber = add_servo_pump(c, tank, v, load=Orifice(A=v["A_load"]))
    # start at the ring held at q_start (the design point of the laws), chamber balancing it
    start = design_equilibrium(ring_position_for_flow(v["q_start"], **v), **v)
    ring.set_start("flange.s", start[RING_POSITION])
    line.set_start("port.p", start[LINE_PRESSURE])
    chamber.set_start("port.p", start[CHAMBER_PRESSURE] + (v["dp_S0"] if edge == "both" else 0.0))
    if edge == "both":
        valve_kw = dict(geometry="rectangular", leakage=True, D=v["D_V"], u_PA=v["u_V"], u_AT=v["u_V"],
                        dr=v["dr_V"], dp_t=v["dp_t"])
        if valve_dynamics:
            servo = c.add("servo", SpoolValve3Way(position="flange", **valve_kw))
            spool = c.add("spool", SpoolBody(m=v["m_V"], d=v["d_V"], c=v["k_V"], F0=0.0, A_F=0.0,
                                             x_min=-v["x_Vmax"], x_max=v["x_Vmax"], p_back=v["p_T"]))
            solenoid = c.add("solenoid", Force())
            c.connect(spool.flange, servo.flange, solenoid.flange)
            c.connect(spool.feedback, tank.port)
        else:
            servo = c.add("servo", SpoolValve3Way(position="signal", **valve_kw))
        c.connect(line.port, servo.P)
        c.connect(chamber.port, servo.A)
        c.connect(tank.port, servo.T)
    else:
        edge_kw = dict(D=v["D_V"], u=v["u_V"], dp_t=v["dp_t"])
        names = {"drop": ("servo",), "rise": ("servo",), "ideal": ("servo_drop", "servo_rise")}[edge]
        kinds = ("drop", "rise") if edge == "ideal" else (edge,)
        for name, kind in zip(names, kinds):
            if kind == "drop":
                servo = c.add(name, ActiveEdge(direction=1, **edge_kw))
                c.connect(line.port, servo.a)
                c.connect(chamber.port, servo.b)
            else:
                servo = c.add(name, ActiveEdge(direction=-1, **edge_kw))
                c.connect(chamber.port, servo.a)
                c.connect(tank.port, servo.b)
    c.metadata.update(t_end=0.1, n_points=1001, solver="cvodes",
                      plot=[LINE_PRESSURE, CHAMBER_PRESSURE, RING_POSITION],
                      csv=[LINE_PRESSURE, CHAMBER_PRESSURE, RING_POSITION, "ring.v", "ring.outlet.q", "load.a.q"],
                      sources={k: d[2] for k, d in VANE_PUMP_SERVO_DEFAULTS.items()})
    return c
