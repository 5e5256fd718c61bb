"""``compile``: the pipeline circuit -> flat model -> aliases -> matching -> BLT -> System.

Each stage is a pure function in its own module (``assembly.flatten``, ``structure.aliases``,
``structure.matching``, ``structure.blt``); this module only wires them and builds the CasADi
functions of the resulting :class:`~hydronet.system.System`.
"""
from __future__ import annotations

import time as _time

import casadi as ca

from .assembly.flatten import FlatModel, flatten, unbind
from .circuit import Circuit
from .core.symbols import time as TIME
from .errors import InitializationError, ModelError, ParameterError
from .structure.aliases import eliminate_aliases
from .structure.blt import solve_blocks
from .structure.matching import Incidence, match
from .system import StateStart, System

__all__ = ["compile"]


def compile(circuit: Circuit, *, name: str | None = None) -> System:  # noqa: A001 - public API name
    """Compile ``circuit`` into a :class:`System` of CasADi functions.

    Parameters
    ----------
    circuit : Circuit
        The circuit to compile; its components are unchanged and may be compiled again.
    name : str, optional
        System name (default: the circuit's name).

    Raises
    ------
    ParameterError
        A parameter value outside its physical range (component and parameter named).
    ModelError, StructureError, HighIndexError
        Unbalanced components, structurally singular or high-index equations.
    """
    if not isinstance(circuit, Circuit):
        raise ModelError(f"compile() takes a Circuit, got {type(circuit).__name__}")
    t0 = _time.perf_counter()
    flat = flatten(circuit)
    try:
        _check_parameters(flat)
        system = _build(flat, name or circuit.name, circuit)
    finally:
        unbind(flat)
    system.compile_time = _time.perf_counter() - t0
    return system


def _check_parameters(flat: FlatModel, overrides: dict[str, float] | None = None) -> None:
    """Range check of every parameter, then each component's own consistency check."""
    values = {k: fp.value for k, fp in flat.parameters.items()}
    if overrides:
        values.update(overrides)
    for path, fp in flat.parameters.items():
        why = fp.declaration.violation(values[path])
        if why:
            raise ParameterError(f"{path}: {why} ({fp.declaration.description or fp.declaration.unit})")
    check_components(flat.components, values, flat.fluid_of)


def check_components(components: dict, values: dict[str, float], fluid_of: dict[str, str]) -> None:
    """Call ``Component.check`` with each component's local parameter values, plus its fluid's as
    ``fluid.<name>``."""
    for path, comp in components.items():
        local = {n: values[f"{path}.{n}"] for n in comp._parameters}
        fp = fluid_of.get(path)
        if fp is not None:
            prefix = fp + "."
            local.update({"fluid." + k[len(prefix):]: v for k, v in values.items() if k.startswith(prefix)})
        comp._path = path
        comp.check(local)


def _build(flat: FlatModel, name: str, circuit: Circuit) -> System:
    al = eliminate_aliases(flat)
    der_to_var = {d.name(): v for v, d in flat.derivatives.items()}
    symbols = dict(flat.symbols)
    symbols.update({d.name(): d for d in flat.derivatives.values()})

    present = {s.name() for e in al.equations for s in ca.symvar(e.residual)}
    roots = sorted({r for r, _ in al.root.values()} - set(al.bound))
    states = sorted(r for r in roots if flat.derivatives[r].name() in present)
    algebraic = [r for r in roots if r not in states]
    unknowns = [flat.derivatives[s].name() for s in states] + algebraic
    owner_of = {u: flat.variables[der_to_var.get(u, u)].owner for u in unknowns}

    inc = Incidence.build(al.equations, unknowns)
    assign = match(inc, states=set(states), owner_of=owner_of)
    solved = solve_blocks(inc, assign, symbols)

    x = ca.vcat([symbols[s] for s in states]) if states else ca.SX(0, 1)
    z = ca.vcat([symbols[v] for v in solved.tears]) if solved.tears else ca.SX(0, 1)
    param_paths = sorted(flat.parameters)
    p = ca.vcat([flat.parameters[k].symbol for k in param_paths]) if param_paths else ca.SX(0, 1)
    u = ca.vcat([symbols[k] for k in flat.inputs]) if flat.inputs else ca.SX(0, 1)

    xdot = ca.vcat([solved.solution[flat.derivatives[s].name()] for s in states]) if states else ca.SX(0, 1)
    g = ca.vcat(solved.residuals) if solved.residuals else ca.SX(0, 1)

    def value_of(root: str) -> ca.SX:
        if root in al.bound:
            return al.bound[root]
        if root in states or root in solved.tears or root in flat.inputs:
            return symbols[root]
        return solved.solution[root]

    output_paths = sorted(flat.variables)
    y_list = []
    for path in output_paths:
        if path in flat.inputs:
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

    starts = _state_starts(flat, al, states)
    return System(
        name=name, circuit=circuit, states=states, algebraics=list(solved.tears), parameters=param_paths,
        inputs=list(flat.inputs), outputs=output_paths, f_ode=f_ode, g_alg=g_alg, f_out=f_out,
        state_starts=starts,
        z_start=[_start_of(flat, al, v) for v in solved.tears],
        x_nominal=[_nominal(flat, al, s) for s in states],
        z_nominal=[_nominal(flat, al, v) for v in solved.tears],
        p_default=[flat.parameters[k].value for k in param_paths],
        flat_info=_flat_info(flat), alias=al, blocks=solved, n_equations=len(flat.equations),
    )


def _group(al, root: str) -> list[str]:
    return [v for v, (r, _) in al.root.items() if r == root]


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


def _flat_info(flat: FlatModel) -> dict:
    """What the System keeps of the flat model (units, descriptions, owners, components)."""
    units = {k: v.unit for k, v in flat.variables.items()}
    units.update({k: fp.declaration.unit for k, fp in flat.parameters.items()})
    desc = {k: v.description for k, v in flat.variables.items()}
    desc.update({k: fp.declaration.description for k, fp in flat.parameters.items()})
    return {
        "units": units, "descriptions": desc,
        "owners": {k: fp.owner for k, fp in flat.parameters.items()},
        "components": dict(flat.components),
        "declarations": {k: fp.declaration for k, fp in flat.parameters.items()},
        "closed_ports": list(flat.closed_ports),
        "fluid_of": dict(flat.fluid_of),
        "variables": dict(flat.variables),
    }
