"""Initialization: consistent tear variables and steady-state operating points."""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from ..errors import InitializationError
from ..system import System
from .problem import FastCall, ScaledProblem

__all__ = ["OperatingPoint", "steady_state", "BatchSolution", "newton_batch"]


@dataclass
class OperatingPoint:
    """A steady state: ``x`` (physical units), tear variables ``z``, the parameters and inputs used,
    and every output by path (``op["vol.port.p"]``)."""

    system: System
    t: float
    x: np.ndarray
    z: np.ndarray
    p: np.ndarray
    u: np.ndarray
    residual: float                        # largest row-scaled residual (scaled-state units)
    rank_deficiency: int = 0               # > 0: a family of equilibria (neutral directions)
    free_directions: list[list[str]] = field(default_factory=list)
    values: dict[str, float] = field(default_factory=dict)

    def __getitem__(self, path: str) -> float:
        return self.values[self.system.outputs[self.system.output_index(path)]]

    @property
    def params(self) -> dict[str, float]:
        return dict(zip(self.system.parameters, self.p))


def _steady_functions(system: System):
    """``(prob, F, J)``: the scaled residual of a steady state in w = (xs, zs) and its Jacobian (cached)."""
    def build():
        prob = system.cache.get("scaled_problem", lambda: ScaledProblem(system))
        t, xs, zs, p, u = prob.sym
        w = ca.vertcat(xs, zs)
        F = ca.vertcat(prob.ode_s, prob.alg_s)
        return prob, ca.Function("F", [w, t, p, u], [F]), ca.Function("J", [w, t, p, u], [ca.jacobian(F, w)])
    return system.cache.get("steady_functions", build)


def free_mask(system: System, hold: list[str] | None = None) -> np.ndarray:
    """Unknowns of a steady state in ``w = (xs, zs)``: False for held states (declared
    ``fixed=True`` or named in ``hold``); also the residual rows kept."""
    held = system.fixed_mask()
    for path in hold or []:
        hit = system.state_of(path)
        if hit is None:
            raise InitializationError(f"initialization: cannot hold '{path}': not a state")
        held[hit[0]] = True
    return np.concatenate([~held, np.ones(system.nz, dtype=bool)])


def steady_state(system: System, *, params: dict[str, float] | None = None, start: dict[str, float] | None = None,
                 inputs: dict[str, float] | None = None, guess: "OperatingPoint | np.ndarray | None" = None,
                 t: float = 0.0, tol: float = 1e-9, hold: list[str] | None = None) -> OperatingPoint:
    """Operating point with every state derivative and loop residual zero.

    Parameters
    ----------
    system : System
    params, inputs : dict, optional
        Parameter and input overrides by path.
    start : dict, optional
        Start guesses by path (any alias of a state).
    guess : OperatingPoint or array, optional
        Previous solution to start from (continuation); overrides the start values.
    t : float
        Time at which the (time-dependent) inputs are evaluated [s].
    tol : float
        Convergence limit on the row-scaled residual (in nominal units of the states).
    hold : list of str, optional
        States kept at their start (their derivative equation dropped); default: states declared
        ``fixed=True``.

    Raises
    ------
    InitializationError
        No steady state found from the guess; names the states whose equations stay unbalanced.
    """
    refuse = getattr(system, "refuse_sampled_blocks", None)
    if refuse is not None:
        refuse("a steady state")
    prob, F, J = _steady_functions(system)
    p = system.param_vector(params)
    u = system.input_vector(inputs)
    if isinstance(guess, OperatingPoint):
        x0, z0 = guess.x.copy(), guess.z.copy()
    else:
        x0 = np.asarray(guess, dtype=float) if guess is not None else system.x_start(params, start)
        z0 = system.z_guess(start)
    nx, nz = system.nx, system.nz
    w0 = np.concatenate([x0 / prob.xn, z0 / prob.zn])
    free = free_mask(system, hold)
    rows = free.copy()            # derivative rows of held states are dropped

    def full(wf: np.ndarray) -> np.ndarray:
        w = w0.copy()
        w[free] = wf
        return w

    def fun(wf):
        return np.array(F(full(wf), t, p, u)).ravel()[rows]

    def jac(wf):
        return np.array(J(full(wf), t, p, u))[np.ix_(rows, free)]

    sol = least_squares(fun, w0[free], jac=jac, method="lm" if free.sum() <= rows.sum() else "trf",
                        xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
    w = full(sol.x)
    Jm = jac(sol.x)
    r = fun(sol.x)
    row_norm = np.linalg.norm(Jm, axis=1)
    scaled = np.abs(r) / np.where(row_norm > 0, row_norm, 1.0)
    labels = [f"der({s})" for s in system.states] + [f"loop residual for {a}" for a in system.algebraics]
    labels = [lab for lab, keep in zip(labels, rows) if keep]
    if not np.all(np.isfinite(r)) or scaled.max(initial=0.0) > tol:
        worst = np.argsort(-scaled)[:3]
        raise InitializationError(
            "initialization (steady state) failed: no equilibrium found from the start values; largest "
            "residuals: " + ", ".join(f"{labels[i]} = {r[i]:.3g}" for i in worst) +
            ". Give better start values (start={...}), hold a state (hold=[...]), or check that an "
            "equilibrium exists (a free mass under a constant force has none)")
    sv = np.linalg.svd(Jm, compute_uv=True)
    s_vals = sv[1]
    smax = s_vals.max(initial=0.0)
    deficiency = int(np.sum(s_vals <= 1e-10 * max(smax, 1e-300))) + max(0, Jm.shape[1] - Jm.shape[0])
    free_dirs = []
    if deficiency:
        names = [n for n, keep in zip(system.states + system.algebraics, free) if keep]
        for vec in sv[2][-deficiency:]:
            big = np.abs(vec) > 0.1 * np.abs(vec).max()
            free_dirs.append([n for n, b in zip(names, big) if b])
    x = w[:nx] * prob.xn
    z = w[nx:] * prob.zn
    y = np.array(system.f_out(t, x, z, p, u)).ravel()
    return OperatingPoint(system, t, x, z, p, u, float(scaled.max(initial=0.0)), deficiency, free_dirs,
                          dict(zip(system.outputs, y)))


# --------------------------------------------------------------------------------------------
# many steady states at once (stability maps, continuation of many branches)


@dataclass
class BatchSolution:
    """Result of :func:`newton_batch` for ``N`` problems.

    Attributes
    ----------
    w : numpy.ndarray
        Scaled unknowns ``(xs, zs)`` per problem, shape ``(N, nx + nz)`` (the last iterate where
        not converged).
    ok : numpy.ndarray of bool
        Converged: row-scaled residual <= ``tol`` (as :func:`steady_state` accepts).
    residual : numpy.ndarray
        Largest row-scaled residual (scaled-state units), NaN where not finite.
    rank_deficiency : numpy.ndarray of int
        Singular values of the Jacobian <= 1e-10 of the largest, as in ``steady_state``.
    iterations : numpy.ndarray of int
        Newton iterations per problem.
    """

    w: np.ndarray
    ok: np.ndarray
    residual: np.ndarray
    rank_deficiency: np.ndarray
    iterations: np.ndarray

    def x(self, system: System) -> np.ndarray:
        """States in physical units, shape ``(N, nx)``."""
        return self.w[:, :system.nx] * _scales(system)[:system.nx]

    def z(self, system: System) -> np.ndarray:
        """Tear variables in physical units, shape ``(N, nz)``."""
        return self.w[:, system.nx:] * _scales(system)[system.nx:]


def _scales(system: System) -> np.ndarray:
    xn = np.where(np.asarray(system.x_nominal) > 0, system.x_nominal, 1.0)
    zn = np.where(np.asarray(system.z_nominal) > 0, system.z_nominal, 1.0)
    return np.concatenate([xn, zn])


def _mapped_residual(system: System, n: int) -> FastCall:
    """``F`` and dense ``J`` of the scaled steady-state problem mapped over ``n`` points
    (a buffered caller, one per thread: its buffers are state)."""
    def build() -> FastCall:
        prob = system.cache.get("scaled_problem", lambda: ScaledProblem(system))
        t, xs, zs, p, u = prob.sym
        w = ca.vertcat(xs, zs)
        expr = ca.vertcat(prob.ode_s, prob.alg_s)
        fj = ca.Function("FJ", [w, t, p, u], [expr, ca.densify(ca.jacobian(expr, w))])
        return FastCall(fj.map(n) if n > 1 else fj)
    return system.cache.get(("steady_residual_map", n), build, per_thread=True)


def _solve_stack(J: np.ndarray, F: np.ndarray) -> np.ndarray:
    """``-J^-1 F`` per problem; NaN rows where ``J`` is singular."""
    try:
        return -np.linalg.solve(J, F[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full(F.shape, np.nan)
        for k in range(len(F)):
            try:
                out[k] = -np.linalg.solve(J[k], F[k])
            except np.linalg.LinAlgError:
                pass
        return out


def newton_batch(system: System, w0: np.ndarray, p: np.ndarray, u: np.ndarray, *, t: float = 0.0,
                 tol: float = 1e-9, hold: list[str] | None = None, max_iter: int = 20,
                 step_tol: float = 1e-11) -> BatchSolution:
    """Newton's method on ``N`` independent steady-state problems at once.

    All problems are evaluated in one call of the CasADi residual and Jacobian mapped over ``N``
    points, and stepped by one stacked ``numpy.linalg.solve``; each problem stops on its own
    (a problem's result does not depend on the others in the batch). A problem is accepted when
    its row-scaled residual is <= ``tol`` (the test of :func:`steady_state`) after a step smaller
    than ``step_tol``, so that it lands on the root to rounding, as the least-squares solve of
    ``steady_state`` does. No globalization: a problem that fails here (singular Jacobian,
    divergence) should be retried with ``steady_state``.

    Parameters
    ----------
    system : System
    w0 : numpy.ndarray
        Start guesses of the scaled unknowns ``(x / x_nominal, z / z_nominal)``, shape
        ``(N, nx + nz)``; held states stay at their guess.
    p, u : numpy.ndarray
        Parameter and input vectors per problem, shapes ``(N, n_p)`` and ``(N, n_u)``.
    t : float
        Time at which the inputs are evaluated [s].
    tol : float
        Limit on the row-scaled residual (nominal units of the states).
    hold : list of str, optional
        States held at their guess (besides those declared ``fixed=True``).
    max_iter : int
        Newton iterations at most.
    step_tol : float
        The last step (infinity norm, scaled units) must be below this for early acceptance.

    Returns
    -------
    BatchSolution
    """
    w = np.array(w0, dtype=float, copy=True)
    n, nw = w.shape
    free = free_mask(system, hold)
    nf = int(free.sum())
    fc = _mapped_residual(system, n)
    fc.set(1, np.full(n, float(t)))
    fc.set(2, np.asarray(p, dtype=float).ravel())
    fc.set(3, np.asarray(u, dtype=float).ravel())
    active = np.ones(n, dtype=bool)
    ok = np.zeros(n, dtype=bool)
    res = np.full(n, np.nan)
    iters = np.zeros(n, dtype=int)
    last = np.full(n, np.inf)
    J_ok = np.zeros((n, nf, nf))
    for it in range(max_iter + 1):
        F_all, J_all = fc(w.ravel())
        F = F_all.reshape(n, nw)[:, free]
        J = J_all.reshape(n, nw, nw).transpose(0, 2, 1)[:, free][:, :, free]
        finite = np.isfinite(F).all(axis=1) & np.isfinite(J).all(axis=(1, 2))
        rn = np.linalg.norm(J, axis=2)
        with np.errstate(invalid="ignore"):
            sc = (np.abs(F) / np.where(rn > 0, rn, 1.0)).max(axis=1, initial=0.0)
        active &= finite
        good = active & (sc <= tol)
        stop = good & (last <= step_tol) if it < max_iter else good
        if stop.any():
            ok |= stop
            res[stop] = sc[stop]
            J_ok[stop] = J[stop]
            iters[stop] = it
        active &= ~stop
        if it == max_iter or not active.any():
            break
        idx = np.flatnonzero(active)
        dw = _solve_stack(J[idx], F[idx])
        bad = ~np.isfinite(dw).all(axis=1)
        if bad.any():                          # singular: keep the point if it already meets tol
            keep = idx[bad & good[idx]]
            ok[keep] = True
            res[keep] = sc[keep]
            J_ok[keep] = J[keep]
            iters[keep] = it
            active[idx[bad]] = False
            idx, dw = idx[~bad], dw[~bad]
        wf = w[idx][:, free] + dw
        w[np.ix_(idx, np.flatnonzero(free))] = wf
        last[idx] = np.abs(dw).max(axis=1, initial=0.0)
    rd = np.full(n, -1, dtype=int)
    if ok.any() and nf:
        s_vals = np.linalg.svd(J_ok[ok], compute_uv=False)
        smax = s_vals.max(axis=1, initial=0.0)
        rd[ok] = np.sum(s_vals <= 1e-10 * np.maximum(smax, 1e-300)[:, None], axis=1)
    elif ok.any():
        rd[ok] = 0
    return BatchSolution(w, ok, res, rd, iters)
