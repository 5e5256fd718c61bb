"""Pumps: fixed displacement with viscous leakage, translatory vane pump and cam ring (reference sections 5, 6)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from component_helpers import evaluate, integral, storage

import hydronet as hn
from hydronet.components import (Damper, EndStop, Fixed, FixedDisplacementPump, Fluid, Mass, Orifice, PressureSource,
                                 ReliefValve, Spring, Tank, VaneCamRing, VariableDisplacementVanePump, Volume)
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


def test_vane_pump_stroke_option_reverses_the_ring_coordinate_and_its_force():
    opts = dict(b=0.02, R=0.03, z=9, e0=2e-3, n=25.0, C_leak=0.0, delta=0.4, alpha=0.1)
    plus = pump_bench(VariableDisplacementVanePump(**opts))
    minus = pump_bench(VariableDisplacementVanePump(stroke=-1, **opts))
    for s in (-1e-3, 0.0, 5e-4, 2e-3):
        q = -evaluate(minus, "pump.outlet.q", {"ring.s0": s})
        assert q == pytest.approx(25.0 * 4 * 0.02 * 0.03 * (2e-3 - s) * 9 * math.sin(math.pi / 9), rel=1e-12,
                                  abs=1e-18)
        assert q == pytest.approx(-evaluate(plus, "pump.outlet.q", {"ring.s0": -s}), rel=1e-14, abs=1e-18)
    # the same physical force (towards smaller eccentricity) is +s for stroke=-1
    F_plus, F_minus = -evaluate(plus, "pump.flange.f"), -evaluate(minus, "pump.flange.f")
    assert F_minus == pytest.approx(2 * 50e5 * 0.02 * 0.03 * math.cos(0.4) * math.sin(0.1), rel=1e-12)
    assert F_minus == -F_plus
    for bad in (0, 2, True, "-1"):
        with pytest.raises(ParameterError, match="stroke must be"):
            VariableDisplacementVanePump(stroke=bad)


RING = dict(b=0.016, R=0.035, z=10, e0=3.5e-3, delta=0.3, alpha=0.0117, n=2000 / 60, C_leak=1e-13)


def ring_circuit(bundled: bool, A_load: float = 6e-6) -> hn.Circuit:
    """Pump into a line volume and a load orifice; the ring either bundled or assembled from parts."""
    c = hn.Circuit("ring")
    tank = c.add("tank", Tank())
    if bundled:
        pump = c.add("pump", VaneCamRing(m=0.32, d=10.0, c=5000.0, F0=25.0, **RING))
    else:
        pump = c.add("pump", VariableDisplacementVanePump(stroke=-1, **RING))
        ring, housing = c.add("ring", Mass(m=0.32)), c.add("housing", Fixed())
        spring, damper = c.add("spring", Spring(c=5000.0, F0=25.0)), c.add("damper", Damper(d=10.0))
        stops = c.add("stops", EndStop(m=0.32, x_min=0.0, x_max=3.5e-3))
        c.connect(housing.flange, spring.a, damper.a)
        c.connect(ring.a, spring.b, damper.b, stops.flange, pump.flange)
    line, load = c.add("line", Volume(V=1e-3)), c.add("load", Orifice(A=A_load))
    c.connect(tank.port, pump.inlet, load.b)
    c.connect(pump.outlet, line.port, load.a)
    return c


def test_vane_cam_ring_is_the_pump_with_mass_spring_damper_and_stops_on_its_flange():
    kw = dict(rtol=1e-10, atol=1e-12, n_points=2001)
    bundled = hn.simulate(hn.compile(ring_circuit(True)), 0.2, **kw)
    parts = hn.simulate(hn.compile(ring_circuit(False)), 0.2, **kw)
    s = bundled["pump.flange.s"]
    assert np.max(np.abs(s - parts["ring.a.s"])) < 1e-6 * 3.5e-3
    assert np.max(np.abs(bundled["line.port.p"] - parts["line.port.p"])) < 1e-6 * np.max(parts["line.port.p"])
    # the ring leaves its stop at full eccentricity and hunts across its stroke (the direct
    # compensation with Table 6.2 damping is unstable, see the vane_pump circuit), stops included
    assert np.max(s) > 3.4e-3 and -1e-5 < np.min(s) < 1e-6


def test_vane_cam_ring_static_force_balance_and_stops():
    c = hn.Circuit("ring_static")
    inlet, outlet = c.add("inlet", PressureSource(p=1e5)), c.add("outlet", PressureSource(p=28e5))
    ring = c.add("ring", VaneCamRing(**RING))
    c.connect(inlet.port, ring.inlet)
    c.connect(outlet.port, ring.outlet)
    system = hn.compile(c)
    K_F = 2 * 0.016 * 0.035 * math.cos(0.3) * math.sin(0.0117)
    for p, start in ((28e5, 1e-3), (12e5, 0.0), (45e5, 3.5e-3)):
        op = hn.steady_state(system, params={"outlet.p": p}, start={"ring.flange.s": start})
        x = op["ring.flange.s"]
        if p == 28e5:                                        # free: K_F*dp = F0 + c*x
            assert K_F * (p - 1e5) == pytest.approx(25.0 + 5000.0 * x, rel=1e-9)
        elif p == 12e5:                                      # held on the full-eccentricity stop
            assert -1e-5 < x <= 0.0
        else:                                                # pushed onto the zero-displacement stop
            assert 3.5e-3 <= x < 3.5e-3 + 1e-5
            assert -op["ring.outlet.q"] == pytest.approx(-1e-13 * 44e5 / 0.01, rel=0.02)
    with pytest.raises(ParameterError, match=r"pump\.e_min"):
        c2 = ring_circuit(True)
        c2.pump.set_parameter("e_min", 4e-3)
        hn.compile(c2)
    with pytest.raises(ParameterError, match=r"pump\.m"):
        c3 = ring_circuit(True)
        c3.pump.set_parameter("m", -1.0)
        hn.compile(c3)
