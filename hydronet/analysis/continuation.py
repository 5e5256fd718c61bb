"""Natural-parameter continuation of steady states along one parameter.

Each point of the branch is solved by :func:`hydronet.steady_state` starting from a predictor built
from the points already found: the secant through the last two solutions (first-order
extrapolation in the parameter), or the last solution alone. When the corrector fails, the step is
retried from the last solution without the secant, then cut into 2, 4, ... sub-steps, and finally
solved from the start values (a cold restart, flagged as a jump). A point that still fails is
flagged and the branch goes on from the last good point.

Natural-parameter continuation cannot pass a fold (turning point) of the branch: beyond it the
points fail or jump to another branch (flagged in ``Branch.jumps``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Sequence

import numpy as np

from ..errors import HydronetError
from ..solvers.initialization import OperatingPoint, steady_state

__all__ = ["Branch", "follow_branch"]


@dataclass
class Branch:
    """Operating points along a parameter; ``None`` where no steady state was found.

    Attributes
    ----------
    param : str
        The continuation parameter path.
    values : numpy.ndarray
        Its values, in the order followed.
    points : list of OperatingPoint or None
        One entry per value; ``None`` where the solve failed.
    errors : dict of int to str
        Index -> why the point failed.
    jumps : list of int
        Indices where the solution moved much further than the predictor expected, or that were
        found by a cold restart: a fold was probably passed and another branch reached.
    substeps : dict of int to int
        Index -> number of sub-steps needed to reach the point (only when > 1).
    """

    param: str
    values: np.ndarray
    points: list[OperatingPoint | None]
    errors: dict[int, str] = field(default_factory=dict)
    jumps: list[int] = field(default_factory=list)
    substeps: dict[int, int] = field(default_factory=dict)

    @property
    def ok(self) -> np.ndarray:
        """True where an operating point was found."""
        return np.array([p is not None for p in self.points], dtype=bool)

    @property
    def failed(self) -> list[int]:
        """Indices of the points that failed."""
        return [i for i, p in enumerate(self.points) if p is None]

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


def follow_branch(system: Any, param: str, values: Sequence[float] | np.ndarray, *,
                  params: dict[str, float] | None = None, start: dict[str, float] | None = None,
                  inputs: dict[str, float] | None = None, hold: list[str] | None = None,
                  guess: OperatingPoint | None = None, t: float = 0.0, tol: float = 1e-9,
                  max_halvings: int = 4, jump_factor: float = 10.0, cold_restart: bool = True,
                  callback: Callable[[int, OperatingPoint | None], None] | None = None) -> Branch:
    """Follow the steady state of ``system`` while ``param`` runs through ``values``.

    Parameters
    ----------
    system : System
        From :func:`hydronet.compile`.
    param : str
        Parameter path to vary (unit as declared, e.g. Pa for a supply pressure).
    values : array_like
        Parameter values in the order to follow (monotone for a meaningful secant predictor).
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
        Residual tolerance of each solve (see ``steady_state``).
    max_halvings : int
        A failed step is retried with up to ``2**max_halvings`` sub-steps.
    cold_restart : bool
        When every continuation step failed, try once more from the start values (``start``,
        ``guess``); such a point is listed in ``Branch.jumps`` since it may lie on another branch.
    jump_factor : float
        A point is flagged in ``Branch.jumps`` when its distance to the predictor (in nominal
        units) exceeds ``jump_factor`` times the step just taken (and 1e-3).
    callback : callable, optional
        ``callback(index, point_or_None)`` after each point (progress reporting).

    Returns
    -------
    Branch
    """
    vals = np.asarray(values, dtype=float).ravel()
    base = dict(params or {})
    if param not in system.parameters:
        # let the system name the closest parameters
        system.param_vector({param: float(vals[0]) if len(vals) else 0.0})
    xn = np.where(np.asarray(system.x_nominal) > 0, system.x_nominal, 1.0)
    zn = np.where(np.asarray(system.z_nominal) > 0, system.z_nominal, 1.0)
    scale = np.concatenate([xn, zn])
    nx = system.nx

    def solve(lam: float, w_guess: np.ndarray | None) -> OperatingPoint:
        pr = dict(base)
        pr[param] = lam
        g = None if w_guess is None else _point(system, t, w_guess[:nx], w_guess[nx:])
        if g is None and guess is not None:
            g = guess
        return steady_state(system, params=pr, start=start, inputs=inputs, guess=g, t=t, tol=tol, hold=hold)

    points: list[OperatingPoint | None] = []
    errors: dict[int, str] = {}
    jumps: list[int] = []
    substeps: dict[int, int] = {}
    restarted: list[int] = []
    hist: list[tuple[float, np.ndarray]] = []   # last consecutive good points (lambda, w)

    for k, lam in enumerate(vals):
        op: OperatingPoint | None = None
        why = ""
        pred = None
        if len(hist) >= 2:
            (l0, w0), (l1, w1) = hist[-2], hist[-1]
            pred = w1 + (w1 - w0) * ((lam - l1) / (l1 - l0)) if l1 != l0 else w1
        elif hist:
            pred = hist[-1][1]
        tries = [pred] if pred is not None else [None]
        if len(hist) >= 2:
            tries.append(hist[-1][1])            # plain previous solution
        for g in tries:
            try:
                op = solve(lam, g)
                break
            except (HydronetError, np.linalg.LinAlgError, ValueError, RuntimeError) as exc:
                why = str(exc)
        if op is None and hist:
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
                    op = opj
                    substeps[k] = n_sub
                    break
                except (HydronetError, np.linalg.LinAlgError, ValueError, RuntimeError) as exc:
                    why = str(exc)
        if op is None and cold_restart and hist:
            # last resort: a cold start from the start values (may land on another branch)
            try:
                op = solve(lam, None)
                restarted.append(k)
            except (HydronetError, np.linalg.LinAlgError, ValueError, RuntimeError) as exc:
                why = str(exc)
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
    return Branch(param, vals, points, errors, jumps, substeps)
