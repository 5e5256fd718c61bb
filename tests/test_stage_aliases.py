"""Stage test of ``structure.aliases.eliminate_aliases``: FlatModel -> AliasResult."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

import hydronet as hn
from hydronet.assembly.flatten import FlatModel, flatten
from hydronet.components import (ControlledPressureSource, FlowSource, Fluid, LaminarResistance, PressureSource,
                                 Sine, Tank, Volume)
from hydronet.core.symbols import time as TIME
from hydronet.errors import StructureError
from hydronet.structure.aliases import AliasResult, eliminate_aliases


def _names(expr) -> set[str]:
    return {s.name() for s in ca.symvar(ca.SX(expr))}


def _value_map(flat: FlatModel, al: AliasResult) -> tuple[list, list]:
    """Every variable replaced by what the alias result says it is: sign * (bound expression or root)."""
    old, new = [], []
    for v, (r, s) in al.root.items():
        old.append(flat.symbols[v])
        new.append(s * (al.bound[r] if r in al.bound else flat.symbols[r]))
    return old, new


def _assert_removed_equations_hold(flat: FlatModel, al: AliasResult) -> None:
    """Each removed alias/binding equation is identically satisfied by the substitution (random points)."""
    old, new = _value_map(flat, al)
    rng = np.random.default_rng(0)
    for eq in al.removed:
        r = ca.substitute([eq.residual], old, new)[0]
        free = ca.symvar(r)
        f = ca.Function("r", free, [r]) if free else None
        for _ in range(3):
            val = float(f(*rng.uniform(0.5, 2.0, len(free)))) if f else float(ca.DM(r))
            assert abs(val) < 1e-12, f"{eq.text()} does not hold after elimination: {r}"


def _roots_only(flat: FlatModel, al: AliasResult) -> None:
    """What is left refers only to root variables (and their derivatives), parameters and time."""
    eliminated = {v for v, (r, _) in al.root.items() if r != v} | set(al.bound)
    for eq in al.equations:
        names = _names(eq.residual)
        assert not names & eliminated, f"{eq.text()} still has {names & eliminated}"
        assert not names & {f"der({v})" for v in eliminated}


def volumes_through_resistance() -> hn.Circuit:
    c = hn.Circuit("two", fluid=Fluid(Kp=0.0))
    v1 = c.add("v1", Volume())
    v2 = c.add("v2", Volume())
    r = c.add("r", LaminarResistance())
    c.connect(v1.port, r.a)
    c.connect(r.b, v2.port)
    return c


def test_plus_minus_one_aliases_resolved_with_signs():
    flat = flatten(volumes_through_resistance())
    al = eliminate_aliases(flat)
    # pressures: each node's resistance port follows the volume (a state candidate, preferred)
    assert al.root["r.a.p"] == ("v1.port.p", 1.0) and al.root["r.b.p"] == ("v2.port.p", 1.0)
    # flows: one group, a.q = -b.q, each volume's inflow is the flow leaving the node into it
    flows = {v: al.root[v] for v in ("r.a.q", "r.b.q", "v1.port.q", "v2.port.q")}
    assert flows == {"r.a.q": ("r.a.q", 1.0), "r.b.q": ("r.a.q", -1.0),
                     "v1.port.q": ("r.a.q", -1.0), "v2.port.q": ("r.a.q", 1.0)}
    assert al.members("r.a.q") == ["r.a.q", "r.b.q", "v1.port.q", "v2.port.q"]
    assert al.bound == {} and al.merged_states == [] and al.known_states == []
    assert al.state_candidates == {"v1.port.p", "v2.port.p"}
    # 8 equations: r 2, v1 1, v2 1, connect 2 x (across + sum); 5 aliases removed, 3 left
    assert len(flat.equations) == 8
    assert sorted(e.text() for e in al.removed) == [
        "connect: r.a.p = v1.port.p", "connect: r.b.p = v2.port.p",
        "connect: sum of q at node r.a, v1.port = 0", "connect: sum of q at node r.b, v2.port = 0",
        "r: equation 2"]
    assert [e.text() for e in al.equations] == ["r: equation 1", "v1: equation 1", "v2: equation 1"]
    assert len(al.removed) + len(al.equations) == len(flat.equations)
    _assert_removed_equations_hold(flat, al)
    _roots_only(flat, al)
    # the flow law is now in the root variables: r.a.q - G*(v1.port.p - v2.port.p)
    law = al.equations[0].residual
    syms = [flat.symbols["r.a.q"], flat.symbols["v1.port.p"], flat.symbols["v2.port.p"],
            flat.parameters["r.G"].symbol]
    assert float(ca.Function("f", syms, [law])(2.0, 5.0, 3.0, 0.25)) == 2.0 - 0.25 * 2.0


class _Chain(hn.Component):
    """a' = 1 - a; b = -a (alias -1); 2c = 2b (alias +1, scaled); d = 3a (kept); e - b = 1 (offset, kept)."""

    a = hn.Variable(1.0)
    b = hn.Variable()
    c = hn.Variable()
    d = hn.Variable()
    e = hn.Variable()

    def equations(self):
        return [hn.Eq(hn.der(self.a), 1 - self.a), hn.Eq(self.a, -self.b), hn.Eq(2 * self.c, 2 * self.b),
                hn.Eq(self.d, 3 * self.a), hn.Eq(self.e - self.b, 1.0)]


def test_only_unit_ratio_offset_free_pairs_are_aliases():
    c = hn.Circuit("chain")
    c.add("k", _Chain())
    flat = flatten(c)
    al = eliminate_aliases(flat)
    assert al.root == {"k.a": ("k.a", 1.0), "k.b": ("k.a", -1.0), "k.c": ("k.a", -1.0),
                       "k.d": ("k.d", 1.0), "k.e": ("k.e", 1.0)}
    assert [e.label for e in al.removed] == ["equation 2", "equation 3"]
    assert [e.label for e in al.equations] == ["equation 1", "equation 4", "equation 5"]
    _assert_removed_equations_hold(flat, al)
    # e - b - 1 with b = -a  ->  e + a - 1
    e5 = al.equations[2].residual
    f = ca.Function("f", [flat.symbols["k.e"], flat.symbols["k.a"]], [e5])
    assert float(f(0.5, 0.25)) == 0.5 + 0.25 - 1.0


def test_knowns_bound_to_source_expressions():
    c = hn.Circuit("src")
    sup = c.add("sup", PressureSource(p=3e6))
    r = c.add("r", LaminarResistance())
    f = c.add("f", FlowSource(q=1e-5))
    v = c.add("v", Volume())
    c.connect(sup.port, r.a)
    c.connect(r.b, f.port, v.port)
    flat = flatten(c)
    al = eliminate_aliases(flat)
    # the supply pressure: its group (sup.port.p, r.a.p) is bound to the parameter sup.p
    (p_root,) = {al.root["sup.port.p"][0], al.root["r.a.p"][0]}
    assert ca.is_equal(al.bound[p_root], flat.parameters["sup.p"].symbol)
    # the flow source: port.q (positive into the source) = -q
    q_root, q_sign = al.root["f.port.q"]
    assert ca.is_equal(q_sign * al.bound[q_root], -flat.parameters["f.q"].symbol, 2)
    assert sorted(al.bound) == sorted([p_root, q_root])
    assert al.known_states == []
    assert [e.text() for e in al.equations] == ["r: equation 1", "v: equation 1",
                                               "connect: sum of q at node f.port, r.b, v.port = 0"]
    _assert_removed_equations_hold(flat, al)
    _roots_only(flat, al)
    # the node balance reads v.q = f.q + r.q, with the source's flow substituted by its parameter
    node = al.equations[2].residual
    assert _names(node) == {"v.port.q", "f.q", "r.a.q"}


def test_state_fixed_by_a_source_is_reported_and_its_derivative_is_known():
    c = hn.Circuit("known", fluid=Fluid(E0=1.5e9, Kp=0.0))
    sine = c.add("sine", Sine(amplitude=1e5, f=2.0, offset=5e5))
    cps = c.add("cps", ControlledPressureSource())
    v = c.add("v", Volume(V=1e-4))
    c.connect(sine.y, cps.u)
    c.connect(cps.port, v.port)
    flat = flatten(c)
    al = eliminate_aliases(flat)
    assert al.known_states == [("v.port.p", "sine")]
    assert al.root["cps.port.p"][0] == al.root["v.port.p"][0] == al.root["cps.u"][0] == al.root["sine.y"][0]
    (veq,) = [e for e in al.equations if e.owner == "v"]
    assert not any(n.startswith("der(") for n in _names(veq.residual))
    # V/E * d/dt(offset + A sin(2 pi f t)) - v.port.q, evaluated at t = 0.1 with the default parameters
    free = ca.symvar(veq.residual)
    values = {s.name(): flat.parameters[s.name()].value for s in free if s.name() in flat.parameters}
    values.update({"time": 0.1, al.root["v.port.q"][0]: 0.0})
    res = float(ca.Function("r", free, [veq.residual])(*[values[s.name()] for s in free]))
    dpdt = 1e5 * 2 * math.pi * 2.0 * math.cos(2 * math.pi * 2.0 * 0.1)
    assert res == pytest.approx(1e-4 / 1.5e9 * dpdt, rel=1e-12)
    assert TIME.name() in _names(veq.residual)


def test_two_volumes_joined_directly_merge_into_one_state():
    c = hn.Circuit("merged", fluid=Fluid(Kp=0.0))
    v1 = c.add("v1", Volume())
    v2 = c.add("v2", Volume())
    r = c.add("r", LaminarResistance())
    t = c.add("t", Tank())
    c.connect(v2.port, v1.port, r.a)
    c.connect(r.b, t.port)
    flat = flatten(c)
    al = eliminate_aliases(flat)
    assert al.merged_states == [["v1.port.p", "v2.port.p"]]
    assert al.root["v2.port.p"] == ("v1.port.p", 1.0) and al.root["r.a.p"] == ("v1.port.p", 1.0)
    (v2eq,) = [e for e in al.equations if e.owner == "v2"]
    names = _names(v2eq.residual)
    assert "der(v1.port.p)" in names and "der(v2.port.p)" not in names and "v2.port.p" not in names
    assert ca.is_equal(al.bound[al.root["t.port.p"][0]], flat.parameters["t.p"].symbol)
    # both capacitances and the node balance stay: 3 equations for der(v1.port.p), v1.q, v2.q (+ r.q)
    assert sorted(e.text() for e in al.equations) == [
        "connect: sum of q at node r.a, v1.port, v2.port = 0", "r: equation 1", "v1: equation 1",
        "v2: equation 1"]
    _assert_removed_equations_hold(flat, al)
    _roots_only(flat, al)


def test_two_pressure_sources_on_one_node_name_both():
    c = hn.Circuit("two_sources")
    s1 = c.add("s1", PressureSource(p=2e5))
    s2 = c.add("s2", PressureSource(p=3e5))
    v = c.add("v", Volume())
    c.connect(s1.port, s2.port, v.port)
    with pytest.raises(StructureError) as err:
        eliminate_aliases(flatten(c))
    msg = str(err.value)
    assert msg.startswith("over-determined: s1: equation 1 and s2: equation 1 both fix the value of "
                          "s1.port.p / s2.port.p (components s1, s2)")
    assert "remove one or put a resistance between them" in msg
    assert err.value.over == {"s1": ["equation 1"], "s2": ["equation 1"]}


def test_flow_source_on_a_closed_port_is_two_fixes_of_one_flow():
    c = hn.Circuit("closed_source")
    c.add("f", FlowSource())
    with pytest.raises(StructureError, match=r"f: equation 1 and connect: f\.port\.q = 0 \(unconnected port, "
                                             r"closed\) both fix the value of f\.port\.q \(components f\)"):
        eliminate_aliases(flatten(c))


class _Link(hn.Component):
    """Rigid connection a = b (no resistance)."""

    a = hn.HydraulicPort()
    b = hn.HydraulicPort()

    def equations(self):
        return [hn.Eq(self.a.p, self.b.p), hn.Eq(self.a.q + self.b.q, 0)]


def test_closed_loop_of_rigid_links_is_over_determined():
    c = hn.Circuit("loop")
    l1 = c.add("l1", _Link())
    l2 = c.add("l2", _Link())
    v1 = c.add("v1", Volume())
    v2 = c.add("v2", Volume())
    c.connect(l1.a, l2.a, v1.port)
    c.connect(l1.b, l2.b, v2.port)
    with pytest.raises(StructureError, match="closed loop of rigid connections") as err:
        eliminate_aliases(flatten(c))
    assert "l1.b.p" in str(err.value) and "l2.b.p" in str(err.value)
    assert err.value.over == {"connect": ["l1.b.p = l2.b.p"]}
