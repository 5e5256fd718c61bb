"""Cylinder drive: the everyday valve-controlled actuator (reference ``fluid-power.md``, actuators and
valves from datasheets [R]).

A fixed displacement pump feeds the supply line, protected by a relief valve; a proportional 4/3
valve with a closed centre (rated ``Q_nom`` at 35 bar per edge, second-order spool) drives a
double-acting differential cylinder carrying a load mass. The command schedule is: rest, extend,
stop (closed centre holds the load), retract, stop. Results a user reads: the extend speed
``Q/A_cap``, the retract speed ``Q/A_rod`` (both while the relief valve is closed), the position held
in the stops, and the supply pressure at the relief setting whenever the valve is closed.

Every default is reconstructed [R] for a small industrial drive (7.5 l/min, 32/18 mm cylinder).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..circuit import Circuit
from ..components import FixedDisplacementPump, Mass, ReliefValve, Table, Tank, Volume
from ..components.cylinders import Cylinder
from ..components.directional import ProportionalValve43
from ..errors import ParameterError
from ..util import suggest
from .registry import register

__all__ = ["cylinder_drive", "CYLINDER_DRIVE_DEFAULTS", "command_schedule", "DriveMetrics", "drive_metrics"]

#: default settings: value, unit, source
CYLINDER_DRIVE_DEFAULTS = {
    "V_g": (5e-6, "m^3", "pump displacement per revolution (5 cm^3) [R]"),
    "n": (25.0, "1/s", "pump speed (1500 rpm) [R]"),
    "V_line": (2e-4, "m^3", "supply line volume between pump, relief valve and valve [R]"),
    "p_relief": (100e5, "Pa", "relief valve cracking pressure (above tank) [R]"),
    "dp_relief": (10e5, "Pa", "relief valve pressure rise to full opening [R]"),
    "Q_nom": (20.0 / 60000.0, "m^3/s", "valve rated flow per edge at dp_nom (20 l/min) [R]"),
    "dp_nom": (35e5, "Pa", "valve rating pressure drop per edge [R]"),
    "f_valve": (30.0, "Hz", "valve spool bandwidth (-90 degrees) [R]"),
    "zeta_valve": (0.8, "1", "valve spool damping ratio [R]"),
    "bore": (0.032, "m", "cylinder bore [R]"),
    "rod": (0.018, "m", "cylinder rod diameter [R]"),
    "stroke": (0.2, "m", "cylinder stroke [R]"),
    "x0": (0.05, "m", "initial piston position [R]"),
    "m_load": (20.0, "kg", "load mass with piston and rod [R]"),
    "F_c": (100.0, "N", "Coulomb seal friction [R]"),
    "sigma": (3000.0, "N*s/m", "viscous friction (damps the oil spring in the stops) [R]"),
    "t_extend": (0.05, "s", "start of the extend command [R]"),
    "t_stop": (0.45, "s", "start of the first stop [R]"),
    "t_retract": (0.65, "s", "start of the retract command [R]"),
    "t_hold": (0.9, "s", "start of the final stop [R]"),
    "t_ramp": (0.02, "s", "command ramp time at each change [R]"),
    "t_end": (1.1, "s", "end of the default scenario [R]"),
}


def command_schedule(v: dict[str, float]) -> tuple[list[float], list[float]]:
    """Valve command [-] over time [s]: rest, extend (+1), stop (0), retract (-1), stop."""
    r = v["t_ramp"]
    t = [0.0, v["t_extend"], v["t_extend"] + r, v["t_stop"], v["t_stop"] + r, v["t_retract"],
         v["t_retract"] + r, v["t_hold"], v["t_hold"] + r]
    u = [0.0, 0.0, 1.0, 1.0, 0.0, 0.0, -1.0, -1.0, 0.0]
    return t, u


def _settings(overrides: dict[str, float]) -> dict[str, float]:
    for key in overrides:
        if key not in CYLINDER_DRIVE_DEFAULTS:
            raise ParameterError(f"cylinder_drive: unknown setting '{key}'{suggest(key, CYLINDER_DRIVE_DEFAULTS)}")
    v = {k: float(overrides.get(k, d[0])) for k, d in CYLINDER_DRIVE_DEFAULTS.items()}
    times = [v[k] for k in ("t_extend", "t_stop", "t_retract", "t_hold", "t_end")]
    if not all(b - a > v["t_ramp"] for a, b in zip(times, times[1:])) or v["t_extend"] <= 0 or v["t_ramp"] <= 0:
        raise ParameterError("cylinder_drive: the schedule needs 0 < t_extend < t_stop < t_retract < t_hold < t_end, "
                             f"each phase longer than t_ramp = {v['t_ramp']} s; got "
                             + ", ".join(f"{k} = {v[k]}" for k in ("t_extend", "t_stop", "t_retract", "t_hold", "t_end")))
    return v


@register("cylinder_drive", "pump, relief valve, proportional 4/3 valve, cylinder and load: extend, stop, retract")
def cylinder_drive(**overrides: float) -> Circuit:
    """Cylinder drive: pump, relief valve, closed-centre 4/3 valve, double-acting cylinder, load mass.

    Parameters
    ----------
    **overrides : float
        Any key of ``CYLINDER_DRIVE_DEFAULTS`` (SI units).

    Returns
    -------
    Circuit
        Components ``tank``, ``pump``, ``line``, ``relief``, ``valve``, ``cylinder``, ``load``,
        ``command``. The valve's A port feeds the cap side (``x > 0`` extends).
    """
    v = _settings(overrides)
    c = Circuit("cylinder_drive", description=__doc__)
    tank = c.add("tank", Tank(p=1e5))
    pump = c.add("pump", FixedDisplacementPump(V_g=v["V_g"], n=v["n"]))
    line = c.add("line", Volume(V=v["V_line"], p0=1e5))
    relief = c.add("relief", ReliefValve(p_crack=v["p_relief"], dp_open=v["dp_relief"]))
    valve = c.add("valve", ProportionalValve43(centre="closed", Q_nom=v["Q_nom"], dp_nom=v["dp_nom"],
                                               w_v=2 * np.pi * v["f_valve"], zeta_v=v["zeta_valve"]))
    cyl = c.add("cylinder", Cylinder(bore=v["bore"], rod=v["rod"], stroke=v["stroke"], F_c=v["F_c"],
                                     F_s=v["F_c"], sigma=v["sigma"], x0=v["x0"]))
    load = c.add("load", Mass(m=v["m_load"], s0=v["x0"]))
    t, u = command_schedule(v)
    command = c.add("command", Table(t, u))

    c.connect(tank.port, pump.inlet, relief.b, valve.T)
    c.connect(pump.outlet, line.port, relief.a, valve.P)
    c.connect(valve.A, cyl.a)
    c.connect(valve.B, cyl.b)
    c.connect(cyl.flange, load.a)
    c.connect(command.y, valve.u)
    c.metadata.update(
        t_end=v["t_end"], n_points=1101, solver="cvodes",
        plot=["load.a.s", "line.port.p", "cylinder.p_A", "cylinder.p_B", "valve.x"],
        csv=["load.a.s", "load.v", "line.port.p", "cylinder.p_A", "cylinder.p_B", "valve.x", "relief.a.q",
             "pump.outlet.q"],
        sources={k: d[2] for k, d in CYLINDER_DRIVE_DEFAULTS.items()},
        summary=functools.partial(_summary, v=dict(v)))   # picklable, unlike a lambda
    return c


@dataclass(frozen=True)
class DriveMetrics:
    """What the drive's user reads off a run (speeds at the middle of each phase)."""

    extend_speed: float       # [m/s] mean rod speed over the middle half of the extend phase
    retract_speed: float      # [m/s] mean rod speed (positive) over the middle half of the retract phase
    extend_expected: float    # [m/s] pump delivery / A_cap over the same window
    retract_expected: float   # [m/s] pump delivery / A_rod over the same window
    drift_stop: float         # [m] position change over the second half of the first stop
    p_max: float              # [Pa] highest supply line pressure


def _window(t: np.ndarray, a: float, b: float) -> np.ndarray:
    lo, hi = a + 0.25 * (b - a), a + 0.75 * (b - a)
    return (t >= lo) & (t <= hi)


def drive_metrics(res, v: dict[str, float] | None = None) -> DriveMetrics:
    """Speeds, hold drift and peak pressure from a ``cylinder_drive`` result (settings ``v``)."""
    v = _settings({}) if v is None else v
    t, x, q = res.t, res["load.a.s"], -res["pump.outlet.q"]
    a_cap = np.pi * v["bore"] ** 2 / 4
    a_rod = np.pi * (v["bore"] ** 2 - v["rod"] ** 2) / 4
    ext = _window(t, v["t_extend"] + v["t_ramp"], v["t_stop"])
    ret = _window(t, v["t_retract"] + v["t_ramp"], v["t_hold"])

    def speed(mask):
        tt, xx = t[mask], x[mask]
        return float((xx[-1] - xx[0]) / (tt[-1] - tt[0]))

    hold = (t >= 0.5 * (v["t_stop"] + v["t_retract"])) & (t <= v["t_retract"])
    return DriveMetrics(speed(ext), -speed(ret), float(np.mean(q[ext])) / a_cap, float(np.mean(q[ret])) / a_rod,
                        float(x[hold][-1] - x[hold][0]), float(np.max(res["line.port.p"])))


def _summary(res, v: dict[str, float]) -> list[str]:
    """Lines the CLI prints after a run."""
    m = drive_metrics(res, v)
    return [f"extend speed                {1e3 * m.extend_speed:8.1f} mm/s  (Q/A_cap {1e3 * m.extend_expected:8.1f} mm/s)",
            f"retract speed               {1e3 * m.retract_speed:8.1f} mm/s  (Q/A_rod {1e3 * m.retract_expected:8.1f} mm/s)",
            f"drift while stopped         {1e6 * m.drift_stop:8.2f} um",
            f"peak supply pressure        {m.p_max / 1e5:8.1f} bar  (relief cracks at {(v['p_relief'] + 1e5) / 1e5:.1f} bar abs)"]
