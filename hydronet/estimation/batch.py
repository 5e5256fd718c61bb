"""``fit_parameters``: batch (output-error) least squares of parameters over a whole record.

Thesis chapter 10 (reconstructed [R], reference section 10) compares the recursive filters with a
batch identification. Here: simulate the record with the candidate parameters, weight the output
errors and minimize their sum of squares with ``scipy.optimize.least_squares`` (trust-region
reflective, a bounded Levenberg-Marquardt). The Jacobian is exact: the state sensitivities
``S_k = d x(t_k) / d theta`` are chained sample to sample from the integrator's forward
sensitivities (``S_k+1 = Phi_x S_k + Phi_theta``, the same functions as the EKF) and mapped by the
exact output Jacobian. The covariance of the estimate is the inverse Fisher information
``s^2 (J' J)^-1`` [Seber and Wild 1989, ch. 2], which gives the standard errors and the correlation
matrix (parameters that the measurements cannot tell apart have correlations near +-1).
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.optimize import least_squares

from ..errors import ParameterError, UnknownPathError
from ..util import suggest
from .checks import (check_inputs, check_outputs, check_params, check_series, check_system, check_time, _number)
from .model import StepModel

__all__ = ["fit_parameters", "FitResult"]


@dataclass
class FitResult:
    """Result of :func:`fit_parameters`.

    Attributes
    ----------
    values, stderr : dict of str -> float
        Estimates and their standard errors [parameter units].
    correlation, covariance : numpy.ndarray
        Correlation and covariance matrices of the estimates, rows in the order of ``params``.
    params : list of str
        Estimated parameter paths.
    residuals, fitted : dict of str -> numpy.ndarray
        Model minus measurement, and the model output, per fitted output (NaN where a sample was
        missing).
    t : numpy.ndarray
        Sample times [s].
    cost : float
        Half the weighted sum of squared residuals at the solution.
    sigma_residual : float
        RMS of the weighted residuals, ``sqrt(2*cost/(m - n))`` (about 1 when the weights are 1/sigma
        of the noise and the model fits).
    condition : float
        Condition number of the Fisher information in the guess-scaled parameters (large: some
        combination of the parameters is not identified by these measurements).
    nfev, njev : int
        Residual and Jacobian evaluations (each one simulation of the record).
    success : bool
    message : str
    wall_time : float
        Seconds spent.
    """

    values: dict[str, float]
    stderr: dict[str, float]
    correlation: np.ndarray
    covariance: np.ndarray
    params: list[str]
    residuals: dict[str, np.ndarray]
    fitted: dict[str, np.ndarray]
    t: np.ndarray
    cost: float
    sigma_residual: float
    condition: float
    nfev: int
    njev: int
    success: bool
    message: str
    wall_time: float
    guesses: dict[str, float] = field(default_factory=dict)
    #: (:func:`~hydronet.estimation.multistart.fit_multistart`) every start of the design with its
    #: screened cost, and the cost reached from each start fitted in full; empty otherwise
    starts: list = field(default_factory=list)
    fits: list = field(default_factory=list)

    def table(self) -> str:
        """Text table: guess, estimate, standard error, then the correlation matrix."""
        lines = [f"{'parameter':28s} {'guess':>12s} {'estimate':>12s} {'stderr':>10s} {'rel.':>7s}"]
        for p in self.params:
            v, se = self.values[p], self.stderr[p]
            rel = abs(se / v) if v else float("inf")
            lines.append(f"{p:28s} {self.guesses.get(p, float('nan')):12.5g} {v:12.5g} {se:10.3g} {100 * rel:6.2f}%")
        if len(self.params) > 1:
            lines.append("correlation:")
            for i, p in enumerate(self.params):
                lines.append(f"  {p:26s} " + " ".join(f"{c:+.3f}" for c in self.correlation[i]))
        lines.append(f"cost {self.cost:.6g}, weighted residual rms {self.sigma_residual:.4g}, "
                     f"condition {self.condition:.3g}, {self.nfev} evaluations, {self.wall_time:.3g} s")
        return "\n".join(lines)


def fit_parameters(system: Any, t: Any, y: Mapping[str, Any], params: Mapping[str, float], *,
                   outputs: Sequence[str] | None = None, weights: Mapping[str, float] | None = None,
                   bounds: Mapping[str, tuple[float | None, float | None]] | None = None,
                   inputs: Mapping[str, float] | None = None, u: Mapping[str, Any] | None = None,
                   start: Mapping[str, float] | None = None, fixed: Mapping[str, float] | None = None,
                   absolute_sigma: bool = False,
                   rtol: float = 1e-8, atol: float = 1e-10, max_nfev: int = 50,
                   xtol: float = 1e-10, ftol: float = 1e-10) -> FitResult:
    """Least-squares fit of parameters of a compiled System to measured outputs.

    Parameters
    ----------
    system : System
        Compiled circuit.
    t : array of float
        Sample times [s], strictly increasing; the simulation starts at ``t[0]`` from the start
        values (``start`` overrides).
    y : dict of str -> array
        Measured series by output path, ``len(t)`` values each; NaN = missing (left out).
    params : dict of str -> float
        Parameters to fit and their first guesses (range-checked).
    outputs : list of str, optional
        The series of ``y`` to fit (default: all of them).
    weights : dict of str -> float, optional
        Residual weight per output (use 1/sigma of its noise); default ``1/std(y[path])``, which
        makes outputs of different units comparable.
    bounds : dict of str -> (low, high), optional
        Bounds per parameter [its unit]; None for a side means the declaration's bound
        (``Parameter(bounds=..., positive=...)``), which also applies to parameters not listed.
    inputs, u : dict, optional
        Constant external inputs, and per-sample input series (held between samples).
    start : dict of str -> float, optional
        State start overrides.
    fixed : dict of str -> float, optional
        Values of other parameters, held during the fit (as ``simulate(params=...)``).
    absolute_sigma : bool
        True: the weights are exactly 1/sigma and the covariance is ``(J'J)^-1``; False (default):
        it is scaled by the residual variance, ``s^2 (J'J)^-1`` (the noise level is estimated).
    rtol, atol : float
        Integrator tolerances (default 1e-8, 1e-10 on the scaled states).
    max_nfev, xtol, ftol
        Passed to ``scipy.optimize.least_squares``.

    Returns
    -------
    FitResult

    Raises
    ------
    ParameterError, UnknownPathError
        Unknown paths, a guess outside its range or bounds, non-monotonic times, a series of the
        wrong length, fewer samples than parameters.
    SolverError
        The integrator failed at some candidate.
    """
    what = "fit_parameters"
    system = check_system(system, what)
    tt = check_time(t, what)
    n = len(tt)
    if not isinstance(y, Mapping):
        raise ParameterError(f"{what}: y must be a dict of output path -> array, got {type(y).__name__}")
    outs = check_outputs(system, list(outputs) if outputs is not None else list(y), what)
    for p in outs:
        if p not in y:
            raise ParameterError(f"{what}: outputs names '{p}' but y has no series for it")
    Y = check_series({p: y[p] for p in outs}, outs, n, what, known=system.outputs)
    paths, guess, _ = check_params(system, params, what, with_sigma=False)
    if not paths:
        raise ParameterError(f"{what}: params is empty; name at least one parameter to fit")
    ok = np.isfinite(Y)
    m_obs = int(ok.sum())
    if m_obs <= len(paths):
        raise ParameterError(f"{what}: {m_obs} measured samples cannot determine {len(paths)} parameters")
    w = _weights(outs, weights, Y, what)
    scale = np.where(guess != 0, np.abs(guess), 1.0)
    lo, hi = _bounds(system, paths, guess, bounds, what)
    model = StepModel(system, paths, scale, outs, rtol=rtol, atol=atol)
    guesses = dict(zip(paths, guess))
    fixed = dict(fixed or {})
    both = set(fixed) & set(paths)
    if both:
        raise ParameterError(f"{what}: {sorted(both)[0]} is both fitted (params) and held (fixed)")
    p_base = system.param_vector({**fixed, **guesses})
    U = check_inputs(system, inputs, u, n, what)
    xs0 = system.x_start({**fixed, **guesses}, dict(start or {})) / model.xn
    breaks = system.breakpoints(p_base)
    constant_u = bool(np.all(U == U[0]))
    last: dict[str, Any] = {}

    def evaluate(th: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        key = th.tobytes()
        if last.get("key") == key:
            return last["r"], last["J"], last["yh"]
        nx, nth = model.nx, model.nth
        yh = np.empty_like(Y)
        dY = np.empty((n, len(outs), nth))
        if constant_u:
            X, S = model.trajectory(xs0, th, p_base, U[0], tt, breaks)
            for k in range(n):
                yk, H = model.measure(tt[k], X[k], th, p_base, U[k])
                yh[k] = yk
                dY[k] = H[:, :nx] @ S[k] + H[:, nx:]
        else:       # inputs change between samples: restart at every sample
            xs, Sk = xs0.copy(), np.zeros((nx, nth))
            for k in range(n):
                yk, H = model.measure(tt[k], xs, th, p_base, U[k])
                yh[k] = yk
                dY[k] = H[:, :nx] @ Sk + H[:, nx:]
                if k + 1 < n:
                    xs, Jk = model.advance(xs, th, p_base, U[k], tt[k], tt[k + 1], breaks)
                    Sk = Jk[:, :nx] @ Sk + Jk[:, nx:]
        r = ((yh - Y) * w)[ok]
        J = (dY * w[None, :, None])[ok]
        last.update(key=key, r=r, J=J, yh=yh)
        return r, J, yh

    t0 = _time.perf_counter()
    sol = least_squares(lambda th: evaluate(th)[0], guess / scale, jac=lambda th: evaluate(th)[1],
                        bounds=(lo / scale, hi / scale), method="trf", x_scale=1.0, max_nfev=max_nfev,
                        xtol=xtol, ftol=ftol, gtol=1e-12)
    r, J, yh = evaluate(sol.x)
    wall = _time.perf_counter() - t0
    dof = max(m_obs - len(paths), 1)
    s2 = 1.0 if absolute_sigma else float(r @ r) / dof
    F = J.T @ J                                                # Fisher information (scaled parameters)
    ev, V = np.linalg.eigh(F)
    cond = float(ev.max() / ev.min()) if ev.min() > 0 else float("inf")
    cov_s = np.linalg.pinv(F, rcond=1e-13, hermitian=True) * s2
    cov = cov_s * np.outer(scale, scale)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    # a (numerically) singular Fisher information: the parameters along its null directions are not
    # identified at all -- their standard error is infinite, not the pseudo-inverse's finite value
    null = V[:, ev <= 1e-13 * max(ev.max(), 1e-300)]
    se[np.any(np.abs(null) > 1e-6, axis=1)] = np.inf
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    values = dict(zip(paths, (sol.x * scale).tolist()))
    return FitResult(values=values, stderr=dict(zip(paths, se.tolist())), correlation=corr, covariance=cov,
                     params=paths, residuals={p: np.where(ok[:, j], yh[:, j] - Y[:, j], np.nan) for j, p in enumerate(outs)},
                     fitted={p: yh[:, j].copy() for j, p in enumerate(outs)}, t=tt, cost=float(sol.cost),
                     sigma_residual=float(np.sqrt(float(r @ r) / dof)), condition=cond, nfev=int(sol.nfev),
                     njev=int(sol.njev or 0), success=bool(sol.success), message=str(sol.message), wall_time=wall,
                     guesses=guesses)


def _weights(outs: list[str], weights: Mapping[str, float] | None, Y: np.ndarray, what: str) -> np.ndarray:
    if weights is not None and not isinstance(weights, Mapping):
        raise ParameterError(f"{what}: weights must be a dict of output path -> weight")
    for p in weights or {}:
        if p not in outs:
            raise UnknownPathError(f"{what}: weights names '{p}', which is not a fitted output{suggest(str(p), outs)}")
    w = np.empty(len(outs))
    for j, p in enumerate(outs):
        if weights and p in weights:
            w[j] = _number(weights[p], f"{what}: weights['{p}']")
            if not w[j] > 0:
                raise ParameterError(f"{what}: weights['{p}'] must be > 0, got {w[j]!r}")
        else:
            sd = float(np.nanstd(Y[:, j]))
            w[j] = 1.0 / sd if sd > 0 else 1.0
    return w


def _bounds(system: Any, paths: list[str], guess: np.ndarray, bounds: Mapping | None,
            what: str) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds [SI]: the user's, else the declarations' (``positive``: > 0)."""
    bounds = dict(bounds or {})
    for p in bounds:
        if p not in paths:
            raise UnknownPathError(f"{what}: bounds names '{p}', which is not a fitted parameter{suggest(str(p), paths)}")
    lo, hi = np.full(len(paths), -np.inf), np.full(len(paths), np.inf)
    for j, p in enumerate(paths):
        decl = system.declarations[p]
        dlo, dhi = decl.bounds
        if decl.positive:
            dlo = 0.0 if dlo is None else max(dlo, 0.0)
        user = bounds.get(p, (None, None))
        if not (isinstance(user, (tuple, list)) and len(user) == 2):
            raise ParameterError(f"{what}: bounds['{p}'] must be (low, high), got {user!r}")
        a = dlo if user[0] is None else _number(user[0], f"{what}: lower bound of {p}")
        b = dhi if user[1] is None else _number(user[1], f"{what}: upper bound of {p}")
        lo[j] = -np.inf if a is None else a
        hi[j] = np.inf if b is None else b
        if not lo[j] < guess[j] < hi[j]:
            raise ParameterError(f"{what}: the guess {guess[j]!r} of {p} must lie strictly inside its bounds "
                                 f"({lo[j]!r}, {hi[j]!r})")
    return lo, hi
