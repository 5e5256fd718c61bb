"""A transmission hydraulic: servo-valve vane pump, line, pressure control valve and clutch, and a
secondary (lubrication and cooling) consumer; the MIMO plant of thesis chapter 9 (reference
section 9 [R]: the thesis text of that chapter is not available, the circuit and every value
not taken from the chapter 3, 4 and 8 circuits are reconstructed).

Structure (pressures absolute; forces use gauge pressures against the tank)::

    pump (vane_pump_servo, ch. 8) --> line p_1 --+--> secondary orifice --> tank   (q_sec, output 2)
          ^ servo valve servo.x (input 1)        +--> demand w (unknown load)  --> tank
                                                 +--> PCV (ch. 3, valve.F_M input 2) --> clutch p_K (output 1)
                                                                                          +--> clutch_leak w_K

* Pump [R, ch. 8]: the Table 6.2 vane pump whose actuator chamber is fed by a three-way servo
  valve (components and defaults of :mod:`hydronet.circuits.vane_pump_servo`, reused), equations
  (8.1)-(8.3) there. ``servo="valve"`` (default, the simulation plant): the full valve with both
  rectangular edges and leakage, but an overlap of 5 um instead of chapter 8's 50 um (a nearly
  critically lapped servo valve: with 50 um the spool holds inside a dead band where the design
  edge below is far off, and the flow loop hunts: ~1 % residual error after a demand step);
  ``servo="ideal"``: the design model, one
  :class:`~hydronet.circuits.vane_pump_servo.ActiveEdge` (drop law ``Q_V = gamma*pi*D_V*(x_V -
  u_V)*sqrt(p_1 - p_S)``, affine in ``x_V``, continued through the overlap) from which the control
  law is derived, with an extra :class:`LoadDemand` ``servo_bias`` on the chamber: the part of the
  real valve's flow the affine edge misses (dead band, leakage, vent edge), estimated as a load.
  ``servo="compensated"``: the full valve (``servo_valve``) behind the overlap compensation
  :class:`~hydronet.circuits.transmission_overlap.OverlapInverse` (``servo``), which inverts
  the real edge laws for the flow the law asks of its ideal edge (chapter 8's ``EdgeSelector``
  with one law): the plant that runs with chapter 8's 50 um overlap (``u_V=5e-5``). Measured
  with 50 um (``examples/transmission_control.py``, DOB with the flow sensor): steps reach
  100.0 % with 6.3 % / 8.9 % cross-coupling, a demand step leaves < 1e-4 % error; the plain
  valve with 50 um: 96 % / 111 % of the steps, 17 % / 22 % cross-coupling, +0.3 % / +0.8 %
  steady error and ~0.1 % hunting.
* Pressure control valve [R, ch. 3]: :class:`~hydronet.components.PressureControlValve` with the
  ``PCV_DEFAULTS`` of ``pressure_control_valve`` (triangular notches, 0.5 mm overlap, leakage),
  supply from the line, its output straight into the clutch chamber (no feed orifice: the clutch
  pressure is the controlled pressure): ``m*x'' + d*x' + c*x = F_M - A_F*(p_K - p_T) - F0``.
* Clutch [R, ch. 4]: :class:`~hydronet.components.Clutch` (``CLUTCH_DEFAULTS`` of
  ``clutch_actuation``) with a rotary-seal leakage ``G_leak`` so that the valve's supply edge is
  open at a held pressure (a spool holding inside its overlap leaves the pressure loop only
  the leakage flow gain).
* Secondary consumer [R]: an orifice ``secondary`` (area ``A_sec``) from the line to tank; its
  flow ``q_sec = gamma_F*A_sec*sqrt(p_1 - p_T)`` (``secondary.a.q``) is output 2, measured by a
  flow sensor (a tap on ``secondary.a.q``). The design model with ``consumer="estimated"``
  makes the area a state (``secondary.area``,
  :mod:`hydronet.circuits.transmission_consumer`) that the observers estimate from that sensor:
  with the nominal orifice law instead the law infers ``q_sec`` from the line pressure and a
  +-20 % area leaves a +-20 % flow error (measured -19.99 % / +20.00 %); with the area
  estimated the steady q_sec error is below 0.02 % and the p_K error below 0.08 % (DOB and PI
  observer after 0.3 s, ``tests/test_control_disturbance.py``).
* Unknown loads [R]: :class:`LoadDemand` ``demand`` (an extra draw from the line: other
  consumers, line leakage) and ``clutch_leak`` (extra clutch leakage), each a slowly varying state
  ``w' = (w_set - w)/tau`` whose set value a disturbance step changes; the control design treats
  ``w`` as constant (``tau`` large in the design model) and estimates it
  (:mod:`hydronet.control.disturbance`).

Relative degrees and dead bands [R]. The PCV spool velocity enters the clutch balance (the
feedback chamber's displacement ``A_F*x'``), so ``F_M`` reaches ``p_K''``; the servo draws from the
line, so ``x_V`` reaches ``q_sec'`` directly. The control design extends the servo input by one
integrator (``affine(..., extend=["servo.x"])``, the law commands the spool velocity, a smooth
spool); the vector relative degree of ``(p_K, q_sec)`` is then ``(2, 2)`` and the decoupling
matrix

    A = [[0, a_KF], [a_qV, 0]],   det A = -a_KF*a_qV,

``a_KF = dp_K''/dF_M ~ dQ_PA/dx`` (PCV flow gain), ``a_qV = dq_sec''/dx_V' ~ dQ_V/dx_V`` (servo flow
gain); without the extension it is ``(2, 1)`` with ``A = [[a_KV, a_KF], [a_qV, 0]]``, same
determinant. The PCV column ``a_KF = (A_F/m_V)*E/V_K`` never vanishes (the feedback piston's
displacement reaches ``p_K''`` open or covered). ``A`` is singular where the servo valve has no
flow gain *from the line*: inside its overlap (ideal edges: ``a_qV = 0``, refused; leakage
model: the laminar gap's slope, ~1e-3 of the open gain) and on the whole vent side
``x_V < -u_V`` (the tank edge draws nothing from the line). Measured with 50 um
(:mod:`hydronet.circuits.transmission_deadband`, p_K = 11 bar, q_sec = 21 l/min):
``a_qV`` = -63.2 past the supply edge (closed form ``-(dq_sec/dp_1)*(E/V_10)*gamma_F*pi*D*
sqrt(p_1 - p_S)`` = -63.22), -0.044 at the centre, -0.011 at ``-u_V``, -0.005 at ``-2*u_V``
(leakage) and exactly 0 there with ideal edges; 0 also at ``x_V = u_V`` exactly (the truncated
cone's slope vanishes at the closing point). ``check_decoupling`` refuses such points, naming
the dead band; the compensated plant keeps the law on the ideal edge's constant gain.
"""
from __future__ import annotations

from typing import Any, Iterable

from ..circuit import Circuit
from ..components import Clutch, Fluid, Orifice, PressureControlValve, SpoolValve3Way, Tank
from ..core import Component, Eq, HydraulicPort, Parameter, Variable, der
from ..errors import ParameterError
from .clutch_actuation import CLUTCH_DEFAULTS
from .pressure_control_valve import PCV_DEFAULTS
from .registry import register
from .transmission_consumer import AREA_STATE as SECONDARY_AREA
from .transmission_consumer import EstimatedOrifice
from .transmission_overlap import OverlapInverse
from .vane_pump import _values
from .vane_pump_servo import (VANE_PUMP_SERVO_DEFAULTS, ActiveEdge, add_servo_pump, design_equilibrium,
                              ring_position_for_flow)

__all__ = ["transmission", "TRANSMISSION_DEFAULTS", "LoadDemand", "with_start", "operating_point", "SERVO_INPUT",
           "SOLENOID_INPUT",
           "CLUTCH_PRESSURE", "SECONDARY_FLOW", "LINE_PRESSURE", "DEMAND", "CLUTCH_LEAK", "SERVO_BIAS", "SERVO_MODELS",
           "CONSUMER_MODELS", "SECONDARY_AREA"]

#: paths of the inputs, outputs, the line pressure and the disturbance states
SERVO_INPUT = "servo.x"
SOLENOID_INPUT = "valve.F_M"
CLUTCH_PRESSURE = "clutch.p_K"
SECONDARY_FLOW = "secondary.a.q"
LINE_PRESSURE = "line.port.p"
DEMAND = "demand.w"
SERVO_BIAS = "servo_bias.w"
CLUTCH_LEAK = "clutch_leak.w"
SERVO_MODELS = ("valve", "ideal", "compensated")
CONSUMER_MODELS = ("orifice", "estimated")

_PUMP_KEYS = ("n", "b", "R", "z", "e_max", "delta", "alpha", "C_leak", "m_PS", "d_PS", "k_S", "F_S0", "V_10", "p_T",
              "eta", "A_S1", "A_S2", "V_S0", "d_act", "D_V", "dr_V", "dp_t")

#: defaults of ``transmission``: value, unit, source
TRANSMISSION_DEFAULTS: dict[str, tuple[float, str, str]] = {
    **{k: VANE_PUMP_SERVO_DEFAULTS[k] for k in _PUMP_KEYS},
    "u_V": (5e-6, "m", "servo valve overlap: a nearly critically lapped servo valve (chapter 8 uses 50 um; with it "
                       "the plain valve's dead band makes the flow loop hunt, servo='compensated' runs with it, see "
                       "the module docstring) [R]"),
    "q_start": (3.6e-4, "m^3/s", "pump flow of the start point (22 l/min) [R]"),
    "A_sec": (8.7e-6, "m^2", "secondary (lubrication/cooling) orifice: 21 l/min at 20 bar [R]"),
    "m_V": (PCV_DEFAULTS["m"][0], "kg", "PCV spool mass, chapter 3 [R]"),
    "d_V": (PCV_DEFAULTS["d"][0], "N*s/m", "PCV spool damping, chapter 3 [R]"),
    "c_V": (PCV_DEFAULTS["c"][0], "N/m", "PCV spring stiffness, chapter 3 [R]"),
    "F0_V": (PCV_DEFAULTS["F0"][0], "N", "PCV spring preload, chapter 3 [R]"),
    "A_F": (PCV_DEFAULTS["A_F"][0], "m^2", "PCV feedback area, chapter 3 [R]"),
    "u_PCV": (PCV_DEFAULTS["u"][0], "m", "PCV overlap of both edges, Table 2.1 [T]"),
    "x_stroke": (CLUTCH_DEFAULTS["x_stroke"][0], "m", "PCV spool stroke to either stop, chapter 4 [R]"),
    "A_K": (CLUTCH_DEFAULTS["A_K"][0], "m^2", "clutch piston area, chapter 4 [R]"),
    "F_K0": (CLUTCH_DEFAULTS["F_K0"][0], "N", "clutch return spring preload, chapter 4 [R]"),
    "c_K": (CLUTCH_DEFAULTS["c_K"][0], "N/m", "clutch return spring stiffness, chapter 4 [R]"),
    "x_fill": (CLUTCH_DEFAULTS["x_fill"][0], "m", "clutch fill stroke, chapter 4 [R]"),
    "G_leak": (2e-11, "m^3/(s*Pa)", "clutch rotary-seal leakage: 1.2 l/min at 10 bar [R]"),
    "w_line": (1e-5, "m^3/s", "unknown draw from the line (other consumers, line leakage), set value [R]"),
    "w_clutch": (1e-6, "m^3/s", "unknown extra clutch leakage, set value [R]"),
    "tau_w": (5e-3, "s", "time constant of the unknown loads (how fast a demand step arrives) [R]"),
    "p_K_start": (11e5, "Pa", "clutch pressure of the start point (filled clutch) [R]"),
}


class LoadDemand(Component):
    """An unknown, slowly varying flow drawn from a node: a load the controller does not measure
    (consumer demand, leakage), as an extra state (thesis chapter 9, reference section 9 [R])::

        port.q = w,        tau*w' = w_set - w

    The set value ``w_set`` is a parameter: a demand step is a run with another ``w_set`` started
    from the old operating point, so ``w`` moves to it with the time constant ``tau``. A design
    model gives ``tau`` a large value (``w`` constant, the disturbance model of the observers).

    Ports
    -----
    port : HydraulicPort
        The node the flow is drawn from (flow positive into this component).

    Parameters
    ----------
    w_set : float
        Set value of the drawn flow [m^3/s], default 0 (any sign: negative feeds the node).
    tau : float
        Time constant [s], > 0, default 5e-3.

    Other Parameters
    ----------------
    w : Variable (state)
        Drawn flow [m^3/s], nominal 1e-5, start 0.
    """

    port = HydraulicPort("node the flow is drawn from")
    w_set = Parameter(0.0, "m^3/s", description="set value of the drawn flow")
    tau = Parameter(5e-3, "s", positive=True, description="time constant of the load")
    w = Variable(0.0, nominal=1e-5, unit="m^3/s", description="drawn flow (unknown load)")

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.port.q, self.w), Eq(der(self.w), (self.w_set - self.w) / self.tau)]


def _add_pump(c: Circuit, tank: Any, v: dict[str, float], servo: str, leakage: bool = True) -> Any:
    """The servo-valve vane pump of ``vane_pump_servo`` (its :func:`add_servo_pump`: same components and
    names, without its load orifice) with the servo valve of ``servo`` and the start point; returns the
    line volume."""
    ring, line, chamber = add_servo_pump(c, tank, v)
    if servo in ("valve", "compensated"):
        name = "servo" if servo == "valve" else "servo_valve"
        sv = c.add(name, SpoolValve3Way(position="signal", geometry="rectangular", leakage=leakage, D=v["D_V"],
                                        u_PA=v["u_V"], u_AT=v["u_V"], dr=v["dr_V"], dp_t=v["dp_t"]))
        c.connect(line.port, sv.P)
        c.connect(chamber.port, sv.A)
        c.connect(tank.port, sv.T)
        if servo == "compensated":
            # the law's input servo.x is the ideal edge's position (overlap as offset); the inverse of
            # the real edge laws sets the real spool (chapter 8's EdgeSelector, one law)
            inv = c.add("servo", OverlapInverse(leakage=leakage, u=v["u_V"], D=v["D_V"], dr=v["dr_V"],
                                                dp_t=v["dp_t"]))
            c.connect(line.port, inv.P)
            c.connect(chamber.port, inv.A)
            c.connect(tank.port, inv.T)
            c.connect(inv.y, sv.x)
    else:
        sv = c.add("servo", ActiveEdge(direction=1, D=v["D_V"], u=v["u_V"], dp_t=v["dp_t"]))
        c.connect(line.port, sv.a)
        c.connect(chamber.port, sv.b)
        # what the affine edge misses of the real valve (dead band, leakage, the vent edge): an
        # unknown load on the chamber, estimated by the observers
        bias = c.add("servo_bias", LoadDemand(w_set=0.0, tau=v["tau_w"]))
        c.connect(chamber.port, bias.port)
    # start: the ring held at q_start with a line balanced by the secondary orifice (closed form of
    # vane_pump_servo with A_load = A_sec), the clutch filled at p_K_start
    pump_v = {k: v[k] for k in VANE_PUMP_SERVO_DEFAULTS if k in v}
    pump_v["A_load"] = v["A_sec"]
    start = design_equilibrium(ring_position_for_flow(v["q_start"], **pump_v), **pump_v)
    ring.set_start("flange.s", start["ring.flange.s"])
    line.set_start("port.p", start[LINE_PRESSURE])
    chamber.set_start("port.p", start["chamber.port.p"])
    return line


@register("transmission", "servo vane pump, line, pressure control valve and clutch, secondary consumer: the MIMO "
                          "plant of chapter 9 (inputs servo.x, valve.F_M; outputs clutch.p_K, secondary.a.q)")
def transmission(servo: str = "valve", leakage: bool = True, consumer: str = "orifice",
                 **overrides: float) -> Circuit:
    """The transmission hydraulic of thesis chapter 9 (reference section 9 [R]; module docstring).

    Default scenario: the inputs are left unconnected (system inputs ``servo.x`` [m] and
    ``valve.F_M`` [N], both 0 by default: servo spool centred, no solenoid force). The run starts
    with the ring held at ``q_start`` and the clutch filled at ``p_K_start``; the PCV spool goes to
    its rest stop and vents the clutch, the covered servo valve lets the ring drift to full flow,
    and the line settles where the secondary orifice takes the flow. The inputs are meant to be
    closed by a controller (``hydronet.control``; ``examples/transmission_control.py``).

    Parameters
    ----------
    servo : {"valve", "ideal", "compensated"}
        "valve" (default): the full three-way servo valve (simulation plant). "ideal": the affine
        design edge (:class:`~hydronet.circuits.vane_pump_servo.ActiveEdge`) for the control law;
        ``demand.tau`` and ``clutch_leak.tau`` should then be made large (constant loads).
        "compensated": the full valve (component ``servo_valve``) driven by the overlap
        compensation :class:`~hydronet.circuits.transmission_overlap.OverlapInverse` (component
        ``servo``, input ``servo.x`` = the ideal edge's position): the plant for a law designed
        on the ideal edge with the chapter-8 overlap of 50 um (``u_V=5e-5``); needs ``leakage=True``.
    leakage : bool
        The thesis leakage model on the edges of the PCV and of the full servo valve (default
        True); False: ideal edges, no flow at all inside the overlaps (their dead bands).
    consumer : {"orifice", "estimated"}
        "orifice" (default, the plant): the secondary consumer is an
        :class:`~hydronet.components.Orifice` of area ``A_sec`` (parameter ``secondary.A``).
        "estimated" (design models): an
        :class:`~hydronet.circuits.transmission_consumer.EstimatedOrifice` whose area is the
        state ``secondary.area`` (constant, ``secondary.tau`` = 1e6 s), started at ``A_sec``: the
        observers estimate the real area from a flow sensor on the consumer.
    **overrides : float
        Any key of ``TRANSMISSION_DEFAULTS`` (SI units).

    Returns
    -------
    Circuit
        Components ``tank``, pump (``ring``, ``housing``, ``actuator_damper``, ``line``,
        ``line_force``, ``chamber``, ``vent``, ``servo``; ``servo_valve`` with
        ``servo="compensated"``; ``servo_bias`` with ``servo="ideal"``), ``secondary``,
        ``demand``, ``valve``, ``clutch``, ``clutch_leak``.

    Raises
    ------
    ParameterError
        An unknown setting, servo model or consumer model.
    """
    v = _values("transmission", TRANSMISSION_DEFAULTS, overrides)
    if consumer not in CONSUMER_MODELS:
        raise ParameterError(f"transmission: consumer must be one of {', '.join(map(repr, CONSUMER_MODELS))}, "
                             f"got {consumer!r}")
    if not isinstance(leakage, bool):
        raise ParameterError(f"transmission: leakage must be True or False, got {leakage!r}")
    if servo not in SERVO_MODELS:
        raise ParameterError(f"transmission: servo must be one of {', '.join(map(repr, SERVO_MODELS))}, "
                             f"got {servo!r}")
    c = Circuit("transmission", fluid=Fluid(eta=v["eta"]), description=__doc__)
    tank = c.add("tank", Tank(p=v["p_T"]))
    line = _add_pump(c, tank, v, servo, leakage)
    if consumer == "orifice":
        sec = c.add("secondary", Orifice(A=v["A_sec"]))
    else:
        sec = c.add("secondary", EstimatedOrifice(A=v["A_sec"], tau=1e6))
        sec.set_start("area", v["A_sec"])
    demand = c.add("demand", LoadDemand(w_set=v["w_line"], tau=v["tau_w"]))
    valve = c.add("valve", PressureControlValve(
        geometry="triangular", leakage=leakage, m=v["m_V"], d=v["d_V"], c=v["c_V"], F0=v["F0_V"], A_F=v["A_F"],
        u_PA=v["u_PCV"], u_AT=v["u_PCV"], x_min=-v["x_stroke"], x_max=v["x_stroke"]))
    clutch = c.add("clutch", Clutch(A_K=v["A_K"], F_K0=v["F_K0"], c_K=v["c_K"], x_fill=v["x_fill"],
                                    G_leak=v["G_leak"], p_amb=v["p_T"]))
    leak = c.add("clutch_leak", LoadDemand(w_set=v["w_clutch"], tau=v["tau_w"]))
    c.connect(line.port, sec.a, demand.port, valve.P)
    c.connect(valve.A, clutch.port, leak.port)
    c.connect(sec.b, valve.T, tank.port)
    demand.set_start("w", v["w_line"])
    leak.set_start("w", v["w_clutch"])
    clutch.set_start("p_K", v["p_K_start"])
    clutch.set_start("port.p", v["p_K_start"])
    c.metadata.update(t_end=0.05, n_points=501, solver="cvodes",
                      plot=[LINE_PRESSURE, CLUTCH_PRESSURE, "ring.flange.s"],
                      csv=[LINE_PRESSURE, CLUTCH_PRESSURE, SECONDARY_FLOW, "ring.flange.s", "valve.x", "clutch.x_K"],
                      sources={k: d[2] for k, d in TRANSMISSION_DEFAULTS.items()})
    return c


def with_start(circuit: Circuit, values: dict[str, float]) -> Circuit:
    """Set start values ``{state path: value}`` on the components of ``circuit`` (in place; returns
    it), e.g. an operating point's states so that a law's model (``affine``) starts there.

    Raises
    ------
    ParameterError
        A path whose component the circuit does not have.
    """
    for path, value in values.items():
        owner, _, local = path.partition(".")
        comp = circuit.components.get(owner)
        if comp is None or not local:
            raise ParameterError(f"with_start: '{path}' names no component of {circuit.name} "
                                 f"(components: {', '.join(circuit.components)})")
        comp.set_start(local, float(value))
        if path == CLUTCH_PRESSURE:
            # the factory starts the clutch pressure under both of its names (one state)
            comp.set_start("port.p", float(value))
    return circuit


def operating_point(system: Any, p_K: float, q_sec: float, *, params: dict[str, float] | None = None,
                    **overrides: float) -> Any:
    """Operating point of a compiled ``transmission`` with the clutch held at ``p_K`` [Pa, absolute]
    and the secondary consumer taking ``q_sec`` [m^3/s]: the two inputs that hold it and the states.

    Levenberg-Marquardt (``scipy.optimize.least_squares``, scaled by the nominal values) on ``f(x, u) = 0``,
    ``h(x) = (p_K, q_sec)`` with the inputs free, from a guess built of closed forms (the line
    pressure of the orifice law, the ring position of the pump flow, the spool positions just past
    the PCV overlap and inside the servo overlap); polished by ``hydronet.steady_state``. Tear
    variables (``servo.y``, the real spool of ``servo="compensated"``) are unknowns of the same
    solve, with their loop residuals as equations.

    Parameters
    ----------
    system : System
        ``hydronet.compile(transmission(...))``.
    p_K, q_sec : float
        Clutch pressure [Pa] above the tank pressure; secondary flow [m^3/s] > 0.
    params : dict, optional
        Parameter overrides by path (e.g. ``{"secondary.A": 1.1*A}``, ``{"demand.w_set": 2e-5}``).
    **overrides : float
        The factory settings the circuit was built with (for the guess).

    Returns
    -------
    OperatingPoint
        ``op.u`` holds ``servo.x`` [m] and ``valve.F_M`` [N].

    Raises
    ------
    ParameterError
        ``p_K`` not above the tank pressure or ``q_sec <= 0``.
    InitializationError
        No operating point found (e.g. a flow the pump cannot deliver).
    """
    import math

    import numpy as np
    import scipy.optimize

    from ..errors import InitializationError
    from ..solvers.initialization import steady_state
    from .vane_pump_servo import delivered_flow

    v = _values("operating_point", TRANSMISSION_DEFAULTS, overrides)
    if not p_K > v["p_T"]:
        raise ParameterError(f"operating_point: p_K = {p_K!r} Pa must be above the tank pressure {v['p_T']!r} Pa")
    if not q_sec > 0:
        raise ParameterError(f"operating_point: q_sec = {q_sec!r} m^3/s must be > 0")
    P = dict(zip(system.parameters, system.param_vector(params)))
    gam = 0.6 * math.sqrt(2.0 / 850.0)
    p_1 = v["p_T"] + (q_sec / (gam * P["secondary.A"])) ** 2
    dpK = p_K - v["p_T"]
    q_tot = q_sec + P["clutch.G_leak"] * dpK + P["demand.w_set"] + P["clutch_leak.w_set"]
    pump_v = {k: v[k] for k in VANE_PUMP_SERVO_DEFAULTS if k in v}
    lo, hi = 0.0, v["e_max"]
    for _ in range(60):   # delivered flow falls with x_S
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if delivered_flow(mid, p_1, **pump_v) > q_tot else (lo, mid)
    x_S = 0.5 * (lo + hi)
    dp1 = p_1 - v["p_T"]
    f_pump = 2.0 * dp1 * v["b"] * v["R"] * math.cos(v["delta"]) * math.sin(v["alpha"])
    p_S = v["p_T"] + (v["k_S"] * x_S + v["F_S0"] + v["A_S2"] * dp1 - f_pump) / v["A_S1"]
    x_pcv = 1.1 * v["u_PCV"]
    x_K = v["x_fill"] + max(v["A_K"] * dpK - v["F_K0"] - v["c_K"] * v["x_fill"], 0.0) / P["clutch.k_c"]
    guess = {"chamber.port.p": p_S, CLUTCH_PRESSURE: p_K, "clutch.x_K": x_K, LINE_PRESSURE: p_1,
             "ring.flange.s": x_S, "valve.x": x_pcv, DEMAND: P["demand.w_set"], CLUTCH_LEAK: P["clutch_leak.w_set"]}
    states = list(system.states)
    x_g = np.array([guess.get(s, 0.0) for s in states], dtype=float)
    ideal = "servo.q_PA" not in system.outputs
    u_g = np.array([v["u_V"] if ideal else 0.4 * v["u_V"],
                    P["valve.A_F"] * dpK + P["valve.F0"] + P["valve.c"] * x_pcv])
    i_u = [system.inputs.index(SERVO_INPUT), system.inputs.index(SOLENOID_INPUT)]
    sx = np.maximum(np.abs(np.asarray(system.x_nominal, dtype=float)), 1e-12)
    su = np.array([1e-5, 10.0])
    p = system.param_vector(params)
    rows = [system.output_index(CLUTCH_PRESSURE), system.output_index(SECONDARY_FLOW)]
    # tear variables (the overlap inverse's spool position of servo="compensated") are unknowns too,
    # with their loop residuals as equations
    nz, nx = system.nz, len(states)
    z_g = np.asarray(system.z_guess(params), dtype=float).ravel() if nz else np.zeros(0)
    if nz and hasattr(system, "z_nominal"):
        sz = np.maximum(np.abs(np.asarray(system.z_nominal, dtype=float)), 1e-12)
    else:
        sz = np.maximum(np.abs(z_g), 1e-6)
    if "servo.y" in system.algebraics:      # the overlap inverse's real spool: held near the centre
        z_g[system.algebraics.index("servo.y")] = 0.0

    def full_u(u: np.ndarray) -> np.ndarray:
        out = np.zeros(len(system.inputs))
        out[i_u] = u
        return out

    def split(w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return w[:nx] * sx, w[nx + nz:] * su, w[nx:nx + nz] * sz

    def residual(w: np.ndarray) -> np.ndarray:
        x, u, z = split(w)
        f = np.asarray(system.f_ode(0.0, x, z, p, full_u(u)), dtype=float).ravel() / sx
        y = np.asarray(system.f_out(0.0, x, z, p, full_u(u)), dtype=float).ravel()[rows]
        parts = [f * 1e-3, [(y[0] - p_K) / 1e5, (y[1] - q_sec) / 1e-5]]
        if nz:
            parts.append(np.asarray(system.g_alg(0.0, x, z, p, full_u(u)), dtype=float).ravel() / 1e-6)
        return np.concatenate(parts)

    w0 = np.concatenate([x_g / sx, z_g / sz, u_g / su])
    sol = scipy.optimize.least_squares(residual, w0, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14,
                                       max_nfev=20000)
    w, msg = sol.x, sol.message
    if np.max(np.abs(residual(w))) > 1e-6:
        raise InitializationError(f"operating_point: no inputs hold p_K = {p_K!r} Pa and q_sec = {q_sec!r} m^3/s "
                                  f"({msg.strip()}); choose a point inside what the pump and the valve can reach")
    x, u, _ = split(w)
    inputs = {SERVO_INPUT: float(u[0]), SOLENOID_INPUT: float(u[1])}
    return steady_state(system, params=params, inputs=inputs, guess=x)
