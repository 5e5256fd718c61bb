"""PistonVolume (reference section 1): moving-boundary capacitance, piston force, mass conservation."""
from __future__ import annotations

import math

import numpy as np
import pytest
from component_helpers import integral

import hydronet as hn
from hydronet.components import Damper, Fixed, FlowSource, Mass, PistonVolume, Spring
from hydronet.errors import ParameterError

E0, KP = 1.65e9, 9.558


def E(p):
    return E0 + KP * p


def piston_on_spring(direction: int = 1, p0: float = 50e5, feed: float | None = None) -> hn.Circuit:
    """Chamber (V0 = 1e-5, A = 1e-4) on a damped mass-spring; closed, or fed by a flow source."""
    c = hn.Circuit("piston")
    pv = c.add("pv", PistonVolume(V0=1e-5, A=1e-4, p0=p0, direction=direction))
    mass = c.add("mass", Mass(m=0.1))
    spring, damper, wall = c.add("spring", Spring(c=1e5)), c.add("damper", Damper(d=300.0)), c.add("wall", Fixed())
    c.connect(pv.flange, mass.a)
    c.connect(mass.b, spring.b, damper.b)
    c.connect(wall.flange, spring.a, damper.a)
    if feed is not None:
        src = c.add("src", FlowSource(q=feed))
        c.connect(src.port, pv.port)
    return c


def test_closed_chamber_expands_against_a_spring_conserving_its_mass():
    res = hn.simulate(hn.compile(piston_on_spring()), 0.3, rtol=1e-10, atol=1e-12)
    x, p = res.final("mass.a.s"), res.final("pv.port.p")
    # pressure pushes the piston out (+x) until p*A balances the spring
    assert x > 0
    assert p * 1e-4 == pytest.approx(1e5 * x, rel=1e-7)
    # closed chamber: int dp/E(p) = ln(V_start/V), i.e. ln(E(p)/E(p0))/Kp = ln(V0/(V0 + A*x))
    assert math.log(E(p) / E(50e5)) / KP == pytest.approx(math.log(1e-5 / (1e-5 + 1e-4 * x)), rel=1e-7)
    # the flange force is the pressure force on the piston, p*A, pushing +x
    assert np.allclose(-res["pv.flange.f"], res["pv.port.p"] * 1e-4, rtol=1e-12)


def test_rod_side_chamber_pushes_the_other_way():
    res = hn.simulate(hn.compile(piston_on_spring(direction=-1)), 0.3, rtol=1e-10, atol=1e-12)
    x, p = res.final("mass.a.s"), res.final("pv.port.p")
    assert x < 0
    assert p * 1e-4 == pytest.approx(-1e5 * x, rel=1e-7)
    assert math.log(E(p) / E(50e5)) / KP == pytest.approx(math.log(1e-5 / (1e-5 - 1e-4 * x)), rel=1e-7)


def test_fed_chamber_stores_what_it_receives():
    q = 2e-5
    res = hn.simulate(hn.compile(piston_on_spring(p0=1e5, feed=q)), 0.05, rtol=1e-10, atol=1e-12,
                      n_points=5001)
    x, p = res["mass.a.s"], res["pv.port.p"]
    V = 1e-5 + 1e-4 * x
    # volume flow in = piston displacement + compression of the (changing) chamber volume
    dpdt = np.gradient(p, res.t)
    compressed = integral(res.t, V / E(p) * dpdt)
    assert q * res.t[-1] == pytest.approx(1e-4 * (x[-1] - x[0]) + compressed, rel=1e-4)
    assert 1e-4 * x[-1] > 0.5 * q * res.t[-1]          # most of it moved the piston
    assert res["pv.port.q"][-1] == pytest.approx(q, rel=1e-12)


def test_bad_parameters_are_refused():
    with pytest.raises(ParameterError, match=r"pv\.V0"):
        hn.compile(piston_on_spring()).param_vector({"pv.V0": 0.0})
    with pytest.raises(ParameterError, match=r"pv\.A"):
        pv = PistonVolume(A=-1e-4)
        c = hn.Circuit("bad")
        c.add("pv", pv)
        hn.compile(c)
    with pytest.raises(ParameterError, match="direction"):
        PistonVolume(direction=0)


@pytest.mark.parametrize("direction", [1, -1])
def test_ambient_pressure_on_the_dry_side_makes_the_force_gauge(direction):
    # a piston with the atmosphere behind it settles where the spring takes A*(p - p_amb)
    c = piston_on_spring(direction=direction)
    c.pv.set_parameter("p_amb", 1e5)
    res = hn.simulate(hn.compile(c), 0.3, rtol=1e-10, atol=1e-12)
    x, p = res.final("mass.a.s"), res.final("pv.port.p")
    assert direction * (p - 1e5) * 1e-4 == pytest.approx(1e5 * x, rel=1e-7)
    assert np.allclose(-res["pv.flange.f"], direction * (res["pv.port.p"] - 1e5) * 1e-4, rtol=1e-12)
    # at ambient pressure no force at all; the default p_amb = 0 keeps the absolute force
    system = hn.compile(piston_on_spring(direction=direction, p0=1e5))
    at_rest = hn.simulate(system, 0.01, params={"pv.p_amb": 1e5}, rtol=1e-10, atol=1e-12)
    assert np.allclose(at_rest["mass.a.s"], 0.0, atol=1e-15)
    pushed = hn.simulate(system, 0.3, rtol=1e-10, atol=1e-12)
    assert direction * pushed.final("pv.port.p") * 1e-4 == pytest.approx(1e5 * pushed.final("mass.a.s"), rel=1e-7)
