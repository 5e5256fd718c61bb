"""Initialization: consistent tear variables and steady-state operating points."""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from ..errors import InitializationError
from ..system import System
from .problem import ScaledProblem

__all__ = ["OperatingPoint", "steady_state"]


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
    held = system.fixed_mask()
    for path in hold or []:
        hit = system.state_of(path)
        if hit is None:
            raise InitializationError(f"initialization: cannot hold '{path}': not a state")
        held[hit[0]] = True
    nx, nz = system.nx, system.nz
    w0 = np.concatenate([x0 / prob.xn, z0 / prob.zn])
    free = np.concatenate([~held, np.ones(nz, dtype=bool)])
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
