"""Symbolic helpers of the input-affine analysis: structural zero tests, total derivatives through
torn algebraic loops (implicit function theorem) and wrapping expressions of ``(x, z, p)`` into
CasADi Functions of ``(x, p)``.
"""
from __future__ import annotations

from typing import Sequence

import casadi as ca
import numpy as np

__all__ = ["structurally_zero", "ImplicitVariables"]


def structurally_zero(expr: ca.SX) -> bool:
    """True when every entry of ``expr`` is the constant 0 in CasADi's graph (a proof, not a test
    at points: ``False`` means only that CasADi cannot show it is zero)."""
    expr = ca.SX(expr)
    return all(expr.nz[k].is_zero() for k in range(expr.nnz()))


class ImplicitVariables:
    """The states ``x``, tear variables ``z`` and parameters ``p`` of an analysis, with ``z = z(x, p)``
    defined implicitly by the torn residuals ``g(x, z, p) = 0``.

    Every expression is kept in ``(x, z, p)``; derivatives with respect to ``x`` are total
    derivatives through ``z`` by the implicit function theorem:

        d phi/dx = phi_x + phi_z dz/dx,   dz/dx = -(g_z)^-1 g_x.

    Parameters
    ----------
    x, z, p : casadi.SX
        Column symbols; ``z`` may be empty (no torn loops), then the derivatives are ordinary.
    residual : casadi.SX
        ``g(x, z, p)``, same size as ``z``.
    z_guess : array_like
        First guess of ``z`` for the Newton rootfinder that evaluates the Functions of ``(x, p)``.
    """

    def __init__(self, x: ca.SX, z: ca.SX, p: ca.SX, residual: ca.SX, z_guess: Sequence[float]) -> None:
        self.x, self.z, self.p = x, z, p
        self.nz = int(z.numel())
        self.residual = residual
        self.z_guess = np.asarray(z_guess, dtype=float).ravel()
        if self.nz:
            gz = ca.jacobian(residual, z)
            gx = ca.jacobian(residual, x)
            self.dz_dx = -ca.solve(gz, gx)
            res_fun = ca.Function("torn_loops", [z, ca.vertcat(x, p)], [residual])
            self._rootfinder = ca.rootfinder("torn_loops_rf", "newton", res_fun,
                                             {"abstol": 1e-12, "max_iter": 50, "error_on_fail": True})
        else:
            self.dz_dx = ca.SX(0, int(x.numel()))
            self._rootfinder = None

    def jacobian(self, phi: ca.SX) -> ca.SX:
        """Total Jacobian ``d phi/dx`` of an expression of ``(x, z, p)`` (z eliminated implicitly)."""
        jac = ca.jacobian(phi, self.x)
        if self.nz:
            jac = jac + ca.mtimes(ca.jacobian(phi, self.z), self.dz_dx)
        return jac

    def function(self, name: str, exprs: Sequence[ca.SX], names_out: Sequence[str] | None = None) -> ca.Function:
        """A Function ``(x, p) -> exprs``; with torn loops, ``z`` comes from a Newton rootfinder."""
        names_out = list(names_out) if names_out is not None else [f"o{i}" for i in range(len(exprs))]
        if not self.nz:
            return ca.Function(name, [self.x, self.p], list(exprs), ["x", "p"], names_out)
        inner = ca.Function(name + "_xz", [self.x, self.z, self.p], list(exprs))
        xm = ca.MX.sym("x", self.x.numel())
        pm = ca.MX.sym("p", self.p.numel())
        zm = self._rootfinder(ca.DM(self.z_guess), ca.vertcat(xm, pm))
        return ca.Function(name, [xm, pm], inner.call([xm, zm, pm]), ["x", "p"], names_out)
