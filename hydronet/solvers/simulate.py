"""``simulate``: initialize, split the horizon at input breakpoints, integrate, collect a Result."""
from __future__ import annotations

import sys
import time as _time
from dataclasses import dataclass

import numpy as np

from ..errors import InitializationError, ParameterError, SolverError
from ..result import Result
from ..system import System
from ..util import suggest
from .casadi_backend import CasadiBackend, _Failure
from .initialization import steady_state
from .problem import ScaledProblem, Trajectory
from .scipy_backend import ScipyBackend

__all__ = ["simulate", "Event", "SOLVERS"]

SOLVERS = ("cvodes", "idas", "bdf", "radau", "lsoda")


@dataclass(frozen=True)
class Event:
    """A state event: ``value(path) - threshold`` crosses zero (scipy solvers only).

    Parameters
    ----------
    path : str
        Any output path, e.g. ``"clutch.x"``.
    threshold : float
        Level in the unit of ``path``.
    direction : float
        +1 rising only, -1 falling only, 0 both.
    terminal : bool
        Stop the simulation at the first crossing.
    """

    path: str
    threshold: float = 0.0
    direction: float = 0.0
    terminal: bool = False


class _Progress:
    """Progress bar (tqdm, else plain text on stderr) shown once a run has lasted a second.

    ``update(t)`` is called by the integrator at every step; it redraws at most ten times a second.
    """

    clock = staticmethod(_time.perf_counter)     # wall clock [s]

    def __init__(self, enabled: bool, t0: float, t1: float) -> None:
        self.enabled, self.t0, self.t1 = enabled, t0, t1
        self.start = self.last = self.clock()
        self.bar = None
        self.shown = False

    def update(self, t: float) -> None:
        now = self.clock()
        if not self.enabled or now - self.last < 0.1 or now - self.start < 1.0:
            return
        self.last = now
        frac = min(max((t - self.t0) / (self.t1 - self.t0), 0.0), 1.0)
        if not self.shown:
            self.shown = True
            try:
                from tqdm import tqdm
                self.bar = tqdm(total=1000, desc="simulating", unit="‰", leave=True, file=sys.stderr,
                                bar_format="{desc} {percentage:5.1f}%|{bar}| t = {postfix} [{elapsed}<{remaining}]")
            except ImportError:           # tqdm is optional: a plain bar
                self.bar = None
        if self.bar is not None:
            self.bar.n = int(1000 * frac)
            self.bar.set_postfix_str(f"{t:.4g} s", refresh=False)
            self.bar.refresh()
        else:
            bar = "#" * int(40 * frac)
            sys.stderr.write(f"\r  simulating [{bar:<40}] {100 * frac:5.1f}%  t = {t:.4g} s")
            sys.stderr.flush()

    def close(self, t: float | None = None) -> None:
        if not self.shown:
            return
        if self.bar is not None:
            if t is not None:
                self.bar.n = int(1000 * min(max((t - self.t0) / (self.t1 - self.t0), 0.0), 1.0))
            self.bar.close()
        else:
            sys.stderr.write("\n")
        self.shown = False


def simulate(system: System, t_end: float, *, solver: str = "cvodes", rtol: float = 1e-6, atol: float = 1e-8,
             params: dict[str, float] | None = None, start: dict[str, float] | None = None,
             inputs: dict[str, float] | None = None, t_start: float = 0.0, n_points: int = 501,
             t_eval: np.ndarray | None = None, init: str = "start", events: list[Event] | None = None,
             max_step: float | None = None, progress: bool = False) -> Result:
    """Simulate a compiled system from ``t_start`` to ``t_end``.

    Parameters
    ----------
    system : System
        From :func:`hydronet.compile`.
    t_end : float
        End time [s].
    solver : {"cvodes", "idas", "bdf", "radau", "lsoda"}
        CasADi SUNDIALS (default) or scipy ``solve_ivp`` methods.
    rtol, atol : float
        Relative tolerance; absolute tolerance on states scaled by their nominal values.
    params, start, inputs : dict, optional
        Overrides by path: parameter values (no recompilation), state start values, constant
        values of external inputs.
    t_start, n_points, t_eval : float, int, array, optional
        Output grid: ``n_points`` equidistant points, or the explicit sorted array ``t_eval``.
    init : {"start", "steady"}
        Start from the start values, or from the steady state at ``t_start``.
    events : list of Event, optional
        State events (scipy solvers); found times are in ``Result.events``.
    max_step : float, optional
        Largest step [s].
    progress : bool
        Show a progress bar when the run lasts more than a second.

    Returns
    -------
    Result

    Raises
    ------
    SolverError
        The integrator failed; carries the time reached and the state there.
    """
    if solver not in SOLVERS:
        raise ParameterError(f"unknown solver '{solver}'{suggest(solver, SOLVERS)}; choose one of {', '.join(SOLVERS)}")
    if not (np.isfinite(t_end) and t_end > t_start):
        raise ParameterError(f"t_end must be a finite time after t_start={t_start}, got {t_end!r}")
    for name, tol in (("rtol", rtol), ("atol", atol)):
        if not tol > 0:
            raise ParameterError(f"{name} must be > 0, got {tol!r}")
    if events and solver not in ("bdf", "radau", "lsoda"):
        raise ParameterError(f"state events need a scipy solver (bdf, radau, lsoda), not '{solver}'")
    if init not in ("start", "steady"):
        raise ParameterError(f"init must be 'start' or 'steady', got {init!r}")
    grid = _grid(t_start, t_end, n_points, t_eval)
    p = system.param_vector(params)
    u = system.input_vector(inputs)
    prob = _problem(system)
    if init == "steady":
        op = steady_state(system, params=params, start=start, inputs=inputs, t=t_start)
        if op.rank_deficiency:
            raise InitializationError(
                f"initialization (steady state) is not unique: {op.rank_deficiency} free direction(s) along "
                + "; ".join(", ".join(d) for d in op.free_directions) + ". Pick one equilibrium: "
                "hn.steady_state(system, hold=[<one of these states>], start={...}) and simulate from it "
                "with start={path: value}")
        x0, z0 = op.x, op.z
    else:
        x0, z0 = system.x_start(params, start), system.z_guess(start)
    xs0 = x0 / prob.xn
    zs0 = prob.solve_z(t_start, xs0, p, u, z0 / prob.zn)

    if system.nx == 0:
        backend = _Stateless(system)       # nothing to integrate: outputs are functions of t and u
    elif solver in ("cvodes", "idas"):
        backend = CasadiBackend(prob, solver, rtol, atol, max_step)
    else:
        backend = ScipyBackend(prob, solver, rtol, atol, max_step, events)
    bps = [b for b in system.breakpoints(p) if t_start < b < t_end]
    blocks = _SampledBlocks(system, t_start, t_end)
    if blocks and t_eval is None:
        grid = blocks.grid()   # one output per communication point keeps one cached integrator
    edges = sorted(set([t_start] + bps + blocks.times() + [t_end]))
    bar = _Progress(progress, t_start, t_end)
    if progress:
        backend.on_time = bar.update      # called at each step; never changes the steps taken
    first = grid[0] == t_start
    rows = _Rows(len(grid), system.nx, system.nz, len(system.inputs))
    xs, zs = xs0, zs0
    wall = _time.perf_counter()
    stopped = False
    try:
        blocks.begin(t_start)
        if blocks:
            u = blocks.exchange(t_start, prob, xs, zs, p, u)
        if first:
            rows.add(np.array([t_start]), xs0[None, :], zs0[None, :], u)
        for ta, tb in zip(edges[:-1], edges[1:]):
            if blocks and ta > t_start:
                u = blocks.exchange(ta, prob, xs, zs, p, u)
            blocks.advance(ta, tb - ta)
            for ca_, cb in ((ta, tb),):      # the integrator runs each segment in one call
                inside = grid[(grid > ca_) & (grid <= cb)]
                pts = inside if len(inside) and inside[-1] == cb else np.append(inside, cb)
                try:
                    xo, zo = backend.run(ca_, cb, pts, xs, zs, p, u)
                except _Failure as exc:
                    bar.close()
                    t_fail, xs_fail = _locate_failure(backend, ca_, cb, xs, zs, p, u, exc.t)
                    state = {s: float(v) for s, v in zip(system.states, xs_fail * prob.xn)}
                    raise SolverError(f"{system.name}: solver {solver} failed at t = {t_fail:.6g} s (in the "
                                      f"segment {ca_:g} .. {cb:g} s); state there: " +
                                      ", ".join(f"{k} = {v:.4g}" for k, v in state.items()) +
                                      f". Solver message: {_last_line(str(exc))}", t_fail, state) from None
                keep = min(len(inside), len(xo))       # pts is inside, or inside and the segment end
                rows.add(pts[:keep], xo[:keep], zo[:keep], u)
                xs, zs = xo[-1].copy(), zo[-1].copy() if len(zo) else zs
                bar.update(cb)
                if getattr(backend, "stopped_at", None) is not None:
                    stopped = True
                    break
            if stopped:
                break
    finally:
        blocks.end()
        bar.close(float(rows.t[rows.k - 1]) if rows.k else None)
    t, xs_all, zs_all, u_all = rows.arrays()
    # tear variables the integrator did not return are solved, with the outputs, when first read
    source = Trajectory(prob, t, xs_all, zs_all if (backend.has_z or not system.nz) else None, p, u_all, zs0)
    stats = dict(backend.stats)
    stats["wall_time"] = _time.perf_counter() - wall
    stats["segments"] = len(edges) - 1
    found = getattr(backend, "found", [])
    return Result(t, list(system.outputs), None, dict(system.units), list(system.states), solver, stats,
                  found, dict(zip(system.parameters, p)), system.name, source=source)


class _Rows:
    """Preallocated output rows (time, scaled states and tears, inputs), filled segment by segment."""

    def __init__(self, n: int, nx: int, nz: int, nu: int) -> None:
        self.t, self.xs, self.zs, self.u = np.empty(n), np.empty((n, nx)), np.empty((n, nz)), np.empty((n, nu))
        self.k = 0

    def add(self, t: np.ndarray, xs: np.ndarray, zs: np.ndarray, u: np.ndarray) -> None:
        a, b = self.k, self.k + len(t)
        self.t[a:b], self.xs[a:b], self.zs[a:b], self.u[a:b] = t, xs, zs, u
        self.k = b

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        k = self.k        # fewer than allocated after a terminal event
        return self.t[:k], self.xs[:k], self.zs[:k], self.u[:k]


class _Stateless:
    """Backend of a system without states (signal-only circuits, a block fed by sources)."""

    has_z = False

    def __init__(self, system: System) -> None:
        self.nz = system.nz
        self.stats: dict[str, float] = {}

    def run(self, ta, tb, t_out, xs0, zs0, p, u):
        return np.zeros((len(t_out), 0)), np.zeros((len(t_out), self.nz))


class _SampledBlocks:
    """The co-simulated blocks of a system and their communication points (see core.sampled)."""

    def __init__(self, system: System, t0: float, t1: float) -> None:
        from ..core.sampled import HELD_PREFIX
        self.system = system
        self.blocks = sorted(system.sampled.items())
        self.t0, self.t1 = t0, t1
        self._held = {}
        self._reads = {}
        for path, c in self.blocks:
            if not c.step > 0:
                raise ParameterError(f"{path}: communication step must be > 0, got {c.step!r}")
            self._held[path] = {n: system.inputs.index(f"{path}.{HELD_PREFIX}{n}") for n in c.output_names()}
            self._reads[path] = {n: system.output_index(f"{path}.{n}") for n in c.input_names()}
        self._due: dict[str, float] = {}

    def __bool__(self) -> bool:
        return bool(self.blocks)

    def times(self) -> list[float]:
        out: set[float] = set()
        for _, c in self.blocks:
            n = int(np.floor((self.t1 - self.t0) / c.step + 1e-9))
            out.update(float(self.t0 + k * c.step) for k in range(1, n + 1) if self.t0 + k * c.step < self.t1)
        return sorted(out)

    def grid(self) -> np.ndarray:
        return np.array([self.t0] + self.times() + [self.t1])

    def begin(self, t0: float) -> None:
        for path, c in self.blocks:
            c.begin(t0)
            self._due[path] = t0

    def exchange(self, t: float, prob: ScaledProblem, xs, zs, p, u) -> np.ndarray:
        u = u.copy()
        y = None
        for path, c in self.blocks:
            if abs(t - self._due[path]) > 1e-9 * max(1.0, abs(t)):
                continue
            if y is None:
                y = np.array(self.system.f_out(t, xs * prob.xn, zs * prob.zn, p, u)).ravel()
            outs = c.exchange(t, {n: float(y[i]) for n, i in self._reads[path].items()})
            for n, i in self._held[path].items():
                u[i] = float(outs[n])
        return u

    def advance(self, t: float, h: float) -> None:
        for path, c in self.blocks:
            if abs(t - self._due[path]) <= 1e-9 * max(1.0, abs(t)):
                c.advance(t, c.step)
                self._due[path] = t + c.step

    def end(self) -> None:
        for _, c in self.blocks:
            c.end()


def _locate_failure(backend, ta: float, tb: float, xs, zs, p, u, hint: float) -> tuple[float, np.ndarray]:
    """Time and state of an integrator failure, found by halving the remaining interval.

    SUNDIALS reports the failure time only on stderr; a dozen short restarts recover it to
    about 1e-3 of the segment length.
    """
    if hint > ta:
        return hint, xs
    step = (tb - ta) / 2
    t = ta
    while step > 1e-3 * (tb - ta):
        try:
            xo, zo = backend.run(t, t + step, np.array([t + step]), xs, zs, p, u)
            t, xs = t + step, xo[-1].copy()
            zs = zo[-1].copy() if len(zo[-1]) else zs
        except _Failure:
            step /= 2
    return t + step, xs


def _last_line(message: str) -> str:
    lines = [ln.strip() for ln in message.strip().splitlines() if ln.strip()]
    return lines[-1][-300:] if lines else ""


def _problem(system: System) -> ScaledProblem:
    return system.cache.get("scaled_problem", lambda: ScaledProblem(system))


def _grid(t0: float, t1: float, n: int, t_eval) -> np.ndarray:
    if t_eval is None:
        if n < 2:
            raise ParameterError(f"n_points must be >= 2, got {n}")
        return np.linspace(t0, t1, n)
    g = np.asarray(t_eval, dtype=float)
    if g.ndim != 1 or len(g) < 1 or np.any(np.diff(g) <= 0) or g[0] < t0 or g[-1] > t1:
        raise ParameterError(f"t_eval must be strictly increasing inside [{t0}, {t1}]")
    return g


