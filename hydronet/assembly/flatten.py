"""Stage 1 of compilation: bind every component, collect equations and variables with origins.

The result, ``FlatModel``, is pure data: symbols, equations (each tagged with the component that
wrote it), variable declarations, parameters with values, the external inputs, connection
equations generated from a networkx graph of ports (one connection set per connected component),
and the components' parameter constraints and breakpoints as expressions of the parameters.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import networkx as nx

from ..circuit import Circuit
from ..core.component import Component, Eq, Require
from ..core.context import BindingContext, activated
from ..core.declarations import Parameter, VariableInfo
from ..core.ports import Port
from ..errors import ConnectionError_, ModelError, ParameterError

__all__ = ["FlatModel", "FlatEquation", "FlatParameter", "FlatConstraint", "flatten"]


@dataclass
class FlatEquation:
    """One scalar equation ``residual == 0`` and where it comes from."""

    residual: ca.SX
    owner: str          # component path, or "connect" for connection equations
    label: str          # short human description
    #: physical domain(s) of the owner's ports, "+"-joined ("hydraulic", "translational",
    #: "hydraulic+translational"); for a connection equation its port kind; "" when unknown
    domain: str = ""
    #: components whose prescribed values (a source, a fixed point) were substituted into this
    #: equation by alias elimination (set by :func:`hydronet.structure.eliminate_aliases`)
    fixed_by: tuple[str, ...] = ()

    def text(self) -> str:
        """``owner: label``, for error messages."""
        return f"{self.owner}: {self.label}"


@dataclass
class FlatParameter:
    """One parameter: path, symbol, value in use, declaration and owning component."""

    path: str
    symbol: ca.SX
    value: float
    declaration: Parameter
    owner: str


@dataclass
class FlatConstraint:
    """A component's parameter relation (``Require``) and where it comes from."""

    owner: str              # component path
    require: Require
    fluid: str | None       # path of the component's fluid, whose parameters the message may quote


@dataclass
class FlatModel:
    """Flattened circuit (output of :func:`flatten`)."""

    name: str
    components: dict[str, Component]
    equations: list[FlatEquation]
    variables: dict[str, VariableInfo]          # path -> info (internal and port variables)
    symbols: dict[str, ca.SX]                    # path -> symbol
    derivatives: dict[str, ca.SX]                # variable path -> der symbol
    parameters: dict[str, FlatParameter]
    inputs: list[str]                            # paths of external (undriven) signal inputs
    explicit_starts: set[str] = field(default_factory=set)
    closed_ports: list[str] = field(default_factory=list)   # unconnected physical ports
    fluid_of: dict[str, str] = field(default_factory=dict)  # component path -> path of its fluid
    constraints: list[FlatConstraint] = field(default_factory=list)
    breakpoints: list[tuple[str, Any]] = field(default_factory=list)   # (component path, time expression)


def flatten(circuit: Circuit) -> FlatModel:
    """Flatten ``circuit`` into a :class:`FlatModel`.

    The components are bound in a fresh :class:`~hydronet.core.context.BindingContext` that is
    active only while their ``equations()``, ``constraints()`` and ``breakpoints()`` run; nothing
    is written into a component or circuit, so one circuit may be compiled from several threads.

    Raises
    ------
    ModelError
        The circuit has no components; a component's equation count does not match its unknowns;
        an equation of one component reads another component's variable or parameter (not
        through its own ports); ``equations()`` fails (each names the component).
    ConnectionError_
        A port of a component outside the circuit is connected, or two signal outputs meet.
    """
    from ..components.fluid import Fluid

    ctx = BindingContext()
    comps: dict[str, Component] = {}
    fluids_used: dict[str, Component] = {}
    fluid_obj: dict[str, Component] = {}
    connections: list[tuple[str, tuple[Port, ...]]] = []
    fluid_of: dict[str, str] = {}

    def walk(c: Circuit, prefix: str, fluid: Any, fluid_path: str) -> None:
        if c.fluid is not None:
            fluid, fluid_path = c.fluid, f"{prefix}fluid"
        for name, comp in c.components.items():
            path = f"{prefix}{name}"
            if isinstance(comp, Circuit):
                walk(comp, path + ".", fluid, fluid_path)
                continue
            comps[path] = comp
            if comp.uses_fluid:
                if comp._own_fluid is not None:
                    fluids_used[f"{path}.fluid"] = comp._own_fluid
                    fluid_of[path] = f"{path}.fluid"
                    fluid_obj[path] = comp._own_fluid
                else:
                    fluids_used.setdefault(fluid_path, fluid)
                    fluid_of[path] = fluid_path
                    fluid_obj[path] = fluids_used[fluid_path]
        for ports in c.connections:
            connections.append((c.name, ports))

    top_fluid = circuit.fluid if circuit.fluid is not None else Fluid()
    walk(circuit, "", top_fluid, "fluid")
    if not comps:
        raise ModelError(f"circuit {circuit.name} has no components (nothing to simulate); add some with "
                         "circuit.add(name, component)")

    for path, comp in sorted(comps.items()):
        ctx.bind(comp, path, fluid=fluid_obj.get(path))
    for path, fl in sorted(fluids_used.items()):
        ctx.bind(fl, path)

    model = FlatModel(circuit.name, dict(sorted(comps.items())), [], {}, {}, {}, {}, [], fluid_of=fluid_of)
    with activated(ctx):
        _collect(model, fluids_used, ctx)
        _connect(model, connections)
        _collect_constraints(model, fluids_used, ctx)
    return model


def _collect(model: FlatModel, fluids: dict[str, Component], ctx: BindingContext) -> None:
    """Variables, parameters and component equations, with the per-component balance check."""
    owners = list(model.components.items()) + sorted(fluids.items())
    for path, comp in owners:
        b = ctx.binding_of(comp)
        for name, decl in comp._parameters.items():
            model.parameters[f"{path}.{name}"] = FlatParameter(f"{path}.{name}", b.symbols[name],
                                                               comp._param_values[name], decl, path)
        for name, decl in comp._variables.items():
            vp = f"{path}.{name}"
            model.variables[vp] = VariableInfo(vp, comp._start_values[name], decl.fixed, decl.nominal,
                                               decl.unit, decl.description, "internal", path)
            model.symbols[vp] = b.symbols[name]
            if name in comp._explicit_starts:
                model.explicit_starts.add(vp)
        for pname, port in comp._ports.items():
            for pv in port.declaration.variables():
                local = f"{pname}.{pv.name}" if pv.name else pname
                vp = f"{path}.{local}"
                start = comp._start_values.get(local, pv.start)
                role = {"across": "across", "through": "through", "input": "input", "output": "output"}[pv.role]
                model.variables[vp] = VariableInfo(vp, start, None, pv.nominal, comp._units.get(local, pv.unit),
                                                   port.declaration.description, role, path)
                model.symbols[vp] = b.ports[pname][pv.name]
                if local in comp._explicit_starts:
                    model.explicit_starts.add(vp)

    for path, comp in model.components.items():
        try:
            eqs = list(comp.equations())
        except (ModelError, ParameterError) as exc:
            if str(exc).startswith(path):
                raise
            raise type(exc)(f"{path} ({type(comp).__name__}): equations(): {exc}") from exc
        except Exception as exc:
            raise ModelError(f"{path} ({type(comp).__name__}): equations() failed: {exc}{_hint(exc)}") from exc
        _check_balance(path, comp, eqs)
        domain = _domain(comp)
        allowed = {path, model.fluid_of.get(path)} if comp.uses_fluid else {path}
        for i, eq in enumerate(eqs):
            if not isinstance(eq, Eq):
                raise ModelError(f"{path}: equations() must return Eq objects, item {i} is {eq!r}")
            label = eq.origin or f"equation {i + 1}"
            _check_own_symbols(path, comp, label, eq.residual, allowed, ctx)
            model.equations.append(FlatEquation(eq.residual, path, label, domain))
    der = ctx.derivatives()
    for vp in model.variables:
        if vp in der:
            model.derivatives[vp] = der[vp]


def _domain(comp: Component) -> str:
    """The physical port kinds of ``comp``, sorted and ``+``-joined ("" for signal-only blocks)."""
    return "+".join(sorted({p.kind.name for p in comp._ports.values() if not p.kind.signal}))


def _check_own_symbols(path: str, comp: Component, label: str, residual: ca.SX, allowed: set,
                       ctx: BindingContext) -> None:
    """Refuse an equation of ``path`` that reads another component's symbols (it must go through
    its own ports, so the connection stage sees the coupling) or a symbol of no component."""
    for sym in ca.symvar(residual):
        name = sym.name()
        owner = ctx.owner_of(name)
        if owner in allowed:
            continue
        if owner is None:
            if name == "time":
                continue
            raise ModelError(f"{path} ({type(comp).__name__}), {label}: uses the symbol '{name}', which is no "
                             "variable, parameter or port of the circuit; use hn.Variable/hn.Parameter "
                             "declarations (or hn.time)")
        raise ModelError(f"{path} ({type(comp).__name__}), {label}: reads '{name}' of component {owner}; a "
                         f"component's equations may use only its own variables, parameters and ports. Give "
                         f"{type(comp).__name__} a port (or a RealInput) and connect it to {owner}")


def _hint(exc: Exception) -> str:
    """The fix for the mistakes a new component author makes in ``equations()``."""
    text = str(exc)
    if "truth value" in text and "symbolic" in text:
        return ("; a Python `if`, `and`, `or`, `min`, `max` or `abs` cannot decide on a symbol: the equations are "
                "built once for all values. Write casadi.if_else(condition, a, b) (or casadi.fmax/fmin/fabs), or "
                "a smooth helper from hydronet.core (smooth_step, smooth_max, smooth_abs, positive_part)")
    return ""


def _collect_constraints(model: FlatModel, fluids: dict[str, Component], ctx: BindingContext) -> None:
    """Each component's (and each fluid's) ``constraints()`` and ``breakpoints()`` as expressions of
    the parameters."""
    for path, comp in [*model.components.items(), *sorted(fluids.items())]:
        try:
            reqs = list(comp.constraints())
            bps = list(comp.breakpoints())
        except (ModelError, ParameterError):
            raise
        except Exception as exc:
            raise ModelError(f"{path} ({type(comp).__name__}): constraints() or breakpoints() failed: {exc}") from exc
        for r in reqs:
            if not isinstance(r, Require):
                raise ModelError(f"{path}: constraints() must return Require objects, got {r!r}")
            if r.parameter not in comp._parameters:
                raise ModelError(f"{path}: a Require names '{r.parameter}', which is not a parameter of "
                                 f"{type(comp).__name__}")
            model.constraints.append(FlatConstraint(path, r, model.fluid_of.get(path)))
        for t in bps:
            model.breakpoints.append((path, t))


def _check_balance(path: str, comp: Component, eqs: list) -> None:
    """Modelica's local balance: equations = internal unknowns + physical ports + outputs."""
    n_internal = len(comp._variables)
    n_phys = sum(1 for p in comp._ports.values() if not p.kind.signal)
    n_out = sum(1 for p in comp._ports.values() if p.kind.signal and p.declaration.variables()[0].role == "output")
    need = n_internal + n_phys + n_out
    if len(eqs) != need:
        what = "too many" if len(eqs) > need else "too few"
        raise ModelError(f"{path} ({type(comp).__name__}) is unbalanced: {len(eqs)} equations for {need} "
                         f"unknowns ({n_internal} variables + {n_phys} physical ports + {n_out} outputs); "
                         f"{what} equations")


def _connect(model: FlatModel, connections: list[tuple[str, tuple[Port, ...]]]) -> None:
    """Connection sets from a networkx graph: equal across variables, zero flow sums."""
    known = {id(c) for c in model.components.values()}
    graph = nx.Graph()
    ports_by_path: dict[str, Port] = {}
    for comp_path, comp in model.components.items():
        for port in comp._ports.values():
            ports_by_path[port.path] = port
            graph.add_node(port.path)
    for cname, ports in connections:
        for p in ports:
            if id(p.owner) not in known:
                raise ConnectionError_(f"circuit {cname}: port {p.path} belongs to a component that was never "
                                       "added to the circuit; add it with circuit.add(name, component)")
        for p in ports[1:]:
            graph.add_edge(ports[0].path, p.path)
    for group in sorted((sorted(g) for g in nx.connected_components(graph)), key=lambda g: g[0]):
        ports = [ports_by_path[p] for p in group]
        kind = ports[0].kind
        if kind.signal:
            _connect_signals(model, ports)
            continue
        if len(ports) == 1:
            model.closed_ports.append(group[0])
        dom = kind.name
        across = [v.name for v in kind.variables if v.role == "across"]
        through = [v.name for v in kind.variables if v.role == "through"]
        for var in across:
            first = ports[0]._symbols[var]
            for other in ports[1:]:
                model.equations.append(FlatEquation(first - other._symbols[var], "connect",
                                                    f"{ports[0].path}.{var} = {other.path}.{var}", dom))
        for var in through:
            total = ca.SX(0)
            for p in ports:
                total = total + p._symbols[var]
            label = (f"sum of {var} at node {', '.join(group)} = 0" if len(ports) > 1
                     else f"{group[0]}.{var} = 0 (unconnected port, closed)")
            model.equations.append(FlatEquation(total, "connect", label, dom))


def _connect_signals(model: FlatModel, ports: list[Port]) -> None:
    outs = [p for p in ports if p.declaration.variables()[0].role == "output"]
    ins = [p for p in ports if p.declaration.variables()[0].role == "input"]
    if len(outs) > 1:
        raise ConnectionError_("signal outputs " + ", ".join(p.path for p in outs) +
                               " are connected together; a signal node takes exactly one output")
    if not outs:
        if not ins:
            return
        model.inputs.append(ins[0].path)   # undriven: an external input of the system
        source = ins[0]
        rest = ins[1:]
    else:
        source, rest = outs[0], ins
    for p in rest:
        model.equations.append(FlatEquation(p._symbols[""] - source._symbols[""], "connect",
                                            f"{p.path} = {source.path}"))
