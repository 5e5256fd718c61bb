"""Stage test of ``structure.matching``: hand-built equations -> Incidence -> assignment or diagnostics."""
from __future__ import annotations

import casadi as ca
import pytest

from hydronet.assembly.flatten import FlatEquation
from hydronet.errors import HighIndexError, StructureError
from hydronet.structure.matching import Incidence, match

x, y, z, q, p = (ca.SX.sym(n) for n in ("x", "y", "z", "q", "p"))
p1, p2 = ca.SX.sym("v1.p"), ca.SX.sym("v2.p")
dp1, dp2 = ca.SX.sym("der(v1.p)"), ca.SX.sym("der(v2.p)")


def eq(residual, owner: str, label: str) -> FlatEquation:
    return FlatEquation(ca.SX(residual), owner, label)


def _valid(inc: Incidence, assign: list[int]) -> None:
    assert sorted(assign) == list(range(len(inc.unknowns)))
    for i, j in enumerate(assign):
        assert j in inc.rows[i], f"equation {i} matched to {inc.unknowns[j]}, which it does not contain"


def test_incidence_rows_are_sorted_unknown_indices_and_ignore_knowns():
    eqs = [eq(x + y * y + z - p, "c", "sum"), eq(y - 2 * p, "a", "y"), eq(z - y * x * x, "b", "z"),
           eq(p * 3 - 1, "k", "knowns only")]
    inc = Incidence.build(eqs, ["z", "x", "y"])
    assert inc.rows == [[0, 1, 2], [2], [0, 1, 2], []]
    assert inc.unknowns == ["z", "x", "y"] and inc.equations is eqs


def test_unique_perfect_matching_of_a_triangular_system():
    eqs = [eq(x + y + z - p, "c", "sum"), eq(y - 2, "a", "y"), eq(z - y * y, "b", "z")]
    inc = Incidence.build(eqs, ["z", "x", "y"])
    # y only in 'a', then z only in 'b' (y taken), x left for 'c'
    assert match(inc, states=set(), owner_of={}) == [1, 2, 0]


def test_perfect_matching_of_a_cycle_is_valid_and_repeatable():
    # x+y, y+z, z+x, q: every equation has two candidates except the last
    eqs = [eq(x + y, "a", "1"), eq(y + z - 1, "b", "2"), eq(z + x - q, "c", "3"), eq(q - p, "d", "4")]
    inc = Incidence.build(eqs, ["x", "y", "z", "q"])
    first = match(inc, states=set(), owner_of={})
    _valid(inc, first)
    assert first[3] == 3
    assert all(match(inc, states=set(), owner_of={}) == first for _ in range(5))


def test_over_determined_part_named_by_component():
    eqs = [eq(x - 1, "c1", "x = 1"), eq(x - 2, "c2", "x = 2"), eq(y - x, "c3", "y = x")]
    inc = Incidence.build(eqs, ["x", "y"])
    with pytest.raises(StructureError) as err:
        match(inc, states=set(), owner_of={"x": "c1", "y": "c3"})
    assert not isinstance(err.value, HighIndexError)
    assert err.value.over == {"c1": ["x = 1"], "c2": ["x = 2"]}      # c3 is not part of the conflict
    assert err.value.under == {}
    assert str(err.value) == ("structurally singular (3 equations, 2 unknowns): over-determined (too many "
                              "equations): c1: x = 1; c2: x = 2")


def test_under_determined_part_named_by_component():
    eqs = [eq(x + y, "node", "x + y = 0"), eq(z - 1, "src", "z = 1")]
    inc = Incidence.build(eqs, ["x", "y", "z"])
    with pytest.raises(StructureError) as err:
        match(inc, states=set(), owner_of={"x": "pipe", "y": "valve"})
    assert err.value.over == {}
    assert err.value.under == {"pipe": ["x"], "valve": ["y"]}          # z is matched and not reported
    assert str(err.value) == ("structurally singular (2 equations, 3 unknowns): under-determined (variables "
                              "without an equation): pipe: x; valve: y")


def test_square_but_singular_reports_both_parts_and_unknown_owner():
    eqs = [eq(x - 1, "c1", "x = 1"), eq(x * x - p, "c2", "x^2 = p")]
    inc = Incidence.build(eqs, ["x", "y"])
    with pytest.raises(StructureError) as err:
        match(inc, states=set(), owner_of={"x": "c1"})
    assert err.value.over == {"c1": ["x = 1"], "c2": ["x^2 = p"]}
    assert err.value.under == {"?": ["y"]}
    assert str(err.value) == ("structurally singular (2 equations, 2 unknowns): over-determined (too many "
                              "equations): c1: x = 1; c2: x^2 = p | under-determined (variables without an "
                              "equation): ?: y")


def test_equation_relating_states_only_is_high_index():
    # two capacitances and a rigid relation between their pressures (states): no unknown left in it
    eqs = [eq(dp1 - q, "v1", "capacitance"), eq(dp2 + 2 * q, "v2", "capacitance"),
           eq(p2 - 2 * p1, "rigid", "b.p = 2 a.p")]
    inc = Incidence.build(eqs, ["der(v1.p)", "der(v2.p)", "q"])
    assert inc.rows[2] == []
    with pytest.raises(HighIndexError) as err:
        match(inc, states={"v1.p", "v2.p"}, owner_of={"der(v1.p)": "v1", "der(v2.p)": "v2", "q": "rigid"})
    assert isinstance(err.value, StructureError)
    msg = str(err.value)
    assert msg.startswith("high index: the equations of rigid constrain the states v1.p, v2.p algebraically")
    assert "put a resistance (Orifice, LaminarResistance) between them" in msg
    assert err.value.over["rigid"] == ["b.p = 2 a.p"]


def test_high_index_from_connection_equations_names_the_connections():
    eqs = [eq(dp1 - q, "v1", "capacitance"), eq(dp2 + q, "v2", "capacitance"),
           eq(p1 - p2, "connect", "v1.p = v2.p")]
    inc = Incidence.build(eqs, ["der(v1.p)", "der(v2.p)", "q"])
    with pytest.raises(HighIndexError, match=r"^high index: the equations of the connections constrain the "
                                             r"states v1\.p, v2\.p"):
        match(inc, states={"v1.p", "v2.p"}, owner_of={})


def test_equation_of_knowns_only_is_structural_not_high_index():
    eqs = [eq(x - p, "a", "x = p"), eq(p - 1, "b", "p = 1")]
    inc = Incidence.build(eqs, ["x", "y"])
    with pytest.raises(StructureError) as err:
        match(inc, states={"v1.p"}, owner_of={"y": "c"})
    assert type(err.value) is StructureError
    assert err.value.over == {"b": ["p = 1"]} and err.value.under == {"c": ["y"]}
