"""The direct-acting 3-way pressure control valve feeding a consumer volume with a load orifice
(thesis chapter 3; reference section 4 [R]).

Sources of the default values: notch geometry, overlap, clearance and viscosity from Table 2.1 of
the thesis [T]; alpha_d = 0.6 and rho = 850 kg/m^3 inferred from the thesis' figures [I]; spool mass,
damping, spring, preload, feedback area, supply pressure, consumer volume, load orifice and the
solenoid force step are reconstructed to give a valve of the thesis' size (controlled pressure
around 10 bar, spool natural frequency ~110 Hz) [R].

The spool damping is 20 N s/m (spool damping ratio d/(2*sqrt(m*c)) = 1.41): with the default
triangular notches the coupled valve/consumer mode (~450 Hz) then has a damping ratio of ~0.2 at
both solenoid levels, so the default step settles within the scenario; with 10 N s/m it rings
(damping ratio ~0.04) and the circular notch is unstable there. The rectangular edge is unstable at
the default operating points for any of these dampings (reference section 4).

:func:`operating_settings` inverts the equilibrium: the supply pressure, load area and solenoid
force that put the steady state at a chosen controlled pressure, pressure drop and spool position,
for stability maps over ``(p_S - p, x)`` (reference section 4).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from ..circuit import Circuit
from ..components import Fluid, Orifice, PressureControlValve, PressureSource, Step, Tank, Volume
from ..errors import ParameterError
from .registry import register

__all__ = ["pressure_control_valve", "PCV_DEFAULTS", "operating_settings"]

#: default parameters and where they come from
PCV_DEFAULTS = {
    "p_S": (30e5, "Pa", "supply pressure [R]"),
    "p_T": (1e5, "Pa", "tank pressure [R]"),
    "F_M0": (60.0, "N", "solenoid force before the step [R]"),
    "F_M1": (80.0, "N", "solenoid force after the step [R]"),
    "t_step": (0.02, "s", "time of the solenoid step [R]"),
    "V": (5e-5, "m^3", "consumer volume [R]"),
    "A_load": (3e-7, "m^2", "load orifice area [R]"),
    "m": (0.01, "kg", "spool mass [R]"),
    "d": (20.0, "N*s/m", "spool damping [R]; damping ratio ~0.2 of the valve/consumer mode (triangular)"),
    "c": (5000.0, "N/m", "spring stiffness [R]"),
    "F0": (20.0, "N", "spring preload [R]"),
    "A_F": (5e-5, "m^2", "feedback area [R]"),
    "u": (5e-4, "m", "overlap of both edges, Table 2.1 [T]"),
    "D": (0.01, "m", "bore diameter, Table 2.1 [T]"),
    "dr": (15e-6, "m", "radial clearance, Table 2.1 [T]"),
    "eta": (0.01, "Pa*s", "viscosity, Table 2.1 [T]"),
}


@register("pressure_control_valve", "direct-acting 3-way pressure control valve, consumer volume, load orifice")
def pressure_control_valve(geometry: str = "triangular", leakage: bool = True, solenoid: str = "step",
                           **overrides: float) -> Circuit:
    """Pressure control valve circuit (thesis chapter 3).

    Parameters
    ----------
    geometry : {"rectangular", "triangular", "circular"}
        Notch geometry of both control edges (Table 2.1 dimensions, n_N = 4).
    leakage : bool
        Thesis leakage model on the edges (True) or ideal edges (False).
    solenoid : {"step", "input"}
        "step": the solenoid force steps from ``F_M0`` to ``F_M1`` at ``t_step``; "input": the
        valve's ``F_M`` is left unconnected, an external input of the system (for linearization,
        Bode plots and controllers).
    **overrides : float
        Any key of ``PCV_DEFAULTS``.

    Returns
    -------
    Circuit
        Components ``supply``, ``tank``, ``valve``, ``consumer``, ``load`` (and ``solenoid``).
    """
    unknown = set(overrides) - set(PCV_DEFAULTS)
    if unknown:
        from ..util import suggest
        name = sorted(unknown)[0]
        raise ParameterError(f"pressure_control_valve: unknown setting '{name}'{suggest(name, PCV_DEFAULTS)}")
    v = {k: overrides.get(k, d[0]) for k, d in PCV_DEFAULTS.items()}
    c = Circuit("pressure_control_valve", fluid=Fluid(eta=v["eta"]), description=__doc__)
    sup = c.add("supply", PressureSource(p=v["p_S"]))
    tank = c.add("tank", Tank(p=v["p_T"]))
    valve = c.add("valve", PressureControlValve(
        geometry=geometry, leakage=leakage, m=v["m"], d=v["d"], c=v["c"], F0=v["F0"], A_F=v["A_F"],
        u_PA=v["u"], u_AT=v["u"], D=v["D"], dr=v["dr"]))
    vol = c.add("consumer", Volume(V=v["V"], p0=v["p_T"]))
    load = c.add("load", Orifice(A=v["A_load"]))
    c.connect(sup.port, valve.P)
    c.connect(valve.A, vol.port, load.a)
    c.connect(valve.T, load.b, tank.port)
    if solenoid == "step":
        sol = c.add("solenoid", Step(offset=v["F_M0"], height=v["F_M1"] - v["F_M0"], t0=v["t_step"]))
        c.connect(sol.y, valve.F_M)
    elif solenoid != "input":
        raise ParameterError(f"pressure_control_valve: solenoid must be 'step' or 'input', got {solenoid!r}")
    c.metadata.update(t_end=0.06, n_points=1201, solver="cvodes",
                      plot=["consumer.port.p", "valve.x"],
                      csv=["consumer.port.p", "valve.x", "valve.q_PA", "valve.q_AT", "load.a.q"],
                      sources={k: d[2] for k, d in PCV_DEFAULTS.items()})
    return c


def operating_settings(system: Any, *, x: float, dp: float, p: float,
                       params: dict[str, float] | None = None) -> dict[str, dict[str, float]]:
    """Settings that make ``(p, v = 0, x)`` the steady state of a compiled PCV circuit.

    The equilibrium of reference section 4 has two conditions,

    * force balance of the spool: ``F_M = A_F*(p - p_T) + F0 + c*x`` (stops not touched), and
    * flow balance of the consumer: ``q_PA(x, p_S, p) - q_AT(x, p, p_T) = q_load(A_load, p - p_T)``,

    so for a chosen controlled pressure ``p``, pressure drop ``dp = p_S - p`` and spool position
    ``x`` the supply pressure is ``p + dp``, the solenoid force follows from the first and the load
    area from the second condition. Both are solved on the compiled equations themselves
    (``system.f_ode``), so every detail of the edge laws (leakage, the regularized root) is honoured:
    ``F_M`` exactly (the spool equation is linear in it), ``A_load`` by Brent's method on
    ``log(A_load)`` (the load flow grows monotonically with the area).

    Parameters
    ----------
    system : System
        ``hydronet.compile(pressure_control_valve(...))``, with ``solenoid="input"`` (``F_M`` is then
        the input ``valve.F_M``) or ``"step"`` (the parameter ``solenoid.offset``, the force before
        the step, i.e. at ``t = 0``).
    x : float
        Spool position [m]; inside the stops.
    dp : float
        Supply minus controlled pressure ``p_S - p`` [Pa], > 0.
    p : float
        Controlled (consumer) pressure [Pa], absolute, above the tank pressure.
    params : dict, optional
        Other parameter overrides by path (e.g. ``{"valve.d": 20.0}``); kept in the result.

    Returns
    -------
    dict
        ``{"params": {...}, "inputs": {...}, "start": {...}}``: pass them as ``params=``, ``inputs=``
        and ``start=`` to :func:`hydronet.steady_state` (or :func:`hydronet.analysis.linearize`).

    Raises
    ------
    ParameterError
        ``p`` not above the tank pressure, ``dp <= 0``, ``x`` outside the stops, or no load area
        balances the valve flow (the valve passes more to the tank than from the supply there).
    """
    from scipy.optimize import brentq

    base = dict(params or {})
    pv = system.param_vector(base)
    P = dict(zip(system.parameters, pv))
    p_T = P["tank.p"]
    if not p > p_T:
        raise ParameterError(f"operating_settings: p = {p!r} Pa must be above the tank pressure {p_T!r} Pa")
    if not dp > 0:
        raise ParameterError(f"operating_settings: dp = p_S - p must be > 0, got {dp!r} Pa")
    if not P["valve.x_min"] + P["valve.eps_stop"] < x < P["valve.x_max"] - P["valve.eps_stop"]:
        raise ParameterError(f"operating_settings: x = {x!r} m is not inside the stops "
                             f"({P['valve.x_min']!r}, {P['valve.x_max']!r}) m")
    force_in_input = "valve.F_M" in system.inputs
    if not force_in_input and "solenoid.offset" not in P:
        raise ParameterError("operating_settings: the system has neither the input valve.F_M nor the "
                             "parameter solenoid.offset")
    base["supply.p"] = p + dp
    states = {"consumer.port.p": p, "valve.v": 0.0, "valve.x": x}
    xv = np.array([states[s] for s in system.states], dtype=float)
    i_p, i_v = system.states.index("consumer.port.p"), system.states.index("valve.v")
    z0 = system.z_guess(None)

    def rates(force: float, area: float) -> np.ndarray:
        prm = {**base, "load.A": area}
        inp: dict[str, float] = {}
        if force_in_input:
            inp["valve.F_M"] = force
        else:
            prm["solenoid.offset"] = force
        return np.array(system.f_ode(0.0, xv, z0, system.param_vector(prm), system.input_vector(inp))).ravel()

    a_ref = P["load.A"]
    r0, r1 = rates(0.0, a_ref)[i_v], rates(1.0, a_ref)[i_v]
    force = -r0 / (r1 - r0)                      # v' is affine in F_M

    def balance(log_area: float) -> float:
        return rates(force, float(np.exp(log_area)))[i_p]

    lo, hi = np.log(1e-16), np.log(1e-2)
    if not balance(lo) > 0 > balance(hi):
        raise ParameterError(f"operating_settings: no load area balances the valve flow at x = {x!r} m, "
                             f"p = {p!r} Pa, p_S = {p + dp!r} Pa (the valve does not deliver there)")
    area = float(np.exp(brentq(balance, lo, hi, xtol=1e-14, rtol=1e-15, maxiter=200)))
    base["load.A"] = area
    out = {"params": base, "inputs": {}, "start": states}
    if force_in_input:
        out["inputs"]["valve.F_M"] = float(force)
    else:
        base["solenoid.offset"] = float(force)
    return out
