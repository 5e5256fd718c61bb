"""Incidence graph and maximum matching (networkx Hopcroft-Karp) with singularity diagnostics.

Nodes are integers (equations 0..m-1, unknowns m..m+n-1) so that the matching does not depend on
string hashing; ``PYTHONHASHSEED`` cannot change the result.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import casadi as ca
import networkx as nx

from ..assembly.flatten import FlatEquation
from ..errors import HighIndexError, StructureError

__all__ = ["Incidence", "match"]


@dataclass
class Incidence:
    """Which unknowns (by index) each equation contains."""

    equations: list[FlatEquation]
    unknowns: list[str]                 # names of unknown symbols (variables and der(...))
    rows: list[list[int]]               # rows[i] = sorted unknown indices in equation i

    @classmethod
    def build(cls, equations: list[FlatEquation], unknowns: list[str]) -> "Incidence":
        """Incidence of ``equations`` in ``unknowns`` (symbol names)."""
        index = {u: j for j, u in enumerate(unknowns)}
        rows = []
        for eq in equations:
            rows.append(sorted({index[s.name()] for s in ca.symvar(eq.residual) if s.name() in index}))
        return cls(equations, unknowns, rows)


def match(inc: Incidence, *, states: set[str], owner_of: dict[str, str]) -> list[int]:
    """Return ``assign[i]`` = unknown index matched to equation i.

    Raises
    ------
    HighIndexError
        Equations left over constrain only states (an algebraic relation between states).
    StructureError
        Otherwise structurally singular; ``over``/``under`` name components and equations/variables.
    """
    m, n = len(inc.equations), len(inc.unknowns)
    g = nx.Graph()
    g.add_nodes_from(range(m), bipartite=0)
    g.add_nodes_from(range(m, m + n), bipartite=1)
    for i, row in enumerate(inc.rows):
        g.add_edges_from((i, m + j) for j in row)
    matching = nx.bipartite.hopcroft_karp_matching(g, top_nodes=range(m))
    eq_to_var = {i: matching[i] - m for i in range(m) if i in matching}
    var_to_eq = {j: i for i, j in eq_to_var.items()}
    if len(eq_to_var) == m == n:
        return [eq_to_var[i] for i in range(m)]

    # Dulmage-Mendelsohn style: alternating paths from unmatched equations / unknowns
    cols: list[list[int]] = [[] for _ in range(n)]
    for i, row in enumerate(inc.rows):
        for j in row:
            cols[j].append(i)
    over_eqs = _reach([i for i in range(m) if i not in eq_to_var], inc.rows, var_to_eq)
    under_vars = _reach([j for j in range(n) if j not in var_to_eq], cols, eq_to_var)
    over: dict[str, list[str]] = {}
    for i in sorted(over_eqs):
        over.setdefault(inc.equations[i].owner, []).append(inc.equations[i].label)
    under: dict[str, list[str]] = {}
    for j in sorted(under_vars):
        name = inc.unknowns[j]
        under.setdefault(owner_of.get(name, "?"), []).append(name)

    # an equation left without any unknown relates states (and knowns) only: index > 1
    const = [i for i in sorted(over_eqs) if not inc.rows[i]
             and any(s.name() in states for s in ca.symvar(inc.equations[i].residual))]
    if const:
        raise _high_index([inc.equations[i] for i in const], states, over, under)
    parts = []
    if over:
        parts.append("over-determined (too many equations): " +
                     "; ".join(f"{k}: {', '.join(v)}" for k, v in over.items()))
    if under:
        parts.append("under-determined (variables without an equation): " +
                     "; ".join(f"{k}: {', '.join(v)}" for k, v in under.items()))
    raise StructureError(f"structurally singular ({m} equations, {n} unknowns): " + " | ".join(parts),
                         over=over, under=under)


#: per mechanical domain: (the moving body, a compliance, a force-like source) for the advice
_MECHANICAL = {"translational": ("a position source driving a mass", "a Spring/Damper",
                                 "a force (ConstantForce, Force)"),
               "rotational": ("a speed or angle source (ConstantSpeed) driving an inertia",
                              "a RotationalSpring/RotationalDamper", "a torque (ConstantTorque, Torque)")}


def _high_index(eqs: list[FlatEquation], states: set[str], over: dict, under: dict) -> HighIndexError:
    """The error for equations that relate states only, with advice for the states' domain:
    capacitances joined rigidly (hydraulic) or a prescribed position (angle) driving a mass (inertia)
    in translational (rotational) mechanics."""
    comps = sorted({e.owner for e in eqs} - {"connect"})
    sts = sorted({s.name() for e in eqs for s in ca.symvar(e.residual) if s.name() in states})
    fixers = sorted({f for e in eqs for f in getattr(e, "fixed_by", ())})
    domains = {d for e in eqs for d in getattr(e, "domain", "").split("+") if d}
    who = ", ".join(comps) or "the connections"
    mech = [d for d in _MECHANICAL if d in domains]
    if domains and domains <= set(_MECHANICAL):
        cause = (f"{', '.join(fixers)} prescribe{'s' if len(fixers) == 1 else ''} the motion of {who}" if fixers
                 else f"the equations of {who} fix the motion")
        advice = "; ".join(f"{_MECHANICAL[d][0]} needs a compliance: put {_MECHANICAL[d][1]} between them, or "
                           f"prescribe {_MECHANICAL[d][2]} instead of a {'position' if d == 'translational' else 'speed'}"
                           for d in mech)
        return HighIndexError(
            f"high index: {cause}, which constrains the states {', '.join(sts)} algebraically (index > 1): {advice}",
            over=over, under=under)
    advice = ("put a resistance (Orifice, LaminarResistance) between them, or merge them into one Volume")
    for d in mech:
        body = "mass" if d == "translational" else "inertia"
        what = "position" if d == "translational" else "speed"
        advice += (f"; where a prescribed {what} drives a{'n' if body == 'inertia' else ''} {body}, put "
                   f"{_MECHANICAL[d][1]} between them or prescribe {_MECHANICAL[d][2].split(' (')[0]}")
    by = f" (with the values prescribed by {', '.join(fixers)})" if fixers else ""
    return HighIndexError(
        f"high index: the equations of {who} constrain the states {', '.join(sts)} algebraically{by} (index > 1, "
        f"e.g. capacitances joined by a rigid relation); {advice}", over=over, under=under)


def _reach(start: list[int], adj: list[list[int]], back: dict[int, int]) -> set[int]:
    """Nodes of one side reachable by alternating paths (adjacency then matched edge back)."""
    seen = set(start)
    queue = deque(start)
    while queue:
        a = queue.popleft()
        for b in adj[a]:
            nxt = back.get(b)
            if nxt is not None and nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return seen
