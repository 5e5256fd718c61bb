"""Symbols shared by every equation: simulation time and the derivative operator ``der``.

Variables get a paired derivative symbol when a component is bound into a circuit (in the
thread's :class:`~hydronet.core.context.BindingContext`); ``der`` looks it up there. ``der`` of an expression applies the chain rule over the variables it contains,
so ``der(V0 + A*x)`` is ``A*der(x)`` (parameters are constant in time, ``der(time) = 1``).
"""
from __future__ import annotations

from typing import Any

import casadi as ca

__all__ = ["time", "der"]

#: Simulation time t [s]; use it in equations of time-dependent components.
time: ca.SX = ca.SX.sym("time")


def _context():
    from .context import current_context
    ctx = current_context()
    if ctx is None:
        from ..errors import ModelError
        raise ModelError("der() can only be used inside Component.equations(), while a circuit compiles "
                         "(hn.compile calls equations(); outside it, variables are plain numbers)")
    return ctx


def der(expr: Any) -> ca.SX:
    """Time derivative of a variable or of an expression of variables.

    Parameters
    ----------
    expr : casadi.SX or port
        A variable symbol (``self.p``), a signal port, or an expression of them.

    Returns
    -------
    casadi.SX
        The derivative symbol, or the chain-rule expression for a compound expression.
    """
    if hasattr(expr, "__SX__"):
        expr = expr.__SX__()
    expr = ca.SX(expr)
    reg = _context()
    if expr.is_symbolic() and expr.numel() == 1:
        d = reg.derivative_of(expr.name())
        if d is not None:
            return d
        if expr.name() == time.name():
            return ca.SX(1)
        return ca.SX(0)  # a parameter: constant in time
    total = ca.SX(0)
    for s in ca.symvar(expr):
        ds = der(s)
        if not (ds.is_constant() and float(ds) == 0.0):
            total = total + ca.jacobian(expr, s) * ds
    return total
