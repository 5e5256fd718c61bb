"""Normal form and linearized zero dynamics of an input-affine model (thesis chapter 7).

Normal form: ``xi`` stacks ``h_i, L_f h_i, ..., L_f^{r_i - 1} h_i`` for every output (Byrnes-Isidori
external coordinates). All rank decisions use ``d xi/dx`` in scaled states (``x = D x_s``) with its
rows normalized to unit length: the rows' own units differ by many decades (on the transmission a
pressure's row against its rate's, ~1e14 per scaled state), which an unequilibrated SVD or
condition number reads as a rank deficiency although the row space is the same. With a
well-defined vector relative degree and a regular decoupling matrix the rows are independent
(``d xi/dx`` times ``[g, ad_f g, ..]`` is block anti-triangular with the decoupling matrix on its
anti-diagonal), so the refusal is kept only for a numerically dependent set of rows and names them.
The internal coordinates ``eta`` are the ``n - sum(r)`` states that a column-pivoted QR of the
equilibrated Jacobian does *not* pick (the states least involved in ``xi``) when ``(xi, eta)`` is
then well conditioned (``STATE_COMPLEMENT_COND``); otherwise the orthonormal complement of the row
space (SVD), ``eta = V^T D^-1 x``, which always is (named ``+0.7*line.port.p/D ...``).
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


#: the row-equilibrated, state-scaled ``d xi/dx`` is rank deficient when ``s_min / s_max`` is below this
XI_RANK_RTOL = 1e-12
#: largest condition number of the equilibrated ``[d xi/dx; d eta/dx]`` accepted for a complement of states;
#: above it the orthonormal complement is used instead
STATE_COMPLEMENT_COND = 1e8


def _equilibrated(model: "AffineModel", T: np.ndarray, scale: np.ndarray, names: list[str],
                  degrees: tuple[int, ...], x_at: np.ndarray) -> np.ndarray:
    """``d xi/dx`` in scaled states (``x = D x_s``) with every row normalized to unit length.

    Row scaling does not change the row space (so neither the complement nor the zero dynamics),
    but the rows differ by many decades in their own units (a pressure and its rate: 1e6 against
    1e10 per scaled state), and an SVD or condition number of the unequilibrated matrix reads that
    spread as a rank deficiency. Refuses (``ModelError``) only a genuinely dependent set of rows.
    """
    ts = T * scale[None, :]
    norms = np.linalg.norm(ts, axis=1)
    where = ", ".join(f"{s}={v:.6g}" for s, v in zip(model.states, x_at))
    if np.any(norms == 0):
        dead = [names[i] for i in np.flatnonzero(norms == 0)]
        raise ModelError(f"control: the normal form does not exist at {where}: d({', '.join(dead)})/dx = 0 "
                         f"there (relative degree {degrees}); evaluate at another operating point")
    tn = ts / norms[:, None]
    u, sv, _ = np.linalg.svd(tn, full_matrices=False)
    if sv[-1] <= XI_RANK_RTOL * sv[0]:
        weights = np.abs(u[:, -1])
        dep = [names[i] for i in np.flatnonzero(weights > 0.1 * weights.max())]
        raise ModelError(
            f"control: the normal form does not exist at {where}: the differentials of {', '.join(dep)} are "
            f"linearly dependent there (singular values of the row-equilibrated, state-scaled d xi/dx "
            f"{np.array2string(sv, precision=3)}), so (xi, eta) is no coordinate change for any eta; with a "
            f"well-defined relative degree {degrees} this only happens where L_g L_f^(r-1) h is negligible "
            f"against the other terms: evaluate at another operating point")
    return tn


def _complement(tn: np.ndarray, rho: int) -> tuple[list[int], np.ndarray | None]:
    """Internal coordinates: the states a column-pivoted QR of ``tn`` picks last (the states least
    involved in ``xi``) when they make a well-conditioned coordinate change; otherwise ``([], V)``
    with ``V`` an orthonormal basis of ``ker(tn)`` (from the SVD), which always does."""
    n = tn.shape[1]
    if rho == n:
        return [], None
    _, _, piv = scipy.linalg.qr(tn, pivoting=True)
    internal = sorted(int(j) for j in piv[rho:])
    sel = np.zeros((n - rho, n))
    sel[np.arange(n - rho), internal] = 1.0
    if np.linalg.cond(np.vstack([tn, sel])) <= STATE_COMPLEMENT_COND:
        return internal, None
    _, _, vt = np.linalg.svd(tn)
    return [], vt[rho:].T


def _combination_name(model: "AffineModel", v: np.ndarray) -> str:
    """A readable name of the internal coordinate ``v . x_s`` (its three largest weights)."""
    order = np.argsort(-np.abs(v))[:3]
    return " ".join(f"{v[j]:+.3g}*{model.states[j]}/D" for j in order if abs(v[j]) > 1e-3)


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
        The internal coordinates ``eta`` (``n - sum(r)`` of them): state paths, or, where no set of
        states complements ``xi`` well, names of the orthonormal combinations ``v . x/D``.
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
    tn = _equilibrated(model, T, scale, names, info.degrees, x_at)
    internal, basis = _complement(tn, rho)
    x_sym = iv.x
    if basis is None:
        eta = ca.vertcat(*[x_sym[j] for j in internal]) if internal else ca.SX(0, 1)
        sel = np.zeros((len(internal), n))
        for row, j in enumerate(internal):
            sel[row, j] = 1.0
        internal_names = [model.states[j] for j in internal]
    else:
        # no set of states complements xi well: eta = V^T D^-1 x, the orthonormal complement of
        # the row space of the scaled d xi/dx (a linear coordinate change, exact for any point)
        sel = basis.T / scale[None, :]
        eta = ca.mtimes(ca.DM(sel), x_sym)
        internal_names = [_combination_name(model, basis[:, k]) for k in range(basis.shape[1])]
    jac = np.vstack([T, sel])
    decoupling = ca.vertcat(*[model.lie_g_expr(r - 1, i) for i, r in enumerate(info.degrees)])
    alpha = ca.vertcat(*[model.lie_expr(r, i) for i, r in enumerate(info.degrees)])
    u = ca.SX.sym("u", model.nu)
    eta_dot = ca.mtimes(ca.DM(sel), model._f + ca.mtimes(model._g, u)) if sel.shape[0] else ca.SX(0, 1)
    if iv.nz:
        inner = iv.function("eta_dot_u", [ca.substitute(eta_dot, u, ca.SX.zeros(model.nu))], ["f_eta"])
        g_eta = iv.function("g_eta", [ca.jacobian(eta_dot, u)], ["g_eta"])
        xm, um, pm = ca.MX.sym("x", n), ca.MX.sym("u", model.nu), ca.MX.sym("p", p.size)
        internal_fun = ca.Function("internal_dynamics", [xm, um, pm],
                                   [inner(xm, pm) + ca.mtimes(g_eta(xm, pm), um)], ["x", "u", "p"], ["eta_dot"])
    else:
        internal_fun = ca.Function("internal_dynamics", [x_sym, u, iv.p], [eta_dot], ["x", "u", "p"], ["eta_dot"])
    return NormalForm(
        relative_degree=info.degrees, xi_names=names, internal_states=internal_names,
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
    ts = ts / np.linalg.norm(ts, axis=1, keepdims=True)     # equilibrated rows: same kernel, honest SVD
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
