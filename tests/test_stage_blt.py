"""Stage test of ``structure.blt.solve_blocks``: assignment -> ordered blocks, explicit/linear/torn solutions."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from conftest import series_orifices
from hydronet.assembly.flatten import FlatEquation, flatten
from hydronet.structure import blt
from hydronet.structure.aliases import eliminate_aliases
from hydronet.structure.blt import blt_blocks, solve_blocks
from hydronet.structure.matching import Incidence, match


def syms(*names: str) -> dict[str, ca.SX]:
    return {n: ca.SX.sym(n) for n in names}


def setup(residuals: list, unknowns: list[str], s: dict[str, ca.SX]):
    eqs = [FlatEquation(ca.SX(r), f"c{i}", f"e{i}") for i, r in enumerate(residuals)]
    inc = Incidence.build(eqs, unknowns)
    assign = match(inc, states=set(), owner_of={})
    return inc, assign, solve_blocks(inc, assign, s)


def assert_valid_order(inc: Incidence, assign: list[int], out) -> None:
    """Each block uses only unknowns solved in earlier blocks or in itself; solutions are closed."""
    assert sorted(i for b in out.blocks for i in b) == list(range(len(inc.equations)))
    var_to_eq = {j: i for i, j in enumerate(assign)}
    block_of = {i: k for k, b in enumerate(out.blocks) for i in b}
    for k, block in enumerate(out.blocks):
        for i in block:
            for j in inc.rows[i]:
                assert block_of[var_to_eq[j]] <= k, (f"block {k} (equation {i}) uses {inc.unknowns[j]}, "
                                                     f"solved later in block {block_of[var_to_eq[j]]}")
    assert len(out.block_kind) == len(out.blocks)
    assert len(out.residuals) == len(out.tears)
    unknowns = set(inc.unknowns)
    assert set(out.solution) | set(out.tears) == unknowns and not set(out.solution) & set(out.tears)
    for name, expr in out.solution.items():
        free = {v.name() for v in ca.symvar(expr)} & unknowns
        assert free <= set(out.tears), f"{name} still depends on unsolved {free - set(out.tears)}"
    for r in out.residuals:
        assert {v.name() for v in ca.symvar(r)} & unknowns <= set(out.tears)


def value(expr, s: dict[str, ca.SX], **vals: float) -> float:
    names = sorted(vals)
    return float(ca.Function("f", [s[n] for n in names], [expr])(*[vals[n] for n in names]))


def test_chain_is_explicit_blocks_in_dependency_order():
    s = syms("x1", "x2", "x3", "p")
    # given out of order: x3 needs x2 and x1, x2 needs x1
    res = [s["x3"] - s["x2"] * s["x1"], s["x1"] - s["p"], s["x2"] - 2 * s["x1"]]
    inc, assign, out = setup(res, ["x1", "x2", "x3"], s)
    assert out.blocks == [[1], [2], [0]]
    assert out.block_kind == ["explicit"] * 3
    assert out.tears == [] and out.residuals == []
    assert_valid_order(inc, assign, out)
    assert value(out.solution["x3"], s, p=3.0) == 18.0        # 2 p^2


def test_independent_blocks_are_ordered_deterministically():
    s = syms("a", "b", "c")
    res = [s["a"] - s["b"], s["b"] - 1, s["c"] - 2]
    inc, assign, _ = setup(res, ["a", "b", "c"], s)
    # lexicographic topological order keyed by the first equation of each block
    assert blt_blocks(inc, assign) == [[1], [0], [2]]


def test_linear_two_by_two_loop_is_one_symbolic_linear_block():
    s = syms("x", "y", "w", "p")
    res = [s["x"] + s["y"] - s["p"], s["x"] - s["y"] - 1, s["w"] - s["x"] * s["y"]]
    inc, assign, out = setup(res, ["x", "y", "w"], s)
    assert out.blocks == [[0, 1], [2]]
    assert out.block_kind == ["linear", "explicit"]
    assert out.tears == []
    assert_valid_order(inc, assign, out)
    assert value(out.solution["x"], s, p=5.0) == pytest.approx(3.0, rel=1e-15)
    assert value(out.solution["y"], s, p=5.0) == pytest.approx(2.0, rel=1e-15)
    assert value(out.solution["w"], s, p=5.0) == pytest.approx(6.0, rel=1e-15)


def test_two_orifices_in_series_tear_the_middle_pressure():
    s = syms("q1", "q2", "pm", "ps", "pt", "k1", "k2")
    res = [s["q1"] - s["k1"] * ca.sqrt(s["ps"] - s["pm"]),     # upstream orifice
           s["q2"] - s["k2"] * ca.sqrt(s["pm"] - s["pt"]),     # downstream orifice
           s["q1"] - s["q2"]]                                  # continuity at the middle node
    inc, assign, out = setup(res, ["q1", "q2", "pm"], s)
    assert out.blocks == [[0, 1, 2]] and out.block_kind == ["torn"]
    assert out.tears == ["pm"] and len(out.residuals) == 1
    assert_valid_order(inc, assign, out)
    # the residual vanishes at the closed-form middle pressure: k1^2 (ps - pm) = k2^2 (pm - pt)
    k1, k2, ps, pt = 2.0, 3.0, 10.0, 1.0
    pm = (k1 ** 2 * ps + k2 ** 2 * pt) / (k1 ** 2 + k2 ** 2)
    vals = dict(k1=k1, k2=k2, ps=ps, pt=pt, pm=pm)
    assert abs(value(out.residuals[0], s, **vals)) < 1e-12
    assert value(out.solution["q1"], s, **vals) == pytest.approx(k1 * np.sqrt(ps - pm), rel=1e-14)
    assert abs(value(out.residuals[0], s, **{**vals, "pm": pm + 0.1})) > 1e-3


def test_series_orifices_from_a_circuit_tear_one_pressure():
    c = series_orifices()
    flat = flatten(c)
    al = eliminate_aliases(flat)
    symbols = dict(flat.symbols)
    symbols.update({d.name(): d for d in flat.derivatives.values()})
    roots = sorted({r for r, _ in al.root.values()} - set(al.bound))
    unknowns = ["der(vol.port.p)"] + [r for r in roots if r != "vol.port.p"]
    inc = Incidence.build(al.equations, unknowns)
    assign = match(inc, states={"vol.port.p"}, owner_of={})
    out = solve_blocks(inc, assign, symbols)
    assert_valid_order(inc, assign, out)
    assert out.tears == ["o1.b.p"] and len(out.residuals) == 1
    torn = [k for k, kind in enumerate(out.block_kind) if kind == "torn"]
    assert len(torn) == 1
    assert sorted(al.equations[i].owner for i in out.blocks[torn[0]]) == ["o1", "o2"]
    assert out.block_kind.count("explicit") == len(out.blocks) - 1


def test_affine_scalar_solution_is_exact():
    s = syms("x", "a", "b")
    inc, assign, out = setup([s["a"] * s["x"] - s["b"]], ["x"], s)
    assert out.block_kind == ["explicit"]
    f = ca.Function("f", [s["a"], s["b"]], [out.solution["x"]])
    for a, b in [(3.0, 1.0), (7.0, 0.1), (1e-9, 2e5), (-2.5, 1e-30)]:
        assert float(f(a, b)) == b / a           # bit-exact: one division, no iteration


def test_nonlinear_scalar_is_torn_on_itself():
    s = syms("x", "p")
    inc, assign, out = setup([s["x"] * s["x"] - s["p"]], ["x"], s)
    assert out.block_kind == ["torn"] and out.tears == ["x"] and len(out.residuals) == 1
    assert value(out.residuals[0], s, x=3.0, p=9.0) == 0.0


@pytest.mark.parametrize("n, kind", [(blt.MAX_SYMBOLIC_LINEAR, "linear"), (blt.MAX_SYMBOLIC_LINEAR + 1, "torn")])
def test_linear_loop_beyond_symbolic_size_is_torn_with_one_tear(n, kind):
    names = [f"x{i}" for i in range(n)]
    s = syms(*names)
    c = np.arange(1.0, n + 1.0)
    res = [s[names[i]] - 0.5 * s[names[(i + 1) % n]] - c[i] for i in range(n)]
    inc, assign, out = setup(res, names, s)
    assert out.block_kind == [kind] and len(out.blocks) == 1
    assert_valid_order(inc, assign, out)
    a = np.eye(n) - 0.5 * np.roll(np.eye(n), 1, axis=1)
    exact = np.linalg.solve(a, c)
    if kind == "linear":
        got = [float(ca.evalf(out.solution[v])) for v in names]     # constants: no free symbol
    else:
        assert len(out.tears) == 1 and len(out.residuals) == 1
        # the residual is affine in the tear: one Newton step from 0 solves it
        t = s[out.tears[0]]
        r, dr = ca.Function("r", [t], [out.residuals[0], ca.jacobian(out.residuals[0], t)])(0.0)
        tv = -float(r) / float(dr)
        got = [tv if v == out.tears[0] else float(ca.Function("f", [t], [out.solution[v]])(tv)) for v in names]
    assert np.allclose(got, exact, rtol=1e-12, atol=0)
