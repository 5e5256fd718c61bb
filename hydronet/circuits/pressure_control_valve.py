"""The direct-acting 3-way pressure control valve feeding a consumer volume with a load orifice
(thesis chapter 3; reference section 4 [R]).

Sources of the default values: notch geometry, overlap, clearance and viscosity from Table 2.1 of
the thesis [T]; alpha_d = 0.6 and rho = 850 kg/m^3 inferred from the thesis' figures [I]; spool mass,
damping, spring, preload, feedback area, supply pressure, consumer volume, load orifice and the
solenoid force step are reconstructed to give a valve of the thesis' size (controlled pressure
around 10 bar, spool natural frequency ~110 Hz) [R].
"""
from __future__ import annotations

from ..circuit import Circuit
from ..components import Fluid, Orifice, PressureControlValve, PressureSource, Step, Tank, Volume
from .registry import register

__all__ = ["pressure_control_valve", "PCV_DEFAULTS"]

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
    "d": (10.0, "N*s/m", "spool damping [R]"),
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
        from ..errors import ParameterError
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
        from ..errors import ParameterError
        raise ParameterError(f"pressure_control_valve: solenoid must be 'step' or 'input', got {solenoid!r}")
    c.metadata.update(t_end=0.06, n_points=1201, solver="cvodes",
                      plot=["consumer.port.p", "valve.x"],
                      csv=["consumer.port.p", "valve.x", "valve.q_PA", "valve.q_AT", "load.a.q"],
                      sources={k: d[2] for k, d in PCV_DEFAULTS.items()})
    return c
