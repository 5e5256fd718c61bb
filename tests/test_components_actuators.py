"""Clutch actuator (reference section 5): return spring, fill stroke, plate-pack contact, mass conservation."""
from __future__ import annotations

import math

import numpy as np
import pytest
from component_helpers import integral

import hydronet as hn
from hydronet.components import Clutch, FlowSource, Orifice, PressureSource
from hydronet.errors import ParameterError

A_K, F_K0, C_K, X_FILL, K_C = 5e-3, 200.0, 2e4, 2e-3, 5e7


def fed_clutch(p: float = 3e5, **clutch) -> hn.System:
    c = hn.Circuit("clutch")
    src = c.add("src", PressureSource(p=p))
    feed = c.add("feed", Orifice(A=2e-5))
    c.add("cl", Clutch(**clutch))
    c.connect(src.port, feed.a)
    c.connect(feed.b, c.cl.port)
    return hn.compile(c)


def test_clutch_stroke_follows_the_spring_then_the_plate_pack():
    system = fed_clutch()
    k_rest = 0.5 * (2 * math.pi * 500.0) ** 2
    cases = {
        1.2e5: -(F_K0 - A_K * 0.2e5) / (k_rest + C_K),                     # below the preload: on the rest stop
        1.44e5: (A_K * 0.44e5 - F_K0) / C_K,                                # inside the fill stroke
        10e5: X_FILL + (A_K * 9e5 - F_K0 - C_K * X_FILL) / (C_K + K_C),      # clamped on the plates
    }
    for p, x_expected in cases.items():
        res = hn.simulate(system, 1.0, params={"src.p": p}, rtol=1e-10, atol=1e-12)
        assert res.final("cl.x_K") == pytest.approx(x_expected, rel=1e-6), p
        assert res.final("cl.p_K") == pytest.approx(p, rel=1e-9)
    # clamping force: what the pressure leaves after the return spring
    res = hn.simulate(system, 0.3, params={"src.p": 10e5}, rtol=1e-10, atol=1e-12)
    assert res.final("cl.F_c") == pytest.approx(A_K * 9e5 - F_K0 - C_K * res.final("cl.x_K"), rel=1e-8)
    assert np.all(res["cl.F_c"][res["cl.x_K"] < X_FILL - 1e-6] == 0.0)


def test_fill_takes_the_swept_volume_and_conserves_mass():
    q = 2e-4
    c = hn.Circuit("fill")
    src = c.add("src", FlowSource(q=q))
    cl = c.add("cl", Clutch())
    c.connect(src.port, cl.port)
    res = hn.simulate(hn.compile(c), 0.08, rtol=1e-10, atol=1e-12, n_points=16001)
    x, p = res["cl.x_K"], res["cl.p_K"]
    # kiss point after about A_K*x_fill/q (a little later: compression and the preload phase)
    t_kiss = res.t[np.argmax(x >= X_FILL)]
    assert A_K * X_FILL / q < t_kiss < 1.1 * A_K * X_FILL / q
    # the pressure rises steeply once the plates are hit
    assert res.final("cl.p_K") > 30e5
    V = 5e-5 + A_K * x
    E = 1.65e9 + 9.558 * p
    compressed = integral(res.t, V / E * np.gradient(p, res.t))
    assert q * res.t[-1] == pytest.approx(A_K * (x[-1] - x[0]) + compressed, rel=1e-3)


def test_seal_leakage_drains_a_closed_clutch():
    system = fed_clutch(p=10e5, G_leak=1e-11)
    res = hn.simulate(system, 0.5, rtol=1e-10, atol=1e-12)
    # steady: the feed orifice passes exactly the seal leakage to ambient
    p_K = res.final("cl.p_K")
    assert res.final("cl.port.q") == pytest.approx(1e-11 * (p_K - 1e5), rel=1e-6)
    assert p_K < 10e5


def test_clutch_refuses_bad_parameters():
    with pytest.raises(ParameterError, match=r"cl\.eps"):
        fed_clutch(eps=1e-3)
    with pytest.raises(ParameterError, match=r"cl\.A_K"):
        fed_clutch(A_K=0.0)
    with pytest.raises(ParameterError, match=r"cl\.x_fill"):
        fed_clutch(x_fill=-1e-3)
