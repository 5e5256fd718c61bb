"""Block-lower-triangular ordering and the symbolic solution of each block.

Blocks are strongly connected components of the equation dependency graph (networkx
condensation, ordered by ``lexicographical_topological_sort`` for determinism). A scalar block
affine in its unknown is solved symbolically; a linear block by a symbolic linear solve; a
nonlinear block (an algebraic loop, e.g. two orifices in series) is torn: most unknowns are
computed causally from a few tear variables ``z``, and the remaining residuals ``g(z) = 0`` are
left to a Newton solver (in the integrator or a rootfinder).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import networkx as nx

from .matching import Incidence

__all__ = ["SolvedSystem", "solve_blocks", "blt_blocks"]

#: linear blocks up to this size are solved symbolically; larger ones are torn
MAX_SYMBOLIC_LINEAR = 8


@dataclass
class SolvedSystem:
    """Explicit solution of every unknown in terms of states, tear variables and knowns."""

    solution: dict[str, ca.SX]                    # unknown name -> expression
    tears: list[str]                              # tear variable names (z), in block order
    residuals: list[ca.SX]                        # g(z) = 0, one per tear
    blocks: list[list[int]]                       # equation indices per block, in solve order
    block_kind: list[str] = field(default_factory=list)   # "explicit", "linear", "torn"


def blt_blocks(inc: Incidence, assign: list[int]) -> list[list[int]]:
    """Equation blocks in an order where every block uses only unknowns of earlier blocks."""
    var_to_eq = {j: i for i, j in enumerate(assign)}
    g = nx.DiGraph()
    g.add_nodes_from(range(len(assign)))
    for i, row in enumerate(inc.rows):
        for j in row:
            k = var_to_eq[j]
            if k != i:
                g.add_edge(k, i)       # equation k computes an unknown that equation i needs
    cond = nx.condensation(g)
    members = {c: sorted(cond.nodes[c]["members"]) for c in cond.nodes}
    order = nx.lexicographical_topological_sort(cond, key=lambda c: members[c][0])
    return [members[c] for c in order]


def solve_blocks(inc: Incidence, assign: list[int], symbols: dict[str, ca.SX]) -> SolvedSystem:
    """Solve every block for its unknowns; see the module docstring."""
    blocks = blt_blocks(inc, assign)
    sol: dict[str, ca.SX] = {}
    out = SolvedSystem(sol, [], [], blocks)

    def subst(exprs: list[ca.SX]) -> list[ca.SX]:
        names = {s.name() for e in exprs for s in ca.symvar(e)}
        keys = sorted(n for n in names if n in sol)
        if not keys:
            return exprs
        return ca.substitute(exprs, [symbols[k] for k in keys], [sol[k] for k in keys])

    for block in blocks:
        unknowns = [inc.unknowns[assign[i]] for i in block]
        res = subst([inc.equations[i].residual for i in block])
        if len(block) == 1:
            u = symbols[unknowns[0]]
            expr = _affine_solve(res[0], u)
            if expr is not None:
                sol[unknowns[0]] = expr
                out.block_kind.append("explicit")
                continue
        elif len(block) <= MAX_SYMBOLIC_LINEAR:
            us = ca.vcat([symbols[n] for n in unknowns])
            r = ca.vcat(res)
            if ca.is_linear(r, us):
                a = ca.jacobian(r, us)
                b = -ca.substitute(r, us, ca.DM.zeros(us.numel()))
                x = ca.solve(a, b)
                for k, n in enumerate(unknowns):
                    sol[n] = x[k]
                out.block_kind.append("linear")
                continue
        _tear(res, unknowns, symbols, sol, out)
        out.block_kind.append("torn")
    return out


def _affine_solve(r: ca.SX, u: ca.SX) -> ca.SX | None:
    """``u`` from ``r(u) = 0`` when r is affine in u with a non-zero coefficient, else None."""
    expr = _explicit_form(r, u)
    if expr is not None:
        return expr
    if not ca.is_linear(r, u):
        return None
    coef = ca.jacobian(r, u)
    if coef.is_zero():
        return None
    return -ca.substitute(r, u, ca.SX(0)) / coef


def _explicit_form(r: ca.SX, u: ca.SX) -> ca.SX | None:
    """Fast path of :func:`_affine_solve` for the forms components write, read off the top nodes:
    ``u - e``, ``e - u``, ``k*u - e`` and ``e - k*u`` (``k``, ``e`` free of ``u``, ``k`` not a
    structural zero). ``ca.is_linear`` + ``ca.jacobian`` cost ~0.5 ms per call (each builds a
    Function); two ``depends_on`` checks cost ~0.1 ms. None: use the general test."""
    if r.n_dep() != 2 or not (r.is_op(ca.OP_SUB) or r.is_op(ca.OP_ADD)):
        return None
    minus = r.is_op(ca.OP_SUB)
    for side in (0, 1):
        t, e = r.dep(side), r.dep(1 - side)
        if t.is_symbolic() and ca.is_equal(t, u):
            k = None
        elif t.is_op(ca.OP_MUL) and t.n_dep() == 2 and any(
                t.dep(i).is_symbolic() and ca.is_equal(t.dep(i), u) for i in (0, 1)):
            k = t.dep(0) if ca.is_equal(t.dep(1), u) else t.dep(1)
            if k.is_zero() or ca.depends_on(k, u):
                continue
        else:
            continue
        if ca.depends_on(e, u):
            return None
        # r = s_t*k*u + s_e*e with s_t, s_e = +-1  ->  u = -s_e*s_t*e/k
        s_t = -1.0 if (minus and side == 1) else 1.0
        s_e = -1.0 if (minus and side == 0) else 1.0
        val = e if s_t * s_e < 0 else -e
        return val if k is None else val / k
    return None


def _tear(res: list[ca.SX], unknowns: list[str], symbols: dict[str, ca.SX],
          sol: dict[str, ca.SX], out: SolvedSystem) -> None:
    """Greedy tearing: assign causally where an equation has one open unknown, else tear the
    unknown that occurs most often; leftover equations become residuals of the tears."""
    open_vars = list(unknowns)
    eqs = list(res)
    local: dict[str, ca.SX] = {}
    tears: list[str] = []
    while open_vars:
        progress = False
        for k, e in enumerate(eqs):
            names = {s.name() for s in ca.symvar(e)}
            inside = [v for v in open_vars if v in names]
            if len(inside) != 1:
                continue
            e_sub = _substitute_local(e, local, symbols)
            expr = _affine_solve(e_sub, symbols[inside[0]])
            if expr is None:
                continue
            local[inside[0]] = expr
            open_vars.remove(inside[0])
            eqs.pop(k)
            progress = True
            break
        if not progress:
            tear = max(open_vars, key=lambda v: (_unlocked(v, eqs, open_vars, symbols),
                                                 sum(1 for e in eqs if ca.depends_on(e, symbols[v])),
                                                 -open_vars.index(v)))
            tears.append(tear)
            open_vars.remove(tear)
    # each local expression was built after substituting earlier ones: it depends on tears and
    # outer knowns only
    sol.update(local)
    for e in eqs:
        out.residuals.append(_substitute_local(e, {k: sol[k] for k in local}, symbols))
    out.tears.extend(tears)


def _unlocked(v: str, eqs: list[ca.SX], open_vars: list[str], symbols: dict[str, ca.SX]) -> int:
    """How many equations become solvable (one open unknown, affine in it) if ``v`` is torn."""
    rest = [w for w in open_vars if w != v]
    n = 0
    for e in eqs:
        inside = [w for w in rest if ca.depends_on(e, symbols[w])]
        if len(inside) == 1 and ca.is_linear(e, symbols[inside[0]]):
            n += 1
    return n


def _substitute_local(e: ca.SX, local: dict[str, ca.SX], symbols: dict[str, ca.SX]) -> ca.SX:
    keys = [k for k in sorted(local) if ca.depends_on(e, symbols[k])]
    if not keys:
        return e
    return ca.substitute(e, ca.vcat([symbols[k] for k in keys]), ca.vcat([local[k] for k in keys]))
