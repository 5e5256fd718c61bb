"""Benches and evaluation helpers shared by the component tests (tests/test_components_*.py)."""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

import hydronet as hn
from hydronet.components import Fixed, PressureSource

GAMMA = 0.6 * np.sqrt(2.0 / 850.0)      # default fluid: alpha_d = 0.6, rho = 850


def two_port_bench(dut: Any, *, p_a: float = 21e5, p_b: float = 1e5, x: float | None = None,
                   fluid: Any = None, name: str = "bench") -> hn.Circuit:
    """``dut`` (named "dut") between pressure sources "pa" and "pb"; a flange-driven ``dut`` gets a
    Fixed "pos" at ``x`` (parameter ``pos.s0``)."""
    c = hn.Circuit(name, fluid=fluid)
    pa = c.add("pa", PressureSource(p=p_a))
    pb = c.add("pb", PressureSource(p=p_b))
    c.add("dut", dut)
    c.connect(pa.port, dut.a)
    c.connect(dut.b, pb.port)
    if "flange" in dut._ports:
        pos = c.add("pos", Fixed(s0=0.0 if x is None else x))
        c.connect(pos.flange, dut.flange)
    return c


def _vectors(system: hn.System, params: dict | None, inputs: dict | None):
    if system.nx or system.nz:
        raise ValueError("evaluate() is for benches without states or loops")
    return system.param_vector(params), system.input_vector(inputs)


def evaluate(system: hn.System, path: str, params: dict | None = None, inputs: dict | None = None) -> float:
    """Value of output ``path`` of a stateless bench."""
    p, u = _vectors(system, params, inputs)
    y = system.f_out(0.0, ca.DM(0, 1), ca.DM(0, 1), p, u)
    return float(y[system.output_index(path)])


def sensitivity(system: hn.System, path: str, wrt: str, params: dict | None = None,
                inputs: dict | None = None) -> float:
    """d(path)/d(wrt) by CasADi AD on the compiled output function; ``wrt`` a parameter or input path."""
    p0, u0 = _vectors(system, params, inputs)
    p = ca.MX.sym("p", len(p0))
    u = ca.MX.sym("u", len(u0))
    y = system.f_out(0.0, ca.MX(0, 1), ca.MX(0, 1), p, u)[system.output_index(path)]
    if wrt in system.parameters:
        var, idx = p, system.parameters.index(wrt)
    else:
        var, idx = u, system.inputs.index(wrt)
    jac = ca.Function("dydw", [p, u], [ca.jacobian(y, var)])
    return float(jac(p0, u0)[idx])


def ode_jacobian(system: hn.System, x: np.ndarray, params: dict | None = None,
                 inputs: dict | None = None, t: float = 0.0) -> np.ndarray:
    """d(xdot)/dx of a compiled system without tear variables, at state ``x`` (physical units)."""
    assert system.nz == 0
    p0, u0 = system.param_vector(params), system.input_vector(inputs)
    xs = ca.MX.sym("x", system.nx)
    f = system.f_ode(t, xs, ca.MX(0, 1), p0, u0)
    return np.array(ca.Function("J", [xs], [ca.jacobian(f, xs)])(x))


def integral(t: np.ndarray, y: np.ndarray) -> float:
    """Trapezoidal integral of samples ``y`` over ``t``."""
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def storage(V: float, p0: float, p1: float, E0: float = 1.65e9, Kp: float = 9.558) -> float:
    """Fluid volume [m^3] (at reference density) stored in a rigid V when p goes p0 -> p1 with
    E = E0 + Kp*p: ``V*int dp/E = V/Kp*ln(E(p1)/E(p0))``."""
    return V / Kp * np.log((E0 + Kp * p1) / (E0 + Kp * p0))
