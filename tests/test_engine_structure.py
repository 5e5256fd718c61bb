"""Structural analysis: algebraic loops, index reduction, singular systems, determinism."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import hydronet as hn
from conftest import series_orifices
from hydronet.components import Fluid, LaminarResistance, Orifice, PressureSource, Tank, Volume
from hydronet.errors import HighIndexError, ModelError, StructureError


def test_series_orifice_loop_is_torn_and_solved():
    system = hn.compile(series_orifices())
    assert system.nz == 1 and "torn block of 2 equations: o1, o2" in system.report
    op = hn.steady_state(system)
    # closed form: orifices in series add as 1/A^2, and the flow is continuous
    A12 = 1 / np.sqrt(1 / 1e-6 ** 2 + 1 / 2e-6 ** 2)
    A_tot = 1 / np.sqrt(1 / A12 ** 2 + 1 / 1.5e-6 ** 2)
    gamma = 0.6 * np.sqrt(2 / 850)
    q = gamma * A_tot * np.sqrt(59e5)
    assert op["o1.a.q"] == pytest.approx(q, rel=1e-5)
    assert op["o2.a.q"] == pytest.approx(q, rel=1e-5)
    assert op["o1.b.p"] == pytest.approx(60e5 - (q / (gamma * 1e-6)) ** 2, rel=1e-5)
    # the same loop integrated by cvodes (Newton inside) and idas (DAE) agrees
    r1 = hn.simulate(system, 0.01, solver="cvodes", rtol=1e-9, atol=1e-11)
    r2 = hn.simulate(system, 0.01, solver="idas", rtol=1e-9, atol=1e-11)
    assert np.max(np.abs(r1["o1.b.p"] - r2["o1.b.p"])) < 1e-5 * 60e5


def test_two_volumes_joined_directly_are_merged_into_one_state():
    fluid = Fluid(Kp=0.0, air_release=0.0)  # linear: constant E0, no gas release
    c = hn.Circuit("joined", fluid=fluid)
    v1 = c.add("v1", Volume(V=1e-4, p0=50e5))
    v2 = c.add("v2", Volume(V=3e-4))
    r = c.add("r", LaminarResistance(G=1e-11))
    t = c.add("t", Tank(p=0.0))
    c.connect(v1.port, v2.port, r.a)
    c.connect(r.b, t.port)
    system = hn.compile(c)
    assert system.nx == 1
    assert "v1.port.p = v2.port.p" in system.report
    res = hn.simulate(system, 0.05, rtol=1e-10, atol=1e-12)
    # one capacitance of V1 + V2 discharging through the resistance
    exact = 50e5 * np.exp(-1e-11 * 1.65e9 * res.t / 4e-4)
    assert np.max(np.abs(res["v2.port.p"] - exact) / exact) < 1e-7


def test_algebraic_constraint_between_states_is_high_index():
    class Doubler(hn.Component):
        """Forces p_b = 2*p_a without any flow law: a rigid constraint between two capacitances."""
        a = hn.HydraulicPort()
        b = hn.HydraulicPort()

        def equations(self):
            return [hn.Eq(self.b.p, 2 * self.a.p), hn.Eq(self.a.q + 2 * self.b.q, 0)]

    c = hn.Circuit("rigid")
    v1 = c.add("v1", Volume())
    v2 = c.add("v2", Volume())
    d = c.add("d", Doubler())
    c.connect(v1.port, d.a)
    c.connect(d.b, v2.port)
    with pytest.raises(HighIndexError, match=r"high index.*d.*v1\.port\.p.*resistance"):
        hn.compile(c)


def test_two_pressure_sources_on_one_node_name_both():
    c = hn.Circuit("two_sources")
    s1 = c.add("s1", PressureSource(p=10e5))
    s2 = c.add("s2", PressureSource(p=20e5))
    v = c.add("v", Volume())
    c.connect(s1.port, s2.port, v.port)
    with pytest.raises(StructureError) as err:
        hn.compile(c)
    assert "s1" in str(err.value) and "s2" in str(err.value)
    assert set(err.value.over) >= {"s1", "s2"}


def test_dangling_variable_is_named():
    class Dangling(hn.Component):
        port = hn.HydraulicPort()
        x = hn.Variable(0.0)
        y = hn.Variable(0.0)

        def equations(self):  # y never appears: x is over-, y under-determined
            return [hn.Eq(self.port.q, 0), hn.Eq(hn.der(self.x), -self.x), hn.Eq(self.x, 1.0)]

    c = hn.Circuit("dangling")
    d = c.add("dang", Dangling())
    v = c.add("v", Volume())
    c.connect(d.port, v.port)
    with pytest.raises(StructureError) as err:
        hn.compile(c)
    assert "dang.y" in str(err.value) and "dang" in err.value.under


def test_unbalanced_component_is_named():
    class TooFew(hn.Component):
        a = hn.HydraulicPort()
        b = hn.HydraulicPort()

        def equations(self):
            return [hn.Eq(self.a.q, 1e-5)]

    c = hn.Circuit("unbalanced")
    c.add("bad", TooFew())
    with pytest.raises(ModelError, match=r"bad \(TooFew\) is unbalanced: 1 equations for 2 unknowns"):
        hn.compile(c)


def test_report_is_independent_of_hash_seed():
    code = textwrap.dedent("""
        import sys
        sys.path.insert(0, %r)
        import hydronet as hn
        from test_engine_structure import series_orifices
        s = hn.compile(series_orifices())
        print(s.report); print(s.states, s.algebraics, s.outputs)
    """) % os.path.dirname(__file__)
    outs = []
    for seed in ("1", "12345"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        outs.append(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                   check=True).stdout)
    assert outs[0] == outs[1] and "torn" in outs[0]


def test_subcircuit_as_component_matches_flat_circuit():
    def branch() -> hn.Circuit:
        sub = hn.Circuit("branch")
        o1 = sub.add("o1", Orifice(A=1e-6))
        v = sub.add("v", Volume(V=1e-5))
        o2 = sub.add("o2", Orifice(A=1e-6))
        sub.connect(o1.b, v.port, o2.a)
        sub.expose("inlet", o1.a)
        sub.expose("outlet", o2.b)
        return sub

    top = hn.Circuit("top")
    sup = top.add("sup", PressureSource(p=40e5))
    br = top.add("br", branch())
    tank = top.add("tank", Tank())
    top.connect(sup.port, br.inlet)
    top.connect(br.outlet, tank.port)
    res = hn.simulate(hn.compile(top), 0.01, rtol=1e-9, atol=1e-11)
    op = hn.steady_state(hn.compile(top))
    assert op["br.v.port.p"] == pytest.approx((40e5 + 1e5) / 2, rel=1e-8)   # equal orifices split dp in half
    assert res["br.v.port.p"][-1] == pytest.approx(op["br.v.port.p"], rel=1e-6)


def test_subclass_inherits_declarations_and_extends_equations():
    class Base(hn.Component):
        partial = True
        a = hn.HydraulicPort()
        b = hn.HydraulicPort()
        G = hn.Parameter(1e-11, "m^3/(s*Pa)", positive=True)

        def equations(self):
            return [hn.Eq(self.a.q + self.b.q, 0)]

    class Leak(Base):
        def equations(self):
            return list(super().equations()) + [hn.Eq(self.a.q, self.G * (self.a.p - self.b.p))]

    c = hn.Circuit("inherit")
    with pytest.raises(ModelError, match="partial"):
        c.add("base", Base())
    v = c.add("v", Volume(V=1e-4, p0=10e5))
    leak = c.add("leak", Leak(G=2e-11))
    t = c.add("t", Tank(p=1e5))
    c.connect(v.port, leak.a)
    c.connect(leak.b, t.port)
    op = hn.simulate(hn.compile(c), 1e-3)
    assert op["leak.a.q"][0] == pytest.approx(2e-11 * 9e5, rel=1e-9)
    assert np.allclose(op["leak.a.q"], -op["leak.b.q"])
