"""Closed-form solutions reproduced by the compiled and integrated circuits."""
from __future__ import annotations

import numpy as np

import hydronet as hn
from hydronet.components import Damper, Fixed, Mass, Spring


def test_laminar_discharge_is_exponential(laminar_discharge):
    system = hn.compile(laminar_discharge)
    res = hn.simulate(system, 0.2, rtol=1e-9, atol=1e-11)
    G, E, V, p0, pt = 3e-12, 1.5e9, 2e-4, 100e5, 2e5
    exact = pt + (p0 - pt) * np.exp(-G * E * res.t / V)
    assert np.max(np.abs(res["vol.port.p"] - exact) / exact) < 1e-6
    # the flow through the resistance is the laminar law at every output point
    assert np.allclose(res["res.a.q"], G * (res["vol.port.p"] - pt), rtol=1e-9, atol=0)


def test_orifice_drain_follows_sqrt_law(orifice_drain):
    system = hn.compile(orifice_drain)
    E, V, A = 1.5e9, 1e-3, 1e-6
    gamma = 0.6 * np.sqrt(2 / 850.0)
    t_end = 0.8 * 2 * V * np.sqrt(100e5) / (E * gamma * A)   # stop well before p = 0
    res = hn.simulate(system, t_end, rtol=1e-9, atol=1e-11)
    exact = (np.sqrt(100e5) - E * gamma * A * res.t / (2 * V)) ** 2
    # the laminar regularization near dp = 0 costs < 1e-5 relative while p > 4 bar
    assert np.max(np.abs(res["vol.port.p"] - exact) / exact) < 1e-4
    assert res["vol.port.p"][-1] < 0.05 * 100e5


def test_mass_spring_damper_rings_at_natural_frequency():
    m, k, d, x0 = 0.5, 2000.0, 6.0, 1e-3
    c = hn.Circuit("msd")
    wall = c.add("wall", Fixed())
    spring = c.add("spring", Spring(c=k))
    damper = c.add("damper", Damper(d=d))
    mass = c.add("mass", Mass(m=m, s0=x0))
    c.connect(wall.flange, spring.a, damper.a)
    c.connect(spring.b, damper.b, mass.a)
    res = hn.simulate(hn.compile(c), 1.0, rtol=1e-10, atol=1e-12, n_points=4001)
    wn = np.sqrt(k / m)
    zeta = d / (2 * np.sqrt(k * m))
    wd = wn * np.sqrt(1 - zeta ** 2)
    exact = x0 * np.exp(-zeta * wn * res.t) * (np.cos(wd * res.t) + zeta * wn / wd * np.sin(wd * res.t))
    assert np.max(np.abs(res["mass.a.s"] - exact)) < 1e-6 * x0
    # frequency from the zero crossings, damping ratio from the logarithmic decrement
    x = res["mass.a.s"]
    up = np.where((x[:-1] < 0) & (x[1:] >= 0))[0]
    t_up = res.t[up] - x[up] * (res.t[up + 1] - res.t[up]) / (x[up + 1] - x[up])
    f_meas = 1.0 / np.mean(np.diff(t_up))
    assert abs(f_meas - wd / (2 * np.pi)) / (wd / (2 * np.pi)) < 1e-4
    peaks = [i for i in range(1, len(x) - 1) if x[i] > x[i - 1] and x[i] >= x[i + 1] and x[i] > 0]
    delta = np.log(x[peaks[0]] / x[peaks[1]])
    zeta_meas = delta / np.sqrt(4 * np.pi ** 2 + delta ** 2)
    assert abs(zeta_meas - zeta) / zeta < 1e-3
