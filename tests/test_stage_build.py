"""Stage test of the build step (``compiler._build`` / ``hn.compile``): FlatModel -> System functions."""
from __future__ import annotations

import pickle

import casadi as ca
import numpy as np
import pytest
from conftest import constant_e_fluid

import hydronet as hn
from hydronet import compiler
from hydronet.assembly.flatten import flatten
from hydronet.components import ControlledFlowSource, FlowSource, Fluid, Orifice, PressureSource, Tank, Volume
from hydronet.errors import ModelError

E = 1.5e9


def tiny(kp: float = 0.0) -> hn.Circuit:
    """FlowSource (q = 2e-5 m^3/s) into a 1e-4 m^3 Volume at 30 bar."""
    c = hn.Circuit("tiny", fluid=constant_e_fluid(E) if kp == 0.0 else Fluid(E0=E, Kp=kp))
    src = c.add("src", FlowSource(q=2e-5))
    vol = c.add("vol", Volume(V=1e-4, p0=30e5))
    c.connect(src.port, vol.port)
    return c


def _call(f: ca.Function, system: hn.System, t=0.0, x=None, z=None, p=None, u=None) -> np.ndarray:
    x = system.x_start() if x is None else x
    z = system.z_guess() if z is None else z
    p = system.p_default if p is None else p
    u = system.u_default if u is None else u
    return np.asarray(f(t, x, z, p, u), dtype=float).ravel()


def test_function_signatures_and_sizes():
    system = hn.compile(tiny())
    assert (system.nx, system.nz, len(system.parameters), len(system.inputs)) == (1, 0, 16, 0)
    for f, out, n_out in ((system.f_ode, "xdot", 1), (system.g_alg, "res", 0), (system.f_out, "y", 4)):
        assert f.name_in() == ["t", "x", "z", "p", "u"]
        assert f.name_out() == [out]
        assert [f.size1_in(i) for i in range(5)] == [1, 1, 0, 16, 0]
        assert f.size1_out(0) == n_out
    assert system.outputs == ["src.port.p", "src.port.q", "vol.port.p", "vol.port.q"]
    assert system.parameters == sorted(system.parameters) and "vol.V" in system.parameters


def test_f_ode_at_start_is_the_capacitance_law():
    system = hn.compile(tiny())
    assert system.states == ["vol.port.p"] and system.x_start()[0] == 30e5
    # V/E dp/dt = q  ->  dp/dt = E/V q
    assert _call(system.f_ode, system)[0] == pytest.approx(E / 1e-4 * 2e-5, rel=1e-14)
    # parameters enter through p, not baked in: twice the volume, half the rate
    p = system.param_vector({"vol.V": 2e-4, "src.q": 5e-5})
    assert _call(system.f_ode, system, p=p)[0] == pytest.approx(E / 2e-4 * 5e-5, rel=1e-14)


def test_f_ode_with_pressure_dependent_bulk_modulus():
    system = hn.compile(tiny(kp=9.558))
    for pressure in (30e5, 200e5):
        expect = (E + 9.558 * pressure) / 1e-4 * 2e-5
        assert _call(system.f_ode, system, x=[pressure])[0] == pytest.approx(expect, rel=1e-13)


def test_f_out_gives_aliases_with_their_signs():
    system = hn.compile(tiny())
    y = dict(zip(system.outputs, _call(system.f_out, system, x=[42e5])))
    assert y == {"src.port.p": 42e5, "vol.port.p": 42e5, "src.port.q": -2e-5, "vol.port.q": 2e-5}


def test_build_directly_matches_compile():
    c = tiny()
    flat = flatten(c)
    system = compiler._build(flat, "tiny", compiler._lower_constraints(flat))
    ref = hn.compile(c)
    assert system.report == ref.report
    assert system.n_equations == len(flat.equations) == 4
    assert system.parameters == sorted(flat.parameters)
    assert list(system.p_default) == [flat.parameters[k].value for k in sorted(flat.parameters)]
    assert system.closed_ports == [] and system.fluid_of == {"vol": "fluid"}
    assert _call(system.f_ode, system) == pytest.approx(_call(ref.f_ode, ref), rel=0)
    assert system.report.splitlines() == [
        "system tiny",
        "  equations: 4 flattened, 3 removed as aliases/knowns, 1 left",
        "  states (1): vol.port.p",
        "  tear variables (0): none",
        "  parameters: 16; inputs: none",
        "  blocks: 1 (largest 1); explicit 1, linear 0, algebraic loops torn 0",
        "  index: 1 (after alias elimination)",
    ]


def test_states_sorted_by_path_and_rows_follow_them():
    c = hn.Circuit("three", fluid=constant_e_fluid(E))
    spec = {"zz": (1e-4, 1e-5), "aa": (2e-4, 3e-5), "mm": (5e-5, 4e-5)}    # name -> (V, q), added unsorted
    for name, (v, q) in spec.items():
        vol = c.add(name, Volume(V=v))
        src = c.add(f"s_{name}", FlowSource(q=q))
        c.connect(src.port, vol.port)
    system = hn.compile(c)
    assert system.states == ["aa.port.p", "mm.port.p", "zz.port.p"]
    xdot = _call(system.f_ode, system)
    expect = [E / spec[n][0] * spec[n][1] for n in ("aa", "mm", "zz")]
    assert xdot == pytest.approx(expect, rel=1e-14)
    assert list(system.x_nominal) == [1e5, 1e5, 1e5]


def test_external_input_is_the_u_argument():
    c = hn.Circuit("driven", fluid=constant_e_fluid(E))
    src = c.add("src", ControlledFlowSource())
    vol = c.add("vol", Volume(V=1e-4))
    c.connect(src.port, vol.port)
    system = hn.compile(c)
    assert system.inputs == ["src.u"] and system.f_ode.size1_in(4) == 1
    assert _call(system.f_ode, system, u=[3e-5])[0] == pytest.approx(E / 1e-4 * 3e-5, rel=1e-14)
    y = dict(zip(system.outputs, _call(system.f_out, system, u=[3e-5])))
    assert y["src.u"] == 3e-5 and y["vol.port.q"] == 3e-5


def test_torn_loop_gives_z_and_a_residual_with_a_root_between_the_pressures():
    c = hn.Circuit("series")
    sup = c.add("sup", PressureSource(p=60e5))
    o1 = c.add("o1", Orifice(A=1e-6))
    o2 = c.add("o2", Orifice(A=2e-6))
    vol = c.add("vol", Volume(V=1e-5, p0=10e5))
    tank = c.add("tank", Tank(p=1e5))
    o3 = c.add("o3", Orifice(A=1.5e-6))
    c.connect(sup.port, o1.a)
    c.connect(o1.b, o2.a)
    c.connect(o2.b, vol.port, o3.a)
    c.connect(o3.b, tank.port)
    system = hn.compile(c)
    assert system.algebraics == ["o1.b.p"] and system.nz == 1
    assert system.g_alg.size1_out(0) == 1 and system.g_alg.size1_in(2) == 1
    # middle pressure at the supply: o1 carries nothing, o2 drains; at the volume pressure the reverse
    lo = _call(system.g_alg, system, z=[10e5])[0]
    hi = _call(system.g_alg, system, z=[60e5])[0]
    assert lo * hi < 0


def test_report_is_deterministic_and_independent_of_insertion_order():
    def build(reverse: bool) -> hn.Circuit:
        c = hn.Circuit("order", fluid=constant_e_fluid(E))
        names = ["sup", "o1", "vol", "o2", "tank"]
        kinds = {"sup": lambda: PressureSource(p=50e5), "o1": lambda: Orifice(A=1e-6),
                 "vol": lambda: Volume(V=1e-5), "o2": lambda: Orifice(A=2e-6), "tank": lambda: Tank(p=1e5)}
        comps = {n: c.add(n, kinds[n]()) for n in (reversed(names) if reverse else names)}
        pairs = [(comps["sup"].port, comps["o1"].a), (comps["o1"].b, comps["vol"].port, comps["o2"].a),
                 (comps["o2"].b, comps["tank"].port)]
        for ports in (reversed(pairs) if reverse else pairs):
            c.connect(*(reversed(ports) if reverse else ports))
        return c

    a, b = hn.compile(build(False)), hn.compile(build(True))
    assert a.report == hn.compile(build(False)).report
    assert a.report == b.report
    assert (a.states, a.algebraics, a.outputs, a.parameters) == (b.states, b.algebraics, b.outputs, b.parameters)
    assert _call(a.f_ode, a) == pytest.approx(_call(b.f_ode, b), rel=1e-15)


def test_system_pickles_with_its_functions():
    system = hn.compile(tiny())
    twin = pickle.loads(pickle.dumps(system))
    assert (twin.states, twin.outputs, twin.parameters, twin.report) == \
        (system.states, system.outputs, system.parameters, system.report)
    assert twin.f_ode.name_in() == ["t", "x", "z", "p", "u"]
    x = np.array([55e5])
    assert _call(twin.f_ode, twin, x=x) == pytest.approx(_call(system.f_ode, system, x=x), rel=0)
    assert _call(twin.f_out, twin, x=x) == pytest.approx(_call(system.f_out, system, x=x), rel=0)


def test_compile_refuses_a_non_circuit_by_type():
    with pytest.raises(ModelError, match=r"^compile\(\) takes a Circuit, got Volume$"):
        hn.compile(Volume())
