"""``fit_multistart``: batch least squares from several starts, for records with local minima.

Why: on the thesis' clutch case (chapter 10, reconstructed [R]) the fill stroke ``x_fill`` acts as
a timing parameter -- it decides when the pressure rises at the kiss point. From a guess of the
kiss point that is too late, the Gauss-Newton/Levenberg-Marquardt fit moves the preload instead
(F_K0 from 260 N to 890 N, weighted residual rms 24 instead of 1) and stops in that local minimum;
fitting a growing window (continuation) lands in the same minimum already on the first 30 ms.
Started with the kiss point 25 % earlier it converges to the truth. So: screen a small design of
starts around the guesses by the cost alone (one simulation each, no sensitivities), then run the
full fit from the best few and keep the lowest cost.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..errors import HydronetError, ParameterError, SolverError
from .batch import FitResult, _weights, fit_parameters
from .checks import check_outputs, check_params, check_series, check_system, check_time

__all__ = ["fit_multistart"]


def fit_multistart(system: Any, t: Any, y: Mapping[str, Any], params: Mapping[str, float], *, spread: float = 0.3,
                   n_random: int = 0, keep: int = 2, seed: int = 0, outputs: Any = None,
                   weights: Mapping[str, float] | None = None, **kwargs: Any) -> FitResult:
    """Least-squares fit (:func:`fit_parameters`) from the best of several starts.

    Parameters
    ----------
    system, t, y, params, outputs, weights
        As :func:`fit_parameters`; ``params`` holds the central guesses.
    spread : float
        Relative size of the start design, in (0, 1) (default 0.3, the ±30 % of the thesis case):
        the guesses, each parameter alone moved to ``guess*(1 -+ spread)`` (``2n + 1`` starts), and
        ``n_random`` points drawn uniformly in ``guess*(1 +- spread)``.
    n_random : int
        Extra random starts (default 0), drawn from ``seed``.
    keep : int
        Number of best-screened starts fitted in full, >= 1 (default 2).
    **kwargs
        Passed to :func:`fit_parameters` (``bounds``, ``fixed``, ``start``, ``inputs``,
        ``absolute_sigma``, tolerances...). Per-sample inputs ``u`` are not supported here.

    Returns
    -------
    FitResult
        The fit with the lowest cost; ``starts`` lists ``(start values, screened cost)`` of every
        start in the design (cost inf where the simulation failed) and ``fits`` the cost reached
        from each start fitted in full.

    Raises
    ------
    ParameterError
        ``spread``, ``keep`` or ``n_random`` out of range, ``u`` given, or every full fit failed.
    """
    import hydronet as hn
    what = "fit_multistart"
    system = check_system(system, what)
    if not 0 < spread < 1:
        raise ParameterError(f"{what}: spread must be in (0, 1), got {spread!r}")
    if int(keep) != keep or keep < 1:
        raise ParameterError(f"{what}: keep must be an integer >= 1, got {keep!r}")
    if int(n_random) != n_random or n_random < 0:
        raise ParameterError(f"{what}: n_random must be an integer >= 0, got {n_random!r}")
    if kwargs.get("u") is not None:
        raise ParameterError(f"{what}: per-sample inputs u are not supported; use fit_parameters")
    tt = check_time(t, what)
    outs = check_outputs(system, list(outputs) if outputs is not None else list(y), what)
    Y = check_series({p: y[p] for p in outs if p in y}, outs, len(tt), what, known=system.outputs)
    paths, guess, _ = check_params(system, params, what, with_sigma=False)
    w = _weights(outs, weights, Y, what)
    # the start design: centre, one parameter at a time to either side, random points
    design = [guess.copy()]
    for j in range(len(paths)):
        for s in (-spread, spread):
            g = guess.copy()
            g[j] *= 1.0 + s
            design.append(g)
    rng = np.random.default_rng(seed)
    for _ in range(int(n_random)):
        design.append(guess * (1.0 + spread * rng.uniform(-1.0, 1.0, len(paths))))
    fixed = dict(kwargs.get("fixed") or {})
    ok = np.isfinite(Y)
    screened = []
    for g in design:
        values = dict(zip(paths, g.tolist()))
        try:
            res = hn.simulate(system, float(tt[-1]), t_start=float(tt[0]), t_eval=tt, params={**fixed, **values},
                              start=kwargs.get("start"), inputs=kwargs.get("inputs"))
            yh = np.column_stack([np.asarray(res[p]) for p in outs])
            r = ((yh - Y) * w)[ok]
            cost = 0.5 * float(r @ r)
        except (HydronetError, RuntimeError):
            cost = float("inf")
        screened.append((values, cost))
    order = np.argsort([c for _, c in screened], kind="stable")
    best: FitResult | None = None
    fits = []
    for i in order[:int(keep)]:
        values, cost = screened[i]
        if not np.isfinite(cost):
            continue
        try:
            fit = fit_parameters(system, tt, {p: y[p] for p in outs}, values, outputs=outs,
                                 weights=dict(zip(outs, w.tolist())), **kwargs)
        except SolverError:
            continue
        fits.append((values, fit.cost))
        if best is None or fit.cost < best.cost:
            best = fit
    if best is None:
        raise ParameterError(f"{what}: no start of the design could be fitted (the simulation failed at all of "
                             f"them); give closer guesses or a smaller spread")
    best.starts = screened
    best.fits = fits
    best.guesses = dict(zip(paths, guess.tolist()))
    return best
