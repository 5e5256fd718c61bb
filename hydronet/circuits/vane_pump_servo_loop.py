"""Flow control of the servo-valve vane pump (thesis chapter 8, reference section 8 [R]): the
closed loop of ``vane_pump_servo`` with exact (feedback) linearization, feedforward
linearization or an adaptive law, optionally with an observer.

Separate drop and rise laws. The spool position does not enter the full valve affinely (two
edges, roots of the pressure drops, leakage), so each law is designed on an affine design model
of one edge (``vane_pump_servo(edge="drop")`` / ``edge="rise"``: the ideal edge past its
overlap, the overlap as an offset). Both laws see the same state and reference and demand the
same ring jerk ``v``; with ``a(x)`` the jerk at zero valve flow, their inputs are

    x_drop = u_V + (v - a)/(b_d K_d)        x_rise = -u_V + (v - a)/(b_r K_r)

(``K`` the edge's flow gain, ``b`` the chamber's pressure-to-jerk gain): the drop law asks for
``x_drop > u_V`` exactly when the rise law asks for ``x_rise > -u_V``, i.e. when the flow must
drop. :class:`EdgeSelector` takes the active edge's demanded flow and inverts the real valve's
edge laws for it (truncated cone, leakage, both edges), so that the valve passes the flow the law
asked of its ideal edge: the loop cancels the
2.2 kHz oil column of the chamber, and a few per cent of error in the edge's flow gain is a
velocity feedback of that order times ``omega_h^2`` (~1e7 1/s^2), far beyond the placed gains.

Observers (``observer="high_gain"`` / ``"tracking"`` / ``"luenberger"``) measure the ring position
only and estimate the four states on the two-edge ideal model ``vane_pump_servo(edge="ideal")``
(one input per edge; :class:`EdgeSplit` turns each law's command into its edge opening).

Status of the single-output observers: with the pole choice below (oil column kept, slow modes
at -5000 1/s) the extended Luenberger observer from the ring position alone also runs through
from 20 % off in the loop (chamber-pressure error 1.6e5 -> 1.8e4 Pa at 5 ms -> 19 Pa at 80 ms,
measured once, not in a test); with four poles at -600 1/s it does not finish 0.08 s within
90 s of CPU. The high-gain observer (``chi`` = 600) injects ~1e14 Pa/(s m): the observability map
from the ring position is nearly singular in the ``p_1``/``p_S`` direction; it and the tracking
observer (four poles at -600 1/s) do not finish 0.08 s within 90 s of CPU either (measured).
``observer_in_loop=False`` runs an observer beside the law.

``observer="two_output"`` measures the line pressure as well and uses
:class:`~hydronet.control.observers_multi.PlacedGainObserver` (constant gain placed on the
linearization in scaled states). With the plant's own oil-column pair kept as observer poles and
the two slow modes moved beyond its decay, ``observer_poles=(-2475.68 +- 13529.8j, -5000, -5001)``,
it converges from 20 % off with the law running on the estimate: errors below 1 % of each state's
range within 2 ms, ~1e-5 after 5 ms, and the loop tracks a 24 -> 36 l/min step to 0.2 %
(tests/test_control_observers_servo.py); the wrong start kicks the flow by ~19 % first. Slower
slow modes (-500, -2000 1/s) let the law vent the chamber to tank before the estimate settles
(the integrator stops at 0.9 / 3.8 ms). The observers get the edge openings the laws demanded of
their ideal edges (:class:`EdgeSplit` of each law's command), not the real spool position, whose
leakage flow near the overlap the ideal model lacks (a velocity bias of ~1e-4 m/s otherwise, which
stalled the tracking with the law on the estimate).

``valve_dynamics=True`` runs the law designed *without* valve dynamics on the plant *with* them:
the spool command becomes the solenoid force ``k_V*x_V`` (the centring spring's static force),
the 151 Hz spool is unmodelled dynamics of the loop.
"""
from __future__ import annotations

import functools
import math
from typing import Any, Sequence

import casadi as ca
import numpy as np

from ..circuit import Circuit
from ..components import Add, Gain, Step, Table
from ..components import edge_laws
from ..core import Component, Eq, Parameter, RealInput, RealOutput, positive_part, reg_root, time
from ..errors import ParameterError
from .vane_pump_servo import (CHAMBER_PRESSURE, LINE_PRESSURE, RING_POSITION, SPOOL_INPUT,
                              VANE_PUMP_SERVO_DEFAULTS, design_equilibrium, ring_position_for_flow, vane_pump_servo)
from .vane_pump import _values

__all__ = ["vane_pump_servo_loop", "EdgeSelector", "EdgeSplit", "MultiSine", "design_model", "observer_model",
           "CONTROLLERS", "OBSERVERS", "STATES", "flow_reference"]

CONTROLLERS = ("flc", "feedforward", "adaptive")
OBSERVERS = ("none", "high_gain", "tracking", "luenberger", "two_output")
#: the plant states the laws use, in the order of the design models
STATES = (CHAMBER_PRESSURE, LINE_PRESSURE, RING_POSITION, "ring.v")


class EdgeSelector(Component):
    """Spool command from the separate drop and rise laws: the spool position at which the real
    valve passes the flow the active law asked of its ideal edge (reference 2.1, 2.2, section 8 [R]).

    Each law is designed on the ideal edge (area ``b*s``, ``b = pi*D``) and asks for the ideal
    opening ``s_d = x_drop - u`` (drop edge P -> S) or ``s_r = -x_rise - u`` (rise edge S -> T).
    Both laws demand the same ring jerk, so ``s_d > 0`` exactly when ``s_r < 0`` (module
    docstring): the drop edge is active then, the rise edge otherwise. The demanded flow into the
    chamber is

        q_dem = gamma_F*b*s_d*root(p_1 - p_S)     (s_d > 0)
        q_dem = -gamma_F*b*s_r*root(p_S - p_T)    (otherwise)

    (``root`` the regularized root of the edges), continuous where the edge changes, and the
    command ``y`` solves ``q_PS(y) - q_ST(y) = q_dem`` with the thesis' edge laws of the valve
    (:func:`~hydronet.components.edge_laws.rectangular_flow` with leakage: truncated cone open,
    laminar gap and orifice covered, both edges): the inverse of the real valve, monotone in ``y``,
    solved by the compiler's Newton iteration (one tear variable). So the loop's linearization is
    exact up to the pressures it is fed, also inside the overlap where only leakage flows.

    Ports
    -----
    x_drop, x_rise : RealInput
        Spool positions [m] demanded by the drop and the rise law.
    p_1, p_S : RealInput
        Line and chamber pressure [Pa] (as the laws see them).
    y : RealOutput
        Spool position command [m].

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

    x_drop = RealInput("spool position demanded by the drop law [m]", unit="m", nominal=1e-4)
    x_rise = RealInput("spool position demanded by the rise law [m]", unit="m", nominal=1e-4)
    p_1 = RealInput("line pressure [Pa]", unit="Pa", nominal=1e6)
    p_S = RealInput("chamber pressure [Pa]", unit="Pa", nominal=1e6)
    y = RealOutput("spool position command [m]", unit="m", nominal=1e-4)
    u = Parameter(5e-5, "m", bounds=(0.0, None), description="overlap of the servo edges")
    D = Parameter(6e-3, "m", positive=True, description="spool diameter")
    dr = Parameter(2e-6, "m", positive=True, description="radial clearance of the spool")
    gamma_F = Parameter(0.6 * math.sqrt(2.0 / 850.0), "sqrt(m^3/kg)", positive=True, description="orifice coefficient")
    eta = Parameter(0.01, "Pa*s", positive=True, description="viscosity")
    p_T = Parameter(1e5, "Pa", description="tank pressure")
    dp_t = Parameter(1e3, "Pa", positive=True, description="transition pressure of the regularized root")

    def equations(self) -> list[Eq]:
        b = math.pi * self.D
        s_d = self.x_drop - self.u
        s_r = -self.x_rise - self.u
        k_d = self.gamma_F * b * reg_root(self.p_1 - self.p_S, self.dp_t)
        k_r = self.gamma_F * b * reg_root(self.p_S - self.p_T, self.dp_t)
        q_dem = ca.if_else(s_d > 0, k_d * s_d, -k_r * s_r)
        law = dict(d=self.D, u=self.u, gamma_F=self.gamma_F, leakage=True, dr=self.dr, eta=self.eta,
                   dp_t=self.dp_t)
        q_ps = edge_laws.rectangular_flow(self.y, self.p_1, self.p_S, direction=1, **law)
        q_st = edge_laws.rectangular_flow(self.y, self.p_S, self.p_T, direction=-1, **law)
        return [Eq(q_ps - q_st, q_dem)]


class EdgeSplit(Component):
    """The two edge inputs of the ideal two-edge model from one spool command [R]:
    ``x_drop = u + pos(x - u)``, ``x_rise = -u - pos(-x - u)`` (``pos`` the smooth positive part
    over ``w``), so that each ideal edge is open only on its side of the overlap.

    Ports
    -----
    x : RealInput
        Spool position [m].
    x_drop, x_rise : RealOutput
        Inputs of the drop and rise edges of ``vane_pump_servo(edge="ideal")`` [m].

    Parameters
    ----------
    u : float
        Overlap [m], >= 0, default 5e-5.
    w : float
        Smoothing width [m], > 0, default 1e-7.
    """

    x = RealInput("spool position [m]", unit="m", nominal=1e-4)
    x_drop = RealOutput("input of the drop edge [m]", unit="m", nominal=1e-4)
    x_rise = RealOutput("input of the rise edge [m]", unit="m", nominal=1e-4)
    u = Parameter(5e-5, "m", bounds=(0.0, None), description="overlap")
    w = Parameter(1e-7, "m", positive=True, description="smoothing width")

    def equations(self) -> list[Eq]:
        return [Eq(self.x_drop, self.u + positive_part(self.x - self.u, self.w)),
                Eq(self.x_rise, -self.u - positive_part(-self.x - self.u, self.w))]


class MultiSine(Component):
    """Deterministic broadband test noise [R]: ``y = sigma*sqrt(2/N)*sum_k sin(2*pi*f_k*t + phi_k)``,
    ``N`` tones log-spaced over ``[f_lo, f_hi]`` with random phases (seeded): RMS ``sigma``, smooth
    (no breakpoints, unlike a sampled noise table).

    Parameters
    ----------
    sigma : float
        RMS value [unit of the signal], default 1.

    Other Parameters
    ----------------
    n, f_lo, f_hi, seed : constructor options: number of tones (24), band [Hz] (20, 2000), seed (0).
    """

    y = RealOutput("noise")
    sigma = Parameter(1.0, description="RMS value")

    def __init__(self, *, n: int = 24, f_lo: float = 20.0, f_hi: float = 2000.0, seed: int = 0, **kwargs: Any) -> None:
        if int(n) < 1 or not 0.0 < f_lo < f_hi:
            raise ParameterError(f"MultiSine: need n >= 1 and 0 < f_lo < f_hi, got n={n!r}, f_lo={f_lo!r}, f_hi={f_hi!r}")
        super().__init__(**kwargs)
        rng = np.random.default_rng(seed)
        self.freqs = np.geomspace(f_lo, f_hi, int(n))
        self.phases = rng.uniform(0.0, 2.0 * math.pi, int(n))

    def equations(self) -> list[Eq]:
        waves = sum(ca.sin(2.0 * math.pi * f * time + ph) for f, ph in zip(self.freqs, self.phases))
        return [Eq(self.y, self.sigma * math.sqrt(2.0 / len(self.freqs)) * waves)]


# --------------------------------------------------------------------------------------------
# design and observer models (compiled once per setting)


def _key(overrides: dict[str, float]) -> tuple:
    return tuple(sorted((k, float(v)) for k, v in overrides.items()))


@functools.lru_cache(maxsize=16)
def _design(edge: str, key: tuple) -> Any:
    from .. import compile as hn_compile
    from ..control import affine
    return affine(hn_compile(vane_pump_servo(edge=edge, **dict(key))), [SPOOL_INPUT], [RING_POSITION])


def design_model(edge: str, **overrides: float) -> Any:
    """The affine design model (``AffineModel``) of the drop or rise edge: input ``servo.x``,
    output the ring position, relative degree 3 (cached per setting)."""
    if edge not in ("drop", "rise"):
        raise ParameterError(f"design_model: edge must be 'drop' or 'rise', got {edge!r}")
    return _design(edge, _key(overrides))


@functools.lru_cache(maxsize=8)
def _observer_model(key: tuple) -> Any:
    from .. import compile as hn_compile
    from ..control import affine
    system = hn_compile(vane_pump_servo(edge="ideal", **dict(key)))
    return affine(system, ["servo_drop.x", "servo_rise.x"], [RING_POSITION])


@functools.lru_cache(maxsize=8)
def _two_output_model(key: tuple) -> Any:
    from ..control import affine
    return affine(_observer_model(key).system, ["servo_drop.x", "servo_rise.x"], [RING_POSITION, LINE_PRESSURE])


def two_output_observer_model(**overrides: float) -> Any:
    """The two-edge ideal model with two measurements, the ring position and the line pressure
    (``observer="two_output"``; cached per setting)."""
    return _two_output_model(_key(overrides))


def observer_model(**overrides: float) -> Any:
    """The two-edge ideal model (inputs ``servo_drop.x``, ``servo_rise.x``, output the ring
    position) the observers run on (cached per setting)."""
    return _observer_model(_key(overrides))


def flow_reference(times: Sequence[float], flows: Sequence[float], **overrides: float) -> Table:
    """A ring-position reference through the flow setpoints ``flows`` [m^3/s] at ``times`` [s]
    (piecewise linear between them: equal neighbouring times are not allowed, so a step is a
    1 ms ramp), each flow mapped by :func:`ring_position_for_flow`."""
    return Table(times, [ring_position_for_flow(q, **overrides) for q in flows])


# --------------------------------------------------------------------------------------------
# the loop


def vane_pump_servo_loop(controller: str = "flc", observer: str = "none", *, valve_dynamics: bool = False,
                         reference: Any = None, poles: Sequence[complex] = (-300.0, -300.0, -300.0),
                         chi: float = 600.0, observer_poles: Sequence[complex] = (-600.0,) * 4,
                         observer_error: float = 0.2, observer_in_loop: bool = True, gamma: float = 1e5,
                         theta0: float | None = None,
                         noise: dict[str, float] | None = None, noise_band: tuple[float, float] = (20.0, 200.0),
                         **overrides: float) -> Circuit:
    """Closed loop of the servo-valve vane pump: plant, separate drop and rise laws, edge selector,
    reference and optional observer (see the module docstring).

    Parameters
    ----------
    controller : {"flc", "feedforward", "adaptive"}
        Feedback linearization (:class:`~hydronet.control.FeedbackLinearization`), feedforward
        linearization (:class:`~hydronet.control.FeedforwardLinearization`) or the adaptive law
        (:class:`~hydronet.control.AdaptiveFeedbackLinearization`) estimating the ring damping
        ``d_PS`` (plant parameter ``ring.d``); each as a drop and a rise law.
    observer : {"none", "high_gain", "tracking", "luenberger", "two_output"}
        Full state feedback from ideal taps ("none"), or the ring position measured and the state
        estimated by :class:`~hydronet.control.HighGainObserver` (gain ``chi``) or
        :class:`~hydronet.control.TrackingObserver` (``observer_poles``).
        ``"two_output"``: :class:`~hydronet.control.observers_multi.PlacedGainObserver` measuring the
        ring position and the line pressure (``observer_poles``, four distinct values; see the module
        docstring for a choice that converges).
    valve_dynamics : bool
        Run the laws (designed without valve dynamics) on the plant with them.
    reference : Component, optional
        Ring-position reference (a block with output ``y`` [m]); default: held at the start point.
    poles : sequence of complex
        Poles of the tracking error (three) [1/s], default -300 (triple).
    chi : float
        High-gain factor [1/s], default 600.
    observer_poles : sequence of complex
        Tracking observer poles (four) [1/s], default -600 (four-fold).
    observer_error : float
        Relative error of the observer's start: the unmeasured pressures ``(1 + observer_error)``
        times the plant's start, the velocity ``observer_error*0.01`` m/s; the measured ring
        position starts at its measurement. Default 0.2.
    observer_in_loop : bool
        True (default): the laws use the estimates. False: the laws use the (ideal) measured
        states and the observer runs alongside (its convergence along the closed-loop trajectory).
    gamma : float
        Adaptation gain of ``controller="adaptive"``.
    theta0 : float, optional
        Start of the adaptive estimate of ``d_PS`` [N s/m] (default the model's value).
    noise : dict, optional
        RMS measurement noise per measured state path (``{"ring.flange.s": 5e-6, ...}``), added as
        :class:`MultiSine` signals between the taps and the law (or the observer).
    noise_band : (float, float)
        Frequency band of the noise [Hz], default 20 .. 200 (below the 2.2 kHz oil-column mode).
    **overrides : float
        Settings of ``vane_pump_servo`` (the plant; the laws' models use the same values, except
        that a plant parameter may be changed after compiling for mismatch studies).

    Returns
    -------
    Circuit
        The plant's components under their names, plus ``law_drop``, ``law_rise``, ``selector``,
        ``ref`` and ``observer``, ``split`` (with an observer), ``solenoid_gain`` (with valve
        dynamics), ``noise_<k>`` / ``noisy_<k>`` (with noise).
    """
    from .. import control as ctl
    from ..control.taps import copy_circuit, tapped

    if controller not in CONTROLLERS:
        raise ParameterError(f"vane_pump_servo_loop: controller must be one of {', '.join(map(repr, CONTROLLERS))}, "
                             f"got {controller!r}")
    if observer not in OBSERVERS:
        raise ParameterError(f"vane_pump_servo_loop: observer must be one of {', '.join(map(repr, OBSERVERS))}, "
                             f"got {observer!r}")
    v = _values("vane_pump_servo_loop", VANE_PUMP_SERVO_DEFAULTS, overrides)
    # the loop starts at the hold: no chamber offset (the open-loop scenario's ring-down)
    plant = vane_pump_servo(valve_dynamics=valve_dynamics, **{"dp_S0": 0.0, **overrides})
    laws = {}
    for edge in ("drop", "rise"):
        model = design_model(edge, **overrides)
        if controller == "flc":
            law = ctl.FeedbackLinearization(model, poles=list(poles))
        elif controller == "feedforward":
            law = ctl.FeedforwardLinearization(model, poles=list(poles))
        else:
            law = ctl.AdaptiveFeedbackLinearization(model, parameter="ring.d", gamma=gamma, poles=list(poles),
                                                    theta0=theta0)
        laws[edge] = law
    model = laws["drop"].model

    # taps on the plant states (ideal measurements)
    noise = dict(noise or {})
    observed = [RING_POSITION, LINE_PRESSURE] if observer == "two_output" else [RING_POSITION]
    measured = list(STATES) if observer == "none" or not observer_in_loop else observed
    for path in noise:
        if path not in measured:
            raise ParameterError(f"vane_pump_servo_loop: noise on '{path}', which is not measured "
                                 f"(measured: {', '.join(measured)})")
    requests: dict[str, list[str]] = {}
    for path in measured:
        owner, local = path.split(".", 1)
        requests.setdefault(owner, []).append(local)
    replace, remap, taps = {}, {}, {}
    for owner, locals_ in requests.items():
        new, ports, rm = tapped(plant.components[owner], locals_, owner)
        replace[id(plant.components[owner])] = new
        remap.update(rm)
        for local, port in ports.items():
            taps[f"{owner}.{local}"] = port
    loop = copy_circuit(plant, replace, remap, name=f"vane_pump_servo_{controller}_{observer}")
    signals = dict(taps)
    for k, (path, rms) in enumerate(noise.items()):
        src = loop.add(f"noise_{k}", MultiSine(sigma=rms, seed=k, f_lo=noise_band[0], f_hi=noise_band[1]))
        add = loop.add(f"noisy_{k}", Add())
        loop.connect(taps[path], add.u1)
        loop.connect(src.y, add.u2)
        signals[path] = add.y

    # laws, selector and the plant input
    for edge, law in laws.items():
        loop.add(f"law_{edge}", law)
    selector = loop.add("selector", EdgeSelector(u=v["u_V"], D=v["D_V"], dr=v["dr_V"], eta=v["eta"], p_T=v["p_T"],
                                                  dp_t=v["dp_t"]))
    loop.connect(laws["drop"].input_port(0), selector.x_drop)
    loop.connect(laws["rise"].input_port(0), selector.x_rise)
    servo = loop.components["servo"]
    if valve_dynamics:
        gain = loop.add("solenoid_gain", Gain(k=v["k_V"]))
        loop.connect(selector.y, gain.u)
        loop.connect(gain.y, loop.components["solenoid"].u)
    else:
        loop.connect(selector.y, servo.x)

    # reference
    x_start = design_equilibrium(ring_position_for_flow(v["q_start"], **v), **v)
    ref = reference if reference is not None else Step(offset=x_start[RING_POSITION], height=0.0)
    loop.add("ref", ref)
    loop.connect(ref.y, *[law.reference_ports(0)[0] for law in laws.values()])

    # states: taps or estimates (the selector inverts the edge laws at the same pressures)
    def feed(path: str, src: Any) -> None:
        extra = {LINE_PRESSURE: [selector.p_1], CHAMBER_PRESSURE: [selector.p_S]}.get(path, [])
        loop.connect(src, *[law.state_port(path) for law in laws.values()], *extra)

    if observer == "none" or not observer_in_loop:
        for path in STATES:
            feed(path, signals[path])
    if observer != "none":
        om = observer_model(**overrides) if observer != "two_output" else two_output_observer_model(**overrides)
        x0 = np.array([x_start[s] for s in om.states]) * (1.0 + observer_error)
        x0[om.states.index("ring.v")] = observer_error * 0.01
        x0[om.states.index(RING_POSITION)] = x_start[RING_POSITION]     # starts at its measurement
        if observer == "high_gain":
            obs = ctl.HighGainObserver(om, chi=chi, x0=x0)
        elif observer == "tracking":
            obs = ctl.TrackingObserver(om, poles=list(observer_poles), x0=x0)
        elif observer == "two_output":
            from ..control.observers_multi import PlacedGainObserver
            obs = PlacedGainObserver(om, poles=list(observer_poles), x0=x0,
                                     at=np.array([x_start[s] for s in om.states]))
        else:
            obs = ctl.ExtendedLuenberger(om, poles=list(observer_poles), x0=x0)
        loop.add("observer", obs)
        # the ideal model's edges get the openings the laws demanded of their ideal edges (the
        # flow the selector makes the real valve pass), not the real spool position: near the
        # overlap the real valve's leakage and cone pass a flow the ideal edges would not, a
        # model error the observer turns into a velocity bias (measured ~1e-4 m/s, which stalls
        # the tracking when the law runs on the estimate)
        split = loop.add("split", EdgeSplit(u=v["u_V"]))
        split_rise = loop.add("split_rise", EdgeSplit(u=v["u_V"]))
        loop.connect(laws["drop"].input_port(0), split.x)
        loop.connect(laws["rise"].input_port(0), split_rise.x)
        loop.connect(split.x_drop, obs.input_port(0))
        loop.connect(split_rise.x_rise, obs.input_port(1))
        for k, path in enumerate(observed):
            loop.connect(signals[path], obs.measurement_port(k))
        if observer_in_loop:
            for path in STATES:
                feed(path, obs.estimate_port(path))
    loop.metadata.update(t_end=0.5, n_points=2501, solver="cvodes",
                         plot=[RING_POSITION, LINE_PRESSURE, CHAMBER_PRESSURE, "selector.y"])
    return loop
