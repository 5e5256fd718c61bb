"""The engine's basic components against their closed forms: fluid, volume, orifice, laminar
resistance, sources, mechanics and signal blocks."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

import hydronet as hn
from hydronet.components import (Add, Constant, ConstantForce, ControlledPressureSource, Damper, Fixed, FlowSource,
                                 Fluid, Gain, LaminarResistance, Mass, Orifice, PressureSource, Spring, Tank, Volume)


# -- fluid -------------------------------------------------------------------------------------

def test_fluid_defaults_and_laws():
    fl = Fluid()
    assert fl.gamma() == pytest.approx(0.029104, abs=5e-7)          # alpha_d = 0.6, rho = 850 [I]
    assert fl.bulk_modulus(100e5) == pytest.approx(1.65e9 + 9.558 * 100e5)
    assert fl.viscosity() == pytest.approx(0.01)
    hot = Fluid(T=50.0)
    assert hot.viscosity() == pytest.approx(0.01 * math.exp(-0.3))   # 10 K above T_ref
    # the transition pressure is where the orifice Reynolds number reaches Re_crit
    A = 2e-6
    dpt = fl.transition_pressure(A)
    q = fl.gamma() * A * math.sqrt(dpt)
    re = q * math.sqrt(4 * A / math.pi) / (A * fl.viscosity() / fl.rho)
    assert re == pytest.approx(fl.Re_crit, rel=1e-12)


def test_entrained_air_softens_the_fluid_at_low_pressure_only():
    air = Fluid(air_fraction=0.01)
    oil = Fluid()
    # at p_atm: 1/E = (1-a)/E_oil + a/p_atm  (isothermal gas, mixture of compliances)
    e_atm = 1.0 / ((1 - 0.01) / oil.bulk_modulus(1e5) + 0.01 / 1e5)
    assert air.bulk_modulus(1e5) == pytest.approx(e_atm, rel=1e-3)
    assert air.bulk_modulus(1e5) < 0.01 * oil.bulk_modulus(1e5)
    assert air.bulk_modulus(300e5) > 0.9 * oil.bulk_modulus(300e5)
    # symbolic and numeric evaluation agree
    p = ca.SX.sym("p")
    f = ca.Function("E", [p], [Fluid(air_fraction=0.01).bulk_modulus(p)])
    assert float(f(50e5)) == pytest.approx(air.bulk_modulus(50e5), rel=1e-12)


# -- volume with E(p) = E0 + Kp*p ------------------------------------------------------------------

def test_volume_filled_at_constant_flow_follows_the_bulk_modulus_law():
    q, V, p0 = 2e-5, 1e-3, 1e5
    c = hn.Circuit("fill")
    src = c.add("src", FlowSource(q=q))
    vol = c.add("vol", Volume(V=V, p0=p0))
    c.connect(src.port, vol.port)
    res = hn.simulate(hn.compile(c), 0.2, rtol=1e-10, atol=1e-12)
    E0, Kp = 1.65e9, 9.558
    # V/(E0 + Kp p) dp/dt = q  ->  ln((E0 + Kp p)/(E0 + Kp p0))/Kp = q t/V
    exact = ((E0 + Kp * p0) * np.exp(Kp * q * res.t / V) - E0) / Kp
    assert np.max(np.abs(res["vol.port.p"] - exact) / exact) < 1e-8
    assert np.allclose(res["src.port.q"], -q)                     # sign convention: q into the source


# -- orifice and laminar resistance -----------------------------------------------------------------

def _two_sources(component, p_a, p_b):
    c = hn.Circuit("bench")
    a = c.add("a", PressureSource(p=p_a))
    b = c.add("b", PressureSource(p=p_b))
    r = c.add("r", component)
    c.connect(a.port, r.a)
    c.connect(r.b, b.port)
    return hn.compile(c)


def _flow(system, params=None):
    p = system.param_vector(params)
    return float(system.f_out(0, [], [], p, [])[system.output_index("r.a.q")])


def test_orifice_turbulent_law_reversal_and_laminar_slope():
    A = 1e-6
    system = _two_sources(Orifice(A=A), 50e5, 1e5)
    g = Fluid().gamma()
    assert _flow(system) == pytest.approx(g * A * math.sqrt(49e5), rel=1e-9)
    assert _flow(system, {"a.p": 1e5, "b.p": 50e5}) == pytest.approx(-g * A * math.sqrt(49e5), rel=1e-9)
    # finite slope at dp = 0: the regularized root is linear there, dq/ddp = gamma*A/sqrt(dp_t)
    dpt = Fluid().transition_pressure(A)
    h = 1e-3 * dpt
    slope = (_flow(system, {"a.p": 1e5 + h}) - _flow(system, {"a.p": 1e5 - h})) / (2 * h)
    assert slope == pytest.approx(g * A / math.sqrt(dpt), rel=1e-4)


def test_laminar_resistance_is_linear_and_symmetric():
    system = _two_sources(LaminarResistance(G=3e-12), 20e5, 5e5)
    assert _flow(system) == pytest.approx(3e-12 * 15e5, rel=1e-12)
    assert _flow(system, {"a.p": 5e5, "b.p": 20e5}) == pytest.approx(-3e-12 * 15e5, rel=1e-12)


def test_controlled_pressure_source_follows_its_signal():
    c = hn.Circuit("cps")
    k = c.add("k", Constant(k=7e5))
    ps = c.add("ps", ControlledPressureSource())
    r = c.add("r", LaminarResistance(G=1e-12))
    t = c.add("t", Tank(p=2e5))
    c.connect(k.y, ps.u)
    c.connect(ps.port, r.a)
    c.connect(r.b, t.port)
    s = hn.compile(c)
    y = np.array(s.f_out(0, [], [], s.p_default, [])).ravel()
    assert y[s.output_index("r.a.q")] == pytest.approx(1e-12 * 5e5)


# -- mechanics ------------------------------------------------------------------------------------

def test_constant_force_accelerates_a_free_mass():
    c = hn.Circuit("push")
    m = c.add("m", Mass(m=2.0))
    f = c.add("f", ConstantForce(F=10.0))
    c.connect(f.flange, m.a)
    res = hn.simulate(hn.compile(c), 1.0, rtol=1e-10, atol=1e-12)
    assert np.allclose(res["m.a.s"], 10.0 / 2.0 * res.t ** 2 / 2, atol=1e-9)
    assert np.allclose(res["m.v"], 5.0 * res.t, atol=1e-9)


def test_spring_preload_and_damper_sign_conventions():
    """A mass held by a preloaded spring against a force settles where the forces balance; the
    damper only slows the way there."""
    c = hn.Circuit("preload")
    wall = c.add("wall", Fixed())
    k = c.add("k", Spring(c=1e4, F0=50.0))
    d = c.add("d", Damper(d=300.0))
    m = c.add("m", Mass(m=0.5))
    f = c.add("f", ConstantForce(F=-20.0))
    c.connect(wall.flange, k.a, d.a)
    c.connect(k.b, d.b, m.a)
    c.connect(m.b, f.flange)
    s = hn.compile(c)
    op = hn.steady_state(s)
    # spring tension c*s + F0 pulls the mass back to the wall; the force pushes it there too:
    # c*s + F0 = F  ->  s = (F - F0)/c
    assert op["m.a.s"] == pytest.approx((-20.0 - 50.0) / 1e4, rel=1e-9)
    res = hn.simulate(s, 0.5, rtol=1e-9, atol=1e-12)
    assert res.final("m.a.s") == pytest.approx(op["m.a.s"], rel=1e-4)
    assert np.all(np.diff(res["m.a.s"]) <= 1e-12)                 # overdamped: monotonic approach
    assert abs(res.final("d.b.f")) < 1e-5 * 50.0                 # no damper force at rest (vs 50 N)


# -- signal blocks -------------------------------------------------------------------------------

def test_gain_and_add_blocks():
    c = hn.Circuit("sig")
    k1 = c.add("k1", Constant(k=2.0))
    k2 = c.add("k2", Constant(k=-3.0))
    g = c.add("g", Gain(k=4.0))
    a = c.add("a", Add(k1=0.5, k2=2.0))
    c.connect(k1.y, g.u)
    c.connect(g.y, a.u1)
    c.connect(k2.y, a.u2)
    res = hn.simulate(hn.compile(c), 0.1, n_points=3)
    assert np.allclose(res["a.y"], 0.5 * 8.0 + 2.0 * -3.0)
