"""Alias elimination: drop ``a = +-b`` and ``a = known`` equations with a signed union-find.

Connection equations make most of a hydraulic DAE trivial (equal pressures, opposite flows);
removing them before matching shrinks the problem several-fold. Merging two variables whose
derivatives both appear (two volumes joined directly) also merges their derivatives, which is
exactly the index reduction Pantelides' algorithm would perform for that case; it is reported.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

from ..assembly.flatten import FlatEquation, FlatModel
from ..core.symbols import time as TIME
from ..errors import StructureError

__all__ = ["AliasResult", "eliminate_aliases"]


@dataclass
class AliasResult:
    """Output of :func:`eliminate_aliases`."""

    equations: list[FlatEquation]                 # what is left, aliases substituted
    root: dict[str, tuple[str, float]]            # var path -> (root path, sign): var = sign*root
    bound: dict[str, ca.SX]                       # root path -> known expression (params, time, inputs)
    removed: list[FlatEquation]                   # alias and binding equations
    merged_states: list[list[str]] = field(default_factory=list)
    known_states: list[tuple[str, str]] = field(default_factory=list)  # (state path, who fixes it)
    state_candidates: set[str] = field(default_factory=set)

    def members(self, root: str) -> list[str]:
        """Every variable path that is an alias of ``root`` (root included), sorted.

        The inverse of ``root`` is built once (O(n)), so a call costs O(group size), not O(n).
        """
        index = self.__dict__.get("_members")
        if index is None or index[0] is not self.root or index[1] != len(self.root):
            groups: dict[str, list[str]] = {}
            for v in sorted(self.root):
                groups.setdefault(self.root[v][0], []).append(v)
            index = (self.root, len(self.root), groups)
            self.__dict__["_members"] = index
        return list(index[2].get(root, []))


def _names(expr: ca.SX) -> list[str]:
    return [s.name() for s in ca.symvar(expr)]


def _plain_alias(r: ca.SX) -> float | None:
    """``sign`` when ``r`` is literally ``a - b`` (sign +1: a = b) or ``a + b`` (-1: a = -b) of two
    distinct symbols, else None. Connection equations have this form; recognising it from the
    top node skips the five CasADi calls of the general affine test (the same result)."""
    if r.n_dep() != 2:
        return None
    if r.is_op(ca.OP_SUB):
        sign = 1.0
    elif r.is_op(ca.OP_ADD):
        sign = -1.0
    else:
        return None
    a, b = r.dep(0), r.dep(1)
    if not (a.is_symbolic() and b.is_symbolic()) or a.name() == b.name():
        return None
    return sign


def eliminate_aliases(flat: FlatModel) -> AliasResult:
    """Find and remove alias and binding equations of ``flat``.

    Raises
    ------
    StructureError
        Two equations fix the same group of aliased variables (e.g. two pressure sources on one
        node); the error names both components.
    """
    var_names = set(flat.symbols) - set(flat.inputs)
    der_to_var = {d.name(): v for v, d in flat.derivatives.items()}
    eq_names = [_names(e.residual) for e in flat.equations]
    state_cand = {der_to_var[n] for names in eq_names for n in names if n in der_to_var}

    parent: dict[str, tuple[str, float]] = {v: (v, 1.0) for v in var_names}
    bound: dict[str, tuple[ca.SX, FlatEquation]] = {}
    kept: list[FlatEquation] = []
    kept_names: list[list[str]] = []
    removed: list[FlatEquation] = []

    def find(v: str) -> tuple[str, float]:
        r, s = parent[v]
        if r == v:
            return v, 1.0
        rr, ss = find(r)
        parent[v] = (rr, s * ss)
        return rr, s * ss

    preferred = {f"{path}.{local}" for path, comp in flat.components.items() for local in comp.prefer_states}

    def rank(v: str) -> tuple:
        info = flat.variables[v]
        return (0 if v in state_cand else 1, 0 if v in preferred else 1, 0 if info.kind == "internal" else 1,
                v.count("."), v)

    def _merge(eq: FlatEquation, vs: list[str], sign: float) -> None:
        """Record ``vs[0] = sign * vs[1]`` in the union-find."""
        (ra, sa), (rb, sb) = find(vs[0]), find(vs[1])
        if ra == rb:
            if flat.variables[vs[0]].kind == "through":
                _no_reference(flat, eq, vs, [v for v in parent if find(v)[0] == ra])
            raise StructureError(
                f"over-determined: {eq.text()} repeats a relation already implied by other connections "
                f"between {vs[0]} and {vs[1]} (a closed loop of rigid connections); remove one connection",
                over={eq.owner: [eq.label]})
        # a = sa*ra, b = sb*rb, a = sign*b  ->  ra = sign*sb/sa * rb
        rel = sign * sb / sa
        keep, drop, s_drop = (ra, rb, 1.0 / rel) if rank(ra) <= rank(rb) else (rb, ra, rel)
        # drop = s_drop * keep
        if drop in bound and keep in bound:
            _two_fix(flat, eq, bound[keep][1], bound[drop][1], vs)
        parent[drop] = (keep, s_drop)
        if drop in bound:
            expr, src = bound.pop(drop)
            bound[keep] = (expr / s_drop, src)
        removed.append(eq)

    for eq, names in zip(flat.equations, eq_names):
        vs = [n for n in names if n in var_names]
        if any(n in der_to_var for n in names) or len(vs) not in (1, 2):
            kept.append(eq)
            kept_names.append(names)
            continue
        r = eq.residual
        sign = _plain_alias(r) if len(vs) == 2 and len(names) == 2 else None
        if sign is not None:
            _merge(eq, vs, sign)
            continue
        vsym = ca.vcat([flat.symbols[n] for n in vs])
        if not ca.is_linear(r, vsym):
            kept.append(eq)
            kept_names.append(names)
            continue
        coef = ca.jacobian(r, vsym)
        if not coef.is_constant():
            kept.append(eq)
            kept_names.append(names)
            continue
        c = [float(ca.DM(coef[0, i])) for i in range(len(vs))]
        offset = ca.simplify(ca.substitute(r, vsym, ca.DM.zeros(len(vs))))
        if len(vs) == 2:
            if not (offset.is_zero() and abs(abs(c[0]) - abs(c[1])) == 0.0 and c[0] != 0.0):
                kept.append(eq)
                kept_names.append(names)
                continue
            _merge(eq, vs, -c[1] / c[0])             # a = sign * b
        else:
            if c[0] == 0.0:
                kept.append(eq)
                kept_names.append(names)
                continue
            r0, s0 = find(vs[0])
            expr = -offset / c[0] / s0               # value of the root
            if r0 in bound:
                _two_fix(flat, eq, bound[r0][1], eq, vs)
            bound[r0] = (expr, eq)
            removed.append(eq)

    root = {v: find(v) for v in sorted(var_names)}
    result = AliasResult([], root, {k: v[0] for k, v in bound.items()}, removed, state_candidates=state_cand)

    # substitution of eliminated variables and their derivatives
    old, new = [], []
    groups: dict[str, list[str]] = {}
    for v, (r, s) in root.items():
        groups.setdefault(r, []).append(v)
    fixer: dict[str, str] = {}          # symbol of a state fixed by a source -> that source
    for r, members in sorted(groups.items()):
        states = [m for m in members if m in state_cand]
        if r in result.bound:
            expr = result.bound[r]
            if states:
                _refuse_input_driven_state(flat, states, expr, bound[r][1].owner)
                for m in members:
                    fixer[m] = fixer[flat.derivatives[m].name()] = bound[r][1].owner
            dexpr = ca.jacobian(expr, TIME) if ca.depends_on(expr, TIME) else ca.SX(0)
            for m in members:
                s = root[m][1]
                old += [flat.symbols[m], flat.derivatives[m]]
                new += [s * expr, s * dexpr]
            for m in states:
                result.known_states.append((m, bound[r][1].owner))
        else:
            for m in members:
                if m == r:
                    continue
                s = root[m][1]
                old += [flat.symbols[m], flat.derivatives[m]]
                new += [s * flat.symbols[r], s * flat.derivatives[r]]
            if len(states) > 1:
                result.merged_states.append(sorted(states))
    if old:
        res = ca.substitute([e.residual for e in kept], old, new)
    else:
        res = [e.residual for e in kept]
    result.equations = [FlatEquation(r_, e.owner, e.label, e.domain,
                                     tuple(sorted({fixer[n] for n in names if n in fixer})) if fixer else ())
                        for r_, e, names in zip(res, kept, kept_names)]
    return result


def _port_kind(flat: FlatModel, var: str) -> str:
    """Kind name of the port that variable ``var`` belongs to ("" for an internal variable)."""
    info = flat.variables.get(var)
    comp = flat.components.get(info.owner) if info is not None else None
    if comp is None:
        return ""
    port = comp._ports.get(var[len(info.owner) + 1:].split(".")[0])
    return port.kind.name if port is not None else ""


def _no_reference(flat: FlatModel, eq: FlatEquation, vs: list[str], members: list[str]) -> None:
    """A closed ring of rigid flow (force) relations: an island of two-ports that only see
    differences of pressure (position), so nothing fixes its level."""
    comps = sorted({flat.variables[m].owner for m in members})
    port_kind = _port_kind(flat, vs[0])
    if port_kind == "translational":
        what, fix = ("position reference", "nothing fixes where it is (no Fixed point, position source or "
                     "Mass on it). Connect a Fixed (or a Mass) to one of its flanges")
    elif port_kind == "rotational":
        what, fix = ("angle reference", "nothing fixes its angle (no FixedRotation, speed source or Inertia on "
                     "it). Connect a FixedRotation (or an Inertia) to one of its shaft flanges")
    else:
        what, fix = ("pressure reference", "nothing fixes its pressure level (no Tank, pressure source or "
                     "Volume on it). Connect a Tank (or a Volume) to one of its nodes")
    raise StructureError(
        f"no {what}: {', '.join(comps)} form a closed ring of two-ports ({' and '.join(vs)} are one flow "
        f"all around it; {eq.text()} closes the ring) and {fix}",
        over={eq.owner: [eq.label]}, under={c: [] for c in comps})


def _two_fix(flat: FlatModel, eq: FlatEquation, first: FlatEquation, second: FlatEquation,
             vs: list[str]) -> None:
    owners = sorted({first.owner, second.owner, eq.owner} - {"connect"})
    over = {o: [e.label for e in (first, second, eq) if e.owner == o] for o in owners}
    both = (f"{first.text()} and {second.text()} both fix the value of {' / '.join(vs)}" +
            (f" (components {', '.join(owners)})" if owners else ""))
    closed = [e for e in (first, second) if e.owner == "connect" and e.label.endswith("(unconnected port, closed)")]
    source = [e for e in (first, second) if all(e is not c for c in closed)]
    if len(closed) == 2:
        ports = [e.label.split(" = ", 1)[0].rsplit(".", 1)[0] for e in closed]
        comps = sorted({p.rsplit(".", 1)[0] for p in ports})
        by = " and ".join(comps)
        raise StructureError(
            f"over-determined: ports {ports[0]} and {ports[1]} are both unconnected (closed), and {by} tie"
            f"{'s' if len(comps) == 1 else ''} "
            f"their through-flows together ({both}): connect at least one of them (a pump or two-port needs "
            "something on both sides)", over=over)
    if closed and source:
        port = closed[0].label.split(" = ", 1)[0].rsplit(".", 1)[0]
        src = source[0].owner
        kind = type(flat.components[src]).__name__ if src in flat.components else "component"
        port_kind = _port_kind(flat, vs[0])
        if port_kind == "translational":
            quantity, state, fix = "force", "free: zero force", "a Mass, a Spring or a Fixed point"
        elif port_kind == "rotational":
            quantity, state, fix = ("torque", "free: zero torque",
                                    "an Inertia, a RotationalSpring or a FixedRotation")
        else:
            quantity, state, fix = "flow", "closed: zero flow", "a Volume, a Tank or a resistance leading to one"
        if port.startswith(src + "."):
            where = f"its port {port} is not connected ({state})"
        else:
            where = f"it feeds a dead end: port {port} is not connected ({state})"
        raise StructureError(
            f"over-determined: {src} ({kind}) sets a {quantity}, but {where}, so the {quantity} has nowhere to "
            f"go ({both}); this is one source at a closed node, not two sources. Connect {port} to {fix}, or "
            f"remove {src}", over=over)
    raise StructureError(
        f"over-determined: {both}; two sources cannot set the same node: remove one or put a "
        "resistance between them", over=over)


def _refuse_input_driven_state(flat: FlatModel, states: list[str], expr: ca.SX, owner: str) -> None:
    """A state fixed to an external input would need the input's time derivative (a volume's
    capacitive flow ``V/E*dp/dt``), which nothing provides: refuse instead of using zero."""
    used = [k for k in flat.inputs if ca.depends_on(expr, flat.symbols[k])]
    if used:
        raise StructureError(
            f"{', '.join(states)} is fixed by {owner}, which follows the external input(s) {', '.join(used)}; "
            "its time derivative is unknown, so the flow into the capacitance cannot be computed. Drive "
            f"{owner} from a signal block (Step, Ramp, Table, Sine) or put a resistance (Orifice, "
            "LaminarResistance) between it and the volume", over={owner: [f"fixes {', '.join(states)}"]})
