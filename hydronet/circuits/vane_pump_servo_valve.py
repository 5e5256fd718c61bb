"""Flow control of the servo-valve vane pump *with* valve dynamics: a relative-degree-5 exact
linearization from the solenoid force to the cam-ring position (thesis chapter 8, reference
section 8 [R]).

Plant: ``vane_pump_servo(valve_dynamics=True)``, the full leaky, overlapped valve driven by a
spool of mass ``m_V`` on its centring spring ``k_V`` (damping ``d_V``), the solenoid force ``F_M``
(``solenoid.u``) entering the spool's equation linearly::

    F_M -> v_V' -> x_V' -> Q_V(x_V, p_1, p_S) -> p_S' -> v_S' -> x_S'        (relative degree 5)

Why not linearize the plant directly: ``L_g L_f^4 h = b(x) dQ_V/dx_V / m_V`` (``b`` the chamber's
flow-to-jerk gain) and inside the overlap the real valve passes only leakage, so ``dQ_V/dx_V`` is
almost zero there (and jumps at each corner, reference 2.2): the linearizing force grows without
bound exactly where the loop holds, and the solver stalls (measured by an earlier session).

Design model [R]: the same pump, chamber and spool with a **smooth two-edge ideal valve without
overlap** (:class:`IdealServoValve`) in the *opening coordinate* ``s``::

    Q_V = gamma_F*pi*D*( pos(s)*root(p_1 - p_S) - pos(-s)*root(p_S - p_T) )       (pos: smooth max(., 0))

Its flow gain ``dQ_V/ds`` lies between the two edges' gains everywhere, so the decoupling term
never vanishes and one law serves both directions (no drop/rise switch: with the spool a state,
switching between two laws makes their Lie derivatives, which contain the edge flow and its
derivative, jump by the model flow of the overlap, ~b*gamma_F*pi*D*u_V*root(dp) in jerk). The
overlap and the leakage enter as an **offset** between the real spool position and the model's
opening, computed by :class:`EquivalentOpening`: ``s`` is the opening at which the ideal valve
passes the flow the real valve passes at the measured spool position (past the overlap
``s ~ x_V - u_V`` or ``x_V + u_V``, inside it the leakage's small equivalent opening), so the
law's ``L_f^3 h`` (the ring jerk) is exact; its rate is ``s' = (dq_real/dx_V)/(dq_ideal/ds)*v_V``
(``rate="flow"``; with ``rate="spool"``, ``s' = v_V``, the law compensates a motion of ``s`` that
does not happen inside the overlap, a term ``~(K_r - K_d)/w*v_V^2`` that diverged within 1.8 ms:
measured). The solenoid force gets the spring force of the offset and replaces the spool damping
of the motion the law does not see (``v_V - s'``, non-zero only inside the overlap) by
``c_band``::

    F_M = F_law + k_V*(x_V - s) + (d_V - c_band)*(v_V - s')

so that outside the overlap the real spool accelerates as the model's does. Inside the overlap
the ring does not respond to the spool, and the law crosses it on the force its ring error asks
for, damped by ``c_band`` (5 N s/m; 50 crossed too slowly to leave the overlap within 50 ms, 2
overshot by 21 % of the step, 10 and 15 stalled the solver: measured).

Measured (default poles, ``c_band`` = 5; commands in the session report): steps 24 -> 36 l/min
rise (10-90 %) 11.4 ms, overshoot 14.4 %, steady error +4.8 %; 36 -> 24 l/min 14.9 ms after a
28.8 ms delay, no overshoot, +2.7 %; a ramp 24 -> 36 l/min over 50 ms lags 5.9 l/min and ends at
+4.9 %. The steady offset: the spool parks inside the overlap, where only leakage flows, and the
law holds with the bias of its model (the line's leakage is not in it) balanced by a ring error.
The r = 3 law on the same plant reaches 30.2 of 36 l/min in 100 ms and does not come back down
(+57 % at the end of the down step). Smaller steps are worse: 24 -> 30 l/min at 5 ms takes 25 ms to
cross the overlap (the ring error, hence the force, is smaller), then the flow runs on to
35.3 l/min while the reference is back at 24 (40 ms) and stays there at 80 ms: with these
poles the loop is not fit for use on the real valve (and the law on the observer's estimate
stalls within 1-4 ms from 1 %, 5 % and 20 % start errors).

**Use** :func:`valve_column_poles` **on the real valve.** The default poles make the law cancel the
plant's 2.2 kHz oil column and 151 Hz spool, which it cannot do through the overlap. Leaving both
pairs where the plant has them and moving only the free integrator to -300 1/s (the same cure as
the r = 3 loop's ``column_poles``) turns the law into a near ring-position feedback on the
solenoid: 24 -> 36 -> 18 l/min steps end within 0.05 % of each setting (+0.045 %, -0.015 %
measured), no overshoot, and the same on the observer's estimate started 20 % off
(``tests/test_control_servo_valve_dynamics.py``; filter pole -300 1/s, so slower: 35.76 of 36 l/min
35 ms after the step).

Observer: :class:`~hydronet.control.observers_multi.PlacedGainObserver` on the full plant model measuring the ring position, the
line pressure and the spool position (an LVDT), gain placed at the hold with the plant's
oil-column pair kept and the four other modes at -5000 .. -6001 1/s.
"""
from __future__ import annotations

import functools
import math
from typing import Any, Sequence

import casadi as ca
import numpy as np

from ..circuit import Circuit
from ..components import Fluid, Force, Orifice, SpoolBody, Step, Tank
from ..core import Component, Eq, Flange, HydraulicPort, Parameter, RealInput, RealOutput, positive_part, reg_root
from ..control.observers_multi import PlacedGainObserver
from ..errors import ParameterError
from .vane_pump import _values
from .vane_pump_servo import (CHAMBER_PRESSURE, ServoEdgeLaws, LINE_PRESSURE, RING_POSITION, SOLENOID_INPUT,
                              VANE_PUMP_SERVO_DEFAULTS, add_servo_pump, design_equilibrium, hold_point,
                              ring_position_for_flow, vane_pump_servo)

__all__ = ["IdealServoValve", "EquivalentOpening", "valve_design_circuit", "valve_design_model",
           "valve_plant_model", "vane_pump_servo_valve_loop", "SPOOL_POSITION", "SPOOL_VELOCITY", "STATES",
           "DEFAULT_POLES", "DEFAULT_OBSERVER_POLES", "valve_column_poles"]

SPOOL_POSITION = "spool.flange.s"
#: how EquivalentOpening makes the model spool's velocity: the opening's rate or the spool's own
RATES = ("flow", "spool")
SPOOL_VELOCITY = "spool.v"
#: the states of the plant with valve dynamics and of the design model (same paths)
STATES = (RING_POSITION, "ring.v", LINE_PRESSURE, CHAMBER_PRESSURE, SPOOL_POSITION, SPOOL_VELOCITY)
#: ring poles as the r = 3 law (-300 1/s, triple) and two spool poles beyond the 151 Hz spool
DEFAULT_POLES = (-300.0, -300.0, -300.0, -2000.0, -2000.0)
#: observer: the oil column's own pair kept (24 l/min hold), the slow modes moved beyond its decay
DEFAULT_OBSERVER_POLES = (-2475.68 + 13529.8j, -2475.68 - 13529.8j, -5000.0, -5001.0, -6000.0, -6001.0)


# --------------------------------------------------------------------------------------------
# components


class IdealServoValve(Component):
    """Smooth two-edge ideal servo valve without overlap, spool position from a flange: the design
    model of the relative-degree-5 law (module docstring, reference 2.2 without the clearance [R])::

        q_PA = gamma_F*pi*D*pos(s)*root(p_P - p_A)       (P -> A, opens with +s)
        q_AT = gamma_F*pi*D*pos(-s)*root(p_A - p_T)      (A -> T, opens with -s)

    ``pos(s) = (s + sqrt(s^2 + w^2))/2`` and ``pos(s) - pos(-s) = s`` exactly, so the flow into A
    is affine in ``s`` on either side and its gain ``dq/ds`` lies between the two edges' gains (it
    never vanishes: a well-defined relative degree everywhere). ``root`` is the regularized root
    (:func:`hydronet.core.reg_root`, transition ``dp_t``). The spool feels no flow force.

    Ports
    -----
    P, A, T : HydraulicPort
        Supply, consumer (the actuator chamber), tank.
    flange : Flange
        The spool: its position ``s`` is the opening [m]; no reaction force.

    Parameters
    ----------
    D : float
        Spool diameter [m] (edge width ``pi*D``), > 0, default 6e-3.
    w : float
        Smoothing width of ``pos`` [m], > 0, default 1e-7.
    dp_t : float
        Transition pressure of the regularized root [Pa], > 0, default 1e3.
    """

    uses_fluid = True
    P = HydraulicPort("supply")
    A = HydraulicPort("consumer (actuator chamber)")
    T = HydraulicPort("tank")
    flange = Flange("spool: position = opening s [m]; no reaction force")
    D = Parameter(6e-3, "m", positive=True, description="spool diameter")
    w = Parameter(1e-7, "m", positive=True, description="smoothing width of the edge openings")
    u = Parameter(0.0, "m", bounds=(0.0, None), description="overlap of both edges (0: critically lapped)")
    dp_t = Parameter(1e3, "Pa", positive=True, description="transition pressure of the regularized root")

    def equations(self) -> list[Eq]:
        s = self.flange.s
        k = self.fluid.gamma() * math.pi * self.D
        q_pa = k * positive_part(s - self.u, self.w) * reg_root(self.P.p - self.A.p, self.dp_t)
        q_at = k * positive_part(-s - self.u, self.w) * reg_root(self.A.p - self.T.p, self.dp_t)
        return [Eq(self.P.q, q_pa), Eq(self.T.q, -q_at), Eq(self.A.q, q_at - q_pa), Eq(self.flange.f, 0)]


class EquivalentOpening(ServoEdgeLaws):
    """The overlap (and leakage) as an offset between the real spool and the design model's
    opening, and the solenoid force of that offset (module docstring) [R].

    ``s`` solves ``q_ideal(s) = q_real(x)``: the ideal valve of :class:`IdealServoValve` passes
    the flow that the real valve (:func:`~hydronet.components.edge_laws.rectangular_flow`, both
    rectangular edges with the thesis' leakage, reference 2.2, 2.7) passes at the measured spool
    position ``x`` and pressures. ``q_ideal`` is monotone in ``s``, so the compiler's Newton
    iteration finds one root (a tear variable). The model spool's velocity is the measured one
    and the force is ``F = F_law + k_V*(x - s) + d_V*(v - s_dot)``.

    Ports
    -----
    x, v : RealInput
        Spool position [m] and velocity [m/s] (measured or estimated).
    p_1, p_S : RealInput
        Line and chamber pressure [Pa].
    F_law : RealInput
        Force the law asks for the model's spool [N].
    s, s_dot : RealOutput
        Equivalent opening [m] and its rate [m/s] (the law's spool states).
    F : RealOutput
        Solenoid force [N].

    Parameters
    ----------
    u, D, dr, gamma_F, eta, p_T, dp_t : float
        The real valve's overlap, geometry and fluid values
        (:class:`~hydronet.circuits.vane_pump_servo.ServoEdgeLaws`).
    w : float
        Smoothing width of the ideal valve [m], > 0, default 1e-7.
    k_V, d_V : float
        Spool spring [N/m] (default 9000) and damping [N s/m] (default 13), >= 0.
    """

    x = RealInput("spool position [m]", unit="m", nominal=1e-4)
    v = RealInput("spool velocity [m/s]", unit="m/s", nominal=0.01)
    p_1 = RealInput("line pressure [Pa]", unit="Pa", nominal=1e6)
    p_S = RealInput("chamber pressure [Pa]", unit="Pa", nominal=1e6)
    F_law = RealInput("force the law asks for the model spool [N]", unit="N", nominal=1.0)
    s = RealOutput("equivalent opening [m]", unit="m", nominal=1e-4)
    s_dot = RealOutput("rate of the equivalent opening [m/s]", unit="m/s", nominal=0.01)
    F = RealOutput("solenoid force [N]", unit="N", nominal=1.0)
    w = Parameter(1e-7, "m", positive=True, description="smoothing width of the ideal valve")
    k_V = Parameter(9000.0, "N/m", bounds=(0.0, None), description="spool centring spring")
    d_V = Parameter(13.0, "N*s/m", bounds=(0.0, None), description="spool damping")
    c_band = Parameter(5.0, "N*s/m", bounds=(0.0, None),
                       description="damping of the spool motion the law does not see (inside the overlap)")

    def __init__(self, *, rate: str = "flow", **kwargs: Any) -> None:
        if rate not in RATES:
            raise ParameterError(f"EquivalentOpening: rate must be one of {', '.join(map(repr, RATES))}, got {rate!r}")
        self.rate = rate
        super().__init__(**kwargs)

    def equations(self) -> list[Eq]:
        q_real = self.chamber_flow(self.x, self.p_1, self.p_S)
        k = self.gamma_F * math.pi * self.D
        s = self.s
        q_ideal = k * (positive_part(s, self.w) * reg_root(self.p_1 - self.p_S, self.dp_t)
                       - positive_part(-s, self.w) * reg_root(self.p_S - self.p_T, self.dp_t))
        if self.rate == "spool":
            s_dot = self.v.value
        else:
            # ds/dt at frozen pressures: (dq_real/dx) v / (dq_ideal/ds); the pressure terms cancel
            # to first order where both valves pass the same flow through the same root law
            s_dot = ca.jacobian(q_real, self.x.value) * self.v / ca.jacobian(q_ideal, s.value)
        return [Eq(q_ideal, q_real), Eq(self.s_dot, s_dot),
                Eq(self.F, self.F_law + self.k_V * (self.x - s) + (self.d_V - self.c_band) * (self.v - self.s_dot))]


# --------------------------------------------------------------------------------------------
# design and plant models (compiled once per setting)


def _split(overrides: dict[str, float]) -> tuple[dict[str, float], float]:
    kw = dict(overrides)
    w = float(kw.pop("w_V", 1e-7))
    if not w > 0:
        raise ParameterError(f"vane_pump_servo_valve: w_V (smoothing width of the ideal valve) must be > 0 m, "
                             f"got {w!r}")
    return kw, w


def valve_design_circuit(w_V: float = 1e-7, overlap: bool = False, **overrides: float) -> Circuit:
    """The design model of the relative-degree-5 law: the servo pump (``add_servo_pump``, load
    orifice), the spool (``SpoolBody``: ``m_V``, ``k_V``, ``d_V``, stops ``+-x_Vmax``, no preload or
    feedback area), the solenoid ``Force`` and the :class:`IdealServoValve` (smoothing ``w_V`` [m]).
    Input ``solenoid.u`` [N], output ``ring.flange.s``; the same state paths as the plant
    (``STATES``); start: the ring held at ``q_start``, spool centred.

    Parameters
    ----------
    w_V : float
        Smoothing width of the ideal valve [m], default 1e-7.
    overlap : bool
        False (default): the critically lapped ideal valve of the law. True: both ideal edges
        covered by ``u_V`` (the plant's overlap kept in the model; inside it only the smoothing
        ``w_V`` gives the valve a gain: a law designed on it and fed the real spool position stalled
        the solver within 0.8 ms with ``w_V`` = 25 and 50 um, measured).
    **overrides : float
        Keys of ``VANE_PUMP_SERVO_DEFAULTS``.
    """
    if not w_V > 0:
        raise ParameterError(f"valve_design_circuit: w_V (smoothing width of the ideal valve) must be > 0 m, "
                             f"got {w_V!r}")
    v = _values("valve_design_circuit", VANE_PUMP_SERVO_DEFAULTS, overrides)
    c = Circuit("vane_pump_servo_valve_design", fluid=Fluid(eta=v["eta"]))
    tank = c.add("tank", Tank(p=v["p_T"]))
    ring, line, chamber = add_servo_pump(c, tank, v, load=Orifice(A=v["A_load"]))
    start = design_equilibrium(ring_position_for_flow(v["q_start"], **v), **v)
    ring.set_start("flange.s", start[RING_POSITION])
    line.set_start("port.p", start[LINE_PRESSURE])
    chamber.set_start("port.p", start[CHAMBER_PRESSURE])
    valve = c.add("servo", IdealServoValve(D=v["D_V"], w=w_V, dp_t=v["dp_t"], u=v["u_V"] if overlap else 0.0))
    spool = c.add("spool", SpoolBody(m=v["m_V"], d=v["d_V"], c=v["k_V"], F0=0.0, A_F=0.0, x_min=-v["x_Vmax"],
                                     x_max=v["x_Vmax"], p_back=v["p_T"]))
    solenoid = c.add("solenoid", Force())
    c.connect(spool.flange, valve.flange, solenoid.flange)
    c.connect(spool.feedback, tank.port)
    c.connect(line.port, valve.P)
    c.connect(chamber.port, valve.A)
    c.connect(tank.port, valve.T)
    return c


def _key(overrides: dict[str, float]) -> tuple:
    return tuple(sorted((k, float(val)) for k, val in overrides.items()))


@functools.lru_cache(maxsize=8)
def _design(key: tuple) -> Any:
    from .. import compile as hn_compile
    from ..control import affine
    kw, w = _split(dict(key))
    return affine(hn_compile(valve_design_circuit(w_V=w, **kw)), [SOLENOID_INPUT], [RING_POSITION])


def valve_design_model(**overrides: float) -> Any:
    """The affine design model (``AffineModel``) of :func:`valve_design_circuit`: input the
    solenoid force, output the ring position, relative degree 5 (cached per setting; ``w_V`` and
    the keys of ``VANE_PUMP_SERVO_DEFAULTS``)."""
    return _design(_key(overrides))


@functools.lru_cache(maxsize=8)
def _plant(key: tuple) -> Any:
    from .. import compile as hn_compile
    from ..control import affine
    kw, _ = _split(dict(key))
    system = hn_compile(vane_pump_servo(valve_dynamics=True, **{"dp_S0": 0.0, **kw}))
    return affine(system, [SOLENOID_INPUT], [RING_POSITION, LINE_PRESSURE, SPOOL_POSITION])


def valve_plant_model(**overrides: float) -> Any:
    """The plant with valve dynamics (full valve) as an ``AffineModel`` with three measurements,
    ring position, line pressure and spool position (an LVDT): the observer's model (cached)."""
    return _plant(_key(overrides))


@functools.lru_cache(maxsize=8)
def _hold(key: tuple) -> Any:
    kw, _ = _split(dict(key))
    v = _values("vane_pump_servo_valve_loop", VANE_PUMP_SERVO_DEFAULTS, kw)
    return hold_point(valve_plant_model(**dict(key)).system, v["q_start"], **kw)


def valve_column_poles(slow: float = -300.0, **overrides: float) -> tuple[complex, ...]:
    """Error poles of the r = 5 law that leave the plant's own modes where they are [R]: the
    2.2 kHz oil-column pair and the 151 Hz spool pair of the design model's linearization at the
    hold, and ``slow`` in place of its free integrator (the ring integrating the valve flow).

    The analogue of :func:`~hydronet.circuits.vane_pump_servo_loop.column_poles` for the
    relative-degree-5 chain. ``DEFAULT_POLES`` ((-300)^3, (-2000)^2) make the law cancel the
    column and the spool, which the real valve's overlap and leakage do not let it do (steady
    offsets of +2.7..4.8 %, the law on the observer's estimate stalls: module docstring); with
    these poles the law is nearly a ring-position feedback on the solenoid, and the loop tracks
    the real valve (measured: 24 -> 36 -> 18 l/min steps end within 0.05 %, also on the
    observer's estimate started 20 % off; ``tests/test_control_servo_valve_dynamics.py``). Give
    the reference filter explicitly with them (e.g. ``filter_pole=-300``): its default, the
    fastest placed pole, would be the column's.

    Parameters
    ----------
    slow : float
        The pole that replaces the integrator [1/s], real, < 0, default -300.
    **overrides : float
        Settings of ``vane_pump_servo`` (and ``w_V``).

    Returns
    -------
    tuple of complex
        ``(slow, column pair, spool pair)`` [1/s].

    Raises
    ------
    ParameterError
        ``slow`` not a finite negative number.
    ModelError
        The linearization at the hold does not have two oscillatory pairs (another design).
    """
    from ..errors import ModelError
    if not (np.isfinite(slow) and slow < 0):
        raise ParameterError(f"valve_column_poles: slow must be a finite negative pole [1/s], got {slow!r}")
    m = valve_design_model(**overrides)
    op = _hold(_key(overrides))
    plant_states = valve_plant_model(**overrides).system.states
    x = np.array([float(op.x[plant_states.index(st)]) for st in m.states])
    xs, us = ca.SX.sym("x", m.nx), ca.SX.sym("u")
    jac = ca.Function("valve_column_a", [xs, us], [ca.jacobian(m.f(xs, m.p_default) + m.g(xs, m.p_default) * us, xs)])
    ev = np.linalg.eigvals(np.asarray(jac(x, float(op.u[0])), dtype=float))
    upper = sorted((e for e in ev if e.imag > 1e-6 * abs(e)), key=lambda e: -abs(e))
    if len(upper) != 2:
        raise ModelError(f"valve_column_poles: expected the oil-column and the spool pair in the design model's "
                         f"linearization at the hold, got eigenvalues {np.array2string(ev, precision=4)}")
    return (complex(slow),) + tuple(c for e in upper for c in (complex(e), complex(e.conjugate())))


# --------------------------------------------------------------------------------------------
# the loop


def vane_pump_servo_valve_loop(*, reference: Any = None, poles: Sequence[complex] = DEFAULT_POLES,
                               filter_pole: float | None = None, observer: bool = False,
                               observer_poles: Sequence[complex] = DEFAULT_OBSERVER_POLES,
                               observer_error: float = 0.2, observer_in_loop: bool = True, rate: str = "flow",
                               **overrides: float) -> Circuit:
    """Closed loop of ``vane_pump_servo(valve_dynamics=True)`` with the relative-degree-5 law
    (module docstring): plant, :class:`EquivalentOpening`, the law, reference, optional observer.

    Parameters
    ----------
    reference : Component, optional
        Ring-position reference (output ``y`` [m]; ``vane_pump_servo_loop.flow_reference`` makes one
        from flow settings); default: held at the start point.
    poles : sequence of complex
        The five poles of the ring-position error [1/s], default ``DEFAULT_POLES``.
    filter_pole : float, optional
        Pole of the law's fifth-order reference filter [1/s] (default: the fastest placed pole, see ``FeedbackLinearization``).
    observer : bool
        False (default): every state measured (ideal taps). True:
        :class:`~hydronet.control.observers_multi.PlacedGainObserver` on the full plant model
        (:func:`valve_plant_model`) measuring the ring position, the line pressure and the spool
        position, gain placed at the hold (``observer_poles``).
    observer_poles : sequence of complex
        Six observer error poles [1/s] at the hold, default ``DEFAULT_OBSERVER_POLES``.
    observer_error : float
        Relative error of the observer's start: the pressures ``(1 + observer_error)`` times the
        plant's, the ring velocity ``observer_error*0.01`` m/s, the spool velocity
        ``observer_error*0.01`` m/s; the measured ring and spool positions start at their
        measurements. Default 0.2.
    observer_in_loop : bool
        True (default): the law runs on the estimate (stalls: module docstring); False: on the
        measured states, the observer beside it.
    rate : {"flow", "spool"}
        How :class:`EquivalentOpening` makes the model spool's velocity (module docstring).
    **overrides : float
        Settings of ``vane_pump_servo`` and ``w_V`` (smoothing width of the design valve [m]).

    Returns
    -------
    Circuit
        The plant's components under their names, plus ``law``
        (:class:`~hydronet.control.FeedbackLinearization`), ``opening``
        (:class:`EquivalentOpening`), ``ref`` and, with an observer, ``observer``. The plant starts
        at the hold of ``q_start`` (:func:`~hydronet.circuits.vane_pump_servo.hold_point`).
    """
    from .. import control as ctl
    from ..control.taps import tapped_copy

    kw, w = _split(overrides)
    v = _values("vane_pump_servo_valve_loop", VANE_PUMP_SERVO_DEFAULTS, kw)
    if not isinstance(observer, bool):
        raise ParameterError(f"vane_pump_servo_valve_loop: observer must be True or False, got {observer!r}")
    model = valve_design_model(**overrides)
    law = ctl.FeedbackLinearization(model, poles=list(poles),
                                    filter_poles=None if filter_pole is None else [float(filter_pole)])
    plant = vane_pump_servo(valve_dynamics=True, **{"dp_S0": 0.0, **kw})
    op = _hold(_key(overrides))
    system = valve_plant_model(**overrides).system
    x_hold = {s: float(op.x[system.states.index(s)]) for s in STATES}
    for path in STATES:
        owner, local = path.split(".", 1)
        plant.components[owner].set_start(local, x_hold[path])

    measured = [RING_POSITION, LINE_PRESSURE, SPOOL_POSITION] if observer and observer_in_loop else list(STATES)
    loop, taps = tapped_copy(plant, measured, "vane_pump_servo_valve_flc")
    loop.add("law", law)
    opening = loop.add("opening", EquivalentOpening(u=v["u_V"], D=v["D_V"], dr=v["dr_V"], eta=v["eta"], p_T=v["p_T"],
                                                    dp_t=v["dp_t"], w=w, k_V=v["k_V"], d_V=v["d_V"],
                                                    rate=rate))
    loop.connect(law.input_port(0), opening.F_law)
    loop.connect(opening.F, loop.components["solenoid"].u)
    loop.connect(opening.s, law.state_port(SPOOL_POSITION))
    loop.connect(opening.s_dot, law.state_port(SPOOL_VELOCITY))
    ref = reference if reference is not None else Step(offset=x_hold[RING_POSITION], height=0.0)
    loop.add("ref", ref)
    loop.connect(ref.y, law.reference_ports(0)[0])

    def feed(signals: dict[str, Any]) -> None:
        for path in (RING_POSITION, "ring.v", LINE_PRESSURE, CHAMBER_PRESSURE):
            extra = {LINE_PRESSURE: [opening.p_1], CHAMBER_PRESSURE: [opening.p_S]}.get(path, [])
            loop.connect(signals[path], law.state_port(path), *extra)
        loop.connect(signals[SPOOL_POSITION], opening.x)
        loop.connect(signals[SPOOL_VELOCITY], opening.v)

    if not (observer and observer_in_loop):
        feed(taps)
    if observer:
        om = valve_plant_model(**overrides)
        x0 = np.array([x_hold[s] for s in om.states]) * (1.0 + observer_error)
        for path in ("ring.v", SPOOL_VELOCITY):
            x0[om.states.index(path)] = observer_error * 0.01
        for path in (RING_POSITION, SPOOL_POSITION):
            x0[om.states.index(path)] = x_hold[path]          # start at their measurements
        obs = loop.add("observer", PlacedGainObserver(om, poles=list(observer_poles), x0=x0, at=op, u=[float(op.u[0])]))
        loop.connect(opening.F, obs.input_port(0))
        for k, path in enumerate(om.outputs):
            loop.connect(taps[path], obs.measurement_port(k))
        if observer_in_loop:
            feed({s: obs.estimate_port(s) for s in om.states})
    loop.metadata.update(t_end=0.11, n_points=1101, solver="cvodes",
                         plot=[RING_POSITION, LINE_PRESSURE, CHAMBER_PRESSURE, SPOOL_POSITION])
    return loop
