"""Property-based reliability: random valid circuits compile and simulate, or fail with a hydronet error.

Hypothesis draws a random network from the library: ``n`` nodes joined as a random tree (and
sometimes one extra branch, which closes a loop), each branch an ``Orifice``, a
``LaminarResistance`` or a ``Throttle``; each node may hold a ``Volume``; node 0 is fed by a
``FlowSource`` or a ``PressureSource``; one or two nodes drain through a branch into a ``Tank``.
Every parameter is inside its physical range. For each draw:

- ``compile`` + ``simulate`` either succeed or raise a :class:`~hydronet.errors.HydronetError`;
- a run finishes within a bounded amount of work (the solver's step budget ends it otherwise);
- volume is conserved at every connection node: the port flows ``q`` there sum to zero, relative
  to the largest flow in the circuit (exactly where the node is solved explicitly, to the
  tolerance where an algebraic loop is torn and solved by Newton);
- the same system simulated twice, and the circuit compiled again, give bit-identical results.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hydronet as hn
from hydronet.components import (FlowSource, LaminarResistance, Orifice, PressureSource, Tank, Throttle,
                                 Volume)
from hydronet.errors import HydronetError

#: work bound of one simulation: the solver's own step budget ends a run that would take longer
#: (a SolverError, i.e. a refusal with a hydronet error), so no run can hang; deterministic, unlike
#: a wall-clock assertion
MAX_STEPS = 200_000
T_END = 5e-3
RTOL = 1e-6


@dataclass
class Drawn:
    """A drawn circuit and, per connection node, the ports that meet there."""

    circuit: hn.Circuit
    nodes: list[list[str]] = field(default_factory=list)   # port paths ("o1.a") per node


def _log_uniform(lo: float, hi: float):
    return st.floats(np.log10(lo), np.log10(hi)).map(lambda e: float(10.0 ** e))


@st.composite
def branches(draw):
    kind = draw(st.sampled_from(["orifice", "laminar", "throttle"]))
    if kind == "orifice":
        return Orifice(A=draw(_log_uniform(1e-7, 1e-5)))
    if kind == "laminar":
        return LaminarResistance(G=draw(_log_uniform(1e-13, 1e-10)))
    return Throttle(D=draw(_log_uniform(5e-4, 2e-3)), l=draw(_log_uniform(5e-3, 5e-2)))


@st.composite
def circuits(draw) -> Drawn:
    n = draw(st.integers(1, 4))
    c = hn.Circuit("drawn")
    node_ports: list[list] = [[] for _ in range(n)]
    # the feed at node 0
    if draw(st.booleans()):
        feed = c.add("feed", FlowSource(q=draw(_log_uniform(1e-6, 1e-4))))
    else:
        feed = c.add("feed", PressureSource(p=draw(st.floats(2e5, 50e5))))
    node_ports[0].append(feed.port)
    # volumes
    for i in range(n):
        if draw(st.booleans()):
            v = c.add(f"v{i}", Volume(V=draw(_log_uniform(1e-6, 1e-3)), p0=draw(st.floats(1e5, 50e5))))
            node_ports[i].append(v.port)
    # a random tree over the nodes, and sometimes one extra branch (a loop)
    edges = [(draw(st.integers(0, i - 1)), i) for i in range(1, n)]
    if n >= 3 and draw(st.booleans()):
        a, b = draw(st.sampled_from([(a, b) for a in range(n) for b in range(a + 1, n) if (a, b) not in edges]))
        edges.append((a, b))
    for k, (a, b) in enumerate(edges):
        br = c.add(f"b{k}", draw(branches()))
        node_ports[a].append(br.a)
        node_ports[b].append(br.b)
    # one or two drains into tanks
    drains = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=2, unique=True))
    for k, i in enumerate(drains):
        br = c.add(f"d{k}", draw(branches()))
        tank = c.add(f"tank{k}", Tank(p=draw(st.floats(1e5, 3e5))))
        node_ports[i].append(br.a)
        c.connect(br.b, tank.port)
        node_ports.append([br.b, tank.port])
    out = Drawn(c)
    for ports in node_ports:
        if len(ports) >= 2:
            c.connect(*ports)
        out.nodes.append([f"{p.owner._name}.{p.name}" for p in ports])
    return out


def _conserved(res: hn.Result, nodes: list[list[str]]) -> None:
    flows = [res[f"{p}.q"] for ports in nodes for p in ports]
    scale = max(float(np.max(np.abs(q))) for q in flows) if flows else 0.0
    for ports in nodes:
        total = np.sum([res[f"{p}.q"] for p in ports], axis=0)
        # exact at nodes solved explicitly; torn loops are solved by Newton, to about rtol
        assert np.all(np.abs(total) <= RTOL * scale + 1e-18), (ports, float(np.max(np.abs(total))), scale)


def _run(system):
    return hn.simulate(system, T_END, n_points=6, rtol=RTOL, atol=1e-8, max_steps=MAX_STEPS)


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(circuits())
def test_random_circuits_simulate_conserve_volume_and_repeat(drawn: Drawn):
    try:
        system = hn.compile(drawn.circuit)
        first = _run(system)
    except HydronetError:
        return                                  # refused with a hydronet error (or the budget): acceptable
    assert np.all(np.isfinite(first.values))
    _conserved(first, drawn.nodes)
    # the same system again, and the circuit compiled afresh: bit-identical
    again = _run(system)
    assert np.array_equal(first.t, again.t) and np.array_equal(first.values, again.values)
    fresh = _run(hn.compile(drawn.circuit))
    assert fresh.paths == first.paths and np.array_equal(fresh.values, first.values)


@settings(max_examples=10, deadline=None, derandomize=True)
@given(circuits())
def test_random_circuits_refused_only_with_hydronet_errors_when_broken(drawn: Drawn):
    """Removing the tanks leaves no pressure reference for a flow-fed network, or a closed one:
    whatever compile and simulate say, it is a hydronet error or a finite result."""
    c = drawn.circuit
    keep = hn.Circuit("broken")
    for name, comp in c.components.items():
        if not name.startswith("tank"):
            keep.add(name, comp)
    for ports in c.connections:
        inside = [p for p in ports if not p.owner._name.startswith("tank")]
        if len(inside) >= 2:
            keep.connect(*inside)
    try:
        res = hn.simulate(hn.compile(keep), T_END, n_points=3)
    except HydronetError:
        return
    assert np.all(np.isfinite(res.values))
