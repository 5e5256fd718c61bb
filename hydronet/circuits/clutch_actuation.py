"""Clutch actuation in an automatic transmission (thesis chapter 4; reference section 5 [R]).

A fixed displacement pump feeds the main line; a relief-type main pressure regulator (a spool with
pressure feedback opening a rectangular edge to tank) holds the line pressure; the direct-acting
pressure control valve (reference section 4) reduces it to the clutch pressure demanded by its
solenoid force; the clutch piston fills against its return spring and then clamps the plate pack.

The demand is the usual shift profile: a fast-fill pulse, a low fill plateau, then a ramp to full
pressure. Results a transmission engineer looks at: the fill time (piston reaches the kiss point),
the pressure overshoot at the kiss point, and how both change with the notch type of the valve.

Sources of the defaults: valve edges from Table 2.1 [T]; clutch ranges from the reference section 5
(piston area 3e-3..8e-3 m^2, preload 100..400 N, spring 1e4..5e4 N/m, fill stroke 1..3 mm) [R]; pump,
regulator, line volume and the demand profile reconstructed for a transmission of that size [R].
"""
from __future__ import annotations

import functools

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..circuit import Circuit
from ..components import (Clutch, FixedDisplacementPump, Orifice, PressureControlValve, RectangularEdge, SpoolBody,
                          Table, Tank, Volume)
from ..errors import ParameterError
from ..util import suggest
from .registry import register

__all__ = ["clutch_actuation", "add_valve_and_clutch", "connect_valve_and_clutch", "ValveClutchParts",
           "CLUTCH_DEFAULTS", "demand_profile", "ShiftMetrics", "shift_metrics"]

#: default settings: value, unit, source
CLUTCH_DEFAULTS = {
    "V_g": (8e-6, "m^3", "pump displacement per revolution [R]"),
    "n": (40.0, "1/s", "pump speed (2400 rpm) [R]"),
    "V_line": (3e-4, "m^3", "main line volume [R]"),
    "p_line": (15e5, "Pa", "main regulator set pressure (absolute, approx.) [R]"),
    "A_reg": (5e-5, "m^2", "main regulator feedback area [R]"),
    "m_reg": (0.02, "kg", "main regulator spool mass [R]"),
    "d_reg": (150.0, "N*s/m", "main regulator damping (stable: see tests) [R]"),
    "c_reg": (1e4, "N/m", "main regulator spring stiffness [R]"),
    "D_reg": (0.004, "m", "main regulator bore diameter [R]"),
    "u_reg": (2e-4, "m", "main regulator overlap [R]"),
    "x_stroke": (3e-3, "m", "control valve spool stroke (end stops at +-x_stroke) [R]"),
    "d_valve": (10.0, "N*s/m", "control valve spool damping [R]"),
    "V_valve": (2e-6, "m^3", "volume between the control valve and the feed orifice [R]"),
    "A_feed": (3e-5, "m^2", "feed line to the clutch (orifice) [R]"),
    "A_K": (5e-3, "m^2", "clutch piston area, reference section 5 range [R]"),
    "F_K0": (200.0, "N", "clutch return spring preload [R]"),
    "c_K": (2e4, "N/m", "clutch return spring stiffness [R]"),
    "x_fill": (2e-3, "m", "clutch fill stroke to the kiss point [R]"),
    "F_fill": (60.0, "N", "solenoid force of the fast-fill pulse [R]"),
    "F_plateau": (32.0, "N", "solenoid force of the fill plateau [R]"),
    "F_full": (90.0, "N", "solenoid force at full pressure [R]"),
    "t_fill": (0.02, "s", "start of the fast-fill pulse [R]"),
    "T_pulse": (0.04, "s", "duration of the fast-fill pulse [R]"),
    "t_ramp": (0.20, "s", "start of the pressure ramp [R]"),
    "T_ramp": (0.30, "s", "duration of the pressure ramp [R]"),
}


def demand_profile(v: dict[str, float]) -> tuple[list[float], list[float]]:
    """Solenoid force table [N] over time [s]: idle, fast-fill pulse, plateau, ramp, hold."""
    F0 = 20.0  # the valve's spring preload: no pressure demanded below it
    edge = 1e-3  # rise time of the pulse edges [s]
    t = [0.0, v["t_fill"], v["t_fill"] + edge, v["t_fill"] + v["T_pulse"], v["t_fill"] + v["T_pulse"] + edge,
         v["t_ramp"], v["t_ramp"] + v["T_ramp"]]
    f = [F0, F0, v["F_fill"], v["F_fill"], v["F_plateau"], v["F_plateau"], v["F_full"]]
    return t, f


class ValveClutchParts(NamedTuple):
    """The components of :func:`add_valve_and_clutch`."""

    valve: PressureControlValve
    chamber: Volume
    feed: Orifice
    clutch: Clutch
    demand: Table


def add_valve_and_clutch(c: Circuit, v: dict[str, float], geometry: str = "triangular",
                         leakage: bool = True) -> ValveClutchParts:
    """Add the consumer side of :func:`clutch_actuation` to ``c`` (connect it with
    :func:`connect_valve_and_clutch`): the pressure control valve driven by the solenoid force table
    of :func:`demand_profile`, the volume behind it and the feed orifice to the clutch.

    Adds the components ``valve`` (:class:`~hydronet.components.PressureControlValve`, stops at
    ``+-x_stroke``), ``valve_chamber`` (``V_valve``), ``feed`` (orifice ``A_feed``), ``clutch``
    (:class:`~hydronet.components.Clutch`) and ``demand`` (the force table [N]).

    Parameters
    ----------
    c : Circuit
        The circuit the components are added to (the names above must be free).
    v : dict of str to float
        Values by the keys of ``CLUTCH_DEFAULTS`` (SI units; ``d_valve, x_stroke, V_valve, A_feed, A_K,
        F_K0, c_K, x_fill`` and the timing and force keys of :func:`demand_profile`).
    geometry : {"rectangular", "triangular", "circular"}
        Notch geometry of the valve's edges, default "triangular".
    leakage : bool
        Leakage model on the valve edges, default True.

    Returns
    -------
    ValveClutchParts
        ``(valve, chamber, feed, clutch, demand)``; the caller connects the valve's supply ``P`` and
        tank ``T`` ports.
    """
    valve = c.add("valve", PressureControlValve(geometry=geometry, leakage=leakage, d=v["d_valve"],
                                                x_min=-v["x_stroke"], x_max=v["x_stroke"]))
    chamber = c.add("valve_chamber", Volume(V=v["V_valve"], p0=1e5))
    feed = c.add("feed", Orifice(A=v["A_feed"]))
    clutch = c.add("clutch", Clutch(A_K=v["A_K"], F_K0=v["F_K0"], c_K=v["c_K"], x_fill=v["x_fill"]))
    t, f = demand_profile(v)
    demand = c.add("demand", Table(t, f, units={"y": "N"}))
    return ValveClutchParts(valve, chamber, feed, clutch, demand)


def connect_valve_and_clutch(c: Circuit, parts: ValveClutchParts) -> None:
    """Connect the parts of :func:`add_valve_and_clutch`: ``valve.A -> valve_chamber -> feed ->
    clutch`` and the force table into the solenoid input ``valve.F_M``."""
    c.connect(parts.valve.A, parts.chamber.port, parts.feed.a)
    c.connect(parts.feed.b, parts.clutch.port)
    c.connect(parts.demand.y, parts.valve.F_M)


@register("clutch_actuation", "pump, main regulator, pressure control valve and clutch; fill-then-ramp shift")
def clutch_actuation(geometry: str = "triangular", leakage: bool = True, **overrides: float) -> Circuit:
    """Clutch actuation circuit (thesis chapter 4).

    Parameters
    ----------
    geometry : {"rectangular", "triangular", "circular"}
        Notch geometry of the pressure control valve's edges.
    leakage : bool
        Leakage model on the valve edges.
    **overrides : float
        Any key of ``CLUTCH_DEFAULTS``.

    Returns
    -------
    Circuit
        Components ``tank``, ``pump``, ``line``, ``regulator`` (+ ``regulator_edge``), ``valve``,
        ``valve_chamber``, ``feed``, ``clutch``, ``demand``.
    """
    for key in overrides:
        if key not in CLUTCH_DEFAULTS:
            raise ParameterError(f"clutch_actuation: unknown setting '{key}'{suggest(key, CLUTCH_DEFAULTS)}")
    v = {k: float(overrides.get(k, d[0])) for k, d in CLUTCH_DEFAULTS.items()}
    c = Circuit("clutch_actuation", description=__doc__)
    tank = c.add("tank", Tank(p=1e5))
    pump = c.add("pump", FixedDisplacementPump(V_g=v["V_g"], n=v["n"]))
    line = c.add("line", Volume(V=v["V_line"], p0=1e5))
    # relief-type regulator: line pressure on A_reg pushes the spool to -x, the spring (negative
    # preload F0 = -A_reg*(p_line - p_T)) to +x; the edge line -> tank opens with -x
    reg = c.add("regulator", SpoolBody(m=v["m_reg"], d=v["d_reg"], c=v["c_reg"], A_F=v["A_reg"],
                                       F0=-v["A_reg"] * (v["p_line"] - 1e5), x_min=-2e-3, x_max=2e-3))
    reg_edge = c.add("regulator_edge", RectangularEdge(direction=-1, u=v["u_reg"], D=v["D_reg"]))
    parts = add_valve_and_clutch(c, v, geometry=geometry, leakage=leakage)

    c.connect(tank.port, pump.inlet, reg_edge.b, parts.valve.T)
    c.connect(pump.outlet, line.port, reg.feedback, reg_edge.a, parts.valve.P)
    c.connect(reg.flange, reg_edge.flange)
    connect_valve_and_clutch(c, parts)
    c.metadata.update(
        t_end=0.6, n_points=1201, solver="cvodes",
        plot=["line.port.p", "clutch.p_K", "clutch.x_K", "demand.y"],
        csv=["line.port.p", "valve_chamber.port.p", "clutch.p_K", "clutch.x_K", "clutch.F_c", "valve.x",
             "demand.y", "feed.a.q"],
        sources={k: d[2] for k, d in CLUTCH_DEFAULTS.items()},
        summary=functools.partial(_summary, v=dict(v)))   # picklable, unlike a lambda
    return c


def _summary(res, v: dict[str, float]) -> list[str]:
    """Lines the CLI prints after a run: the shift quality figures."""
    try:
        m = shift_metrics(res, x_fill=v["x_fill"], t_fill=v["t_fill"], t_ramp=v["t_ramp"])
    except ValueError as exc:
        return [f"shift: {exc}"]
    return [f"fill time (pulse start to kiss point)    {1e3 * m.fill_time:8.1f} ms",
            f"clutch pressure at the kiss point        {m.kiss_pressure / 1e5:8.2f} bar",
            f"overshoot over the fill plateau (30 ms)  {m.overshoot / 1e5:8.2f} bar",
            f"clutch pressure at the end               {m.final_pressure / 1e5:8.2f} bar"]


@dataclass(frozen=True)
class ShiftMetrics:
    """What a shift calibration engineer reads off a clutch fill."""

    fill_time: float          # [s] from the start of the fast-fill pulse to the kiss point
    kiss_pressure: float      # [Pa] clutch pressure at the kiss point
    overshoot: float          # [Pa] peak clutch pressure within 30 ms after the kiss minus the plateau level
    plateau_pressure: float   # [Pa] clutch pressure at the end of the plateau
    final_pressure: float     # [Pa] clutch pressure at the end of the run


def shift_metrics(res, x_fill: float = CLUTCH_DEFAULTS["x_fill"][0],
                  t_fill: float = CLUTCH_DEFAULTS["t_fill"][0], t_ramp: float = CLUTCH_DEFAULTS["t_ramp"][0]) -> ShiftMetrics:
    """Fill time, kiss-point pressure and overshoot from a ``clutch_actuation`` result.

    Raises
    ------
    ValueError
        The piston never reached the kiss point.
    """
    x, p, t = res["clutch.x_K"], res["clutch.p_K"], res.t
    reached = np.nonzero(x >= x_fill)[0]
    if not len(reached):
        raise ValueError(f"the clutch never reached the kiss point (max travel {x.max():.3g} m < x_fill = {x_fill} m)")
    k = reached[0]
    t_kiss = np.interp(x_fill, x[k - 1:k + 1], t[k - 1:k + 1]) if k > 0 else t[k]
    window = (t >= t_kiss) & (t <= t_kiss + 0.03)
    plateau = float(np.interp(t_ramp, t, p))
    return ShiftMetrics(float(t_kiss - t_fill), float(np.interp(t_kiss, t, p)), float(p[window].max() - plateau),
                        plateau, float(p[-1]))
