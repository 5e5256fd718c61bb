"""Stage test of ``assembly.flatten``: Circuit -> FlatModel, checked on the FlatModel itself."""
from __future__ import annotations

import threading
from collections import Counter

import casadi as ca
import pytest

import hydronet as hn
from hydronet.assembly.flatten import FlatModel, flatten
from hydronet.components import (AnnularGap, Constant, FlowSource, Fluid, Gain, LaminarResistance, Orifice,
                                 Ramp, Step, Table, Tank, Volume)
from hydronet.core.context import current_context
from hydronet.errors import ConnectionError_, ModelError


def _names(expr) -> set[str]:
    return {s.name() for s in ca.symvar(ca.SX(expr))}


def _coefficients(flat: FlatModel, residual) -> dict[str, float]:
    """Constant coefficient of each variable in an affine residual (fails when it is not affine)."""
    names = sorted(n for n in _names(residual) if n in flat.symbols)
    v = ca.vcat([flat.symbols[n] for n in names])
    jac = ca.jacobian(residual, v)
    assert jac.is_constant(), f"{residual} is not affine with constant coefficients"
    return {n: float(ca.DM(jac[0, i])) for i, n in enumerate(names)}


def fed_volume() -> hn.Circuit:
    """src -> node(vol, r.a); r.b left open; an unconnected Step output and Gain input."""
    c = hn.Circuit("fed", fluid=Fluid(E0=1.5e9, Kp=0.0))
    src = c.add("src", FlowSource(q=2e-5))
    vol = c.add("vol", Volume(V=1e-4, p0=5e6))
    r = c.add("r", LaminarResistance(G=1e-11))
    c.add("st", Step(t0=0.3, height=2.0))
    c.add("g", Gain(k=3.0))
    c.connect(src.port, vol.port, r.a)
    return c


def test_equation_count_per_owner_and_total():
    flat = flatten(fed_volume())
    counts = Counter(e.owner for e in flat.equations)
    # src 1, vol 1, r 2 (flow law + a.q + b.q = 0), st 1, g 1; connect: 2 across + 1 sum + 1 closed port
    assert counts == {"src": 1, "vol": 1, "r": 2, "st": 1, "g": 1, "connect": 4}
    assert len(flat.equations) == 10
    assert list(flat.components) == ["g", "r", "src", "st", "vol"]   # sorted by path


def test_connection_equations_across_equal_through_sum_closed_port():
    flat = flatten(fed_volume())
    conn = [e for e in flat.equations if e.owner == "connect"]
    across = [e for e in conn if " = " in e.label and "sum" not in e.label and "closed" not in e.label]
    # one node of three ports: two across equations, each first - other with coefficients +1/-1
    assert sorted(e.label for e in across) == ["r.a.p = src.port.p", "r.a.p = vol.port.p"]
    for e in across:
        first, other = e.label.split(" = ")
        assert _coefficients(flat, e.residual) == {first: 1.0, other: -1.0}
    (total,) = [e for e in conn if e.label.startswith("sum of q at node")]
    for port in ("r.a", "src.port", "vol.port"):
        assert port in total.label
    assert _coefficients(flat, total.residual) == {"r.a.q": 1.0, "src.port.q": 1.0, "vol.port.q": 1.0}
    # the unconnected port is closed: zero flow, and listed
    assert flat.closed_ports == ["r.b"]
    (closed,) = [e for e in conn if "closed" in e.label]
    assert closed.label == "r.b.q = 0 (unconnected port, closed)"
    assert _coefficients(flat, closed.residual) == {"r.b.q": 1.0}


def test_variables_with_kinds_owners_and_starts():
    flat = flatten(fed_volume())
    assert sorted(flat.variables) == ["g.u", "g.y", "r.a.p", "r.a.q", "r.b.p", "r.b.q",
                                      "src.port.p", "src.port.q", "st.y", "vol.port.p", "vol.port.q"]
    kinds = {k: (v.kind, v.owner) for k, v in flat.variables.items()}
    assert kinds["vol.port.p"] == ("across", "vol")
    assert kinds["r.b.q"] == ("through", "r")
    assert kinds["g.u"] == ("input", "g")
    assert kinds["st.y"] == ("output", "st")
    assert flat.variables["vol.port.p"].start == 5e6 and flat.explicit_starts == {"vol.port.p"}
    assert flat.variables["r.a.p"].start == 1e5          # the hydraulic port default
    for path, sym in flat.symbols.items():
        assert sym.name() == path


def test_derivative_registry_pairs_every_variable():
    flat = flatten(fed_volume())
    assert set(flat.derivatives) == set(flat.variables)
    for path, d in flat.derivatives.items():
        assert d.name() == f"der({path})"
    # only the volume's equation uses a derivative, and it is the one of its own pressure
    users = [e for e in flat.equations if _names(e.residual) & {d.name() for d in flat.derivatives.values()}]
    assert [(e.owner, sorted(n for n in _names(e.residual) if n.startswith("der("))) for e in users] == \
        [("vol", ["der(vol.port.p)"])]


def test_parameters_with_values_declarations_and_owners():
    flat = flatten(fed_volume())
    fluid_names = {"E0", "Kp", "Re_crit", "T", "T_ref", "air_fraction", "alpha_d", "eta", "p_atm", "rho",
                   "visc_slope", "p_vap", "p_release", "air_release"}
    assert set(flat.parameters) == ({f"fluid.{n}" for n in fluid_names} |
                                    {"src.q", "vol.V", "r.G", "st.offset", "st.height", "st.t0", "g.k"})
    v = flat.parameters["vol.V"]
    assert (v.value, v.owner, v.symbol.name(), v.declaration) == (1e-4, "vol", "vol.V", Volume.V)
    assert (flat.parameters["fluid.E0"].value, flat.parameters["fluid.E0"].owner) == (1.5e9, "fluid")
    assert flat.parameters["fluid.Kp"].value == 0.0
    assert flat.parameters["g.k"].value == 3.0 and flat.parameters["st.height"].value == 2.0
    # only components that use a fluid are bound to one
    assert flat.fluid_of == {"vol": "fluid"}


def test_no_fluid_parameters_when_no_component_uses_a_fluid():
    c = hn.Circuit("laminar_only")
    src = c.add("src", FlowSource())
    r = c.add("r", LaminarResistance())
    t = c.add("t", Tank())
    c.connect(src.port, r.a)
    c.connect(r.b, t.port)
    flat = flatten(c)
    assert sorted(flat.parameters) == ["r.G", "src.q", "t.p"]
    assert flat.fluid_of == {} and flat.closed_ports == []


def test_fluids_bound_own_circuit_and_subcircuit():
    top = hn.Circuit("top", fluid=Fluid(rho=870.0))
    sub = hn.Circuit("sub", fluid=Fluid(rho=800.0))
    so = sub.add("o", Orifice())
    sub.expose("a", so.a)
    sub.expose("b", so.b)
    o_top = top.add("o_top", Orifice())
    own = top.add("own", Orifice(fluid=Fluid(rho=900.0)))
    top.add("sub", sub)
    t = top.add("t", Tank())
    top.connect(o_top.b, own.a)
    top.connect(own.b, so.a)
    top.connect(so.b, t.port)
    flat = flatten(top)
    assert flat.fluid_of == {"o_top": "fluid", "own": "own.fluid", "sub.o": "sub.fluid"}
    rho = {k: (p.value, p.owner) for k, p in flat.parameters.items() if k.endswith(".rho") or k == "fluid.rho"}
    assert rho == {"fluid.rho": (870.0, "fluid"), "own.fluid.rho": (900.0, "own.fluid"),
                   "sub.fluid.rho": (800.0, "sub.fluid")}
    # each orifice's flow law reads its own fluid's symbols and no other
    law = {e.owner: _names(e.residual) for e in flat.equations if e.label == "equation 1"}
    assert "own.fluid.rho" in law["own"] and "fluid.rho" not in law["own"]
    assert "sub.fluid.rho" in law["sub.o"] and "fluid.rho" not in law["sub.o"]
    assert "fluid.rho" in law["o_top"]
    assert flat.closed_ports == ["o_top.a"]


def test_external_inputs_and_signal_connections():
    c = hn.Circuit("signals")
    k = c.add("k", Constant(k=2.0))
    g1 = c.add("g1", Gain())
    g2 = c.add("g2", Gain())
    g3 = c.add("g3", Gain())
    c.connect(k.y, g1.u)              # driven: not an input
    c.connect(g2.u, g3.u)             # undriven pair: one external input, the other equal to it
    flat = flatten(c)
    assert flat.inputs == ["g2.u"]
    conn = sorted(e.label for e in flat.equations if e.owner == "connect")
    assert conn == ["g1.u = k.y", "g3.u = g2.u"]
    assert flat.closed_ports == []
    assert len(flat.equations) == 4 + 2


def test_two_signal_outputs_on_one_node_are_refused_by_name():
    c = hn.Circuit("two_outputs")
    k1 = c.add("k1", Constant())
    k2 = c.add("k2", Constant())
    c.connect(k1.y, k2.y)
    with pytest.raises(ConnectionError_, match=r"signal outputs k1\.y, k2\.y are connected together"):
        flatten(c)


def test_constraints_and_breakpoints_collected_as_parameter_expressions():
    c = hn.Circuit("bp")
    c.add("st", Step(t0=0.3))
    c.add("ramp", Ramp(t0=1.0, duration=0.5))
    c.add("tab", Table([0.0, 1.0, 2.5], [0.0, 1.0, 0.0]))
    gap = c.add("gap", AnnularGap())
    tank = c.add("tank", Tank())
    c.connect(gap.b, tank.port)
    flat = flatten(c)
    bps = {}
    for owner, expr in flat.breakpoints:
        bps.setdefault(owner, []).append(expr)
    assert sorted(bps) == ["ramp", "st", "tab"]
    assert ca.is_equal(ca.SX(bps["st"][0]), flat.parameters["st.t0"].symbol)
    t0, dur = flat.parameters["ramp.t0"].symbol, flat.parameters["ramp.duration"].symbol
    assert len(bps["ramp"]) == 2 and ca.is_equal(ca.SX(bps["ramp"][0]), t0)
    f = ca.Function("f", [t0, dur], [ca.SX(bps["ramp"][1])])
    assert float(f(1.0, 0.5)) == 1.5
    assert bps["tab"] == [0.0, 1.0, 2.5]
    assert [(fc.owner, fc.require.parameter, fc.fluid) for fc in flat.constraints] == \
        [("gap", "ecc", "fluid"), ("gap", "dr", "fluid"), ("fluid", "p_release", None)]
    assert _names(flat.constraints[0].require.condition) == {"gap.ecc", "gap.dr"}
    assert _names(flat.constraints[1].require.condition) == {"fluid.eta"}
    assert _names(flat.constraints[2].require.condition) == {"fluid.p_release", "fluid.p_vap"}


class _Bad(hn.Component):
    """One port and one variable (2 unknowns), but three equations."""

    port = hn.HydraulicPort()
    x = hn.Variable()

    def equations(self):
        return [hn.Eq(self.x, 1.0), hn.Eq(self.port.q, 0.0), hn.Eq(self.port.p, 1e5)]


class _Short(hn.Component):
    """One variable (1 unknown), no equation."""

    x = hn.Variable()


class _Broken(hn.Component):
    x = hn.Variable()

    def equations(self):
        raise ZeroDivisionError("boom")


def test_unbalanced_component_is_named_with_counts():
    sub = hn.Circuit("sub")
    sub.add("bad", _Bad())
    c = hn.Circuit("top")
    c.add("sub", sub)
    with pytest.raises(ModelError) as err:
        flatten(c)
    msg = str(err.value)
    assert msg.startswith("sub.bad (_Bad) is unbalanced: 3 equations for 2 unknowns "
                          "(1 variables + 1 physical ports + 0 outputs); too many equations")
    c2 = hn.Circuit("few")
    c2.add("short", _Short())
    with pytest.raises(ModelError, match=r"^short \(_Short\) is unbalanced: 0 equations for 1 unknowns.*too few"):
        flatten(c2)


def test_failing_equations_become_model_error_naming_component():
    c = hn.Circuit("broken")
    c.add("br", _Broken())
    with pytest.raises(ModelError, match=r"^br \(_Broken\): equations\(\) failed: boom") as err:
        flatten(c)
    assert isinstance(err.value.__cause__, ZeroDivisionError)


def test_same_instance_in_two_subcircuits_is_refused():
    vol = Volume()
    a, b = hn.Circuit("a"), hn.Circuit("b")
    a.add("v", vol)
    b.add("v", vol)
    c = hn.Circuit("top")
    c.add("a", a)
    c.add("b", b)
    with pytest.raises(ModelError, match=r"Volume is used twice \(a\.v and b\.v\)"):
        flatten(c)


def test_port_of_foreign_component_is_refused():
    c = hn.Circuit("foreign")
    vol = c.add("vol", Volume())
    stray = Tank()
    c.connect(vol.port, stray.port)
    with pytest.raises(ConnectionError_, match=r"circuit foreign: port Tank\.port belongs to a component that was "
                                               r"never added"):
        flatten(c)


def _snapshot(circuit: hn.Circuit) -> dict:
    snap = {"circuit": (sorted(circuit.__dict__), len(circuit.connections), list(circuit.components))}
    for name, comp in circuit.components.items():
        snap[name] = (sorted(comp.__dict__), dict(comp._param_values), dict(comp._start_values),
                      set(comp._explicit_starts), comp._name, comp._own_fluid, dict(comp._units),
                      {pn: (sorted(p.__dict__), p.owner is comp) for pn, p in comp._ports.items()})
    return snap


def test_flatten_leaves_components_unchanged():
    c = fed_volume()
    fluid = c.fluid
    before = _snapshot(c)
    fluid_before = (sorted(fluid.__dict__), dict(fluid._param_values))
    flat = flatten(c)
    assert _snapshot(c) == before
    assert (sorted(fluid.__dict__), dict(fluid._param_values)) == fluid_before
    assert current_context() is None
    vol = c.components["vol"]
    # outside the compile the declarations read numbers again, and ports are not symbolic
    assert vol.V == 1e-4 and vol.port.path == "vol.port"
    with pytest.raises(AttributeError, match="symbolic only while the circuit compiles"):
        vol.port.p   # noqa: B018
    assert flat.components["vol"] is vol      # the FlatModel refers to the instances, it does not copy them


def _signature(flat: FlatModel) -> tuple:
    return (flat.name,
            [(e.owner, e.label, str(e.residual)) for e in flat.equations],
            sorted((k, p.value, p.owner) for k, p in flat.parameters.items()),
            sorted(flat.variables.items()), sorted(flat.derivatives), flat.inputs, flat.closed_ports,
            flat.fluid_of, [(o, str(t)) for o, t in flat.breakpoints],
            [(fc.owner, fc.require.parameter, str(fc.require.condition)) for fc in flat.constraints],
            sorted(flat.explicit_starts))


def test_two_threads_flattening_the_same_circuit_get_equal_results():
    c = fed_volume()
    c.add("gap", AnnularGap())          # constraints too
    c.connect(c.components["r"].b, c.components["gap"].a)
    serial = _signature(flatten(c))
    barrier = threading.Barrier(2)
    results: dict[int, list] = {0: [], 1: []}
    errors: list[BaseException] = []

    def work(k: int) -> None:
        try:
            barrier.wait()
            for _ in range(5):
                results[k].append(_signature(flatten(c)))
        except BaseException as exc:   # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(k,)) for k in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert all(sig == serial for k in (0, 1) for sig in results[k]) and len(results[0]) == len(results[1]) == 5
