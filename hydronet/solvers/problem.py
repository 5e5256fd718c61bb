"""Scaled numerical problem of a System: states divided by their nominal values.

Solvers integrate ``xs = x / x_nominal`` so that one absolute tolerance suits pressures (1e7 Pa)
and positions (1e-3 m) alike. Everything here is a CasADi function plus a fast caller.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..system import System

__all__ = ["ScaledProblem", "FastCall"]


class FastCall:
    """Call a CasADi function through ``Function.buffer()`` (about 1 us instead of 27 us per call).

    Inputs are float arrays; ``set(i, array)`` copies into the bound input buffer, ``__call__``
    evaluates and returns the output arrays (reused between calls: copy if you keep them).
    """

    def __init__(self, f: ca.Function, dense_outputs: bool = True) -> None:
        self.f = f
        self._buf, self._trigger = f.buffer()
        self._in = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self._out = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        for i, a in enumerate(self._in):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self._out):
            self._buf.set_res(i, memoryview(a))

    def set(self, i: int, value) -> None:
        """Copy ``value`` into input ``i`` (kept for later calls)."""
        self._in[i][:] = value

    def __call__(self, *args) -> list[np.ndarray]:
        for i, a in enumerate(args):
            if a is not None:
                self._in[i][:] = a
        self._trigger()
        return self._out


@dataclass
class ScaledProblem:
    """CasADi functions of the scaled problem for one System."""

    system: System

    def __post_init__(self) -> None:
        s = self.system
        self.xn = np.where(s.x_nominal > 0, s.x_nominal, 1.0)
        self.zn = np.where(s.z_nominal > 0, s.z_nominal, 1.0)
        t = ca.SX.sym("t")
        xs, zs = ca.SX.sym("xs", s.nx), ca.SX.sym("zs", s.nz)
        p, u = ca.SX.sym("p", len(s.parameters)), ca.SX.sym("u", len(s.inputs))
        x, z = xs * ca.DM(self.xn), zs * ca.DM(self.zn)
        self.sym = (t, xs, zs, p, u)
        self.ode_s = s.f_ode(t, x, z, p, u) / ca.DM(self.xn)
        self.alg_s = s.g_alg(t, x, z, p, u)
        self.out = s.f_out(t, x, z, p, u)

    # -- functions of (t, xs, zs, p, u) --------------------------------------------------------
    def dae_functions(self) -> tuple[ca.Function, ca.Function]:
        """Scaled ``ode_s(t, xs, zs, p, u)`` and ``alg_s(...)``."""
        t, xs, zs, p, u = self.sym
        return (ca.Function("ode_s", [t, xs, zs, p, u], [self.ode_s]),
                ca.Function("alg_s", [t, xs, zs, p, u], [self.alg_s]))

    def output_function(self) -> ca.Function:
        """Outputs ``y(t, xs, zs, p, u)`` (physical units) of the scaled problem."""
        t, xs, zs, p, u = self.sym
        return ca.Function("out_s", [t, xs, zs, p, u], [self.out])

    # -- explicit (z eliminated) functions of (t, xs, p, u) ----------------------------------------
    def explicit_scaled(self) -> tuple[ca.Function, ca.Function, ca.Function]:
        """``rhs(t, xs, p, u)``, its Jacobian in xs, and outputs ``y(t, xs, p, u)``."""
        s = self.system
        if s.nz == 0:
            t, xs, zs, p, u = self.sym
            rhs = ca.Function("rhs", [t, xs, p, u], [self.ode_s])
            jac = ca.Function("jac_rhs", [t, xs, p, u], [ca.jacobian(self.ode_s, xs)])
            y = ca.Function("y", [t, xs, p, u], [self.out])
            return rhs, jac, y
        f = s.explicit()
        t, xs = ca.MX.sym("t"), ca.MX.sym("xs", s.nx)
        p, u = ca.MX.sym("p", len(s.parameters)), ca.MX.sym("u", len(s.inputs))
        xdot, y = f(t, xs * ca.DM(self.xn), p, u)
        rhs_e = xdot / ca.DM(self.xn)
        rhs = ca.Function("rhs", [t, xs, p, u], [rhs_e])
        jac = ca.Function("jac_rhs", [t, xs, p, u], [ca.jacobian(rhs_e, xs)])
        yf = ca.Function("y", [t, xs, p, u], [y])
        return rhs, jac, yf

    def solve_z(self, t: float, xs: np.ndarray, p: np.ndarray, u: np.ndarray, z0: np.ndarray) -> np.ndarray:
        """Consistent scaled tear variables at (t, xs) by Newton from ``z0`` (scaled)."""
        s = self.system
        if s.nz == 0:
            return np.zeros(0)
        solver = s.cache.get("tear_rootfinder", self._tear_rootfinder, per_thread=True)
        return np.array(solver(z0, np.concatenate([[t], xs, p, u]))).ravel()

    def _tear_rootfinder(self) -> ca.Function:
        tt, xx, zz, pp, uu = self.sym
        g = ca.Function("g", [zz, ca.vertcat(tt, xx, pp, uu)], [self.alg_s])
        return ca.rootfinder("z0", "newton", g, {"abstol": 1e-12, "max_iter": 100, "error_on_fail": False})
