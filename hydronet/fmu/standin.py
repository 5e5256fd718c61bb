"""Small hand-written systems that follow the compiled-``System`` contract (docs/system-interface.md).

They exist so that the FMU layer can be tested and benchmarked on its own: the equations are written
directly as CasADi SX expressions, with the same attribute names, orderings and call signatures the
engine produces.

* :func:`orifice_loop_system` -- a flow source fills a volume that drains through two orifices in
  series (no volume between them: one algebraic loop, the node pressure is a tear variable) into a
  second volume, which drains through a third orifice into a tank. Stiff (eigenvalues ~1e5 1/s).
* :func:`stiff_msd_system` -- two masses, a very stiff damped spring between them and a soft spring
  to the ground, driven by a force input. Eigenvalues from ~-1e6 to ~1 rad/s, no algebraic loop.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import casadi as ca
import numpy as np

from ..errors import ParameterError

__all__ = ["StandInSystem", "orifice_loop_system", "stiff_msd_system"]


@dataclass
class StandInSystem:
    """A compiled system written by hand; same attributes as ``hydronet.System``."""

    name: str
    states: list[str]
    algebraics: list[str]
    parameters: list[str]
    inputs: list[str]
    outputs: list[str]
    f_ode: ca.Function
    g_alg: ca.Function
    f_out: ca.Function
    x_nominal: np.ndarray
    z_nominal: np.ndarray
    p_default: np.ndarray
    u_default: np.ndarray
    units: dict[str, str]
    descriptions: dict[str, str]
    start: np.ndarray
    guess: np.ndarray
    real_outputs: list[str] = field(default_factory=list)
    breakpoint_times: list[float] = field(default_factory=list)
    report: str = ""

    def x_start(self, params: Mapping[str, float] | None = None,
                start: Mapping[str, float] | None = None) -> np.ndarray:
        """Start vector of the states, with per-simulation overrides by path."""
        x0 = np.array(self.start, dtype=float)
        for path, value in (start or {}).items():
            if path not in self.states:
                raise ParameterError(f"unknown state '{path}'")
            x0[self.states.index(path)] = float(value)
        return x0

    def z_guess(self, *args, **kwargs) -> np.ndarray:
        """First guess of the tear variables."""
        return np.array(self.guess, dtype=float)

    def param_vector(self, params: Mapping[str, float] | None = None) -> np.ndarray:
        """Parameter vector with overrides by path."""
        p = np.array(self.p_default, dtype=float)
        for path, value in (params or {}).items():
            if path not in self.parameters:
                raise ParameterError(f"unknown parameter '{path}'")
            p[self.parameters.index(path)] = float(value)
        return p

    def breakpoints(self, p: np.ndarray | None = None) -> list[float]:
        """Times where the inputs are not smooth."""
        return list(self.breakpoint_times)

    def explicit(self) -> ca.Function:
        """``(t, x, p, u) -> (xdot, y)`` with z eliminated by a CasADi Newton rootfinder."""
        t = ca.MX.sym("t")
        x = ca.MX.sym("x", len(self.states))
        p = ca.MX.sym("p", len(self.parameters))
        u = ca.MX.sym("u", len(self.inputs))
        if not self.algebraics:
            z = ca.MX(0, 1)
        else:
            zs = ca.MX.sym("z", len(self.algebraics))
            tx = ca.MX.sym("tx", 1 + len(self.states) + len(self.parameters) + len(self.inputs))
            nx, npar = len(self.states), len(self.parameters)
            res = self.g_alg(tx[0], tx[1:1 + nx], zs, tx[1 + nx:1 + nx + npar], tx[1 + nx + npar:])
            rf = ca.rootfinder("z_solve", "newton", ca.Function("g", [zs, tx], [res]), {"abstol": 1e-12})
            z = rf(ca.DM(self.guess), ca.vertcat(t, x, p, u))
        return ca.Function("explicit", [t, x, p, u], [self.f_ode(t, x, z, p, u), self.f_out(t, x, z, p, u)],
                           ["t", "x", "p", "u"], ["xdot", "y"])


def _reg_flow(dp: ca.SX, k: ca.SX, dp_t: ca.SX) -> ca.SX:
    """Turbulent orifice flow k*sqrt(|dp|)*sign(dp) with a smooth laminar transition at dp_t."""
    return k * dp / (dp * dp + dp_t * dp_t) ** 0.25


def _functions(t, x, z, p, u, xdot, g, y):
    args = [t, x, z, p, u]
    names = ["t", "x", "z", "p", "u"]
    return (ca.Function("f_ode", args, [xdot], names, ["xdot"]),
            ca.Function("g_alg", args, [g], names, ["res"]),
            ca.Function("f_out", args, [y], names, ["y"]))


def orifice_loop_system(name: str = "orifice_loop") -> StandInSystem:
    """Volume + two series orifices (one algebraic loop) + volume + orifice to tank; flow-source input.

    Returns
    -------
    StandInSystem
        States ``vol1.p, vol2.p``; tear variable ``o1.b.p``; input ``src.q_set``; RealOutput
        ``sensor.y`` (the pressure of ``vol2``).
    """
    parameters = ["fluid.beta", "fluid.rho", "o1.A", "o1.Cd", "o1.dp_t", "o2.A", "o2.Cd", "o2.dp_t",
                  "o3.A", "o3.Cd", "o3.dp_t", "tank.p", "vol1.V", "vol2.V"]
    p_default = np.array([1.5e9, 850.0, 2e-6, 0.7, 1e4, 3e-6, 0.7, 1e4, 4e-6, 0.7, 1e4, 1e5, 1e-6, 2e-6])
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 2)
    z = ca.SX.sym("z", 1)
    p = ca.SX.sym("p", len(parameters))
    u = ca.SX.sym("u", 1)
    P = {n: p[i] for i, n in enumerate(parameters)}
    p1, p2, pm = x[0], x[1], z[0]

    def k(o):
        return P[f"{o}.Cd"] * P[f"{o}.A"] * ca.sqrt(2.0 / P["fluid.rho"])

    q1 = _reg_flow(p1 - pm, k("o1"), P["o1.dp_t"])
    q2 = _reg_flow(pm - p2, k("o2"), P["o2.dp_t"])
    q3 = _reg_flow(p2 - P["tank.p"], k("o3"), P["o3.dp_t"])
    q_in = u[0] * (1.0 + 0.5 * ca.sin(40.0 * t))
    xdot = ca.vertcat(P["fluid.beta"] / P["vol1.V"] * (q_in - q1), P["fluid.beta"] / P["vol2.V"] * (q2 - q3))
    g = q1 - q2
    out = {
        "vol1.p": p1, "vol2.p": p2, "o1.b.p": pm,
        "o1.a.p": p1, "o1.a.q": q1, "o1.b.q": -q1,
        "o2.a.p": pm, "o2.a.q": q2, "o2.b.p": p2, "o2.b.q": -q2,
        "o3.a.p": p2, "o3.a.q": q3, "o3.b.p": P["tank.p"], "o3.b.q": -q3,
        "src.q": q_in, "o1.dp": p1 - pm, "sensor.y": p2,
    }
    outputs = sorted(out)
    y = ca.vertcat(*[out[k_] for k_ in outputs])
    f_ode, g_alg, f_out = _functions(t, x, z, p, u, xdot, g, y)
    units = {n: "Pa" for n in outputs if n.endswith(".p") or n.endswith(".dp")}
    units.update({n: "m^3/s" for n in outputs if n.endswith(".q")})
    units.update({"sensor.y": "Pa", "src.q_set": "m^3/s", "fluid.beta": "Pa", "fluid.rho": "kg/m^3",
                  "tank.p": "Pa", "vol1.V": "m^3", "vol2.V": "m^3"})
    for o in ("o1", "o2", "o3"):
        units.update({f"{o}.A": "m^2", f"{o}.Cd": "1", f"{o}.dp_t": "Pa"})
    descriptions = {n: "" for n in parameters + outputs}
    descriptions.update({"vol1.V": "volume of the first chamber", "vol2.V": "volume of the second chamber",
                         "fluid.beta": "bulk modulus", "src.q_set": "mean flow of the source",
                         "o1.b.p": "pressure between the series orifices"})
    return StandInSystem(
        name=name, states=["vol1.p", "vol2.p"], algebraics=["o1.b.p"], parameters=parameters,
        inputs=["src.q_set"], outputs=outputs, f_ode=f_ode, g_alg=g_alg, f_out=f_out,
        x_nominal=np.array([1e6, 1e6]), z_nominal=np.array([1e6]), p_default=p_default,
        u_default=np.array([2e-4]), units=units, descriptions=descriptions,
        start=np.array([1e5, 1e5]), guess=np.array([1e5]), real_outputs=["sensor.y"],
    )


def stiff_msd_system(name: str = "stiff_msd") -> StandInSystem:
    """Two masses joined by a very stiff damped spring, a soft spring to the ground, a force input.

    Returns
    -------
    StandInSystem
        States ``m1.s, m1.v, m2.s, m2.v``; input ``force.f``; no algebraic loop.
    """
    parameters = ["c1.c", "c1.d", "c2.c", "m1.m", "m2.m"]
    p_default = np.array([1e8, 1e4, 40.0, 1.0, 1e-2])
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 4)
    z = ca.SX.sym("z", 0)
    p = ca.SX.sym("p", len(parameters))
    u = ca.SX.sym("u", 1)
    P = {n: p[i] for i, n in enumerate(parameters)}
    s1, v1, s2, v2 = x[0], x[1], x[2], x[3]
    f_c1 = P["c1.c"] * (s2 - s1) + P["c1.d"] * (v2 - v1)  # force on m1 from the coupling
    f_c2 = -P["c2.c"] * s2
    xdot = ca.vertcat(v1, (f_c1 + u[0]) / P["m1.m"], v2, (-f_c1 + f_c2) / P["m2.m"])
    out = {"m1.s": s1, "m1.v": v1, "m2.s": s2, "m2.v": v2, "c1.f": f_c1, "c2.f": -f_c2,
           "c1.flange_a.s": s1, "c1.flange_b.s": s2, "c1.flange_a.f": -f_c1, "c1.flange_b.f": f_c1}
    outputs = sorted(out)
    y = ca.vertcat(*[out[k] for k in outputs])
    f_ode, g_alg, f_out = _functions(t, x, z, p, u, xdot, ca.SX(0, 1), y)
    units = {"m1.s": "m", "m2.s": "m", "m1.v": "m/s", "m2.v": "m/s", "c1.f": "N", "c2.f": "N",
             "c1.flange_a.s": "m", "c1.flange_b.s": "m", "c1.flange_a.f": "N", "c1.flange_b.f": "N",
             "c1.c": "N/m", "c1.d": "N.s/m", "c2.c": "N/m", "m1.m": "kg", "m2.m": "kg", "force.f": "N"}
    return StandInSystem(
        name=name, states=["m1.s", "m1.v", "m2.s", "m2.v"], algebraics=[], parameters=parameters,
        inputs=["force.f"], outputs=outputs, f_ode=f_ode, g_alg=g_alg, f_out=f_out,
        x_nominal=np.array([1e-2, 1e-1, 1e-2, 1e-1]), z_nominal=np.zeros(0), p_default=p_default,
        u_default=np.array([10.0]), units=units, descriptions={},
        start=np.array([0.0, 0.0, 0.0, 0.0]), guess=np.zeros(0),
    )
