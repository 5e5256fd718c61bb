"""``simulate``: initialize, split the horizon at input breakpoints, integrate, collect a Result."""
from __future__ import annotations

import sys
import time as _time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import InitializationError, ParameterError, SolverError
from ..result import Result
from ..system import System
from ..util import suggest
from .casadi_backend import CasadiBackend, _Failure
from .initialization import steady_state
from .problem import ScaledProblem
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
    """Text progress bar on stderr, shown only once a run has lasted more than a second."""

    def __init__(self, enabled: bool, t0: float, t1: float) -> None:
        self.enabled, self.t0, self.t1 = enabled, t0, t1
        self.start = _time.perf_counter()
        self.shown = False

    def update(self, t: float) -> None:
        if not self.enabled or _time.perf_counter() - self.start < 1.0:
            return
        frac = (t - self.t0) / (self.t1 - self.t0)
        bar = "#" * int(40 * frac)
        sys.stderr.write(f"\r  simulating [{bar:<40}] {100 * frac:5.1f}%  t = {t:.4g} s")
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")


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
    first = grid[0] == t_start
    t_rows = [np.array([t_start])] if first else []
    xs_rows, zs_rows = ([xs0[None, :]], [zs0[None, :]]) if first else ([], [])
    u_rows: list[np.ndarray] = []
    xs, zs = xs0, zs0
    wall = _time.perf_counter()
    stopped = False
    try:
        blocks.begin(t_start)
        if blocks:
            u = blocks.exchange(t_start, prob, xs, zs, p, u)
        if first:
            u_rows.append(u[None, :])
        for ta, tb in zip(edges[:-1], edges[1:]):
            if blocks and ta > t_start:
                u = blocks.exchange(ta, prob, xs, zs, p, u)
            blocks.advance(ta, tb - ta)
            for ca_, cb in _chunks(ta, tb, grid, 10 if progress else 1):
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
                keep = np.isin(pts, inside)[:len(xo)]
                t_rows.append(pts[:len(xo)][keep])
                xs_rows.append(xo[keep])
                zs_rows.append(zo[keep])
                u_rows.append(np.repeat(u[None, :], int(keep.sum()), axis=0))
                xs, zs = xo[-1], zo[-1] if len(zo) else zs
                bar.update(cb)
                if getattr(backend, "stopped_at", None) is not None:
                    stopped = True
                    break
            if stopped:
                break
    finally:
        blocks.end()
        bar.close()
    t = np.concatenate(t_rows)
    xs_all, zs_all, u_all = np.vstack(xs_rows), np.vstack(zs_rows), np.vstack(u_rows)
    if system.nz and not backend.has_z:
        zs_all = _tears_along(prob, t, xs_all, zs0, p, u_all)
    values = _outputs(prob, t, xs_all, zs_all, p, u_all)
    stats = dict(backend.stats)
    stats["wall_time"] = _time.perf_counter() - wall
    stats["segments"] = len(edges) - 1
    found = getattr(backend, "found", [])
    return Result(t, list(system.outputs), values, dict(system.units), list(system.states), solver, stats,
                  found, dict(zip(system.parameters, p)), system.name)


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
            t, xs = t + step, xo[-1]
            zs = zo[-1] if len(zo[-1]) else zs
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


def _chunks(ta: float, tb: float, grid: np.ndarray, n: int) -> list[tuple[float, float]]:
    """Split a segment for the progress bar; only long segments (each restart of a stiff
    integrator costs its start-up steps)."""
    if n <= 1:
        return [(ta, tb)]
    inner = grid[(grid > ta) & (grid < tb)]
    if len(inner) < 100 * n:
        return [(ta, tb)]
    cuts = inner[np.linspace(0, len(inner) - 1, n + 1).astype(int)[1:-1]]
    e = [ta, *cuts, tb]
    return list(zip(e[:-1], e[1:]))


def _tears_along(prob: ScaledProblem, t, xs, z0, p, u_rows) -> np.ndarray:
    """Tear variables along a trajectory, each Newton solve warm-started from the previous point."""
    out = np.zeros((len(t), prob.system.nz))
    z = z0
    for k in range(len(t)):
        z = prob.solve_z(float(t[k]), xs[k], p, u_rows[k], z)
        out[k] = z
    return out


def _outputs(prob: ScaledProblem, t, xs, zs, p, u_rows) -> np.ndarray:
    f = prob.output_function()
    n = len(t)
    fm = f.map(n)
    y = fm(ca.DM(t).T, ca.DM(xs.T), ca.DM(zs.T), ca.repmat(ca.DM(p), 1, n), ca.DM(u_rows.T))
    return np.array(y).T.reshape(n, -1)
