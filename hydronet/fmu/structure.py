"""Structural dependencies of the FMU unknowns, from the CasADi sparsity of the Jacobians.

With the tear variables ``z`` eliminated through ``g(t, x, z, p, u) = 0``, an unknown
``F = (xdot, y)`` depends on a known ``v`` (a state, input or parameter) when

    dF/dv = F_v - F_z (g_z)^-1 g_v

is structurally non-zero. The pattern of ``(g_z)^-1`` is taken dense inside each connected block of
``g_z`` (a conservative superset: a listed dependency may be numerically zero, a real one is never
missing).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .model import ExportModel

__all__ = ["Dependencies", "model_symbols", "dependencies"]


@dataclass
class Dependencies:
    """Boolean dependency matrices of the unknowns ``F = [xdot; y]`` (rows) on the knowns.

    Attributes
    ----------
    on_x, on_u, on_p : numpy.ndarray of bool
        Shapes ``(nx + ny, nx)``, ``(nx + ny, nu)`` and ``(nx + ny, np)``.
    """

    on_x: np.ndarray
    on_u: np.ndarray
    on_p: np.ndarray


def model_symbols(model: ExportModel) -> dict[str, ca.SX]:
    """SX symbols and the model expressions: ``t, x, z, p, u, xdot, g, y`` (y restricted to the export)."""
    from .model import _as_sx
    system = model.system
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", model.nx)
    z = ca.SX.sym("z", model.nz)
    p = ca.SX.sym("p", model.np_)
    u = ca.SX.sym("u", model.nu)
    args = {"t": t, "x": x, "z": z, "p": p, "u": u}
    exprs = {}
    for attr, key in (("f_ode", "xdot"), ("g_alg", "g"), ("f_out", "y")):
        f = _as_sx(system, attr)
        names = f.name_in()
        if sorted(names) == sorted(args):
            out = f.call({n: args[n] for n in names})
            exprs[key] = out[f.name_out()[0]]
        else:
            exprs[key] = f(t, x, z, p, u)
    y_all = exprs["y"]
    y = y_all[model.y_rows] if model.y_rows else ca.SX(0, 1)
    g = exprs["g"] if model.nz else ca.SX(0, 1)
    return {**args, "xdot": ca.SX(exprs["xdot"]), "g": ca.SX(g), "y": ca.SX(y)}


def _pattern(expr: ca.SX, var: ca.SX) -> np.ndarray:
    n, m = expr.numel(), var.numel()
    out = np.zeros((n, m), dtype=bool)
    if n == 0 or m == 0:
        return out
    sp = ca.jacobian(expr, var).sparsity()
    rows, cols = sp.get_triplet()
    out[np.asarray(rows, dtype=int), np.asarray(cols, dtype=int)] = True
    return out


def _block_closure(gz: np.ndarray) -> np.ndarray:
    """Conservative pattern of inv(gz): dense within connected blocks of the row/column graph."""
    n = gz.shape[0]
    if n == 0:
        return np.zeros((0, 0), dtype=bool)
    parent = list(range(2 * n))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    rows, cols = np.nonzero(gz)
    for r, c in zip(rows, cols):
        ra, rb = find(int(r)), find(n + int(c))
        if ra != rb:
            parent[ra] = rb
    # inv(gz)[j, i] (z_j from residual i) can be non-zero when column j and row i share a block
    comp_col = np.array([find(n + j) for j in range(n)])
    comp_row = np.array([find(i) for i in range(n)])
    return comp_col[:, None] == comp_row[None, :]


def dependencies(model: ExportModel, symbols: dict[str, ca.SX] | None = None) -> Dependencies:
    """Structural dependencies of ``[xdot; y]`` on x, u and p with z eliminated."""
    s = symbols or model_symbols(model)
    F = ca.vertcat(s["xdot"], s["y"])
    out = {}
    if model.nz:
        Fz = _pattern(F, s["z"])
        inv = _block_closure(_pattern(s["g"], s["z"]))
        through = (Fz.astype(int) @ inv.astype(int)) > 0     # F rows -> residual rows
    for key in ("x", "u", "p"):
        direct = _pattern(F, s[key])
        if model.nz:
            gv = _pattern(s["g"], s[key])
            direct = direct | ((through.astype(int) @ gv.astype(int)) > 0)
        out[key] = direct
    return Dependencies(on_x=out["x"], on_u=out["u"], on_p=out["p"])
