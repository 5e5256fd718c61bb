"""Bad input gives errors that name the component, parameter or path and say what would fix it."""
from __future__ import annotations

import pytest

import hydronet as hn
from conftest import blow_up
from hydronet.components import ConstantForce, Mass, Orifice, Tank, Volume
from hydronet.errors import InitializationError, ParameterError, SolverError


def test_unknown_parameter_path_suggests_close_names(laminar_discharge):
    system = hn.compile(laminar_discharge)
    with pytest.raises(ParameterError, match=r"unknown parameter 'res.GG'.*did you mean: res.G"):
        hn.simulate(system, 0.1, params={"res.GG": 1e-12})
    with pytest.raises(ParameterError, match="unknown parameter or variable 'VV'.*did you mean: V"):
        Volume(VV=1e-3)


def test_negative_volume_and_area_refused_with_component_named(laminar_discharge):
    c = hn.Circuit("neg")
    v = c.add("chamber", Volume(V=-1e-4))
    o = c.add("nozzle", Orifice(A=1e-6))
    t = c.add("t", Tank())
    c.connect(v.port, o.a)
    c.connect(o.b, t.port)
    with pytest.raises(ParameterError, match=r"chamber\.V: must be > 0"):
        hn.compile(c)
    v.set_parameter("V", 1e-4)
    system = hn.compile(c)
    with pytest.raises(ParameterError, match=r"nozzle\.A: must be > 0"):
        hn.simulate(system, 0.1, params={"nozzle.A": -1e-6})


def test_solver_failure_carries_time_and_state():
    system = hn.compile(blow_up())
    with pytest.raises(SolverError) as err:
        hn.simulate(system, 2.0, solver="cvodes")
    assert 0.9 < err.value.t <= 1.01
    assert "b.x" in err.value.state
    with pytest.raises(SolverError) as err:
        hn.simulate(system, 2.0, solver="bdf")
    assert 0.9 < err.value.t <= 1.01


def test_unknown_solver_and_bad_times():
    c = hn.Circuit("x")
    c.add("v", Volume())
    system = hn.compile(c)
    with pytest.raises(ParameterError, match="did you mean: cvodes"):
        hn.simulate(system, 1.0, solver="cvode")
    with pytest.raises(ParameterError, match="t_end"):
        hn.simulate(system, -1.0)


def test_start_errors_say_initialization():
    c = hn.Circuit("starts")
    v1 = c.add("v1", Volume(p0=10e5))
    v2 = c.add("v2", Volume(p0=20e5))
    c.connect(v1.port, v2.port)
    with pytest.raises(InitializationError, match=r"initialization over-fixed.*v1.port.p.*v2.port.p"):
        hn.compile(c)
    c2 = hn.Circuit("starts2")
    v = c2.add("v", Volume())
    o = c2.add("o", Orifice())
    t = c2.add("t", Tank())
    c2.connect(v.port, o.a)
    c2.connect(o.b, t.port)
    system = hn.compile(c2)
    with pytest.raises(InitializationError, match=r"initialization: 'o.a.q' is not a state"):
        hn.simulate(system, 0.1, start={"o.a.q": 1.0})
    with pytest.raises(InitializationError, match="initialization: unknown variable 'v.port.pp'"):
        hn.simulate(system, 0.1, start={"v.port.pp": 1.0})


def test_steady_state_without_equilibrium_is_an_initialization_error():
    c = hn.Circuit("pushed")
    m = c.add("m", Mass(m=1.0))
    f = c.add("f", ConstantForce(F=10.0))
    c.connect(f.flange, m.a)
    system = hn.compile(c)
    with pytest.raises(InitializationError, match="initialization .steady state. failed.*der\\(m.v\\)"):
        hn.steady_state(system)


def test_connecting_foreign_or_mismatched_ports():
    c = hn.Circuit("bad")
    v = c.add("v", Volume())
    m = Mass()
    with pytest.raises(hn.errors.ConnectionError_, match="cannot connect hydraulic port v.port to translational"):
        c.connect(v.port, m.a)
    stray = Tank()
    c.connect(v.port, stray.port)
    with pytest.raises(hn.errors.ConnectionError_, match="never added"):
        hn.compile(c)


def test_fluid_override_reaches_component_checks_and_inviscid_orifice_is_finite():
    from hydronet.components import Fluid, PressureSource, Throttle
    c = hn.Circuit("visc")
    a = c.add("a", PressureSource(p=2e5))
    th = c.add("th", Throttle())
    t = c.add("t", Tank())
    c.connect(a.port, th.a)
    c.connect(th.b, t.port)
    system = hn.compile(c)
    with pytest.raises(ParameterError, match=r"th.l: a laminar throttle needs a fluid viscosity > 0"):
        hn.simulate(system, 0.1, params={"fluid.eta": 0.0})
    # an inviscid fluid has no laminar range: the orifice law stays finite (0) at dp = 0
    c2 = hn.Circuit("inviscid", fluid=Fluid(eta=0.0))
    s1 = c2.add("s1", PressureSource(p=1e5))
    s2 = c2.add("s2", PressureSource(p=1e5))
    o = c2.add("o", Orifice())
    c2.connect(s1.port, o.a)
    c2.connect(o.b, s2.port)
    sys2 = hn.compile(c2)
    q = float(sys2.f_out(0, [], [], sys2.p_default, [])[sys2.output_index("o.a.q")])
    assert q == 0.0


def test_steady_start_of_a_family_of_equilibria_names_the_free_states():
    """Two volumes joined by a laminar resistance, closed otherwise: any equal pressure is a steady
    state, so a steady-state start is refused and names the free states."""
    from hydronet.components import LaminarResistance
    c = hn.Circuit("family")
    v1 = c.add("v1", Volume(p0=5e5))
    v2 = c.add("v2", Volume(p0=2e5))
    r = c.add("r", LaminarResistance())
    c.connect(v1.port, r.a)
    c.connect(r.b, v2.port)
    system = hn.compile(c)
    op = hn.steady_state(system)
    assert op.rank_deficiency == 1 and set(op.free_directions[0]) == {"v1.port.p", "v2.port.p"}
    with pytest.raises(InitializationError, match=r"initialization \(steady state\) is not unique.*v1.port.p"):
        hn.simulate(system, 0.1, init="steady")
