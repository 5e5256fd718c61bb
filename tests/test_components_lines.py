"""Inductance (reference section 1): fluid inertia L = rho*l/A with the flow as state."""
from __future__ import annotations

import math

import numpy as np
import pytest

import hydronet as hn
from hydronet.components import Fluid, Inductance, PressureSource, Volume


def test_flow_accelerates_linearly_between_two_pressures():
    c = hn.Circuit("line")
    pa, pb = c.add("pa", PressureSource(p=11e5)), c.add("pb", PressureSource(p=1e5))
    line = c.add("line", Inductance(l=2.0, A=2e-4))
    c.connect(pa.port, line.a)
    c.connect(line.b, pb.port)
    system = hn.compile(c)
    assert system.states == ["line.q"]
    res = hn.simulate(system, 0.01, rtol=1e-10, atol=1e-12)
    L = 850.0 * 2.0 / 2e-4
    assert np.allclose(res["line.q"], 10e5 / L * res.t, rtol=1e-9, atol=1e-14)
    assert np.allclose(res["line.b.q"], -res["line.q"], rtol=0, atol=0)
    # reversed pressures: the mirror image
    rev = hn.simulate(system, 0.01, rtol=1e-10, atol=1e-12, params={"pa.p": 1e5, "pb.p": 11e5})
    assert np.allclose(rev["line.q"], -res["line.q"], rtol=1e-9, atol=1e-14)


def test_line_and_volume_ring_at_the_helmholtz_frequency():
    c = hn.Circuit("helmholtz", fluid=Fluid(Kp=0.0))
    src = c.add("src", PressureSource(p=20e5))
    line = c.add("line", Inductance(l=1.5, A=1e-4))
    vol = c.add("vol", Volume(V=5e-4, p0=10e5))
    c.connect(src.port, line.a)
    c.connect(line.b, vol.port)
    res = hn.simulate(hn.compile(c), 0.2, rtol=1e-10, atol=1e-12, n_points=8001)
    L, C = 850.0 * 1.5 / 1e-4, 5e-4 / 1.65e9
    w = 1 / math.sqrt(L * C)
    assert np.allclose(res["vol.port.p"], 20e5 - 10e5 * np.cos(w * res.t), rtol=0, atol=1e-4 * 10e5)
    # energy check: the flow amplitude is dp0*sqrt(C/L)
    assert np.max(np.abs(res["line.q"])) == pytest.approx(10e5 * math.sqrt(C / L), rel=1e-3)
