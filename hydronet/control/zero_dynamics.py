"""Normal form and linearized zero dynamics of an input-affine model (thesis chapter 7).

Normal form: ``xi`` stacks ``h_i, L_f h_i, ..., L_f^{r_i - 1} h_i`` for every output (Byrnes-Isidori
external coordinates); the internal coordinates ``eta`` are a complement made of states: the
``n - sum(r)`` states that a column-pivoted QR of the scaled Jacobian ``d xi/dx`` does *not* pick
(the states least involved in ``xi``), so ``x -> (xi, eta)`` is a local diffeomorphism at the point.
Their dynamics ``eta' = f_eta(x) + g_eta(x) u`` are kept with the input (the thesis' form whose
internal dynamics depend on ``u``, not the input-free Byrnes-Isidori form, which needs
``L_g eta = 0``).

Zero dynamics: with the outputs held, the linearizing input
``u*(x) = -A(x)^+ b(x)`` (``A`` the decoupling matrix, ``b_i = L_f^{r_i} h_i``) makes every
``xi`` constant; the closed-loop field ``F = f + g u*`` is tangent to the manifold
``xi = xi(at)``. At an equilibrium of ``F`` its Jacobian ``J`` leaves ``ker(d xi/dx)`` invariant
(``d xi/dx J = N d xi/dx`` with ``N`` the nilpotent Brunovsky shift), and the eigenvalues of the
zero dynamics are those of ``J`` restricted to that kernel: ``V^T J V`` with ``V`` an orthonormal
basis of the kernel (scaled coordinates ``x = D x_s``, ``D = max(|x|, x_nominal)``). The ``sum(r)``
zero eigenvalues of ``N`` (the held outputs) are thereby removed exactly, not by a numerical
search.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
import scipy.linalg

from ..errors import HydronetWarning, ModelError
from .relative_degree import vector_relative_degree

if TYPE_CHECKING:  # pragma: no cover
    from .affine import AffineModel

__all__ = ["NormalForm", "ZeroDynamics", "normal_form", "zero_dynamics"]

#: relative residual ``|J_s V - V M| / |J_s|`` above which the kernel is not invariant (warned)
INVARIANCE_RTOL = 1e-6


def _scale(model: "AffineModel", x: np.ndarray) -> np.ndarray:
    scale = np.maximum(np.abs(x), np.abs(model.x_nominal))
    scale[scale == 0] = 1.0
    return scale


@dataclass(frozen=True)
class NormalForm:
    """Coordinates ``(xi, eta)`` of an input-affine model at a point.

    Attributes
    ----------
    relative_degree : tuple of int
        ``(r_1, ..., r_q)``.
    xi_names : list of str
        ``"<output>"``, ``"L_f^1 <output>"``, ... in the order of ``xi``.
    internal_states : list of str
        The states used as internal coordinates ``eta`` (``n - sum(r)`` of them).
    transform : casadi.Function
        ``(x, p) -> (xi, eta)``.
    jacobian : numpy.ndarray
        ``d(xi, eta)/dx`` at ``x`` (n x n, nonsingular).
    alpha : casadi.Function
        ``(x, p) -> b``, ``b_i = L_f^{r_i} h_i`` (so ``y_i^(r_i) = b_i + A_i u``).
    decoupling : casadi.Function
        ``(x, p) -> A`` the decoupling matrix.
    internal_dynamics : casadi.Function
        ``(x, u, p) -> eta'`` (depends on ``u``: the thesis' non-Byrnes-Isidori form).
    x, p : numpy.ndarray
        The point and the parameters.
    """

    relative_degree: tuple[int, ...]
    xi_names: list[str]
    internal_states: list[str]
    transform: ca.Function
    jacobian: np.ndarray
    alpha: ca.Function
    decoupling: ca.Function
    internal_dynamics: ca.Function
    x: np.ndarray
    p: np.ndarray
    xi_jacobian: np.ndarray = field(repr=False, default=None)


@dataclass(frozen=True)
class ZeroDynamics:
    """Linearized zero dynamics at a point (see the module docstring for the method).

    Attributes
    ----------
    eigenvalues : numpy.ndarray
        Eigenvalues [1/s] of the internal dynamics with the outputs held, sorted by real part;
        empty when ``sum(r) = n``.
    states : list of str
        The internal coordinates (states) of the normal form.
    matrix : numpy.ndarray
        ``V^T J_s V``, the zero dynamics in an orthonormal basis ``basis`` of ``ker(d xi/dx)``
        (scaled coordinates).
    basis : numpy.ndarray
        ``V`` (n x (n - sum(r))), scaled coordinates ``x_s = x / scale``.
    scale : numpy.ndarray
        The state scaling ``D``.
    u_star : numpy.ndarray
        The linearizing input ``-A^+ b`` at the point (the input that holds the outputs).
    invariance_residual : float
        ``|J_s V - V M| / |J_s|``; small at an equilibrium of the closed loop.
    normal_form : NormalForm
    """

    eigenvalues: np.ndarray
    states: list[str]
    matrix: np.ndarray
    basis: np.ndarray
    scale: np.ndarray
    u_star: np.ndarray
    invariance_residual: float
    normal_form: NormalForm = field(repr=False)

    @property
    def minimum_phase(self) -> bool:
        """True when every eigenvalue has a negative real part (locally asymptotically stable
        zero dynamics; vacuously true without internal dynamics)."""
        return bool(np.all(self.eigenvalues.real < 0))


def _xi_exprs(model: "AffineModel", degrees: tuple[int, ...]) -> tuple[list[ca.SX], list[str]]:
    exprs, names = [], []
    for i, r in enumerate(degrees):
        for k in range(r):
            exprs.append(model.lie_expr(k, i))
            names.append(model.outputs[i] if k == 0 else f"L_f^{k} {model.outputs[i]}")
    return exprs, names


def normal_form(model: "AffineModel", at: Any = None) -> NormalForm:
    """The normal form of ``model`` at ``at`` (default the start point); see :class:`NormalForm`."""
    info = vector_relative_degree(model, at)
    x_at, p = info.x, info.p
    iv = model.implicit
    exprs, names = _xi_exprs(model, info.degrees)
    rho, n = len(exprs), model.nx
    if rho > n:
        raise ModelError(f"control: sum of the relative degrees {info.degrees} exceeds the {n} states")
    xi = ca.vertcat(*exprs)
    t_fun = iv.function("xi_jacobian", [iv.jacobian(xi)], ["T"])
    T = np.asarray(t_fun(x_at, p), dtype=float).reshape(rho, n)
    scale = _scale(model, x_at)
    ts = T * scale
    ts = ts / np.linalg.norm(ts, axis=1, keepdims=True)
    _, _, piv = scipy.linalg.qr(ts, pivoting=True)
    internal = sorted(int(j) for j in piv[rho:])
    x_sym = iv.x
    eta = ca.vertcat(*[x_sym[j] for j in internal]) if internal else ca.SX(0, 1)
    sel = np.zeros((len(internal), n))
    for row, j in enumerate(internal):
        sel[row, j] = 1.0
    jac = np.vstack([T, sel])
    if np.linalg.cond(jac * scale) > 1e12:
        raise ModelError(f"control: no complement of states makes (xi, eta) a coordinate change at the point "
                         f"(d xi/dx rank deficient); relative degree {info.degrees}")
    decoupling = ca.vertcat(*[model.lie_g_expr(r - 1, i) for i, r in enumerate(info.degrees)])
    alpha = ca.vertcat(*[model.lie_expr(r, i) for i, r in enumerate(info.degrees)])
    u = ca.SX.sym("u", model.nu)
    eta_dot = ca.mtimes(sel, model._f + ca.mtimes(model._g, u)) if internal else ca.SX(0, 1)
    if iv.nz:
        inner = iv.function("eta_dot_u", [ca.substitute(eta_dot, u, ca.SX.zeros(model.nu))], ["f_eta"])
        g_eta = iv.function("g_eta", [ca.jacobian(eta_dot, u)], ["g_eta"])
        xm, um, pm = ca.MX.sym("x", n), ca.MX.sym("u", model.nu), ca.MX.sym("p", p.size)
        internal_fun = ca.Function("internal_dynamics", [xm, um, pm],
                                   [inner(xm, pm) + ca.mtimes(g_eta(xm, pm), um)], ["x", "u", "p"], ["eta_dot"])
    else:
        internal_fun = ca.Function("internal_dynamics", [x_sym, u, iv.p], [eta_dot], ["x", "u", "p"], ["eta_dot"])
    return NormalForm(
        relative_degree=info.degrees, xi_names=names, internal_states=[model.states[j] for j in internal],
        transform=iv.function("normal_coordinates", [xi, eta], ["xi", "eta"]), jacobian=jac,
        alpha=iv.function("alpha", [alpha], ["b"]), decoupling=iv.function("decoupling", [decoupling], ["A"]),
        internal_dynamics=internal_fun, x=x_at, p=p, xi_jacobian=T)


def zero_dynamics(model: "AffineModel", at: Any = None) -> ZeroDynamics:
    """Linearized zero dynamics of ``model`` at ``at``; see :class:`ZeroDynamics`.

    ``at`` should be an equilibrium of the closed loop with the outputs held (an operating point
    of the plant); elsewhere the kernel of ``d xi/dx`` is not invariant under the linearization,
    the eigenvalues are only approximate and a :class:`~hydronet.errors.HydronetWarning` says so.
    """
    nf = normal_form(model, at)
    iv = model.implicit
    x_at, p = nf.x, nf.p
    degrees = nf.relative_degree
    a = ca.vertcat(*[model.lie_g_expr(r - 1, i) for i, r in enumerate(degrees)])
    b = ca.vertcat(*[model.lie_expr(r, i) for i, r in enumerate(degrees)])
    if a.size1() == a.size2():
        u_star = -ca.solve(a, b)
    else:
        u_star = -ca.mtimes(a.T, ca.solve(ca.mtimes(a, a.T), b))
    closed = model._f + ca.mtimes(model._g, u_star)
    fun = iv.function("zero_dynamics_jacobian", [iv.jacobian(closed), u_star], ["J", "u_star"])
    jac, us = fun(x_at, p)
    n, rho = model.nx, int(sum(degrees))
    scale = _scale(model, x_at)
    js = np.asarray(jac, dtype=float) / scale[:, None] * scale[None, :]
    ts = nf.xi_jacobian * scale[None, :]
    if rho == n:
        basis = np.zeros((n, 0))
        matrix = np.zeros((0, 0))
        eig = np.zeros(0, dtype=complex)
        residual = 0.0
    else:
        _, _, vt = np.linalg.svd(ts)
        basis = vt[rho:].T
        matrix = basis.T @ js @ basis
        eig = np.linalg.eigvals(matrix)
        eig = eig[np.lexsort((eig.imag, eig.real))]
        residual = float(np.linalg.norm(js @ basis - basis @ matrix) / max(np.linalg.norm(js), 1e-300))
        if residual > INVARIANCE_RTOL:
            warnings.warn(f"control: the point {dict(zip(model.states, np.round(x_at, 12)))} is not an equilibrium "
                          f"of the loop with the outputs {model.outputs} held (invariance residual {residual:.2e}); "
                          f"the zero-dynamics eigenvalues are approximate: evaluate at an operating point",
                          HydronetWarning, stacklevel=3)
    return ZeroDynamics(eigenvalues=eig, states=nf.internal_states, matrix=matrix, basis=basis, scale=scale,
                        u_star=np.asarray(us, dtype=float).ravel(), invariance_residual=residual, normal_form=nf)
