"""Parameter sweeps and stability maps over one or two parameters or external inputs, in parallel.

A map is cut into *lines*: for each value of the other parameter, the steady state is followed
along one parameter (``follow``) by natural-parameter continuation, and at every point the
system is linearized and its eigenvalues computed. The lines are independent; they are solved in
blocks of up to ``_BLOCK_LINES`` lines together: one batched Newton solve per followed value for
all lines of the block (:func:`~hydronet.analysis.continuation.follow_branches`, the strategy of
:func:`~hydronet.analysis.follow_branch` for the points it does not settle), one mapped
Jacobian call and one stacked eigen-solve for all points
(:func:`~hydronet.analysis.linearize.state_matrices`,
:func:`~hydronet.analysis.linearize.dominant_modes`) and Brent's method on every boundary
crossing in lockstep. Blocks run in this process, on a local process pool or on a Dask cluster
(``client=``); a line's result does not depend on its block or where the block ran.

Workers get the pickled System (serialized CasADi functions plus plain data, see
:mod:`hydronet.parallel`), sent once per worker: no recompilation, and user-defined component
classes need not be importable in the workers.
"""
from __future__ import annotations

import sys
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import HydronetError, ParameterError
from ..parallel import run_tasks
from ..util import save_figure
from ..solvers.initialization import OperatingPoint
from .continuation import _kind_of, _with_value, follow_branches

__all__ = ["StabilityMap", "stability_map", "boundary_lines"]



# --------------------------------------------------------------------------------------------
# result


@dataclass
class StabilityMap:
    """Stability of the steady states over a grid of one or two parameters.

    Arrays have the grid's shape ``(n1,)`` or ``(n1, n2)`` (``[i, j]`` is at ``values1[i]``,
    ``values2[j]``) and are NaN where no operating point was found.

    Attributes
    ----------
    axes : list of (str, numpy.ndarray)
        Parameter (or external input) paths and their values.
    follow : str
        The path along which each line was followed by continuation.
    max_real : numpy.ndarray
        Largest real part of the eigenvalues [1/s]; < 0 stable.
    frequency : numpy.ndarray
        Oscillation frequency of the dominant mode [Hz] (0 for a real mode).
    damping : numpy.ndarray
        Damping ratio of the dominant mode [-].
    dominant_state : numpy.ndarray of str
        State with the largest participation in the dominant mode ('' where failed).
    rank_deficiency : numpy.ndarray
        From ``steady_state`` (> 0: a family of equilibria; -1 where failed).
    states : numpy.ndarray
        Steady state at each point, shape grid + (nx,).
    state_names : list of str
    values : dict of str to numpy.ndarray
        Recorded output paths (``outputs=`` argument) at each point.
    failures : dict of tuple to str
        Grid index -> why no operating point was found.
    crossings : numpy.ndarray
        Points ``(value1[, value2])`` where ``max_real = 0`` between two grid points of a line,
        refined by root finding along ``follow`` (empty without ``refine``).
    wall_time : float
        Seconds for the whole map.
    workers : int
        Processes used (0: in this process).
    line_times : numpy.ndarray
        Seconds per line (its block's time shared equally by the block's lines).
    backend : str
        ``"serial"``, ``"processes"`` or ``"dask"``.
    """

    axes: list[tuple[str, np.ndarray]]
    follow: str
    max_real: np.ndarray
    frequency: np.ndarray
    damping: np.ndarray
    dominant_state: np.ndarray
    rank_deficiency: np.ndarray
    states: np.ndarray
    state_names: list[str]
    values: dict[str, np.ndarray] = field(default_factory=dict)
    failures: dict[tuple, str] = field(default_factory=dict)
    crossings: np.ndarray = field(default_factory=lambda: np.zeros((0, 1)))
    wall_time: float = 0.0
    workers: int = 0
    backend: str = "serial"
    line_times: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def _repr_html_(self) -> str:
        from ..notebook import analysis_html
        return analysis_html(self)

    @property
    def shape(self) -> tuple[int, ...]:
        return self.max_real.shape

    @property
    def ok(self) -> np.ndarray:
        """True where an operating point was found."""
        return np.isfinite(self.max_real)

    @property
    def stable(self) -> np.ndarray:
        """True where the operating point is asymptotically stable (False where failed)."""
        with np.errstate(invalid="ignore"):
            return np.where(self.ok, self.max_real < 0.0, False)

    @property
    def time_per_point(self) -> float:
        """Wall time per grid point [s] (all workers together)."""
        return self.wall_time / max(self.max_real.size, 1)

    @property
    def boundary(self) -> list[np.ndarray]:
        """Stable/unstable boundary ``max_real = 0``.

        2-D: contour lines (matplotlib's contour algorithm, ``contourpy``) as arrays of
        ``(value1, value2)`` rows, linear interpolation between grid points, NaN cells left out.
        1-D: one array of the parameter values where ``max_real`` changes sign (the refined
        crossings when available, else linear interpolation).
        """
        if len(self.axes) == 1:
            if len(self.crossings):
                return [np.sort(self.crossings[:, 0])]
            return [_sign_changes_1d(self.axes[0][1], self.max_real)]
        return boundary_lines(self.axes[0][1], self.axes[1][1], self.max_real)

    def summary(self) -> str:
        """A few lines: grid, stable share, failures, boundary, timing."""
        n = self.max_real.size
        ok = int(self.ok.sum())
        lines = [f"stability map over {' x '.join(f'{p} ({len(v)})' for p, v in self.axes)}; followed along {self.follow}",
                 f"  points: {n}, operating points found: {ok}, stable: {int(self.stable.sum())}, "
                 f"unstable: {int((self.ok & ~self.stable).sum())}, failed: {n - ok}",
                 f"  boundary: {len(self.crossings)} refined crossings, {len(self.boundary)} line(s)",
                 f"  {self.backend} with {self.workers} worker(s): {self.wall_time:.3g} s, "
                 f"{1e3 * self.time_per_point:.3g} ms per point"]
        return "\n".join(lines)

    def plot(self, file: str | Path | None = None, *, ax: Any = None, cmap: str = "RdBu_r",
             symlog: bool = True):
        """Colour map of the largest real part with the boundary drawn; failed points marked.

        Parameters
        ----------
        file : str or Path, optional
            Save the figure there (PNG, PDF, ...).
        ax : matplotlib Axes, optional
        cmap : str
            Colormap; the default is centred on 0 (blue stable, red unstable).
        symlog : bool
            Symmetric-log colour scale (real parts span decades in stiff circuits).

        Returns
        -------
        matplotlib.figure.Figure
        """
        import matplotlib
        if file is not None and ax is None:
            matplotlib.use("Agg")
        import matplotlib.colors as mcolors
        import matplotlib.pyplot as plt
        if ax is None:
            fig, ax = plt.subplots(figsize=(7, 5))
        else:
            fig = ax.figure
        (p1, v1) = self.axes[0]
        if len(self.axes) == 1:
            ax.plot(v1, self.max_real, ".-", label="max Re(lambda)")
            ax.axhline(0.0, color="k", lw=0.8)
            for b in self.boundary[0]:
                ax.axvline(b, color="k", ls="--", lw=0.8)
            bad = ~self.ok
            if bad.any():
                ax.plot(v1[bad], np.zeros(bad.sum()), "kx", label="no operating point")
            ax.set_xlabel(p1)
            ax.set_ylabel("max Re(lambda) [1/s]")
            ax.legend(fontsize=8)
        else:
            (p2, v2) = self.axes[1]
            z = np.ma.masked_invalid(self.max_real.T)
            vmax = float(np.nanmax(np.abs(self.max_real))) if self.ok.any() else 1.0
            vmax = vmax if vmax > 0 else 1.0
            norm = (mcolors.SymLogNorm(linthresh=max(vmax * 1e-3, 1e-12), vmin=-vmax, vmax=vmax) if symlog
                    else mcolors.TwoSlopeNorm(0.0, -vmax, vmax))
            mesh = ax.pcolormesh(v1, v2, z, cmap=cmap, norm=norm, shading="nearest")
            fig.colorbar(mesh, ax=ax, label="max Re(lambda) [1/s]")
            for line in self.boundary:
                ax.plot(line[:, 0], line[:, 1], "k-", lw=1.5)
            if len(self.crossings):
                ax.plot(self.crossings[:, 0], self.crossings[:, 1], "k.", ms=3)
            bad = ~self.ok
            if bad.any():
                g1, g2 = np.meshgrid(v1, v2, indexing="ij")
                ax.plot(g1[bad], g2[bad], "kx", ms=4, label="no operating point")
                ax.legend(fontsize=8)
            ax.set_xlabel(p1)
            ax.set_ylabel(p2)
        ax.set_title("stability map (black: max Re(lambda) = 0)")
        fig.tight_layout()
        if file is not None:
            save_figure(fig, file, "the stability map plot")
        return fig


def _sign_changes_1d(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    out = []
    for j in range(len(v) - 1):
        a, b = f[j], f[j + 1]
        if np.isfinite(a) and np.isfinite(b) and (a < 0) != (b < 0):
            out.append(v[j] + (v[j + 1] - v[j]) * a / (a - b) if a != b else v[j])
    return np.array(out)


def boundary_lines(v1: np.ndarray, v2: np.ndarray, f: np.ndarray, level: float = 0.0) -> list[np.ndarray]:
    """Contour lines ``f = level`` of ``f[i, j]`` on the grid ``(v1[i], v2[j])`` (NaN cells masked)."""
    import contourpy
    z = np.ma.masked_invalid(np.asarray(f, dtype=float).T)
    if z.count() == 0:
        return []
    gen = contourpy.contour_generator(np.asarray(v1, float), np.asarray(v2, float), z,
                                      line_type=contourpy.LineType.Separate)
    return [np.asarray(seg) for seg in gen.lines(level) if len(seg) >= 2]


# --------------------------------------------------------------------------------------------
# a block of lines of the map (runs in this process or in a worker)

#: lines solved together (one batched Newton solve per followed value)
_BLOCK_LINES = 64
_REFINE_ERRORS = (HydronetError, np.linalg.LinAlgError, ValueError, RuntimeError)
#: projected seconds of in-process work beyond which ``workers=None`` starts a process pool
_POOL_WORTH_S = 4.0


@dataclass
class _BlockTask:
    indices: list[int]               # indices along the non-followed axis (0 for a 1-D map)
    lines: list[tuple[dict[str, float], dict[str, float]]]    # (params, inputs) per line
    follow: str
    values: np.ndarray
    start: dict[str, float] | None
    hold: list[str] | None
    outputs: list[str]
    refine: bool
    refine_tol: float

    @property
    def n_points(self) -> int:
        return len(self.indices) * len(self.values)


@dataclass
class _LineResult:
    index: int
    max_real: np.ndarray
    frequency: np.ndarray
    damping: np.ndarray
    dominant: list[str]
    rank_deficiency: np.ndarray
    states: np.ndarray
    values: np.ndarray
    errors: dict[int, str]
    crossings: list[float]
    seconds: float


def _outputs_at(system: Any, paths: list[str], x, z, p, u) -> np.ndarray:
    """Recorded outputs at a stack of points, shape ``(N, len(paths))``."""
    n = len(x)
    if not paths or n == 0:
        return np.zeros((n, len(paths)))
    rows = [system.output_index(q) for q in paths]
    f = system.f_out.map(n) if n > 1 else system.f_out
    y = np.array(f(0.0, x.T, z.T, p.T, u.T)).reshape(len(system.outputs), n).T
    return y[:, rows]


def _run_block(system: Any, task: _BlockTask) -> list[_LineResult]:
    """Continuation, linearization and eigenvalues of every point of a block of lines, batched."""
    from .linearize import dominant_modes, state_matrices
    t0 = _time.perf_counter()
    L, n = len(task.indices), len(task.values)
    bs = follow_branches(system, task.follow, task.values, task.lines, start=task.start, hold=task.hold)
    mr, fr, dm = (np.full((L, n), np.nan) for _ in range(3))
    dom_i = np.full((L, n), -1, dtype=int)
    lin_ok = bs.ok.copy()
    errors = [dict(e) for e in bs.errors]
    if bs.ok.any():
        A = state_matrices(system, bs.x[bs.ok], bs.z[bs.ok], bs.p[bs.ok], bs.u[bs.ok])
        fin = np.isfinite(A).all(axis=(1, 2))
        res = [np.full(len(A), np.nan), np.full(len(A), np.nan), np.full(len(A), np.nan), np.full(len(A), -1)]
        if fin.any():
            for r, v in zip(res, dominant_modes(A[fin], system.x_nominal)):
                r[fin] = v
        for arr, r in zip((mr, fr, dm, dom_i), res):
            arr[bs.ok] = r
        bad = np.zeros((L, n), dtype=bool)
        bad[bs.ok] = ~fin
        for li, k in zip(*np.nonzero(bad)):
            errors[li][int(k)] = "linearization failed: singular loop Jacobian g_z or non-finite Jacobian"
        lin_ok &= ~bad
    mr[~lin_ok], fr[~lin_ok], dm[~lin_ok] = np.nan, np.nan, np.nan
    xs = np.where(lin_ok[..., None], bs.x, np.nan)
    ys = np.full((L, n, len(task.outputs)), np.nan)
    if task.outputs and lin_ok.any():
        ys[lin_ok] = _outputs_at(system, task.outputs, bs.x[lin_ok], bs.z[lin_ok], bs.p[lin_ok], bs.u[lin_ok])
    rd = np.where(lin_ok, bs.rank_deficiency, -1)
    names = list(system.states)
    out = []
    crossings = _refine_block(system, task, bs, mr) if task.refine else [[] for _ in task.indices]
    for li, idx in enumerate(task.indices):
        dom = [names[d] if ok and d >= 0 else "" for ok, d in zip(lin_ok[li], dom_i[li])]
        out.append(_LineResult(idx, mr[li], fr[li], dm[li], dom, rd[li], xs[li], ys[li], errors[li], crossings[li], 0.0))
    seconds = (_time.perf_counter() - t0) / max(L, 1)
    for r in out:
        r.seconds = seconds
    return out


def _brent(xa: float, xb: float, xtol: float, rtol: float, maxiter: int):
    """Brent's root finder as a generator: yields the abscissae to evaluate, is sent the function
    values, returns the root (``StopIteration.value``). The same steps as ``scipy.optimize.brentq``
    (its C implementation), so that many roots can be found in lockstep with batched evaluations;
    raises RuntimeError when ``maxiter`` is exceeded, ValueError without a sign change."""
    xpre, xcur = xa, xb
    xblk = fblk = spre = scur = 0.0
    fpre = yield xpre
    fcur = yield xcur
    if fpre == 0:
        return xpre
    if fcur == 0:
        return xcur
    if np.signbit(fpre) == np.signbit(fcur):
        raise ValueError("f(a) and f(b) must have different signs")
    for _ in range(maxiter):
        if fpre != 0 and fcur != 0 and np.signbit(fpre) != np.signbit(fcur):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:                       # interpolate
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:                                  # extrapolate (inverse quadratic)
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):
                spre, scur = scur, stry            # good short step
            else:
                spre = scur = sbis                 # bisect
        else:
            spre = scur = sbis                     # bisect
        xpre, fpre = xcur, fcur
        xcur = xcur + (scur if abs(scur) > delta else (delta if sbis > 0 else -delta))
        fcur = yield xcur
    raise RuntimeError(f"Brent's method did not converge in {maxiter} iterations")


def _refine_block(system: Any, task: _BlockTask, bs: Any, mr: np.ndarray) -> list[list[float]]:
    """Roots of max_real along each line between grid points of opposite sign: Brent's method
    for every crossing of the block in lockstep, each round's evaluations batched (a Newton
    solve warm-started from the crossing's previous solution, ``steady_state`` where that
    fails, then the eigenvalues). A failed refinement falls back to linear interpolation."""
    from ..solvers.initialization import _scales, newton_batch, steady_state
    from .linearize import max_real_parts, state_matrices
    v = task.values
    out: list[list[float]] = [[] for _ in task.indices]
    jobs = []                                   # (line, slot in out[line], generator, w, j)
    for line in range(len(task.indices)):
        for j in range(len(v) - 1):
            a, b = mr[line, j], mr[line, j + 1]
            if not (np.isfinite(a) and np.isfinite(b)) or (a < 0) == (b < 0):
                continue
            if a == 0.0 or b == 0.0:
                out[line].append(float(v[j] if a == 0.0 else v[j + 1]))
                continue
            interp = float(v[j] + (v[j + 1] - v[j]) * a / (a - b))
            out[line].append(interp)
            gen = _brent(float(v[j]), float(v[j + 1]), task.refine_tol * abs(v[j + 1] - v[j]), 1e-12, 60)
            jobs.append([line, len(out[line]) - 1, gen, np.concatenate([bs.x[line, j], bs.z[line, j]]), j, None])
    if not jobs:
        return out
    kind = "parameter" if task.follow in system.parameters else "input"
    col = (system.parameters if kind == "parameter" else system.inputs).index(task.follow)
    scale, nx, size = _scales(system), system.nx, len(jobs)
    for job in jobs:
        job[5] = next(job[2])
    active = list(jobs)
    while active:
        rows = np.arange(size).clip(max=len(active) - 1)        # fixed batch size: pad with the last
        lam = np.array([active[r][5] for r in rows])
        P = np.array([bs.p[active[r][0], active[r][4]] for r in rows])
        U = np.array([bs.u[active[r][0], active[r][4]] for r in rows])
        (P if kind == "parameter" else U)[:, col] = lam
        W0 = np.array([active[r][3] for r in rows]) / scale
        sol = newton_batch(system, W0, P, U, hold=task.hold)
        W = sol.w * scale
        good = sol.ok.copy()
        for r in np.flatnonzero(~sol.ok[:len(active)]):
            line, _, _, w_prev, j, _ = active[r]
            fixed, line_inputs = task.lines[line]
            pr, inp = _with_value(task.follow, kind, float(lam[r]), fixed, line_inputs)
            try:
                op = steady_state(system, params=pr, start=task.start, inputs=inp, hold=task.hold,
                                  guess=OperatingPoint(system, 0.0, w_prev[:nx], w_prev[nx:], P[r], U[r], 0.0))
            except _REFINE_ERRORS:
                continue
            W[r], good[r] = np.concatenate([op.x, op.z]), True
        A = state_matrices(system, W[:, :nx], W[:, nx:], P, U)
        f = np.full(size, np.nan)
        fin = good & np.isfinite(A).all(axis=(1, 2))
        if fin.any():
            f[fin] = max_real_parts(A[fin], system.x_nominal)
        still = []
        for r, job in enumerate(active):
            if not fin[r]:
                continue                         # evaluation failed: keep the interpolation
            job[3] = W[r]
            try:
                job[5] = job[2].send(float(f[r]))
                still.append(job)
            except StopIteration as stop:
                out[job[0]][job[1]] = float(stop.value)
            except (RuntimeError, ValueError):
                pass
        active = still
    return out


# --------------------------------------------------------------------------------------------
# progress


class _Bar:
    """Progress of a map: a callable gets ``(points_done, points_total)``; ``True`` shows a tqdm
    bar on stderr (a plain text bar when tqdm is missing). Display only: the map is the same."""

    def __init__(self, progress: Any, total: int) -> None:
        self.cb = progress if callable(progress) else None
        self.text = progress is True
        self.total, self.done = total, 0
        self.t0 = _time.perf_counter()
        self.bar = None
        if self.text:
            try:
                from tqdm.auto import tqdm
                self.bar = tqdm(total=total, desc="stability map", unit="point", leave=True, file=sys.stderr)
            except ImportError:
                pass

    def step(self, n_points: int) -> None:
        self.done += n_points
        if self.cb is not None:
            self.cb(self.done, self.total)
        if self.bar is not None:
            self.bar.update(n_points)
        elif self.text:
            frac = self.done / max(self.total, 1)
            el = _time.perf_counter() - self.t0
            eta = el / frac - el if frac > 0 else float("nan")
            sys.stderr.write(f"\r  stability map [{'#' * int(40 * frac):<40}] {self.done}/{self.total} points, "
                             f"{el:.1f} s, eta {eta:.1f} s")
            sys.stderr.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.text:
            sys.stderr.write("\n")


# --------------------------------------------------------------------------------------------
# public entry point


def _axis(arg: Mapping[str, Sequence[float]], which: str) -> tuple[str, np.ndarray]:
    if not isinstance(arg, Mapping) or len(arg) != 1:
        raise ParameterError(f"stability_map: {which} axis must be a dict {{parameter or input path: values}} "
                             "with one entry")
    (path, vals), = arg.items()
    v = np.asarray(vals, dtype=float).ravel()
    if len(v) < 1 or not np.all(np.isfinite(v)):
        raise ParameterError(f"stability_map: values of '{path}' must be finite and non-empty")
    return str(path), v


def _validate_grid(system: Any, axes: list[tuple[str, np.ndarray]], kinds: dict[str, str],
                   base: dict[str, float], base_inputs: dict[str, float]) -> None:
    """Check every grid point with the real System (ranges, then the component constraints of
    all points in one call of ``f_check``); the first bad point is re-checked by
    ``system.param_vector`` so that its ``ParameterError`` names the culprit."""
    names = [a[0] for a in axes]

    def point(combo) -> dict[str, float]:
        pr = dict(base)
        for n, v in zip(names, combo):
            if kinds[n] == "parameter":
                pr[n] = float(v)
        return pr

    system.input_vector(base_inputs)
    system.param_vector(base)
    for k, (n, vals) in enumerate(axes):
        firsts = [float(a[1][0]) for a in axes]
        if kinds[n] == "input":
            system.input_vector({**base_inputs, n: float(vals[0])})
            continue
        for v in vals:
            if system.declarations[n].violation(float(v)):
                firsts[k] = float(v)
                system.param_vector(point(firsts))       # raises, naming the path
    if not system.constraints:
        return
    grids = np.meshgrid(*[a[1] for a in axes], indexing="ij")
    combos = np.stack([g.ravel() for g in grids], axis=1)
    P = np.repeat(system.param_vector(base)[None], len(combos), axis=0)
    for k, n in enumerate(names):
        if kinds[n] == "parameter":
            P[:, system.parameters.index(n)] = combos[:, k]
    check = system.f_check.map(len(P)) if len(P) > 1 else system.f_check
    ok = np.asarray(check(P.T), dtype=float).reshape(-1, len(P))
    bad = np.flatnonzero((ok == 0.0).any(axis=0))
    if bad.size:
        system.param_vector(point(combos[bad[0]]))       # raises with the component's message


def stability_map(system: Any, axis1: Mapping[str, Sequence[float]], axis2: Mapping[str, Sequence[float]] | None = None,
                  *, params: dict[str, float] | None = None, start: dict[str, float] | None = None,
                  inputs: dict[str, float] | None = None, hold: list[str] | None = None,
                  follow: str | None = None, outputs: Sequence[str] = (), refine: bool = True,
                  refine_tol: float = 1e-6, workers: int | None = None, client: Any = None,
                  start_method: str = "spawn", progress: "bool | Callable[[int, int], None] | None" = None
                  ) -> StabilityMap:
    """Largest real part of the eigenvalues of the steady states over a 1-D or 2-D parameter grid.

    Parameters
    ----------
    system : System
        From :func:`hydronet.compile`.
    axis1, axis2 : dict
        ``{path: values}`` (one entry each); ``axis2`` omitted for a 1-D map. A path is a
        parameter (``system.parameters``) or an external input (``system.inputs``, an unconnected
        ``RealInput``); an input's value is passed to the solves as ``inputs=`` (overriding
        ``inputs``).
    params : dict, optional
        Other parameter overrides, the same at every point.
    start, inputs, hold : dict, dict, list, optional
        As for :func:`hydronet.steady_state` (start guesses of the first point of each line,
        external input values, held states).
    follow : str, optional
        Axis path along which each line is followed by continuation (default: axis 1's).
    outputs : list of str
        Output paths to record at every point (``StabilityMap.values``).
    refine : bool
        Locate ``max_real = 0`` between grid points along ``follow`` by root finding
        (``StabilityMap.crossings``).
    refine_tol : float
        Tolerance of the refinement, relative to the grid step.
    workers : int, optional
        Worker processes of the local pool; ``0`` runs in this process. Default (None):
        automatic, in this process unless the first block's time projects the rest to more than
        ``_POOL_WORTH_S`` seconds, then the rest on one process per core (a pool's start-up
        costs about a second). Ignored when ``client`` is given.
    client : distributed.Client, optional
        Run the lines on this Dask cluster instead.
    start_method : str
        ``multiprocessing`` start method of the local pool (default ``"spawn"``: no fork of a
        process holding CasADi or Dask threads).
    progress : bool or callable, optional
        ``True``: text bar on stderr; a callable gets ``(points_done, points_total)``.

    Returns
    -------
    StabilityMap

    Raises
    ------
    ParameterError
        Unknown parameter / input path or a value out of range (checked for every grid point before
        any work starts).

    Notes
    -----
    With the default ``"spawn"`` start method a script that calls this with worker processes
    needs the usual ``if __name__ == "__main__":`` guard. Results are identical whatever the
    backend and the number of workers: a line is always computed by the same code from the same
    start values.
    """
    t_start = _time.perf_counter()
    axes = [_axis(axis1, "first")]
    if axis2 is not None:
        axes.append(_axis(axis2, "second"))
        if axes[1][0] == axes[0][0]:
            raise ParameterError("stability_map: the two axes must be different parameters")
    names = [a[0] for a in axes]
    follow = names[0] if follow is None else follow
    if follow not in names:
        raise ParameterError(f"stability_map: follow='{follow}' is not an axis ({', '.join(names)})")
    kinds = {n: _kind_of(system, n, float(v[0])) for n, v in axes}
    base = dict(params or {})
    base_inputs = dict(inputs or {})
    for n in names:
        base.pop(n, None)
        base_inputs.pop(n, None)
    outputs = list(outputs)
    for pth in outputs:
        system.output_index(pth)
    _validate_grid(system, axes, kinds, base, base_inputs)
    inputs = base_inputs

    k_follow = names.index(follow)
    other = [a for a in axes if a[0] != follow]
    fvals = axes[k_follow][1]
    if other:
        opath, ovals = other[0]
        lines = [(i, *_with_value(opath, kinds[opath], float(val), base, inputs)) for i, val in enumerate(ovals)]
    else:
        lines = [(0, base, inputs)]

    def blocks(n_blocks: int) -> list[_BlockTask]:
        n_blocks = max(n_blocks, -(-len(lines) // _BLOCK_LINES))
        return [_BlockTask([ln[0] for ln in part], [(ln[1], ln[2]) for ln in part], follow, fvals, start, hold,
                           outputs, refine, refine_tol)
                for part in (lines[k::n_blocks] for k in range(n_blocks)) if part]

    bar = _Bar(progress, len(lines) * len(fvals))
    step = lambda i, r: bar.step(len(r) * len(fvals))          # noqa: E731
    if client is not None or workers:
        n_par = len(client.scheduler_info().get("workers", {})) if client is not None else int(workers)
        results, backend, n_workers = run_tasks(system, _run_block, blocks(2 * max(n_par, 1)), workers=workers,
                                                client=client, start_method=start_method, on_result=step)
    else:
        results, backend, n_workers = _run_auto(system, blocks(1), workers, start_method, step)
    bar.close()
    flat = [r for block in results for r in block]
    return _assemble(system, axes, follow, k_follow, outputs, flat, _time.perf_counter() - t_start,
                     n_workers, backend)


def _run_auto(system: Any, tasks: list[_BlockTask], workers: int | None, start_method: str,
              step: Callable[[int, Any], None]) -> tuple[list[Any], str, int]:
    """In this process (``workers=0``); for ``workers=None`` the first block in this process, the
    rest on a pool of one process per core when its projected in-process time would exceed
    ``_POOL_WORTH_S`` (the pool's start-up costs about a second)."""
    import os
    results: list[Any] = []
    t0 = _time.perf_counter()
    for k, task in enumerate(tasks):
        results.append(_run_block(system, task))
        step(k, results[-1])
        rest = tasks[k + 1:]
        if workers is None and rest and (os.cpu_count() or 1) > 1:
            done = sum(t.n_points for t in tasks[:k + 1])
            left = sum(t.n_points for t in rest)
            if (_time.perf_counter() - t0) * left / done > _POOL_WORTH_S:
                n = min(os.cpu_count() or 1, len(rest))
                more, backend, n_workers = run_tasks(system, _run_block, rest, workers=n,
                                                     start_method=start_method,
                                                     on_result=step)
                return results + more, backend, n_workers
    return results, "serial", 0


def _assemble(system: Any, axes, follow, k_follow, outputs, results, wall, n_workers, backend) -> StabilityMap:
    shape = tuple(len(a[1]) for a in axes)
    nx = system.nx
    mr = np.full(shape, np.nan)
    fr = np.full(shape, np.nan)
    dm = np.full(shape, np.nan)
    dom = np.full(shape, "", dtype=object)
    rd = np.full(shape, -1, dtype=int)
    xs = np.full(shape + (nx,), np.nan)
    ys = np.full(shape + (len(outputs),), np.nan)
    failures: dict[tuple, str] = {}
    crossings = []
    results = sorted(results, key=lambda r: r.index)
    line_times = np.array([r.seconds for r in results])

    def idx(r: _LineResult, j: Any) -> tuple:
        if len(axes) == 1:
            return (j,)
        return (j, r.index) if k_follow == 0 else (r.index, j)

    for r in results:
        sl = idx(r, slice(None))
        mr[sl], fr[sl], dm[sl], rd[sl] = r.max_real, r.frequency, r.damping, r.rank_deficiency
        xs[sl] = r.states
        ys[sl] = r.values
        for j, name in enumerate(r.dominant):
            dom[idx(r, j)] = name
        for j, msg in sorted(r.errors.items()):
            failures[idx(r, j)] = msg
        for c in r.crossings:
            if len(axes) == 1:
                crossings.append([c])
            else:
                ov = float(axes[1 - k_follow][1][r.index])
                crossings.append([c, ov] if k_follow == 0 else [ov, c])
    cr = np.array(crossings, dtype=float).reshape(-1, len(axes))
    return StabilityMap([(p, v.copy()) for p, v in axes], follow, mr, fr, dm, dom, rd, xs, list(system.states),
                        {p: ys[..., k] for k, p in enumerate(outputs)}, failures, cr, wall, n_workers, backend,
                        line_times)
