"""``compile``: the pipeline circuit -> flat model -> aliases -> matching -> BLT -> System.

Each stage is a pure function in its own module (``assembly.flatten``, ``structure.aliases``,
``structure.matching``, ``structure.blt``); this module only wires them and builds the CasADi
functions of the resulting :class:`~hydronet.system.System`.
"""
from __future__ import annotations

import gc
import time as _time
from typing import Any

import casadi as ca
import numpy as np

from .core.symbolic_lock import SYMBOLIC_LOCK
from .assembly.flatten import FlatModel, flatten
from .circuit import Circuit
from .core.symbols import time as TIME
from .errors import InitializationError, ModelError, ParameterError
from .structure.aliases import eliminate_aliases
from .structure.blt import solve_blocks
from .structure.matching import Incidence, match
from .system import ConstraintSpec, StateStart, System

__all__ = ["compile"]


def compile(circuit: Circuit, *, name: str | None = None) -> System:  # noqa: A001 - public API name
    """Compile ``circuit`` into a :class:`System` of CasADi functions.

    Parameters
    ----------
    circuit : Circuit
        The circuit to compile; neither it nor its components are changed, so it may be compiled
        again (also from several threads at once).
    name : str, optional
        System name (default: the circuit's name).

    Raises
    ------
    ParameterError
        A parameter value outside its physical range (component and parameter named).
    ModelError, ``ConnectionError_``, StructureError, HighIndexError
        Unbalanced components, bad connections, structurally singular or high-index equations
        (all are ``ValueError`` subclasses).
    """
    if not isinstance(circuit, Circuit):
        raise ModelError(f"compile() takes a Circuit, got {type(circuit).__name__}")
    t0 = _time.perf_counter()
    # the symbolic graph is millions of small objects without reference cycles; the cyclic
    # collector rescanning it is a third of the compile time at 10^4 states
    with SYMBOLIC_LOCK:                 # CasADi's graph building is not thread-safe (see symbolic_lock)
        gc_was_enabled = gc.isenabled()
        gc.disable()
        try:
            flat = flatten(circuit)
            lowered = _lower_constraints(flat)
            _check_defaults(flat, lowered)
            system = _build(flat, name or circuit.name, lowered)
        finally:
            if gc_was_enabled:
                gc.enable()
    return system.with_compile_time(_time.perf_counter() - t0)


def _check_defaults(flat: FlatModel, lowered: tuple) -> None:
    """Range check of every parameter's value, then the components' constraints, before any
    structural work (a wrong value is reported as such, not as a structural consequence of it)."""
    for path, fp in flat.parameters.items():
        why = fp.declaration.violation(fp.value)
        if why:
            raise ParameterError(f"{path}: {why} ({fp.declaration.description or fp.declaration.unit})")
    f_check, f_show, specs, _ = lowered
    paths = sorted(flat.parameters)
    p0 = np.array([flat.parameters[k].value for k in paths])
    ok = np.asarray(f_check(p0), dtype=float).ravel()
    bad = np.flatnonzero(ok == 0.0)
    if bad.size:
        shown = np.asarray(f_show(p0), dtype=float).ravel()
        raise ParameterError(specs[int(bad[0])].text(dict(zip(paths, p0)), shown))


def parameter_vector_symbol(flat: FlatModel) -> ca.SX:
    """The parameter vector p of the compiled functions: every parameter symbol, sorted by path."""
    paths = sorted(flat.parameters)
    return ca.vcat([flat.parameters[k].symbol for k in paths]) if paths else ca.SX(0, 1)


def _lower_constraints(flat: FlatModel) -> tuple[ca.Function, ca.Function, list[ConstraintSpec], ca.Function]:
    """Constraints and breakpoints as functions of the parameter vector (data for the System)."""
    p = parameter_vector_symbol(flat)
    ok, shown, specs = [], [], []
    by_owner: dict[str, list[str]] = {}
    for path in flat.parameters:
        by_owner.setdefault(flat.parameters[path].owner, []).append(path)
    for fc in flat.constraints:
        names = {k[len(fc.owner) + 1:]: k for k in by_owner.get(fc.owner, [])}
        if fc.fluid:
            names.update({"fluid_" + k[len(fc.fluid) + 1:]: k for k in by_owner.get(fc.fluid, [])})
        show = {}
        for label, expr in fc.require.show.items():
            show[label] = len(shown)
            shown.append(ca.SX(expr))
        ok.append(ca.SX(fc.require.condition))
        specs.append(ConstraintSpec(fc.owner, fc.require.parameter, fc.require.message, names, show))
    times = [ca.SX(t) for _, t in flat.breakpoints]

    def function(fname: str, rows: list[ca.SX]) -> ca.Function:
        try:
            return ca.Function(fname, [p], [ca.vcat(rows) if rows else ca.SX(0, 1)], ["p"], [fname])
        except RuntimeError as exc:
            raise ModelError(f"{flat.name}: constraints() or breakpoints() use something other than parameters "
                             f"(states, inputs or time): {exc}") from exc
    return function("ok", ok), function("shown", shown), specs, function("breakpoints", times)


def _build(flat: FlatModel, name: str, lowered: tuple) -> System:
    al = eliminate_aliases(flat)
    der_to_var = {d.name(): v for v, d in flat.derivatives.items()}
    symbols = dict(flat.symbols)
    symbols.update({d.name(): d for d in flat.derivatives.values()})

    present = {s.name() for e in al.equations for s in ca.symvar(e.residual)}
    roots = sorted({r for r, _ in al.root.values()} - set(al.bound))
    states = sorted(r for r in roots if flat.derivatives[r].name() in present)
    state_set = set(states)
    algebraic = [r for r in roots if r not in state_set]
    unknowns = [flat.derivatives[s].name() for s in states] + algebraic
    owner_of = {u: flat.variables[der_to_var.get(u, u)].owner for u in unknowns}

    inc = Incidence.build(al.equations, unknowns)
    assign = match(inc, states=set(states), owner_of=owner_of)
    solved = solve_blocks(inc, assign, symbols)

    x = ca.vcat([symbols[s] for s in states]) if states else ca.SX(0, 1)
    z = ca.vcat([symbols[v] for v in solved.tears]) if solved.tears else ca.SX(0, 1)
    param_paths = sorted(flat.parameters)
    p = parameter_vector_symbol(flat)
    u = ca.vcat([symbols[k] for k in flat.inputs]) if flat.inputs else ca.SX(0, 1)

    xdot = ca.vcat([solved.solution[flat.derivatives[s].name()] for s in states]) if states else ca.SX(0, 1)
    g = ca.vcat(solved.residuals) if solved.residuals else ca.SX(0, 1)

    direct = state_set | set(solved.tears) | set(flat.inputs)     # sets: O(1) lookups at 10^4 states

    def value_of(root: str) -> ca.SX:
        if root in al.bound:
            return al.bound[root]
        if root in direct:
            return symbols[root]
        return solved.solution[root]

    output_paths = sorted(flat.variables)
    inputs = set(flat.inputs)
    y_list = []
    for path in output_paths:
        if path in inputs:
            y_list.append(symbols[path])
            continue
        r, sgn = al.root[path]
        y_list.append(sgn * value_of(r))
    y = ca.vcat(y_list) if y_list else ca.SX(0, 1)

    args = [TIME, x, z, p, u]
    names = ["t", "x", "z", "p", "u"]
    try:
        f_ode = ca.Function("ode", args, [xdot], names, ["xdot"])
        g_alg = ca.Function("alg", args, [g], names, ["res"])
        f_out = ca.Function("out", args, [y], names, ["y"])
    except RuntimeError as exc:  # free symbols: a bug in a component or in the pipeline
        raise ModelError(f"{name}: equations refer to symbols that are neither states, tear variables, "
                         f"parameters nor inputs: {exc}") from exc
    f_check, f_show, specs, f_breaks = lowered

    from .core.sampled import SampledBlock
    units = {k: v.unit for k, v in flat.variables.items()}
    units.update({k: fp.declaration.unit for k, fp in flat.parameters.items()})
    desc = {k: v.description for k, v in flat.variables.items()}
    desc.update({k: fp.declaration.description for k, fp in flat.parameters.items()})
    system = System(
        name=name, states=states, algebraics=list(solved.tears), parameters=param_paths,
        inputs=list(flat.inputs), outputs=output_paths, f_ode=f_ode, g_alg=g_alg, f_out=f_out,
        f_check=f_check, f_show=f_show, f_breaks=f_breaks, constraints=specs,
        state_starts=_state_starts(flat, al, states),
        z_start=[_start_of(flat, al, v) for v in solved.tears],
        x_nominal=[_nominal(flat, al, s) for s in states],
        z_nominal=[_nominal(flat, al, v) for v in solved.tears],
        p_default=[flat.parameters[k].value for k in param_paths],
        units=units, descriptions=desc,
        declarations={k: fp.declaration for k, fp in flat.parameters.items()},
        owners={k: fp.owner for k, fp in flat.parameters.items()},
        variables=dict(flat.variables), closed_ports=list(flat.closed_ports), fluid_of=dict(flat.fluid_of),
        sampled={k: c for k, c in flat.components.items() if isinstance(c, SampledBlock)},
        n_equations=len(flat.equations),
        report=structure_report(name, flat, al, solved, states, param_paths),
    )
    # Model Exchange FMUs (hydronet.fmu.FMUComponent) entered the SX equations as hidden inputs;
    # they become algebraic unknowns computed by a CasADi callback (MX functions)
    external = {k: c for k, c in flat.components.items() if getattr(c, "embeds_external_function", False)}
    if external:
        from .fmu.embed import embed_external
        system = embed_external(system, external)
    return system


def structure_report(name: str, flat: FlatModel, al: Any, bl: Any, states: list[str], params: list[str]) -> str:
    """Deterministic text of the structural analysis: sizes, states, aliases, index reduction, blocks."""
    lines = [f"system {name}",
             f"  equations: {len(flat.equations)} flattened, {len(al.removed)} removed as aliases/knowns, "
             f"{len(al.equations)} left",
             f"  states ({len(states)}): " + ", ".join(states),
             f"  tear variables ({len(bl.tears)}): " + (", ".join(bl.tears) or "none"),
             f"  parameters: {len(params)}; inputs: " + (", ".join(flat.inputs) or "none")]
    sizes = [len(b) for b in bl.blocks]
    kinds = {k: bl.block_kind.count(k) for k in ("explicit", "linear", "torn")}
    lines.append(f"  blocks: {len(sizes)} (largest {max(sizes) if sizes else 0}); explicit {kinds['explicit']}, "
                 f"linear {kinds['linear']}, algebraic loops torn {kinds['torn']}")
    for k, blk in enumerate(bl.blocks):
        if bl.block_kind[k] != "explicit":
            owners = sorted({al.equations[i].owner for i in blk})
            lines.append(f"    {bl.block_kind[k]} block of {len(blk)} equations: {', '.join(owners)}")
    if al.merged_states:
        lines.append("  merged states (derivatives of one variable in several components; two volumes joined directly "
                     "are reduced this way):")
        for grp in al.merged_states:
            lines.append("    " + " = ".join(grp))
    if al.known_states:
        lines.append("  states fixed by a source (no dynamics left):")
        for s, by in al.known_states:
            lines.append(f"    {s} by {by}")
    if flat.closed_ports:
        lines.append("  unconnected ports (closed, zero flow/force): " + ", ".join(flat.closed_ports))
    lines.append("  index: 1 (after alias elimination" + (" and state merging)" if al.merged_states else ")"))
    return "\n".join(lines)


def _group(al, root: str) -> list[str]:
    return al.members(root)


def _nominal(flat: FlatModel, al, root: str) -> float:
    name = root[4:-1] if root.startswith("der(") else root
    return max(flat.variables[m].nominal for m in _group(al, al.root[name][0]))


def _start_of(flat: FlatModel, al, name: str) -> float:
    if name.startswith("der("):
        return 0.0
    return flat.variables[name].start


def _state_starts(flat: FlatModel, al, states: list[str]) -> list[StateStart]:
    """Start of each state from its alias group: an explicitly set member wins; two different
    explicit values are an over-fixed initialization."""
    out = []
    for s in states:
        members = sorted(_group(al, s))
        explicit = [(m, flat.variables[m].start * al.root[m][1]) for m in members if m in flat.explicit_starts]
        values = {v for _, v in explicit}
        if len(values) > 1:
            raise InitializationError(
                "initialization over-fixed: " + ", ".join(f"{m} start={v:g}" for m, v in explicit) +
                f" are one state ({s}) but were given different start values; set only one")
        fixed = [flat.variables[m].fixed for m in members if flat.variables[m].fixed is not None]
        value = explicit[0][1] if explicit else flat.variables[s].start
        out.append(StateStart(s, value, fixed[0] if fixed else None, members,
                              {m: al.root[m][1] for m in members}))
    return out
