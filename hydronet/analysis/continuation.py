"""Continuation of steady states along one parameter (or external input).

Two methods:

* ``method="natural"`` (default) -- natural-parameter continuation on a requested grid. Each
  point of the branch is solved by :func:`hydronet.steady_state` starting from a predictor built
  from the points already found: the secant through the last two solutions (first-order
  extrapolation in the parameter), or the last solution alone. When the corrector fails, the step
  is retried from the last solution without the secant, then cut into 2, 4, ... sub-steps, and
  finally solved from the start values (a cold restart, flagged as a jump). A point that still
  fails is flagged and the branch goes on from the last good point.
  Natural-parameter continuation cannot pass a fold (turning point) of the branch: beyond it the
  points fail or jump to another branch (flagged in ``Branch.jumps``).

* ``method="arclength"`` -- pseudo-arclength continuation in the scaled unknowns
  ``y = (w, lambda/lambda_scale)`` (``w`` the states and tear variables over their nominal values).
  The tangent is the null vector of the augmented Jacobian ``[J, dF/dlambda]`` (its orientation
  kept by a positive dot product with the previous tangent), the predictor a step ``ds`` along it,
  and the corrector Newton's method on ``[F(y) = 0, tangent . (y - y_k) = ds]``. The step grows
  after easy corrections and is halved after failed ones. Because the parameter is an unknown, the
  branch is followed through its folds (turning points); they are located where the parameter
  component of the tangent changes sign, refined by root finding along the arclength. Hopf
  candidates are intervals where the largest real part of the eigenvalues changes sign while the
  dominant mode is oscillatory on both sides.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Sequence

import casadi as ca
import numpy as np

from ..errors import HydronetError, ParameterError
from ..solvers.initialization import OperatingPoint, _scales, _steady_functions, newton_batch, steady_state

__all__ = ["Branch", "follow_branch", "BranchSet", "follow_branches"]


@dataclass
class Branch:
    """Operating points along a parameter; ``None`` where no steady state was found.

    Attributes
    ----------
    param : str
        The continuation parameter path (a parameter or an external input path).
    values : numpy.ndarray
        Its values, in the order followed: the requested grid for ``method="natural"``; for
        ``method="arclength"`` the value at each point found (the same as ``param_values``).
    points : list of OperatingPoint or None
        One entry per value; ``None`` where the solve failed (never for ``"arclength"``).
    errors : dict of int to str
        Index -> why the point failed.
    jumps : list of int
        Indices where the solution moved much further than the predictor expected, or that were
        found by a cold restart: a fold was probably passed and another branch reached.
    substeps : dict of int to int
        Index -> number of sub-steps needed to reach the point (only when > 1).
    param_values : numpy.ndarray
        Parameter value at each point (NaN where the point failed). With ``"arclength"`` it is
        not monotone: it turns back at each fold.
    method : str
        ``"natural"`` or ``"arclength"``.
    kind : str
        ``"parameter"`` or ``"input"`` (``param`` is a path of ``system.inputs``).
    arclength : numpy.ndarray
        Pseudo-arclength of each point from the first, in scaled units (``"arclength"`` only;
        empty otherwise).
    tangent_param : numpy.ndarray
        Parameter component of the unit tangent at each point, scaled (``"arclength"`` only):
        its sign changes at folds.
    folds : list of int
        Indices ``k`` such that a fold (turning point in the parameter) lies between points ``k``
        and ``k + 1`` (``"arclength"`` only).
    fold_values : numpy.ndarray
        Parameter value at each fold, refined by root finding of the tangent's parameter
        component along the arclength (linear interpolation where the refinement failed).
    fold_points : list of OperatingPoint or None
        Operating point at each refined fold (``None`` where the refinement failed).
    max_real : numpy.ndarray
        Largest real part of the eigenvalues at each point [1/s] (NaN where not computed, see
        ``stability``).
    frequency : numpy.ndarray
        Oscillation frequency of the dominant mode at each point [Hz] (0 for a real mode).
    hopf : list of int
        Indices ``k`` such that a Hopf candidate lies between points ``k`` and ``k + 1``:
        ``max_real`` changes sign and the dominant mode is oscillatory at both points.
    hopf_values : numpy.ndarray
        Parameter value at each Hopf candidate (linear interpolation of ``max_real`` = 0).
    message : str
        Why the continuation stopped (``"arclength"``), e.g. the parameter left the range.
    """

    param: str
    values: np.ndarray
    points: list[OperatingPoint | None]
    errors: dict[int, str] = field(default_factory=dict)
    jumps: list[int] = field(default_factory=list)
    substeps: dict[int, int] = field(default_factory=dict)
    param_values: np.ndarray | None = None
    method: str = "natural"
    kind: str = "parameter"
    arclength: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tangent_param: np.ndarray = field(default_factory=lambda: np.zeros(0))
    folds: list[int] = field(default_factory=list)
    fold_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    fold_points: list[OperatingPoint | None] = field(default_factory=list)
    max_real: np.ndarray | None = None
    frequency: np.ndarray | None = None
    hopf: list[int] = field(default_factory=list)
    hopf_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    message: str = ""

    def __post_init__(self) -> None:
        n = len(self.points)
        if self.param_values is None:
            pv = np.array(self.values, dtype=float, copy=True)
            if len(pv) == n:
                pv[[p is None for p in self.points]] = np.nan
            self.param_values = pv
        if self.max_real is None:
            self.max_real = np.full(n, np.nan)
        if self.frequency is None:
            self.frequency = np.full(n, np.nan)

    @property
    def ok(self) -> np.ndarray:
        """True where an operating point was found."""
        return np.array([p is not None for p in self.points], dtype=bool)

    @property
    def failed(self) -> list[int]:
        """Indices of the points that failed."""
        return [i for i, p in enumerate(self.points) if p is None]

    @property
    def stable(self) -> np.ndarray:
        """True where the point is asymptotically stable (False where failed or not computed)."""
        with np.errstate(invalid="ignore"):
            return np.where(np.isfinite(self.max_real), self.max_real < 0.0, False)

    def __len__(self) -> int:
        return len(self.points)

    def __iter__(self) -> Iterator[OperatingPoint | None]:
        return iter(self.points)

    def __getitem__(self, key: int | str) -> Any:
        """``branch[i]``: the i-th point (or None); ``branch["vol.port.p"]``: that variable along the
        branch (NaN where failed)."""
        if isinstance(key, str):
            return np.array([p[key] if p is not None else np.nan for p in self.points], dtype=float)
        return self.points[key]


def _point(system: Any, t: float, x: np.ndarray, z: np.ndarray) -> OperatingPoint:
    """A bare OperatingPoint used only as a guess for ``steady_state``."""
    return OperatingPoint(system, t, x, z, np.zeros(0), np.zeros(0), 0.0)


_SOLVE_ERRORS = (HydronetError, np.linalg.LinAlgError, ValueError, RuntimeError)


def _kind_of(system: Any, path: str, value: float) -> str:
    """``"parameter"`` or ``"input"``; an unknown path is refused by ``system.param_vector``."""
    if path in system.parameters:
        return "parameter"
    if path in system.inputs:
        return "input"
    system.param_vector({path: value})     # raises ParameterError naming the closest parameters
    raise ParameterError(f"{system.name}: '{path}' is neither a parameter nor an external input")


def _with_value(path: str, kind: str, value: float, params: dict[str, float] | None,
                inputs: dict[str, float] | None) -> tuple[dict[str, float], dict[str, float]]:
    """``(params, inputs)`` with ``path`` set to ``value`` in the right one."""
    pr, inp = dict(params or {}), dict(inputs or {})
    (pr if kind == "parameter" else inp)[path] = float(value)
    return pr, inp


def follow_branch(system: Any, param: str, values: Sequence[float] | np.ndarray, *,
                  params: dict[str, float] | None = None, start: dict[str, float] | None = None,
                  inputs: dict[str, float] | None = None, hold: list[str] | None = None,
                  guess: OperatingPoint | None = None, t: float = 0.0, tol: float = 1e-9,
                  max_halvings: int = 4, jump_factor: float = 10.0, cold_restart: bool = True,
                  callback: Callable[[int, OperatingPoint | None], None] | None = None,
                  method: str = "natural", ds: float | None = None, ds_min: float | None = None,
                  ds_max: float | None = None, max_points: int = 500,
                  stability: bool | None = None) -> Branch:
    """Follow the steady state of ``system`` while ``param`` runs through ``values``.

    Parameters
    ----------
    system : System
        From :func:`hydronet.compile`.
    param : str
        Parameter path to vary (unit as declared, e.g. Pa for a supply pressure), or the path of
        an external input (``system.inputs``; its value is then passed as ``inputs=``).
    values : array_like
        ``"natural"``: parameter values in the order to follow (monotone for a meaningful secant
        predictor). ``"arclength"``: the branch starts at ``values[0]`` and is followed, through
        folds, until the parameter leaves the interval spanned by ``values`` (the last point is
        placed on that end); ``values[1] - values[0]`` sets the first step and the direction.
    params : dict, optional
        Other parameter overrides, fixed along the branch.
    start : dict, optional
        Start guesses of the first point (as for ``steady_state``).
    inputs : dict, optional
        Values of the external inputs.
    hold : list of str, optional
        States held at their start (passed to ``steady_state``).
    guess : OperatingPoint, optional
        Solution to start the first point from (overrides ``start``).
    t : float
        Time at which inputs are evaluated [s].
    tol : float
        Residual tolerance of each solve (row-scaled, as in ``steady_state``).
    max_halvings : int
        ``"natural"``: a failed step is retried with up to ``2**max_halvings`` sub-steps.
    cold_restart : bool
        ``"natural"``: when every continuation step failed, try once more from the start values
        (``start``, ``guess``); such a point is listed in ``Branch.jumps`` since it may lie on
        another branch.
    jump_factor : float
        ``"natural"``: a point is flagged in ``Branch.jumps`` when its distance to the predictor
        (in nominal units) exceeds ``jump_factor`` times the step just taken (and 1e-3).
    callback : callable, optional
        ``callback(index, point_or_None)`` after each point (progress reporting).
    method : str
        ``"natural"`` (default): natural-parameter continuation on the grid ``values``; stops at
        folds. ``"arclength"``: pseudo-arclength continuation through folds (see the module
        docstring).
    ds : float, optional
        ``"arclength"``: first step in scaled arclength (states over their nominal values, the
        parameter over ``|values[-1] - values[0]|``). Default: the first grid step
        ``|values[1] - values[0]|`` in these units.
    ds_min : float, optional
        ``"arclength"``: smallest step; the continuation stops when a step this small fails.
        Default ``1e-6 * ds``.
    ds_max : float, optional
        ``"arclength"``: largest step. Default ``4 * ds``.
    max_points : int
        ``"arclength"``: at most this many points.
    stability : bool, optional
        Compute the eigenvalues at every point (``Branch.max_real``, ``Branch.frequency``) and
        the Hopf candidates. Default: True for ``"arclength"``, False for ``"natural"``.

    Returns
    -------
    Branch

    Raises
    ------
    ParameterError
        Unknown parameter / input path, or an unknown ``method``.
    InitializationError
        ``"arclength"``: no steady state at ``values[0]``.
    """
    vals = np.asarray(values, dtype=float).ravel()
    kind = _kind_of(system, param, float(vals[0]) if len(vals) else 0.0)
    if method == "natural":
        br = _natural(system, param, kind, vals, params, start, inputs, hold, guess, t, tol, max_halvings,
                      jump_factor, cold_restart, callback)
        if stability:
            _stability(system, br)
        return br
    if method == "arclength":
        br = _arclength(system, param, kind, vals, params, start, inputs, hold, guess, t, tol, callback,
                        ds, ds_min, ds_max, max_points)
        if stability is None or stability:
            _stability(system, br)
        return br
    raise ParameterError(f"follow_branch: unknown method '{method}' (use 'natural' or 'arclength')")


def _natural(system, param, kind, values, params, start, inputs, hold, guess, t, tol, max_halvings,
             jump_factor, cold_restart, callback) -> Branch:
    vals = np.asarray(values, dtype=float).ravel()
    xn = np.where(np.asarray(system.x_nominal) > 0, system.x_nominal, 1.0)
    zn = np.where(np.asarray(system.z_nominal) > 0, system.z_nominal, 1.0)
    scale = np.concatenate([xn, zn])
    nx = system.nx

    def solve(lam: float, w_guess: np.ndarray | None) -> OperatingPoint:
        pr, inp = _with_value(param, kind, lam, params, inputs)
        g = None if w_guess is None else _point(system, t, w_guess[:nx], w_guess[nx:])
        if g is None and guess is not None:
            g = guess
        return steady_state(system, params=pr, start=start, inputs=inp, guess=g, t=t, tol=tol, hold=hold)

    points: list[OperatingPoint | None] = []
    errors: dict[int, str] = {}
    jumps: list[int] = []
    substeps: dict[int, int] = {}
    restarted: list[int] = []
    hist: list[tuple[float, np.ndarray]] = []   # last consecutive good points (lambda, w)

    for k, lam in enumerate(vals):
        op, why, pred, n_sub, cold = _natural_step(solve, float(lam), hist, None, max_halvings, cold_restart)
        if n_sub:
            substeps[k] = n_sub
        if cold:
            restarted.append(k)
        if op is None:
            points.append(None)
            errors[k] = why or "no steady state found"
            hist = hist[-1:]                     # no secant across a gap
        else:
            w = np.concatenate([op.x, op.z])
            if restarted and restarted[-1] == k:
                jumps.append(k)
            elif pred is not None and hist:
                step = np.max(np.abs(w - hist[-1][1]) / scale)
                miss = np.max(np.abs(w - pred) / scale)
                prev_step = (np.max(np.abs(hist[-1][1] - hist[-2][1]) / scale) if len(hist) >= 2 else step)
                if miss > jump_factor * max(prev_step, 1e-3) and step > jump_factor * max(prev_step, 1e-3):
                    jumps.append(k)
            points.append(op)
            hist = (hist + [(float(lam), w)])[-2:]
        if callback is not None:
            callback(k, points[-1])
    return Branch(param, vals, points, errors, jumps, substeps, kind=kind)


def _predictor(hist: list[tuple[float, np.ndarray]], lam: float) -> np.ndarray | None:
    """Secant through the last two good points, or the last one, or None (no history)."""
    if len(hist) >= 2:
        (l0, w0), (l1, w1) = hist[-2], hist[-1]
        return w1 + (w1 - w0) * ((lam - l1) / (l1 - l0)) if l1 != l0 else w1
    return hist[-1][1] if hist else None


def _natural_step(solve: Callable[[float, np.ndarray | None], OperatingPoint], lam: float,
                  hist: list[tuple[float, np.ndarray]], failed_first: str | None, max_halvings: int,
                  cold_restart: bool) -> tuple[OperatingPoint | None, str, np.ndarray | None, int, bool]:
    """One point of natural-parameter continuation: predictor, plain previous solution, sub-steps,
    cold restart, in that order.

    ``hist`` holds the last good points ``(lambda, w)`` (``w = (x, z)``, physical units);
    ``failed_first`` is the error of a first try from the predictor made elsewhere (a batched
    Newton solve), which is then retried here with ``steady_state`` all the same.

    Returns ``(op or None, why it failed, predictor, sub-steps used (0: none), cold restart used)``.
    """
    op: OperatingPoint | None = None
    why = failed_first or ""
    pred = _predictor(hist, lam)
    tries = [pred] if pred is not None else [None]
    if len(hist) >= 2:
        tries.append(hist[-1][1])            # plain previous solution
    for g in tries:
        try:
            return solve(lam, g), "", pred, 0, False
        except _SOLVE_ERRORS as exc:
            why = str(exc)
    if hist:
        # sub-steps from the last good point
        l_prev, w_prev = hist[-1]
        for h in range(1, max_halvings + 1):
            n_sub = 2 ** h
            w_here, lam_here, w_before, lam_before = w_prev, l_prev, None, None
            try:
                for j in range(1, n_sub + 1):
                    lam_j = l_prev + (lam - l_prev) * j / n_sub
                    g = w_here
                    if w_before is not None and lam_here != lam_before:
                        g = w_here + (w_here - w_before) * ((lam_j - lam_here) / (lam_here - lam_before))
                    opj = solve(lam_j, g)
                    w_before, lam_before = w_here, lam_here
                    w_here, lam_here = np.concatenate([opj.x, opj.z]), lam_j
                return opj, "", pred, n_sub, False
            except _SOLVE_ERRORS as exc:
                why = str(exc)
    if cold_restart and hist:
        # last resort: a cold start from the start values (may land on another branch)
        try:
            return solve(lam, None), "", pred, 0, True
        except _SOLVE_ERRORS as exc:
            why = str(exc)
    return op, why, pred, 0, False


# --------------------------------------------------------------------------------------------
# many branches at once (the lines of a stability map)


@dataclass
class BranchSet:
    """``L`` branches followed along the same parameter values, as arrays.

    Attributes
    ----------
    param : str
        The continuation path (a parameter or an external input).
    values : numpy.ndarray
        Its values, shape ``(n,)``.
    ok : numpy.ndarray of bool
        Shape ``(L, n)``: an operating point was found.
    x, z, p, u : numpy.ndarray
        States, tear variables, parameter and input vectors, shapes ``(L, n, nx)`` and so on
        (physical units; NaN states where not ok).
    rank_deficiency : numpy.ndarray of int
        As ``OperatingPoint.rank_deficiency``; -1 where not ok.
    errors : list of dict of int to str
        Per branch: index -> why the point failed.
    fallbacks : int
        Points the batched Newton solve did not settle, solved one at a time by ``steady_state``
        (with the sub-step and restart strategy of :func:`follow_branch`).
    """

    param: str
    values: np.ndarray
    ok: np.ndarray
    x: np.ndarray
    z: np.ndarray
    p: np.ndarray
    u: np.ndarray
    rank_deficiency: np.ndarray
    errors: list[dict[int, str]]
    fallbacks: int = 0


def follow_branches(system: Any, param: str, values: Sequence[float] | np.ndarray,
                    lines: Sequence[tuple[dict[str, float], dict[str, float]]], *,
                    start: dict[str, float] | None = None, hold: list[str] | None = None, t: float = 0.0,
                    tol: float = 1e-9, max_halvings: int = 4, cold_restart: bool = True) -> BranchSet:
    """Natural-parameter continuation of several branches along ``param``, solved together.

    Branch ``l`` has the other parameters and inputs ``lines[l] = (params, inputs)``. At each
    value every branch's point is solved by one batched Newton iteration
    (:func:`hydronet.solvers.initialization.newton_batch`) from the predictor of
    :func:`follow_branch` (secant through the last two points, the last point, or the start
    values); a point it does not settle gets the full strategy of ``follow_branch``
    (``steady_state`` from the predictor and the previous point, sub-steps, cold restart). A
    branch's points do not depend on which other branches share the batch.

    Parameters
    ----------
    system : System
    param : str
        Parameter or external-input path followed.
    values : array_like
        Its values, in order.
    lines : sequence of (dict, dict)
        Parameter and input overrides of each branch (range-checked here at ``values[0]`` only:
        the caller checks the grid).
    start, hold, t, tol, max_halvings, cold_restart
        As for :func:`follow_branch`.

    Returns
    -------
    BranchSet
    """
    vals = np.asarray(values, dtype=float).ravel()
    n, L = len(vals), len(lines)
    kind = _kind_of(system, param, float(vals[0]) if n else 0.0)
    index = system.parameters.index(param) if kind == "parameter" else system.inputs.index(param)
    nx, nz = system.nx, system.nz
    nw = nx + nz
    scale = _scales(system)
    P0 = np.array([system.param_vector(_with_value(param, kind, vals[0], pr, inp)[0]) if n else
                   system.param_vector(pr) for pr, inp in lines]).reshape(L, -1)
    U0 = np.array([system.input_vector(_with_value(param, kind, vals[0], pr, inp)[1]) if n else
                   system.input_vector(inp) for pr, inp in lines]).reshape(L, -1)
    w_cold = np.concatenate([system.x_start(None, start), system.z_guess(start)])
    ok = np.zeros((L, n), dtype=bool)
    W = np.full((L, n, nw), np.nan)
    Pk = np.repeat(P0[:, None, :], n, axis=1)
    Uk = np.repeat(U0[:, None, :], n, axis=1)
    (Pk if kind == "parameter" else Uk)[:, :, index] = vals[None, :]
    rd = np.full((L, n), -1, dtype=int)
    errors: list[dict[int, str]] = [{} for _ in range(L)]
    hists: list[list[tuple[float, np.ndarray]]] = [[] for _ in range(L)]
    fallbacks = 0
    for k, lam in enumerate(vals):
        lam = float(lam)
        pred = np.array([_predictor(h, lam) if h else w_cold for h in hists]).reshape(L, nw)
        sol = newton_batch(system, pred / scale, Pk[:, k], Uk[:, k], t=t, tol=tol, hold=hold)
        w_phys = sol.w * scale
        for li in range(L):
            if sol.ok[li]:
                w, rd[li, k] = w_phys[li], sol.rank_deficiency[li]
            else:
                fallbacks += 1
                pr, inp = lines[li]

                def solve(lv: float, w_guess: np.ndarray | None, pr=pr, inp=inp) -> OperatingPoint:
                    prv, inpv = _with_value(param, kind, lv, pr, inp)
                    g = None if w_guess is None else _point(system, t, w_guess[:nx], w_guess[nx:])
                    return steady_state(system, params=prv, start=start, inputs=inpv, guess=g, t=t, tol=tol,
                                        hold=hold)
                op, why, _, _, _ = _natural_step(solve, lam, hists[li], "batched Newton did not converge",
                                                 max_halvings, cold_restart)
                if op is None:
                    errors[li][k] = why or "no steady state found"
                    hists[li] = hists[li][-1:]     # no secant across a gap
                    continue
                w, rd[li, k] = np.concatenate([op.x, op.z]), op.rank_deficiency
            ok[li, k] = True
            W[li, k] = w
            hists[li] = (hists[li] + [(lam, w)])[-2:]
    return BranchSet(param, vals, ok, W[:, :, :nx], W[:, :, nx:], Pk, Uk, rd, errors, fallbacks)


# --------------------------------------------------------------------------------------------
# pseudo-arclength continuation


def _branch_functions(system: Any, kind: str, index: int):
    """``(prob, F, J, F_lambda)``: the scaled steady-state functions of ``steady_state`` and the
    derivative of F in one parameter or input (CasADi, in ``system.cache``)."""
    prob, F, J = _steady_functions(system)

    def build() -> ca.Function:
        t, xs, zs, p, u = prob.sym
        w = ca.vertcat(xs, zs)
        expr = ca.vertcat(prob.ode_s, prob.alg_s)
        sym = p[index] if kind == "parameter" else u[index]
        return ca.Function("F_lambda", [w, t, p, u], [ca.jacobian(expr, sym)])
    return prob, F, J, system.cache.get(("branch_derivative", kind, index), build)


def _null_tangent(J: np.ndarray, L: np.ndarray, prev: np.ndarray | None, direction: float) -> np.ndarray:
    """Unit null vector of the augmented Jacobian ``[J, L]``, oriented along ``prev`` (or so that its
    parameter component has the sign of ``direction`` when there is no previous tangent)."""
    A = np.column_stack([J, L])
    vt = np.linalg.svd(A, full_matrices=True)[2]
    tau = vt[-1]
    ref = float(tau @ prev) if prev is not None else float(tau[-1] * direction)
    return -tau if ref < 0 else tau


def _arclength(system, param, kind, vals, params, start, inputs, hold, guess, t, tol, callback,
               ds, ds_min, ds_max, max_points) -> Branch:
    if len(vals) < 2 or vals[0] == vals[-1] or not np.all(np.isfinite(vals)):
        raise ParameterError("follow_branch: method='arclength' needs finite values with values[0] != values[-1] "
                             "(start and end of the parameter range)")
    lo, hi = float(np.min(vals)), float(np.max(vals))
    # range check of both ends with the real System (the points in between are not checked again)
    for v in (lo, hi):
        pr, inp = _with_value(param, kind, v, params, inputs)
        system.param_vector(pr)
        system.input_vector(inp)
    lam_scale = abs(float(vals[-1] - vals[0]))
    first_step = float(vals[1] - vals[0]) if vals[1] != vals[0] else float(vals[-1] - vals[0])
    direction = np.sign(first_step)
    h = abs(first_step) / lam_scale if ds is None else float(ds)
    if not h > 0:
        raise ParameterError("follow_branch: ds must be > 0")
    h_min = 1e-6 * h if ds_min is None else float(ds_min)
    h_max = 4.0 * h if ds_max is None else float(ds_max)
    index = system.parameters.index(param) if kind == "parameter" else system.inputs.index(param)
    prob, Ff, Jf, Lf = _branch_functions(system, kind, index)

    pr0, inp0 = _with_value(param, kind, vals[0], params, inputs)
    first = steady_state(system, params=pr0, start=start, inputs=inp0, guess=guess, t=t, tol=tol, hold=hold)
    p_base = np.array(first.p, dtype=float)
    u_base = np.array(first.u, dtype=float)
    nx, nz = system.nx, system.nz
    held = np.array(system.fixed_mask(), dtype=bool)
    for path in hold or []:
        held[system.state_of(path)[0]] = True
    free = np.concatenate([~held, np.ones(nz, dtype=bool)])
    w_full = np.concatenate([first.x / prob.xn, first.z / prob.zn])
    names = [n for n, keep in zip(list(system.states) + list(system.algebraics), free) if keep]

    def vectors(lam: float) -> tuple[np.ndarray, np.ndarray]:
        p, u = p_base.copy(), u_base.copy()
        (p if kind == "parameter" else u)[index] = lam
        return p, u

    def full(y: np.ndarray) -> np.ndarray:
        w = w_full.copy()
        w[free] = y[:-1]
        return w

    def evaluate(y: np.ndarray):
        p, u = vectors(y[-1] * lam_scale)
        w = full(y)
        F = np.array(Ff(w, t, p, u)).ravel()[free]
        J = np.array(Jf(w, t, p, u))[np.ix_(free, free)]
        L = np.array(Lf(w, t, p, u)).ravel()[free] * lam_scale
        return F, J, L

    def scaled_residual(F: np.ndarray, J: np.ndarray) -> np.ndarray:
        rn = np.linalg.norm(J, axis=1)
        return np.abs(F) / np.where(rn > 0, rn, 1.0)

    def correct(y: np.ndarray, c: np.ndarray, d: float, max_iter: int = 12):
        """Newton on ``[F(y) = 0, c . y = d]``; ``(y, iterations, F, J, L)`` or None."""
        y = y.copy()
        for it in range(max_iter + 1):
            try:
                F, J, L = evaluate(y)
            except RuntimeError:
                return None
            if not (np.all(np.isfinite(F)) and np.all(np.isfinite(J)) and np.all(np.isfinite(L))):
                return None
            g = float(c @ y - d)
            if scaled_residual(F, J).max(initial=0.0) <= tol and abs(g) <= 1e-10 * max(1.0, abs(d)):
                return y, it, F, J, L
            if it == max_iter:
                return None
            M = np.vstack([np.column_stack([J, L]), c])
            try:
                dy = np.linalg.solve(M, -np.concatenate([F, [g]]))
            except np.linalg.LinAlgError:
                return None
            if not np.all(np.isfinite(dy)):
                return None
            y = y + dy
        return None

    def make_point(y: np.ndarray, F: np.ndarray, J: np.ndarray) -> OperatingPoint:
        w = full(y)
        x, z = w[:nx] * prob.xn, w[nx:] * prob.zn
        p, u = vectors(y[-1] * lam_scale)
        sv = np.linalg.svd(J)
        s_vals = sv[1]
        smax = s_vals.max(initial=0.0)
        deficiency = int(np.sum(s_vals <= 1e-10 * max(smax, 1e-300)))
        dirs = []
        for vec in (sv[2][-deficiency:] if deficiency else []):
            big = np.abs(vec) > 0.1 * np.abs(vec).max()
            dirs.append([n for n, b in zip(names, big) if b])
        yv = np.array(system.f_out(t, x, z, p, u)).ravel()
        return OperatingPoint(system, t, x, z, p, u, float(scaled_residual(F, J).max(initial=0.0)), deficiency,
                              dirs, dict(zip(system.outputs, yv)))

    y = np.concatenate([w_full[free], [vals[0] / lam_scale]])
    F, J, L = evaluate(y)
    tau = _null_tangent(J, L, None, direction)
    ys, taus, arc = [y], [tau], [0.0]
    points: list[OperatingPoint | None] = [first]
    if callback is not None:
        callback(0, first)
    e_lam = np.zeros(len(y))
    e_lam[-1] = 1.0
    message = f"max_points ({max_points}) reached"
    while len(points) < max_points:
        lam_pred = (y[-1] + h * tau[-1]) * lam_scale
        end = None
        if lam_pred > hi or lam_pred < lo:
            end = hi if lam_pred > hi else lo
            frac = (end / lam_scale - y[-1]) / tau[-1]
            res = correct(y + frac * tau, e_lam, end / lam_scale)
        else:
            res = correct(y + h * tau, tau, float(tau @ y) + h)
        tnew = None
        if res is not None:
            y_new = res[0]
            ok_dist = np.linalg.norm(y_new - y) <= 2.0 * h
            if ok_dist:
                try:
                    tnew = _null_tangent(res[3], res[4], tau, direction)
                except np.linalg.LinAlgError:
                    tnew = None
            if tnew is not None and float(tnew @ tau) < 0.5 and h > h_min:
                tnew = None                      # the tangent turned too much: step too long
        if tnew is None:
            if h <= h_min:
                message = (f"step below ds_min at {param} = {y[-1] * lam_scale:.6g}: the branch could not be "
                           "followed further")
                break
            h = max(0.5 * h, h_min)
            continue
        y_new, nit, F, J, L = res
        arc.append(arc[-1] + float(np.linalg.norm(y_new - y)))
        ys.append(y_new)
        taus.append(tnew)
        points.append(make_point(y_new, F, J))
        if callback is not None:
            callback(len(points) - 1, points[-1])
        y, tau = y_new, tnew
        if end is not None:
            message = f"reached the end of the range ({param} = {end:.6g})"
            break
        if nit <= 3:
            h = min(1.5 * h, h_max)
        elif nit >= 7:
            h = max(0.5 * h, h_min)

    lam = np.array([yy[-1] * lam_scale for yy in ys])
    tp = np.array([tt[-1] for tt in taus])
    folds, fold_values, fold_points = [], [], []
    for k in range(len(ys) - 1):
        if tp[k] * tp[k + 1] < 0:
            folds.append(k)
            val, op = _refine_fold(ys[k], taus[k], ys[k + 1], correct, evaluate, direction, lam_scale, make_point)
            if val is None:
                val = float(max(lam[k], lam[k + 1]) if tp[k] > 0 else min(lam[k], lam[k + 1]))
            fold_values.append(val)
            fold_points.append(op)
    return Branch(param, lam.copy(), points, param_values=lam, method="arclength", kind=kind,
                  arclength=np.array(arc), tangent_param=tp, folds=folds,
                  fold_values=np.array(fold_values, dtype=float), fold_points=fold_points, message=message)


def _refine_fold(y0, tau0, y1, correct, evaluate, direction, lam_scale, make_point):
    """Fold between two points: root of the tangent's parameter component along the arclength
    (Brent's method on the offset ``s`` of the constraint ``tau0 . (y - y0) = s``)."""
    from scipy.optimize import brentq

    s1 = float(tau0 @ (y1 - y0))
    cache: dict[float, Any] = {}

    def phi(s: float) -> float:
        res = correct(y0 + s * tau0, tau0, float(tau0 @ y0) + s)
        if res is None:
            raise RuntimeError("corrector failed")
        cache[s] = res
        return float(_null_tangent(res[3], res[4], tau0, direction)[-1])

    try:
        a, b = phi(0.0), phi(s1)
        if a * b > 0:
            return None, None
        root = brentq(phi, 0.0, s1, xtol=1e-12 * max(abs(s1), 1e-300), rtol=1e-14, maxiter=100)
        res = cache.get(root)
        if res is None:
            phi(root)
            res = cache[root]
    except (RuntimeError, ValueError, np.linalg.LinAlgError):
        return None, None
    return float(res[0][-1] * lam_scale), make_point(res[0], res[2], res[3])


# --------------------------------------------------------------------------------------------
# eigenvalues along a branch


def _stability(system: Any, br: Branch) -> None:
    """Fill ``max_real``, ``frequency``, ``hopf``, ``hopf_values`` of a branch in place."""
    from .linearize import linearize
    n = len(br.points)
    mr, fr = np.full(n, np.nan), np.full(n, np.nan)
    for k, op in enumerate(br.points):
        if op is None:
            continue
        try:
            modes = linearize(system, op, inputs=[], outputs=[]).eig()
        except (np.linalg.LinAlgError, ValueError):
            continue
        dom = modes.dominant
        mr[k] = modes.max_real
        fr[k] = dom.frequency if dom is not None else 0.0
    hopf, hv = [], []
    lam = br.param_values
    for k in range(n - 1):
        a, b = mr[k], mr[k + 1]
        if (np.isfinite(a) and np.isfinite(b) and (a < 0) != (b < 0) and fr[k] > 0 and fr[k + 1] > 0):
            hopf.append(k)
            hv.append(float(lam[k] + (lam[k + 1] - lam[k]) * a / (a - b)) if a != b else float(lam[k]))
    br.max_real, br.frequency = mr, fr
    br.hopf, br.hopf_values = hopf, np.array(hv, dtype=float)
