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

Measurement noise (``noise=``, :class:`MultiSine` 20..200 Hz; measured, tests/test_control_noise.py).
The laws differentiate nothing, but the placed triple pole at -300 1/s pulls the plant's damped
2.2 kHz oil-column pair (-2832 +- 13609j 1/s at 24 l/min) down by a factor ~45. The law does that by
cancelling the column: its linear gains (on the drop edge's design model at the hold) put a chamber
pressure error into the commanded jerk with ``((d_PS + d_act)/m_PS - k_2)*A_S1/m_PS`` = 29.2
(m/s^3)/Pa (the cancelled damper; the ``omega_h^2`` ~ 1.6e8 1/s^2 of the column multiplies the
*velocity*, the ring position enters with 1.7e9 1/s^3 through the pump's delivery into the stiff
line volume). Through ``1/(s + 300)^3`` that is a ring error of 0.43 um RMS per Pa RMS (pressure),
25 um per um (position): 1 kPa is ~0.4 mm, the chamber vents to tank and the integrator stops.
Feedforward linearization feeds back ``d u_FL/dx`` on the desired trajectory: the same linear
gains, so it is no less sensitive to small noise. A control
engineer's remedy is to place the poles the plant has: :func:`column_poles` keeps the oil column
and moves only the free integrator (the ring position integrates the valve flow) to -300 1/s; the
law becomes a near pure ring-position feedback (-1.95 m of spool per m of ring at 24 l/min) and
pressure noise reaches the ring 2e4 times weaker. Running the law on the two-output observer's
estimate filters further. Flow steps 24 -> 36 -> 18 l/min (hold 10 ms, steps of 1 ms at 10 and 60
ms, 0.11 s), RMS of ``n*(V_g(x) - V_g(x_ref))`` [l/min] / RMS ring error [um] ("fails": the
integrator stopped at that time [ms]; pressure noise on both pressures without observer, on the
line pressure, the only one measured, with ``observer="two_output"``, start error 0; reproduced
by ``python examples/flow_control_noise.py``)::

    law, poles          observer     x 1 um        x 5 um        p 1 kPa       p 10 kPa
    flc (-300)^3        none         0.456/32.9    2.28/164      fails 6.9     fails 1.3
    flc (-300)^3        two_output   0.068/4.9     0.311/22.5    0.051/3.7     0.450/32.5
    feedforward (-300)^3 none        >60 s CPU     fails 99      >60 s CPU     >60 s CPU
    feedforward (-300)^3 two_output  fails 93      2.88/208      fails 110     fails 28
    flc column          none         0.0107/0.77   0.054/3.87    0.0037/0.27   0.050/3.61
    flc column          two_output   0.0106/0.77   0.053/3.84    0.0006/0.04   0.0059/0.43
    feedforward column  none         0.0107/0.77   0.054/3.88    0.0036/0.26   0.033/2.41
    feedforward column  two_output   0.0106/0.77   0.053/3.85    0.0006/0.04   0.0058/0.42

(without noise: < 1e-4 l/min with column poles, 0.024 l/min / 1.7 um for flc (-300)^3; feedforward
(-300)^3 does not finish this scenario even without noise, >60 s CPU, it stalls after the step
down: its rows say nothing about noise.) The exact
linearization of the loop on the estimate predicts 0.645 um RMS ring error per um of position noise
and 1.6e-11 m per Pa of line-pressure noise (at the hold): the simulated holds (5 um, 10 kPa) give
1.20 and 1.21 times that (tests/test_control_noise.py). With column poles the law's reference filter must be given
(``filter_pole=-300``), else it defaults to the column's -2832 1/s.

Observers (``observer="high_gain"`` / ``"tracking"`` / ``"luenberger"``) measure the ring position
only (or the state named by ``measured=``) and estimate the four states on the two-edge ideal
model ``vane_pump_servo(edge="ideal")``
(one input per edge; :class:`EdgeSplit` turns each law's command into its edge opening).

Status of the single-output observers (measured, the law at (-300)^3; "beside": the observer
runs beside the law, ``observer_in_loop=False``). With the pole choice below (oil column kept, slow modes at -5000 1/s) the extended
Luenberger observer from the ring position alone also runs through from 20 % off in the loop
(chamber-pressure error 1.6e5 -> 1.8e4 Pa at 5 ms -> 19 Pa at 80 ms, measured once, not in a
test); with four poles at -600 1/s it does not finish 0.08 s within 90 s of CPU.
High-gain observer, ring position measured: the injection ``Q^-1 (chi k_1, .., chi^4 k_4)`` is
solved in scaled coordinates (``hydronet.control.observers.observability_scales``): ``Q`` spans 18
decades in SI units and CasADi's symbolic solve does not pivot, so the unscaled solve used before
got both pressure gains with the wrong sign at the hold (at chi = 600: -2.8e13 / -4.4e13 instead
of +1.6e14 / +2.2e14). Everything an earlier session measured on the high-gain observer here (that
chi had to exceed the oil column, the decay at the zero-dynamics rate, stalls below chi = 1e4)
came from that wrong gain. With the scaled solve the default chi = 600 converges from 20 % off
beside and in the loop (relative errors <= 5e-5 at 5 ms, ~1.5e-5 at 20 ms: the floor of the ideal
model's missing valve leakage; 0.02 s simulated in 0.09 s; tests/test_control_observers_servo.py),
chi = 2e4 too. ``measured=`` picks another measurement (the chamber pressure: scaled condition 31;
the velocity alone does not observe the position, scaled condition 3e4).
Tracking observer (ring position, ``observer_poles=TWO_OUTPUT_POLES``): gain by directional
derivatives and the same scaled solve, compiles in 0.6 s and converges from 20 % off beside the
law and in the loop (errors < 1e-2 from 1.35 ms, floor ~4e-4); it fails in fast flow steps, where
the ring position loses observability (det Q changes sign; :class:`~hydronet.control.TrackingObserver`,
tests/test_control_tracking_servo.py). The extended Luenberger observer uses the scaled solve as
well; its numbers above were measured before that change.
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
the 151 Hz spool is unmodelled dynamics of the loop. With the (-300)^3 poles it fails (the flow
never reaches 90 % of the 24 -> 36 l/min step; the law cancels the 2.2 kHz column through a
151 Hz spool); with :func:`column_poles` it tracks steps and ramps in both directions with rise
times 11-13 ms and steady errors below 1e-4 l/min (examples/flow_control.py, measured), also
on the two-output observer's estimate started 20 % off (estimate errors below 1e-3 of each
state's range within 5 ms; tests/test_control_servo_valve_r3.py).
"""
from __future__ import annotations

import functools
import math
from typing import Any, Sequence

import casadi as ca
import numpy as np

from ..circuit import Circuit
from ..components import Add, Gain, Step, Table
from ..core import Component, Eq, Parameter, RealInput, RealOutput, positive_part, reg_root, time
from ..errors import ParameterError
from .vane_pump_servo import (CHAMBER_PRESSURE, ServoEdgeLaws, LINE_PRESSURE, RING_POSITION, SPOOL_INPUT,
                              VANE_PUMP_SERVO_DEFAULTS, design_equilibrium, ring_position_for_flow, vane_pump_servo)
from .vane_pump import _values

__all__ = ["vane_pump_servo_loop", "flow_control_scenario", "EdgeSelector", "EdgeSplit", "MultiSine", "design_model", "observer_model",
           "CONTROLLERS", "OBSERVERS", "STATES", "flow_reference", "column_poles",
           "two_output_observer_model"]

CONTROLLERS = ("flc", "feedforward", "adaptive")
OBSERVERS = ("none", "high_gain", "tracking", "luenberger", "two_output")
#: the plant states the laws use, in the order of the design models
STATES = (CHAMBER_PRESSURE, LINE_PRESSURE, RING_POSITION, "ring.v")


class EdgeSelector(ServoEdgeLaws):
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
    u, D, dr, gamma_F, eta, p_T, dp_t : float
        The valve's overlap, geometry and fluid values (:class:`~hydronet.circuits.vane_pump_servo.ServoEdgeLaws`).
    """

    x_drop = RealInput("spool position demanded by the drop law [m]", unit="m", nominal=1e-4)
    x_rise = RealInput("spool position demanded by the rise law [m]", unit="m", nominal=1e-4)
    p_1 = RealInput("line pressure [Pa]", unit="Pa", nominal=1e6)
    p_S = RealInput("chamber pressure [Pa]", unit="Pa", nominal=1e6)
    y = RealOutput("spool position command [m]", unit="m", nominal=1e-4)

    def equations(self) -> list[Eq]:
        b = math.pi * self.D
        s_d = self.x_drop - self.u
        s_r = -self.x_rise - self.u
        k_d = self.gamma_F * b * reg_root(self.p_1 - self.p_S, self.dp_t)
        k_r = self.gamma_F * b * reg_root(self.p_S - self.p_T, self.dp_t)
        q_dem = ca.if_else(s_d > 0, k_d * s_d, -k_r * s_r)
        return [Eq(self.chamber_flow(self.y, self.p_1, self.p_S), q_dem)]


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


@functools.lru_cache(maxsize=8)
def _measured_model(measured: str, key: tuple) -> Any:
    from ..control import affine
    return affine(_observer_model(key).system, ["servo_drop.x", "servo_rise.x"], [measured])


def observer_model(measured: str = RING_POSITION, **overrides: float) -> Any:
    """The two-edge ideal model (inputs ``servo_drop.x``, ``servo_rise.x``, output the measured
    state ``measured``, default the ring position) the single-output observers run on (cached per
    setting)."""
    if measured not in STATES:
        raise ParameterError(f"observer_model: the measurement must be one of the states {', '.join(STATES)}, "
                             f"got {measured!r}")
    if measured == RING_POSITION:
        return _observer_model(_key(overrides))
    return _measured_model(measured, _key(overrides))


def column_poles(q: float | None = None, *, slow: float = -300.0,
                 **overrides: float) -> tuple[complex, complex, complex]:
    """Error poles for the laws that keep the actuator's oil column where the plant has it [R].

    The placed poles of a relative-degree-3 law are the poles of the ring's chain ``x, v, a``; the
    plant's own chain (the drop edge's design model at the hold of flow ``q``, valve flow zero) has a
    free integrator (the ring position integrates the valve flow) and the damped 2.2 kHz oil-column
    pair. Placing all three at -300 1/s moves that pair down by a factor ~45, which the law can do
    only by cancelling the column's stiffness ``omega_h^2`` and the damper's ``d/m`` with pressure and
    velocity feedback: a measurement error of the chamber pressure then reaches the jerk with
    ``(d/m - k_2)*A_S1/m`` ~ 29 (m/s^3)/Pa (module docstring). Returning ``(slow, column pair)``
    moves only the integrator to ``slow``: the law is then almost a pure ring-position feedback
    (spool gain ~ -1.95 m/m at 24 l/min; its pressure gains are 15 times smaller than the (-300)^3
    law's, and as the column is left as it is, pressure noise reaches the ring 2e4 times weaker).

    Parameters
    ----------
    q : float, optional
        Flow setting of the hold [m^3/s] (default ``q_start``).
    slow : float
        The pole that replaces the integrator [1/s], real, < 0, default -300.
    **overrides : float
        Settings of ``vane_pump_servo``.

    Returns
    -------
    (complex, complex, complex)
        ``slow`` and the oil-column pair [1/s].
    """
    if not (np.isfinite(slow) and slow < 0):
        raise ParameterError(f"column_poles: slow must be a finite negative pole [1/s], got {slow!r}")
    v = _values("column_poles", VANE_PUMP_SERVO_DEFAULTS, overrides)
    m = design_model("drop", **overrides)
    eq = design_equilibrium(ring_position_for_flow(v["q_start"] if q is None else q, **v), **v)
    x = np.array([eq[s] for s in m.states])
    xs, us = ca.SX.sym("x", m.nx), ca.SX.sym("u")
    jac = ca.Function("column_a", [xs, us], [ca.jacobian(m.f(xs, m.p_default) + m.g(xs, m.p_default) * us, xs)])
    ev = np.linalg.eigvals(np.asarray(jac(x, v["u_V"]), dtype=float))     # spool at the overlap: no flow
    pair = ev[np.argmax(np.abs(ev.imag))]
    return (complex(slow), complex(pair.real, abs(pair.imag)), complex(pair.real, -abs(pair.imag)))


def flow_reference(times: Sequence[float], flows: Sequence[float], **overrides: float) -> Table:
    """A ring-position reference through the flow setpoints ``flows`` [m^3/s] at ``times`` [s]
    (piecewise linear between them: equal neighbouring times are not allowed, so a step is a
    1 ms ramp), each flow mapped by :func:`ring_position_for_flow`."""
    return Table(times, [ring_position_for_flow(q, **overrides) for q in flows])


#: the flow-step scenario of the registered closed loop: settings [m^3/s] at times [s]
SCENARIO_TIMES = (0.0, 0.05, 0.051, 0.25, 0.251, 0.5)
SCENARIO_FLOWS = (4e-4, 4e-4, 6e-4, 6e-4, 3e-4, 3e-4)
#: two-output observer poles that converge in the loop (module docstring)
TWO_OUTPUT_POLES = (-2475.68 + 13529.8j, -2475.68 - 13529.8j, -5000.0, -5001.0)


def flow_control_scenario(controller: str = "flc", observer: str = "none", *, valve_dynamics: bool = False,
                          **overrides: float) -> Circuit:
    """The closed flow loop as ``hydronet.circuits.get("vane_pump_servo", controller=...)`` builds
    it: :func:`vane_pump_servo_loop` with the robust design of the measurements above -- the laws
    on :func:`column_poles` with the reference filter at -300 1/s, the high-gain observer at
    its default ``chi``, the other observers on ``TWO_OUTPUT_POLES`` -- and
    the flow steps 24 -> 36 l/min at 50 ms and -> 18 l/min at 250 ms over 0.5 s (the thesis'
    figures; 1 ms ramps).

    Parameters
    ----------
    controller : {"flc", "feedforward", "adaptive"}
        The law (see :func:`vane_pump_servo_loop`).
    observer : {"none", "high_gain", "tracking", "luenberger", "two_output"}
        The observer the law runs on ("none": measured states). "tracking" converges at the
        hold but loses the state in a fast flow step (the ring position stops observing it;
        :class:`~hydronet.control.TrackingObserver`).
    valve_dynamics : bool
        The plant with the spool's own dynamics (the laws stay the r = 3 laws).
    **overrides : float
        Settings of ``vane_pump_servo``.

    Returns
    -------
    Circuit
        As :func:`vane_pump_servo_loop`.
    """
    extra: dict[str, Any] = {}
    if observer in ("two_output", "luenberger", "tracking"):
        extra["observer_poles"] = TWO_OUTPUT_POLES
    ref = flow_reference(SCENARIO_TIMES, SCENARIO_FLOWS, **overrides)
    return vane_pump_servo_loop(controller, observer, valve_dynamics=valve_dynamics, reference=ref,
                                poles=column_poles(**overrides), filter_pole=-300.0, **extra, **overrides)


# --------------------------------------------------------------------------------------------
# the loop


def vane_pump_servo_loop(controller: str = "flc", observer: str = "none", *, valve_dynamics: bool = False,
                         reference: Any = None, poles: Sequence[complex] = (-300.0, -300.0, -300.0),
                         chi: float = 600.0, observer_poles: Sequence[complex] = (-600.0,) * 4,
                         observer_error: float = 0.2, observer_in_loop: bool = True, gamma: float = 1e5,
                         theta0: float | None = None,
                         noise: dict[str, float] | None = None, noise_band: tuple[float, float] = (20.0, 200.0),
                         filter_pole: float | None = None, measured: str = RING_POSITION,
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
        Full state feedback from ideal taps ("none"), or the ring position (or ``measured``)
        measured and the state estimated by :class:`~hydronet.control.HighGainObserver` (gain
        ``chi``),
        :class:`~hydronet.control.TrackingObserver` (``observer_poles``) or
        :class:`~hydronet.control.ExtendedLuenberger` (``observer_poles``, ``"luenberger"``).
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
        High-gain factor [1/s], default 600 (converges from 20 % off; module docstring).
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
    filter_pole : float, optional
        Pole of the laws' third-order reference filters [1/s] (real, < 0); default the laws' own
        default (the most negative real part of ``poles``). With :func:`column_poles` give it
        explicitly (e.g. -300), or a flow step becomes a 2 kHz-filtered jump.
    measured : str
        The measurement of the single-output observers (``"high_gain"``, ``"tracking"``,
        ``"luenberger"``): one of :data:`STATES`, default the ring position. The chamber pressure
        observes all four states with gains of the order of ``chi`` (module docstring).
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
    from ..control.taps import tapped_copy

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
            law = ctl.FeedbackLinearization(model, poles=list(poles), filter_poles=filter_pole)
        elif controller == "feedforward":
            law = ctl.FeedforwardLinearization(model, poles=list(poles), filter_poles=filter_pole)
        else:
            law = ctl.AdaptiveFeedbackLinearization(model, parameter="ring.d", gamma=gamma, poles=list(poles),
                                                    theta0=theta0, filter_poles=filter_pole)
        laws[edge] = law
    model = laws["drop"].model

    # taps on the plant states (ideal measurements)
    noise = dict(noise or {})
    if measured not in STATES:
        raise ParameterError(f"vane_pump_servo_loop: measured must be one of the states {', '.join(STATES)}, "
                             f"got {measured!r}")
    observed = [RING_POSITION, LINE_PRESSURE] if observer == "two_output" else [measured]
    tapped_paths = list(STATES) if observer == "none" or not observer_in_loop else observed
    for path in noise:
        if path not in tapped_paths:
            raise ParameterError(f"vane_pump_servo_loop: noise on '{path}', which is not measured "
                                 f"(measured: {', '.join(tapped_paths)})")
    loop, taps = tapped_copy(plant, tapped_paths, f"vane_pump_servo_{controller}_{observer}")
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
        om = (two_output_observer_model(**overrides) if observer == "two_output"
              else observer_model(measured, **overrides))
        x0 = np.array([x_start[s] for s in om.states]) * (1.0 + observer_error)
        x0[om.states.index("ring.v")] = observer_error * 0.01
        # the single measurement starts at its value (two_output: the ring position only, the line
        # pressure starts off as well, which tests the injection of both measurements)
        for path in ([RING_POSITION] if observer == "two_output" else observed):
            x0[om.states.index(path)] = x_start[path]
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
