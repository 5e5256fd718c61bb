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
from .guards import (DEFAULT_MAX_STEPS, RHS_PER_STEP, Budget, check_arguments, check_system, diagnose,
                     fastest_mode, format_state, result_violations, start_violation)
from .initialization import steady_state
from .operating_range import trajectory_in_range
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
             max_step: float | None = None, progress: bool = False, max_steps: int = DEFAULT_MAX_STEPS,
             max_wall: float | None = None) -> Result:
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
        Relative tolerance; absolute tolerance on states scaled by their nominal values (above
        1e-3 a ``HydronetWarning``: each step may then err by 0.1 % of a state's scale).
    params, start, inputs : dict, optional
        Overrides by path: parameter values (no recompilation), state start values, constant
        values of external inputs; all finite numbers.
    t_start, n_points, t_eval : float, int, array, optional
        Output grid: ``n_points`` (an integer >= 2) equidistant points, or the explicit sorted
        array ``t_eval`` of finite times.
    init : {"start", "steady"}
        Start from the start values, or from the steady state at ``t_start``.
    events : list of Event, optional
        State events (scipy solvers); found times are in ``Result.events``.
    max_step : float, optional
        Largest step [s], finite and > 0.
    progress : bool
        Show a progress bar when the run lasts more than a second.
    max_steps : int
        Work budget: integrator steps of the whole run (default 5e6; the scipy solvers count
        right-hand-side evaluations, four per step). Each CVODES output interval gets its share
        (``max_num_steps``, at least 2000); an interval that needs more is integrated again
        watched, against the total.
    max_wall : float, optional
        Wall-time budget [s] (default None: no limit). When set, the integrator is watched (one
        Python call per step, as with ``progress``) and stops as soon as it is spent.

    Returns
    -------
    Result

    Raises
    ------
    ModelError
        ``system`` is not a compiled System (an uncompiled Circuit: compile it first).
    ParameterError, UnknownPathError
        A bad argument (named), a NaN/inf value, an unknown event path.
    UnsupportedFeatureError
        A Model Exchange FMU component has event indicators to handle and ``solver`` is not
        ``bdf``, ``radau`` or ``lsoda`` (see :mod:`hydronet.fmu.state_events`).
    InitializationError
        The start is not physical (non-finite, below vacuum or the vapour pressure, zero bulk modulus).
    SolverError
        The integrator failed or the budget was spent: carries the time reached and the state
        there, and the message names the likely cause; or the result is not physical
        (non-finite, zero bulk modulus, below the vapour pressure), naming the variable, its
        component and the time. Below vacuum without a vapour pressure: ``CavitationWarning``.
    """
    check_system(system)
    if solver not in SOLVERS:
        raise ParameterError(f"unknown solver '{solver}'{suggest(solver, SOLVERS)}; choose one of {', '.join(SOLVERS)}")
    t_start, t_end = check_arguments(system, t_end, t_start=t_start, rtol=rtol, atol=atol, n_points=n_points,
                                     t_eval=t_eval, max_step=max_step, start=start, inputs=inputs, params=params,
                                     events=events, max_steps=max_steps, max_wall=max_wall)
    if events and solver not in ("bdf", "radau", "lsoda"):
        raise ParameterError(f"state events need a scipy solver (bdf, radau, lsoda), not '{solver}'")
    if init not in ("start", "steady"):
        raise ParameterError(f"init must be 'start' or 'steady', got {init!r}")
    if getattr(system, "external", None):
        # Model Exchange FMU components with event indicators: only the scipy solvers locate them
        from ..fmu.state_events import check_solver
        check_solver(system, solver)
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
    h = prob.hoisted()
    y0 = np.array(h.out(t_start, xs0, zs0, h.w(p), u), dtype=float).ravel()
    start_violation(system, x0, zs0 * prob.zn, p, y0, t_start, steady=init == "steady")

    bps = [b for b in system.breakpoints(p) if t_start < b < t_end]
    blocks = _SampledBlocks(system, t_start, t_end)
    if blocks and t_eval is None:
        grid = blocks.grid()   # one output per communication point keeps one cached integrator
    edges = sorted(set([t_start] + bps + blocks.times() + [t_end]))
    budget = Budget(max_steps, max_wall, t_start, t_end)
    cap = budget.cap(np.union1d(grid, edges))
    coarse = cap >= budget.max_steps      # one interval may take the whole budget: watch it from the start
    if coarse:
        cap = 2 * budget.max_steps         # the watch stops first, with the time and state reached
    if system.nx == 0:
        backend = _Stateless(system)       # nothing to integrate: outputs are functions of t and u
    elif solver in ("cvodes", "idas"):
        backend = CasadiBackend(prob, solver, rtol, atol, max_step, max_num_steps=cap)
    else:
        backend = ScipyBackend(prob, solver, rtol, atol, max_step, events)
        budget.per_step = RHS_PER_STEP
    bar = _Progress(progress, t_start, t_end)
    if progress:
        budget.progress = bar.update      # called at each step; never changes the steps taken
    watched = progress or coarse or max_wall is not None or isinstance(backend, ScipyBackend)
    if watched:
        backend.on_time = budget
    first = grid[0] == t_start
    rows = _Rows(len(grid), system.nx, system.nz, len(system.inputs))
    xs, zs = xs0, zs0
    wall = _time.perf_counter()
    try:
        blocks.begin(t_start)
        u_rec = u
        if blocks:       # recorded at t_start: the blocks' outputs at t_start; held: what the circuit sees
            u_rec, u = blocks.communicate(t_start, prob, xs, zs, p, u)
            zs0 = zs = blocks.consistent_z(prob, t_start, xs, p, u_rec, zs)
        if first:
            rows.add(np.array([t_start]), xs0[None, :], zs0[None, :], u_rec)
        for ta, tb in zip(edges[:-1], edges[1:]):
            t_stop = blocks.stop_time(ta, tb) if blocks else None
            stopping = t_stop is not None                # a block asked to stop in this segment: end there
            if stopping:
                tb = t_stop
                if tb <= ta:
                    break
            inside = grid[(grid > ta) & (grid <= tb)]
            pts = inside if len(inside) and inside[-1] == tb else np.append(inside, tb)
            before = _steps(backend)
            try:
                xo, zo = _run_segment(backend, budget, cap, ta, tb, pts, xs, zs, p, u)
            except _Failure as exc:
                bar.close()
                raise _solver_error(system, prob, backend, solver, exc, budget, ta, tb, pts, xs, zs, p, u) from None
            budget.add(_steps(backend) - before)
            keep = len(pts) if stopping and np.any(grid >= tb) else len(inside)   # pts: inside, or inside and the end
            keep = min(keep, len(xo))
            xs, zs = xo[-1].copy(), zo[-1].copy() if len(zo) else zs
            ended = getattr(backend, "stopped_at", None) is not None
            u_end = u_next = u
            if stopping and not ended:
                u_end = blocks.final(tb, u)
            elif blocks and not ended and blocks.due(tb):   # the values at tb are the blocks' outputs at tb
                u_end, u_next = blocks.communicate(tb, prob, xs, zs, p, u)
            if keep and pts[keep - 1] == tb and u_end is not u:
                zs = blocks.consistent_z(prob, tb, xs, p, u_end, zs)
                rows.add(pts[:keep - 1], xo[:keep - 1], zo[:keep - 1], u)
                rows.add(pts[keep - 1:keep], xo[keep - 1:keep], zs[None, :], u_end)
            else:
                rows.add(pts[:keep], xo[:keep], zo[:keep], u)
            u = u_next
            bar.update(tb)
            if ended or stopping:
                break                              # a terminal event or a block's stop request ended the run
            if tb < t_end and budget.spent():
                bar.close()
                raise _budget_error(system, prob, solver, budget, tb, xs, p, u)
    finally:
        blocks.end()
        bar.close(float(rows.t[rows.k - 1]) if rows.k else None)
    t, xs_all, zs_all, u_all = rows.arrays()
    has_z = backend.has_z or not system.nz
    _check_result(system, prob, t, xs_all, zs_all if has_z else None, p, u_all, zs)
    # tear variables the integrator did not return are solved, with the outputs, when first read
    source = Trajectory(prob, t, xs_all, zs_all if has_z else None, p, u_all, zs0)
    stats = dict(backend.stats)
    stats["wall_time"] = _time.perf_counter() - wall
    stats["segments"] = len(edges) - 1
    if blocks and blocks.stop is not None:
        stats["terminated_by"] = blocks.report()
        blocks.warn(system.name, float(t[-1]) if len(t) else t_start)
    found = getattr(backend, "found", [])
    return Result(t, list(system.outputs), None, dict(system.units), list(system.states), solver, stats,
                  found, dict(zip(system.parameters, p)), system.name, source=source)


def _steps(backend) -> float:
    st = backend.stats
    return float(st.get("nsteps", st.get("nfev", 0.0) / RHS_PER_STEP))


def _run_segment(backend, budget: Budget, cap: int, ta: float, tb: float, pts: np.ndarray, xs, zs, p, u):
    """One segment; when an output interval needs more than its share ``cap`` of the step budget,
    the segment is integrated again watched, with the rest of the budget for any interval."""
    try:
        return backend.run(ta, tb, pts, xs, zs, p, u)
    except _Failure as exc:
        if not isinstance(backend, CasadiBackend) or exc.kind == "budget" or cap > budget.max_steps:
            raise
        report = backend.diagnose(ta, tb, pts, xs, zs, p, u)
        if report.kind != "steps":
            exc.report = report
            raise
    again = CasadiBackend(backend.prob, backend.solver, backend.opts["reltol"], backend.opts["abstol"],
                          backend.max_step, {k: v for k, v in backend.opts.items()
                                             if k not in ("abstol", "reltol", "max_num_steps", "show_eval_warnings")},
                          max_num_steps=2 * budget.max_steps)
    again.stats = backend.stats
    again.on_time = budget
    try:
        return again.run(ta, tb, pts, xs, zs, p, u)
    except _Failure as exc:
        exc.backend = again
        raise


def _solver_error(system: System, prob: ScaledProblem, backend, solver: str, exc: _Failure, budget: Budget,
                  ta: float, tb: float, pts: np.ndarray, xs, zs, p, u) -> SolverError:
    """The SolverError of a failed segment: real time and state of the failure and its likely cause."""
    backend = getattr(exc, "backend", backend)
    if exc.kind == "budget" and backend.stopped is not None:
        t_fail, xs_fail = backend.stopped
        return _budget_error(system, prob, solver, budget, t_fail, xs_fail, p, u, segment=(ta, tb))
    report = getattr(exc, "report", None) or backend.diagnose(ta, tb, pts, xs, zs, p, u)
    t_hint = exc.t if exc.t > ta else report.t
    t_fail, xs_fail = _locate_failure(backend, ta, tb, pts, xs, zs, p, u, t_hint)
    cause = diagnose(report, prob, t_fail, xs_fail, p, u, np.concatenate([[ta], pts]), budget)
    state = {s: float(v) for s, v in zip(system.states, xs_fail * prob.xn)}
    return SolverError(f"{system.name}: solver {solver} failed at t = {t_fail:.6g} s (in the segment {ta:g} .. "
                       f"{tb:g} s); state there: {format_state(state)}. Likely cause: {cause or 'unknown'}. "
                       f"Solver message: {_last_line(report.text or str(exc))}", t_fail, state)


def _budget_error(system: System, prob: ScaledProblem, solver: str, budget: Budget, t: float, xs, p, u,
                  segment: tuple[float, float] | None = None) -> SolverError:
    state = {s: float(v) for s, v in zip(system.states, np.asarray(xs) * prob.xn)}
    mode = fastest_mode(prob, t, np.asarray(xs, dtype=float), p, u)
    return SolverError(f"{system.name}: solver {solver} stopped at t = {t:.6g} s of {budget.t0:g} .. {budget.t1:g} s: "
                       f"{budget.describe(t)}. State there: {format_state(state)}" + (f". Likely cause: {mode}" if mode else ""),
                       t, state)


def _check_result(system: System, prob: ScaledProblem, t, xs_all, zs_all, p, u_all, zs_last) -> None:
    """Physical-range guard: every state at every point, every output at the end."""
    if not len(t):
        return
    quick = trajectory_in_range(system, xs_all, prob.xn, p)
    x = xs_all[-1:] * prob.xn if quick else xs_all * prob.xn
    if system.nz and zs_all is None:
        z_end = prob.solve_z(float(t[-1]), xs_all[-1], p, u_all[-1], zs_last)
    else:
        z_end = zs_all[-1] if system.nz else np.zeros(0)
    h = prob.hoisted()
    y_end = np.array(h.out(float(t[-1]), xs_all[-1], z_end, h.w(p), u_all[-1]), dtype=float).ravel()
    result_violations(system, t, x, p, (x[-1], z_end * prob.zn, y_end), quick=quick)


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
    """The co-simulated blocks of a system and their communication points (see core.sampled).

    Each block communicates at ``t0 + k * step`` and at ``t1`` (its last step is shortened; a point
    within ``1e-9 * step`` of ``t1`` is ``t1``). :meth:`communicate` returns the values recorded at a
    point and those held over the next step (they differ with ``order="gauss-seidel"``); a block's
    :class:`~hydronet.core.sampled.StopRequest` is kept in ``stop`` and ends the run there.
    """

    def __init__(self, system: System, t0: float, t1: float) -> None:
        from ..core.sampled import HELD_PREFIX, ORDERS
        self.system = system
        self.blocks = sorted(system.sampled.items())
        self.t0, self.t1 = t0, t1
        self._held = {}
        self._reads = {}
        self._points: dict[str, np.ndarray] = {}
        for path, c in self.blocks:
            if not c.step > 0:
                raise ParameterError(f"{path}: communication step must be > 0, got {c.step!r}")
            order = getattr(c, "order", "jacobi")
            if order not in ORDERS:
                raise ParameterError(f"{path}: coupling order must be one of {', '.join(ORDERS)}, got {order!r}")
            self._held[path] = {n: system.inputs.index(f"{path}.{HELD_PREFIX}{n}") for n in c.output_names()}
            self._reads[path] = {n: system.output_index(f"{path}.{n}") for n in c.input_names()}
            n = int(np.floor((t1 - t0) / c.step + 1e-9))
            inner = [t0 + k * c.step for k in range(1, n + 1)]
            self._points[path] = np.array([t0] + [t for t in inner if t1 - t > 1e-9 * c.step] + [t1])
        self._next: dict[str, int] = {}
        self.stop: tuple[str, object] | None = None      # (block path, StopRequest)

    def __bool__(self) -> bool:
        return bool(self.blocks)

    def times(self) -> list[float]:
        out: set[float] = set()
        for path, _ in self.blocks:
            out.update(float(t) for t in self._points[path][1:-1])
        return sorted(out)

    def grid(self) -> np.ndarray:
        return np.array([self.t0] + self.times() + [self.t1])

    def begin(self, t0: float) -> None:
        for path, c in self.blocks:
            c.begin(t0)
            self._next[path] = 0

    def _due(self, path: str, t: float) -> bool:
        pts, k = self._points[path], self._next[path]
        return k < len(pts) and abs(t - pts[k]) <= 1e-9 * max(1.0, abs(t))

    def due(self, t: float) -> bool:
        """Whether a block (other than one that asked to stop) communicates at ``t``."""
        stopped = self.stop[0] if self.stop is not None else None
        return any(path != stopped and self._due(path, t) for path, _ in self.blocks)

    def communicate(self, t: float, prob: ScaledProblem, xs, zs, p, u) -> tuple[np.ndarray, np.ndarray]:
        """Exchange with the blocks due at ``t`` and advance them; returns (recorded u, held u).

        The blocks read the circuit's values at ``t`` computed with ``u`` (the values held up to
        ``t``). At ``t1`` or after a stop request nothing is advanced.
        """
        u_rec = u.copy()
        stopped = self.stop[0] if self.stop is not None else None     # a terminated block is not called again
        due = [(path, c) for path, c in self.blocks if path != stopped and self._due(path, t)]
        if not due:
            return u_rec, u_rec.copy()
        y = np.array(self.system.f_out(t, xs * prob.xn, zs * prob.zn, p, u)).ravel()
        for path, c in due:
            outs = c.exchange(t, {n: float(y[i]) for n, i in self._reads[path].items()})
            for n, i in self._held[path].items():
                u_rec[i] = float(outs[n])
        u_hold = u_rec.copy()
        for path, c in due:
            k = self._next[path] = self._next[path] + 1
            if k >= len(self._points[path]) or self._ending(t):
                continue
            h = float(self._points[path][k] - t)
            request = c.advance(t, h)
            if request is not None:
                self.stop = (path, request)
                continue
            if c.order == "gauss-seidel":
                outs = c.read(t + h)
                for n, i in self._held[path].items():
                    u_hold[i] = float(outs[n])
        return u_rec, u_hold

    def stop_time(self, ta: float, tb: float) -> float | None:
        """Where the run ends in the segment ``ta .. tb`` after a stop request (None: not in it)."""
        if self.stop is None or self.stop[1].time > tb + 1e-9 * max(1.0, abs(tb)):
            return None
        return float(min(max(self.stop[1].time, ta), tb))

    def _ending(self, t: float) -> bool:
        return self.stop is not None and self.stop[1].time <= t + 1e-9 * max(1.0, abs(t))

    def final(self, t: float, u: np.ndarray) -> np.ndarray:
        """The values recorded at the stop time ``t``: the stopping block's last outputs if it gives them."""
        path, _ = self.stop
        c = dict(self.blocks)[path]
        u = u.copy()
        try:
            outs = c.read(t)
        except Exception:          # a terminated unit may refuse reads: keep the held values
            return u
        for n, i in self._held[path].items():
            u[i] = float(outs[n])
        return u

    def consistent_z(self, prob: ScaledProblem, t: float, xs, p, u, zs) -> np.ndarray:
        """Scaled tear variables consistent with new held values ``u`` at ``t`` (Newton from ``zs``)."""
        return prob.solve_z(t, xs, p, u, zs) if self.system.nz else zs

    def warn(self, name: str, t: float) -> None:
        """The ``HydronetWarning`` of a run ended by a block's stop request."""
        import warnings

        from ..errors import HydronetWarning
        info = self.report()
        warnings.warn(HydronetWarning(f"{name}: the run ended at t = {t:.6g} s of {self.t1:g} s: block "
                                      f"{info['block']} asked to stop at t = {info['time']:.6g} s ({info['reason']}); "
                                      "the result holds the values up to there (Result.stats['terminated_by'])"),
                      stacklevel=3)

    def report(self) -> dict:
        """``Result.stats["terminated_by"]``: block path, time [s] and reason of the stop request."""
        path, req = self.stop
        return {"block": path, "time": float(req.time), "reason": req.reason}

    def end(self) -> None:
        for _, c in self.blocks:
            c.end()


def _locate_failure(backend, ta: float, tb: float, pts: np.ndarray, xs, zs, p, u,
                    hint: float | None) -> tuple[float, np.ndarray]:
    """Time and state of an integrator failure in the segment ``ta .. tb``; never past ``tb``.

    With the failure time ``hint`` (reported by the solver) the state is integrated up to just
    before it, on the segment's own output points (the same work per interval). Without one, or
    when that fails too, a bounded bisection (at most 12 restarts) finds the latest time reached.
    """
    def reach(t: float):
        inner = pts[pts < t]
        xo, zo = backend.run(ta, t, np.append(inner, t), xs, zs, p, u, **_uncached(backend))
        return xo[-1].copy(), (zo[-1].copy() if zo.shape[1] else zs)

    if hint is not None and ta < hint <= tb:
        prev = float(pts[pts < hint][-1]) if np.any(pts < hint) else ta
        target = prev + 0.999 * (hint - prev)
        if target > ta:
            try:
                return hint, reach(target)[0]
            except _Failure:
                pass
    lo, hi, x_lo = ta, min(hint, tb) if hint is not None and hint > ta else tb, xs
    for _ in range(12):
        mid = lo + (hi - lo) / 2
        if mid <= lo:
            break
        try:
            x_lo = reach(mid)[0]
            lo = mid
        except _Failure:
            hi = mid
    return (hint if hint is not None and hint > ta else lo), x_lo


def _uncached(backend) -> dict:
    return {"cached": False} if isinstance(backend, CasadiBackend) else {}


def _last_line(message: str) -> str:
    lines = [ln.strip() for ln in message.strip().splitlines() if ln.strip()]
    return lines[-1][-300:] if lines else ""


def _problem(system: System) -> ScaledProblem:
    return system.cache.get("scaled_problem", lambda: ScaledProblem(system))


def _grid(t0: float, t1: float, n: int, t_eval) -> np.ndarray:
    if t_eval is None:
        return np.linspace(t0, t1, int(n))
    return np.asarray(t_eval, dtype=float)      # checked by check_arguments


