"""Switching functions of a model, read off its expression graph, as FMU event indicators.

Components write discontinuous laws with ``ca.if_else(condition, a, b)`` or comparisons; the
compiled ``f_ode`` / ``g_alg`` then hold comparison nodes (``OP_LT``, ``OP_LE``, ``OP_EQ``,
``OP_NE``) and ``sign`` nodes. For every such node ``lhs < rhs`` the difference ``rhs - lhs`` is a
switching function: the law changes where it crosses zero. A product or quotient is split into its
factors (``law*x1*x2 >= 0`` switches where ``x1`` or ``x2`` crosses zero; a step may cross both
axes, where the product would not change sign), and factors that depend on the parameters alone
are dropped (they never cross zero during a run). What remains, deduplicated, are the event
indicators ``e(t, x, z, p, u)`` of the FMU: importers of the Model Exchange FMU locate their zero
crossings, and the Co-Simulation integrator locates them when a step across one is rejected.
"""
from __future__ import annotations

import casadi as ca

__all__ = ["switching_functions", "model_indicators", "MAX_INDICATORS"]

#: at most this many indicators are exported (a larger model keeps the first ones, in graph order)
MAX_INDICATORS = 256

_COMPARISONS = (ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE)


def _replay(f: ca.Function, inputs: list[ca.SX]) -> list[ca.SX]:
    """Candidate switching functions of the SX function ``f`` evaluated at ``inputs``, in graph order.

    The algorithm of ``f`` is replayed instruction by instruction on the symbols ``inputs``, so each
    work value is an expression of them; comparisons contribute ``rhs - lhs``, ``sign(a)`` contributes
    ``a``.
    """
    work: dict[int, ca.SX] = {}
    found: list[ca.SX] = []
    flat = [ca.vec(ca.densify(v)) for v in inputs]
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        ins = f.instruction_input(k)
        outs = f.instruction_output(k)
        if op == ca.OP_OUTPUT:
            continue
        if op == ca.OP_INPUT:
            work[outs[0]] = flat[ins[0]][ins[1]]
            continue
        if op == ca.OP_CONST:
            work[outs[0]] = ca.SX(f.instruction_constant(k))
            continue
        args = [work[i] for i in ins]
        if len(args) == 1:
            value = ca.SX.unary(op, args[0])
        elif len(args) == 2:
            value = ca.SX.binary(op, args[0], args[1])
        else:   # no SX operation has more operands; keep the graph consistent all the same
            raise ValueError(f"unexpected CasADi operation {op} with {len(args)} operands")
        work[outs[0]] = value
        if op in _COMPARISONS:
            found.append(args[1] - args[0])
        elif op == ca.OP_SIGN:
            found.append(args[0])
    return found


def _factors(e: ca.SX) -> list[ca.SX]:
    """Factors of a product / quotient / negation (the expression itself when it is none of these)."""
    if e.is_op(ca.OP_MUL) or e.is_op(ca.OP_DIV):
        return _factors(e.dep(0)) + _factors(e.dep(1))
    if e.is_op(ca.OP_NEG):
        return _factors(e.dep(0))
    return [e]


def switching_functions(exprs: list[ca.SX], symbols: dict[str, ca.SX],
                        limit: int = MAX_INDICATORS) -> ca.SX:
    """Event indicators of the expressions ``exprs`` (column vector, possibly empty).

    Parameters
    ----------
    exprs : list of casadi.SX
        The model expressions (``xdot`` and ``g``), functions of ``symbols``.
    symbols : dict of str to casadi.SX
        ``t``, ``x``, ``z``, ``p``, ``u``.
    limit : int
        At most this many indicators.

    Returns
    -------
    casadi.SX
        ``n x 1``: each row crosses zero where a discontinuous law of the model switches.
    """
    names = ["t", "x", "z", "p", "u"]
    args = [symbols[n] for n in names]
    body = [ca.vec(ca.densify(e)) for e in exprs if e.numel()]
    if not body:
        return ca.SX(0, 1)
    f = ca.Function("hn_switching", args, [ca.vertcat(*body)])
    # functions of t and p alone are time events, announced from f_breaks; they are not indicators
    moving = ca.vertcat(symbols["x"], symbols["z"], symbols["u"])
    out: list[ca.SX] = []
    seen: set[str] = set()
    for cand in _replay(f, args):
        for factor in _factors(cand):
            if factor.is_constant() or not ca.depends_on(factor, moving):
                continue
            key = str(factor)
            if key in seen:
                continue
            seen.add(key)
            out.append(factor)
            if len(out) >= limit:
                return ca.vertcat(*out)
    return ca.vertcat(*out) if out else ca.SX(0, 1)


def model_indicators(model, symbols: dict[str, ca.SX] | None = None) -> ca.SX:
    """Event indicators of an :class:`~hydronet.fmu.model.ExportModel` (from its ``xdot`` and ``g``)."""
    from .structure import model_symbols
    s = symbols or model_symbols(model)
    return switching_functions([s["xdot"], s["g"]], s)
