"""Water hammer: a supply feeds a line whose far end is closed by a fast valve (reference section Lines).

Supply (constant pressure) -> :class:`~hydronet.components.lines.Line` -> variable orifice (the
valve, closed by a ramp of its area) -> tank. Closing faster than the wave's round trip ``2L/c``
raises the pressure at the valve by Joukowsky's ``rho c v0``; the pressure then oscillates with the
period ``4L/c`` of a line open at the supply and closed at the valve, damped by friction. The run's
summary prints both beside the simulated peak and period.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from ..circuit import Circuit
from ..components import Fluid, PressureSource, Ramp, Tank, VariableOrifice
from ..components.lines import Line, steady_drop
from ..errors import ParameterError
from ..util import suggest
from .registry import register

__all__ = ["water_hammer", "WATER_HAMMER_DEFAULTS", "hammer_metrics", "HammerMetrics", "dissipative_period"]

#: name -> (default, unit, description); every value chosen for the scenario [R]
WATER_HAMMER_DEFAULTS: dict[str, tuple[float, str, str]] = {
    "L": (20.0, "m", "line length"),
    "D": (0.02, "m", "line inner diameter"),
    "p_supply": (50e5, "Pa", "supply pressure (absolute)"),
    "p_tank": (1e5, "Pa", "tank pressure behind the valve"),
    "A_valve": (5e-6, "m^2", "valve opening before the closure (about 1 m/s in the line)"),
    "t_close": (0.01, "s", "start of the closure"),
    "T_close": (2e-3, "s", "closure time (fast: well below 2L/c = 29 ms)"),
    "n_modes": (16, "1", "modes of the line"),
}


@register("water_hammer", "supply, 20 m line and a valve closing in 2 ms; Joukowsky and 4L/c printed beside the run")
def water_hammer(**overrides: float) -> Circuit:
    """Water hammer: supply -> Line -> fast-closing valve -> tank.

    Parameters
    ----------
    **overrides : float
        Any key of ``WATER_HAMMER_DEFAULTS``: ``L`` [m], ``D`` [m], ``p_supply`` [Pa], ``p_tank``
        [Pa], ``A_valve`` [m^2], ``t_close`` [s], ``T_close`` [s], ``n_modes``.

    Returns
    -------
    Circuit
        Components ``supply``, ``line``, ``valve``, ``closure`` (the valve area ramp), ``tank``;
        the default fluid with ``Kp = 0`` (constant wave speed, so Joukowsky's value is one number).
    """
    for key in overrides:
        if key not in WATER_HAMMER_DEFAULTS:
            raise ParameterError(f"water_hammer: unknown setting '{key}'{suggest(key, WATER_HAMMER_DEFAULTS)}")
    v = {k: float(overrides.get(k, d[0])) for k, d in WATER_HAMMER_DEFAULTS.items()}
    fluid = Fluid(Kp=0.0)
    c = Circuit("water_hammer", fluid=fluid, description=__doc__)
    supply = c.add("supply", PressureSource(p=v["p_supply"]))
    # the line starts in the steady flow through the open valve (the CLI and FMU runs start from
    # the start values), so the closure meets a settled flow
    line = c.add("line", Line(v["L"], v["D"], p0=v["p_supply"], q0=_steady_flow(v, fluid),
                              n_modes=int(v["n_modes"])))
    valve = c.add("valve", VariableOrifice())
    closure = c.add("closure", Ramp(offset=v["A_valve"], height=-v["A_valve"], t0=v["t_close"],
                                    duration=v["T_close"], units={"y": "m^2"}))
    tank = c.add("tank", Tank(p=v["p_tank"]))
    c.connect(supply.port, line.a)
    c.connect(line.b, valve.a)
    c.connect(valve.b, tank.port)
    c.connect(closure.y, valve.A)
    c.metadata.update(
        t_end=0.2, n_points=4001,
        plot=["line.b.p", "line.a.p", "valve.a.q"],
        csv=["line.b.p", "line.a.q", "valve.a.q", "closure.y"],
        sources={k: "[R] chosen for the scenario" for k in WATER_HAMMER_DEFAULTS},
        summary=functools.partial(_summary, v=dict(v)))   # picklable, unlike a lambda
    return c


def _steady_flow(v: dict[str, float], fluid: Fluid) -> float:
    """Flow [m^3/s] through the open valve and the line: the root of ``q = gamma A sqrt(p_b - p_tank)``,
    ``p_b = p_supply - steady_drop(q)`` (bisection; the orifice's laminar transition is negligible)."""
    gamma = fluid.alpha_d * math.sqrt(2.0 / fluid.rho)
    dp = v["p_supply"] - v["p_tank"]
    if dp <= 0:
        raise ParameterError(f"water_hammer: p_supply = {v['p_supply']!r} Pa must exceed p_tank = {v['p_tank']!r} Pa")
    lo, hi = 0.0, gamma * v["A_valve"] * math.sqrt(dp)
    for _ in range(200):
        q = 0.5 * (lo + hi)
        drop = steady_drop(q, L=v["L"], D=v["D"], rho=fluid.rho, eta=fluid.viscosity())
        if gamma * v["A_valve"] * math.sqrt(max(dp - drop, 0.0)) > q:
            lo = q
        else:
            hi = q
    return 0.5 * (lo + hi)


def _summary(res, v: dict[str, float]) -> list[str]:
    """Lines the CLI prints after a run: Joukowsky and 4L/c beside the simulated peak and period."""
    try:
        m = hammer_metrics(res, L=v["L"], D=v["D"], t_close=v["t_close"])
    except ValueError as exc:
        return [f"water hammer: {exc}"]
    return [f"flow velocity before the closure        {m.v0:8.3f} m/s",
            f"Joukowsky rise rho*c*v0                 {m.joukowsky / 1e5:8.2f} bar",
            f"simulated peak rise at the valve        {m.peak_rise / 1e5:8.2f} bar",
            f"period 4L/c                             {1e3 * m.period_theory:8.2f} ms",
            f"period of the exact dissipative line    {1e3 * dissipative_period(v['L'], v['D']):8.2f} ms",
            f"simulated period                        {1e3 * m.period:8.2f} ms"]


def dissipative_period(L: float, D: float, rho: float = 850.0, eta: float = 0.01, bulk_modulus: float = 1.65e9) -> float:
    """1/f_1 [s] of the exact dissipative line: ``f_1`` the first peak of ``|1/cosh Gamma(j 2 pi f)|``
    (blocked end), near ``c/4L`` and below it by the viscous drop of the wave speed."""
    from ..components.lines import exact_line_matrix
    c = math.sqrt(bulk_modulus / rho)
    f1 = c / (4 * L)
    f = np.linspace(0.8 * f1, 1.05 * f1, 5001)
    gamma, _ = exact_line_matrix(2 * np.pi * f, L=L, D=D, rho=rho, nu=eta / rho, c=c)
    return float(1.0 / f[np.argmax(np.abs(1 / np.cosh(gamma)))])


class HammerMetrics:
    """What a water-hammer check reads off a run (all SI units)."""

    __slots__ = ("v0", "c", "joukowsky", "peak_rise", "period_theory", "period")

    def __init__(self, v0: float, c: float, joukowsky: float, peak_rise: float, period_theory: float,
                 period: float) -> None:
        self.v0, self.c, self.joukowsky, self.peak_rise = v0, c, joukowsky, peak_rise
        self.period_theory, self.period = period_theory, period

    def __repr__(self) -> str:
        return (f"HammerMetrics(v0={self.v0:.4g}, c={self.c:.5g}, joukowsky={self.joukowsky:.5g}, "
                f"peak_rise={self.peak_rise:.5g}, period_theory={self.period_theory:.5g}, period={self.period:.5g})")


def hammer_metrics(res, L: float = WATER_HAMMER_DEFAULTS["L"][0], D: float = WATER_HAMMER_DEFAULTS["D"][0],
                   t_close: float = WATER_HAMMER_DEFAULTS["t_close"][0], rho: float = 850.0,
                   bulk_modulus: float = 1.65e9) -> HammerMetrics:
    """Joukowsky rise, 4L/c and the simulated peak rise and period from a ``water_hammer`` result.

    Parameters
    ----------
    res : Result
        A run of the circuit (paths ``line.b.p``, ``valve.a.q``).
    L, D : float
        Line length and diameter [m].
    t_close : float
        Start of the closure [s].
    rho, bulk_modulus : float
        Fluid density [kg/m^3] and (constant) bulk modulus [Pa]: ``c = sqrt(K/rho)``.

    Returns
    -------
    HammerMetrics
        ``v0`` [m/s] before the closure, ``c`` [m/s], ``joukowsky = rho c v0`` [Pa], ``peak_rise`` (max
        of ``line.b.p`` minus its value at the closure) [Pa], ``period_theory = 4L/c`` and the simulated
        ``period`` (mean spacing of the upward crossings of the mean valve pressure) [s].

    Raises
    ------
    ValueError
        The run ends before two oscillation periods are seen.
    """
    t, pb, q = res.t, res["line.b.p"], res["valve.a.q"]
    c = math.sqrt(bulk_modulus / rho)
    before = t <= t_close
    v0 = float(np.interp(t_close, t, q)) / (math.pi * D ** 2 / 4)
    p_before = float(np.interp(t_close, t, pb))
    after = ~before
    ta, pa = t[after], pb[after]
    mid = 0.5 * (pa.max() + pa.min())
    s = pa - mid
    up = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    if len(up) < 2:
        raise ValueError(f"the run ends before two oscillation periods (t_end = {t[-1]:.4g} s, 4L/c = {4 * L / c:.4g} s)")
    crossings = ta[up] - s[up] * (ta[up + 1] - ta[up]) / (s[up + 1] - s[up])
    return HammerMetrics(v0, c, rho * c * v0, float(pa.max() - p_before), 4 * L / c,
                         float(np.mean(np.diff(crossings))))
