"""Parameter sweeps and stability maps over one or two parameters or external inputs, in parallel.

A map is cut into *lines*: for each value of the other parameter, the steady state is followed
along one parameter (``follow``) by natural-parameter continuation
(:func:`~hydronet.analysis.follow_branch`), and at every point the system is linearized and its
eigenvalues computed. Lines are independent and run on a local process pool (default) or on a
Dask cluster (``client=``); the result does not depend on where a line ran.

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

from ..errors import ParameterError
from ..parallel import run_tasks
from .continuation import _kind_of, _with_value, follow_branch
from .linearize import linearize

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
            fig.savefig(file, dpi=120)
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
# one line of the map (runs in a worker)


@dataclass
class _LineTask:
    index: int                       # index along the non-followed axis (0 for a 1-D map)
    follow: str
    values: np.ndarray
    fixed: dict[str, float]
    start: dict[str, float] | None
    inputs: dict[str, float] | None
    hold: list[str] | None
    outputs: list[str]
    refine: bool
    refine_tol: float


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


def _evaluate(system: Any, op: Any) -> tuple[float, float, float, str]:
    modes = linearize(system, op, inputs=[], outputs=[]).eig()
    dom = modes.dominant
    if dom is None:
        return -np.inf, 0.0, 1.0, ""
    return modes.max_real, dom.frequency, dom.damping, dom.states[0] if dom.states else ""


def _run_line(system: Any, task: _LineTask) -> _LineResult:
    t0 = _time.perf_counter()
    n = len(task.values)
    nx = system.nx
    mr = np.full(n, np.nan)
    fr = np.full(n, np.nan)
    dm = np.full(n, np.nan)
    dom = [""] * n
    rd = np.full(n, -1, dtype=int)
    xs = np.full((n, nx), np.nan)
    ys = np.full((n, len(task.outputs)), np.nan)
    branch = follow_branch(system, task.follow, task.values, params=task.fixed, start=task.start,
                           inputs=task.inputs, hold=task.hold)
    errors = dict(branch.errors)
    for j, op in enumerate(branch.points):
        if op is None:
            continue
        try:
            mr[j], fr[j], dm[j], dom[j] = _evaluate(system, op)
        except (np.linalg.LinAlgError, ValueError) as exc:   # singular g_z, say
            errors[j] = f"linearization failed: {exc}"
            continue
        rd[j] = op.rank_deficiency
        xs[j] = op.x
        if task.outputs:
            ys[j] = [op[p] for p in task.outputs]
    crossings: list[float] = []
    if task.refine:
        crossings = _refine(system, task, branch, mr)
    return _LineResult(task.index, mr, fr, dm, dom, rd, xs, ys, errors, crossings, _time.perf_counter() - t0)


def _refine(system: Any, task: _LineTask, branch: Any, mr: np.ndarray) -> list[float]:
    """Root of max_real along the line between grid points of opposite sign (Brent's method,
    each evaluation warm-started from the nearest solution)."""
    from scipy.optimize import brentq

    from ..solvers.initialization import steady_state
    out = []
    v = task.values
    for j in range(len(v) - 1):
        a, b = mr[j], mr[j + 1]
        if not (np.isfinite(a) and np.isfinite(b)) or (a < 0) == (b < 0):
            continue
        if a == 0.0 or b == 0.0:
            out.append(float(v[j] if a == 0.0 else v[j + 1]))
            continue
        guess = {"op": branch.points[j]}
        kind = "parameter" if task.follow in system.parameters else "input"

        def fun(lam: float) -> float:
            pr, inp = _with_value(task.follow, kind, lam, task.fixed, task.inputs)
            op = steady_state(system, params=pr, start=task.start, inputs=inp, guess=guess["op"],
                              hold=task.hold)
            guess["op"] = op
            return _evaluate(system, op)[0]

        try:
            root = brentq(fun, v[j], v[j + 1], xtol=task.refine_tol * abs(v[j + 1] - v[j]), rtol=1e-12, maxiter=60)
        except Exception:   # noqa: BLE001 - a failed refinement falls back to interpolation
            root = v[j] + (v[j + 1] - v[j]) * a / (a - b)
        out.append(float(root))
    return out


# --------------------------------------------------------------------------------------------
# progress


class _Bar:
    def __init__(self, progress: Any, total: int) -> None:
        self.cb = progress if callable(progress) else None
        self.text = progress is True
        self.total, self.done = total, 0
        self.t0 = _time.perf_counter()

    def step(self, n_points: int) -> None:
        self.done += n_points
        if self.cb is not None:
            self.cb(self.done, self.total)
        if self.text:
            frac = self.done / max(self.total, 1)
            el = _time.perf_counter() - self.t0
            eta = el / frac - el if frac > 0 else float("nan")
            sys.stderr.write(f"\r  stability map [{'#' * int(40 * frac):<40}] {self.done}/{self.total} points, "
                             f"{el:.1f} s, eta {eta:.1f} s")
            sys.stderr.flush()

    def close(self) -> None:
        if self.text:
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
        Worker processes of the local pool; default ``os.cpu_count()``; ``0`` runs in this
        process. Ignored when ``client`` is given.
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
    # validate every grid point with the real System (range and consistency checks)
    grids = np.meshgrid(*[a[1] for a in axes], indexing="ij")
    system.input_vector(base_inputs)
    for combo in zip(*[g.ravel() for g in grids]):
        pr, inp = dict(base), dict(base_inputs)
        for n, v in zip(names, combo):
            (pr if kinds[n] == "parameter" else inp)[n] = float(v)
        system.param_vector(pr)
        if len(inp) > len(base_inputs):
            system.input_vector(inp)
    inputs = base_inputs

    k_follow = names.index(follow)
    other = [a for a in axes if a[0] != follow]
    fvals = axes[k_follow][1]
    tasks = []
    if other:
        opath, ovals = other[0]
        for i, val in enumerate(ovals):
            fixed, line_inputs = _with_value(opath, kinds[opath], float(val), base, inputs)
            tasks.append(_LineTask(i, follow, fvals, fixed, start, line_inputs, hold, outputs, refine, refine_tol))
    else:
        tasks.append(_LineTask(0, follow, fvals, base, start, inputs, hold, outputs, refine, refine_tol))

    bar = _Bar(progress, len(tasks) * len(fvals))
    results, backend, n_workers = run_tasks(system, _run_line, tasks, workers=workers, client=client,
                                            start_method=start_method,
                                            on_result=lambda i, r: bar.step(len(fvals)))
    bar.close()
    return _assemble(system, axes, follow, k_follow, outputs, results, _time.perf_counter() - t_start,
                     n_workers, backend)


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
