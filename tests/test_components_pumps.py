"""Pumps: fixed displacement with viscous leakage, translatory vane pump (reference sections 5, 6)."""
from __future__ import annotations

import math

import pytest
from component_helpers import evaluate, integral, storage

import hydronet as hn
from hydronet.components import (Fixed, FixedDisplacementPump, Fluid, PressureSource, ReliefValve, Tank,
                                 VariableDisplacementVanePump, Volume)
from hydronet.components.pumps import vane_displacement
from hydronet.errors import ParameterError


def pump_bench(pump, p_in: float = 1e5, p_out: float = 51e5, fluid=None, s: float = 0.0) -> hn.System:
    c = hn.Circuit("pump", fluid=fluid)
    inlet, outlet = c.add("inlet", PressureSource(p=p_in)), c.add("outlet", PressureSource(p=p_out))
    c.add("pump", pump)
    c.connect(inlet.port, pump.inlet)
    c.connect(pump.outlet, outlet.port)
    if "flange" in pump._ports:
        ring = c.add("ring", Fixed(s0=s))
        c.connect(ring.flange, pump.flange)
    return hn.compile(c)


def test_fixed_pump_delivers_displacement_times_speed_minus_laminar_leakage():
    system = pump_bench(FixedDisplacementPump(V_g=1.2e-5, n=40.0, C_leak=2e-14))
    q = evaluate(system, "pump.outlet.q")
    assert -q == pytest.approx(1.2e-5 * 40.0 - 2e-14 * 50e5 / 0.01, rel=1e-12)
    assert evaluate(system, "pump.inlet.q") == pytest.approx(-q, rel=1e-14)      # enters at the inlet
    # hot oil (60 degC, eta falls by exp(-0.6)) leaks exp(0.6) times more
    leak_cold = 1.2e-5 * 40.0 + q
    leak_hot = 1.2e-5 * 40.0 + evaluate(system, "pump.outlet.q", {"fluid.T": 60.0})
    assert leak_hot / leak_cold == pytest.approx(math.exp(0.6), rel=1e-12)
    # no pressure rise: no leakage
    assert -evaluate(system, "pump.outlet.q", {"outlet.p": 1e5}) == pytest.approx(4.8e-4, rel=1e-14)


def test_pump_against_a_relief_valve_conserves_mass():
    c = hn.Circuit("supply")
    tank, drain = c.add("tank", Tank()), c.add("drain", Tank())
    pump = c.add("pump", FixedDisplacementPump(V_g=5e-6, n=20.0))
    vol = c.add("vol", Volume(V=5e-4))
    rv = c.add("rv", ReliefValve(p_crack=60e5, dp_open=5e5))
    c.connect(tank.port, pump.inlet)
    c.connect(pump.outlet, vol.port, rv.a)
    c.connect(rv.b, drain.port)
    res = hn.simulate(hn.compile(c), 1.0, rtol=1e-10, atol=1e-12, n_points=10001)
    p = res.final("vol.port.p")
    assert 60e5 < p < 66e5
    delivered = integral(res.t, -res["pump.outlet.q"])
    assert delivered == pytest.approx(integral(res.t, res["rv.a.q"]) + storage(5e-4, 1e5, p), rel=1e-4)
    # at the end the relief takes the pump's delivery, smaller than V_g*n by the leakage
    assert res.final("rv.a.q") == pytest.approx(1e-4 - 1e-14 * (p - 1e5) / 0.01, rel=1e-6)


def test_vane_displacement_formula():
    assert vane_displacement(0.02, 0.03, 3e-3, 10) == pytest.approx(4 * 0.02 * 0.03 * 3e-3 * 10 * math.sin(math.pi / 10))
    # many vanes: the 2*pi*D*e*b of a continuous ring
    assert vane_displacement(0.02, 0.03, 3e-3, 1e5) == pytest.approx(2 * math.pi * 0.06 * 3e-3 * 0.02, rel=1e-9)
    assert vane_displacement(0.02, 0.03, -3e-3, 10) == -vane_displacement(0.02, 0.03, 3e-3, 10)


def test_vane_pump_flow_follows_the_cam_ring_and_the_ring_feels_the_pressure():
    pump = VariableDisplacementVanePump(b=0.02, R=0.03, z=9, e0=2e-3, n=25.0, C_leak=0.0, delta=0.4, alpha=0.1)
    system = pump_bench(pump)
    for s in (-3e-3, -2e-3, 0.0, 1e-3):
        q = -evaluate(system, "pump.outlet.q", {"ring.s0": s})
        assert q == pytest.approx(25.0 * 4 * 0.02 * 0.03 * (2e-3 + s) * 9 * math.sin(math.pi / 9), rel=1e-12,
                                  abs=1e-18)
    # stroke force -2*dp*b*R*cos(delta)*sin(alpha) on the ring: towards smaller eccentricity
    F_ring = -evaluate(system, "pump.flange.f")
    assert F_ring == pytest.approx(-2 * 50e5 * 0.02 * 0.03 * math.cos(0.4) * math.sin(0.1), rel=1e-12)
    assert evaluate(system, "pump.flange.f", {"pump.alpha": 0.0}) == 0.0
    # leakage depends on viscosity as for the fixed pump
    leak = (-evaluate(system, "pump.outlet.q", {"pump.C_leak": 0.0})
            + evaluate(system, "pump.outlet.q", {"pump.C_leak": 3e-14, "fluid.eta": 0.02}))
    assert leak == pytest.approx(3e-14 * 50e5 / 0.02, rel=1e-9)


def test_pumps_refuse_bad_parameters():
    with pytest.raises(ParameterError, match=r"pump\.z.*integer"):
        pump_bench(VariableDisplacementVanePump(z=7.5))
    with pytest.raises(ParameterError, match=r"pump\.e0"):
        pump_bench(VariableDisplacementVanePump(e0=0.04, R=0.03))
    with pytest.raises(ParameterError, match=r"pump\.V_g"):
        pump_bench(FixedDisplacementPump(V_g=-1e-6))
    with pytest.raises(ParameterError, match=r"pump\.C_leak.*viscosity"):
        pump_bench(FixedDisplacementPump(), fluid=Fluid(eta=0.0))
    # without leakage an inviscid fluid is fine
    system = pump_bench(FixedDisplacementPump(C_leak=0.0), fluid=Fluid(eta=0.0))
    assert -evaluate(system, "pump.outlet.q") == pytest.approx(1e-5 * 50.0, rel=1e-14)
