"""The solvers agree with each other on a stiff circuit; inputs and breakpoints are hit exactly."""
from __future__ import annotations

import numpy as np
import pytest

import hydronet as hn
from conftest import stiff_two_volumes as stiff_circuit
from hydronet.components import (ControlledFlowSource, Damper, Fixed, Fluid, Mass, Orifice, PressureSource, Ramp,
                                  Sine, Spring, Step, Table, Volume)


def test_solvers_agree_on_stiff_circuit():
    system = hn.compile(stiff_circuit())
    results = {s: hn.simulate(system, 0.5, solver=s, rtol=1e-8, atol=1e-10) for s in hn.solvers.SOLVERS}
    ref = results["cvodes"]
    for name, res in results.items():
        for path in ("small.port.p", "big.port.p", "o2.a.q"):
            scale = np.max(np.abs(ref[path]))
            assert np.max(np.abs(res[path] - ref[path])) < 1e-5 * scale, (name, path)
    # stiffness: the small volume settles within microseconds, the big one in seconds
    assert results["bdf"].stats["nfev"] < 5000


def integrator_bench(signal) -> tuple[hn.Circuit, float]:
    """Controlled flow into a closed volume with constant E: p = p0 + E/V * integral(q dt)."""
    c = hn.Circuit("integrator", fluid=Fluid(E0=1e9, Kp=0.0, air_release=0.0))  # linear: no gas release
    sig = c.add("sig", signal)
    src = c.add("src", ControlledFlowSource())
    vol = c.add("vol", Volume(V=1e-3, p0=1e5))
    c.connect(sig.y, src.u)
    c.connect(src.port, vol.port)
    return c, 1e9 / 1e-3


@pytest.mark.parametrize("solver", ["cvodes", "idas", "bdf"])
def test_step_and_ramp_breakpoints_hit_exactly(solver):
    c, k = integrator_bench(Ramp(offset=1e-5, height=2e-5, t0=0.0123, duration=0.0311))
    system = hn.compile(c)
    assert system.breakpoints(system.p_default) == [0.0123, 0.0123 + 0.0311]
    res = hn.simulate(system, 0.08, solver=solver, rtol=1e-10, atol=1e-12)
    t = res.t
    q_int = np.where(t < 0.0123, 1e-5 * t,
                     1e-5 * t + np.where(t < 0.0434, 1e-5 / 0.0311 * (t - 0.0123) ** 2, 2e-5 * (t - 0.0434) + 1e-5 * 0.0311 * 2e-5 / 2e-5))
    exact = 1e5 + k * q_int
    assert np.max(np.abs(res["vol.port.p"] - exact) / exact) < 1e-7


def test_table_and_step_inputs():
    table = Table([0.0, 0.01, 0.02, 0.05], [0.0, 1e-5, -1e-5, -1e-5])
    c, k = integrator_bench(table)
    res = hn.simulate(hn.compile(c), 0.06, rtol=1e-10, atol=1e-12, t_eval=[0.01, 0.02, 0.05, 0.06])
    # integral of the piecewise-linear table: areas of the triangles/trapezoids
    areas = np.cumsum([0.5 * 0.01 * 1e-5, 0.0, -1e-5 * 0.03, -1e-5 * 0.01])
    assert list(res.t) == [0.01, 0.02, 0.05, 0.06]      # exactly the requested grid
    assert np.allclose(res["vol.port.p"], 1e5 + k * areas, rtol=1e-7)
    assert np.allclose(res["sig.y"], [1e-5, -1e-5, -1e-5, -1e-5])
    c, k = integrator_bench(Step(offset=0.0, height=3e-6, t0=0.0217))
    res = hn.simulate(hn.compile(c), 0.05, rtol=1e-10, atol=1e-12)
    exact = 1e5 + k * 3e-6 * np.maximum(res.t - 0.0217, 0)
    assert np.max(np.abs(res["vol.port.p"] - exact)) < 1e-6 * exact.max()


def test_sine_input_integrates_to_cosine():
    c, k = integrator_bench(Sine(amplitude=1e-5, f=50.0))
    res = hn.simulate(hn.compile(c), 0.05, rtol=1e-10, atol=1e-12)
    w = 2 * np.pi * 50
    exact = 1e5 + k * 1e-5 * (1 - np.cos(w * res.t)) / w
    assert np.max(np.abs(res["vol.port.p"] - exact)) < 1e-6 * exact.max()


def test_state_event_found_by_scipy_solver():
    c = hn.Circuit("fill")
    src = c.add("src", PressureSource(p=50e5))
    o = c.add("o", Orifice(A=1e-6))
    vol = c.add("vol", Volume(V=1e-4))
    c.connect(src.port, o.a)
    c.connect(o.b, vol.port)
    system = hn.compile(c)
    ev = hn.Event("vol.port.p", 30e5, direction=1, terminal=True)
    res = hn.simulate(system, 1.0, solver="radau", events=[ev], rtol=1e-9, atol=1e-11)
    assert len(res.events) == 1
    t_hit = res.events[0][1]
    dense = hn.simulate(system, t_hit, solver="cvodes", rtol=1e-10, atol=1e-12)
    assert abs(dense["vol.port.p"][-1] - 30e5) < 1e-3 * 30e5
    assert res.t[-1] <= t_hit + 1e-12
    with pytest.raises(hn.errors.ParameterError, match="scipy solver"):
        hn.simulate(system, 1.0, solver="cvodes", events=[ev])


def test_solver_statistics_and_mass_spring_on_all_solvers():
    c = hn.Circuit("osc")
    wall = c.add("wall", Fixed())
    k = c.add("k", Spring(c=1e4))
    d = c.add("d", Damper(d=5.0))
    m = c.add("m", Mass(m=0.1, s0=1e-3))
    c.connect(wall.flange, k.a, d.a)
    c.connect(k.b, d.b, m.a)
    system = hn.compile(c)
    finals = []
    for s in hn.solvers.SOLVERS:
        res = hn.simulate(system, 0.1, solver=s, rtol=1e-9, atol=1e-12)
        assert res.stats["wall_time"] > 0
        finals.append(res["m.a.s"][-1])
    assert np.ptp(finals) < 1e-8
