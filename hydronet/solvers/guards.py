"""Argument checks, work budget, failure diagnosis and physical-range guards of ``simulate``.

* :func:`check_arguments` refuses bad arguments up front, naming the argument or path.
* :class:`Budget` is the work budget of one run: a total number of integrator steps
  (``max_steps``) and a wall time (``max_wall`` [s]); :meth:`Budget.cap` turns the total into
  CVODES' per-output-interval ``max_num_steps``.
* :func:`diagnose` explains a failure: the time and state reached and the likely cause (too much
  work per interval or per run, the fastest mode of the Jacobian and its dominant state, a
  collapsed step size: a discontinuity or a chattering component).
* :func:`start_violation` / :func:`result_violations` check the physical range (finite values,
  positive bulk modulus, absolute pressure at or above the fluid's vapour pressure or vacuum).
"""
from __future__ import annotations

import math
import numbers
import time as _time
import warnings

import numpy as np

from ..errors import HydronetWarning, InitializationError, ModelError, ParameterError, SolverError
from ..system import System
from .operating_range import CavitationWarning, _owner, first_violation, trajectory_violations

__all__ = ["check_system", "check_arguments", "Budget", "diagnose", "start_violation", "result_violations",
           "DEFAULT_MAX_STEPS", "ATOL_WARN"]

#: default total step budget of one run [-]
DEFAULT_MAX_STEPS = 5_000_000
#: the least ``max_num_steps`` per output interval (CVODES' own default is 500) [-]
CAP_FLOOR = 2000
#: scipy solvers count right-hand-side evaluations, this many per step of the budget [-]
RHS_PER_STEP = 4
#: ``atol`` applies to states divided by their nominal values: above this an error of
#: ``atol`` nominal values per step is more than 0.1 % of a state's scale (a warning) [-]
ATOL_WARN = 1e-3


def _number(name: str, value, *, positive: bool = False, allow_none: bool = False) -> float | None:
    """``value`` as a finite float (``positive``: > 0), else ParameterError naming ``name``."""
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    if positive and not v > 0:
        raise ParameterError(f"{name} must be > 0, got {value!r}")
    return v


def check_system(system) -> None:
    """Refuse anything but a compiled System (an uncompiled Circuit: say how to compile it)."""
    if isinstance(system, System):
        return
    from ..circuit import Circuit
    if isinstance(system, Circuit):
        raise ModelError(f"simulate needs a compiled system, got the circuit '{system.name}': "
                         "compile it first: system = hn.compile(circuit)")
    raise ModelError(f"simulate needs a compiled System from hn.compile(circuit), got {type(system).__name__}")


def _values(kind: str, values) -> None:
    if values is None:
        return
    if not isinstance(values, dict):
        raise ParameterError(f"{kind} must be a dict of path -> value, got {type(values).__name__}")
    for path, value in values.items():
        _number(f"{kind}['{path}']", value)


def check_arguments(system: System, t_end, *, t_start, rtol, atol, n_points, t_eval, max_step, start, inputs,
                    params, events, max_steps, max_wall) -> tuple[float, float]:
    """Refuse bad ``simulate`` arguments (ParameterError / UnknownPathError naming the argument or
    path); warn (HydronetWarning) when ``atol`` is loose for the scaled states. Returns
    ``(t_start, t_end)`` as floats."""
    t0 = _number("t_start", t_start)
    t1 = _number("t_end", t_end)
    if not t1 > t0:
        raise ParameterError(f"t_end must be a finite time after t_start={t0:g} s, got {t_end!r}")
    for name, tol in (("rtol", rtol), ("atol", atol)):
        _number(name, tol, positive=True)
    if atol > ATOL_WARN:
        xn = np.where(system.x_nominal > 0, system.x_nominal, 1.0)
        i = int(np.argmax(xn)) if len(xn) else None
        where = (f"; the largest absolute error per step is atol*nominal = {atol * xn[i]:.3g} on "
                 f"{system.states[i]} (nominal {xn[i]:.3g})") if i is not None else ""
        warnings.warn(f"atol = {atol:g} is loose: it applies to the states divided by their nominal values, so "
                      f"each step may err by {atol:g} nominal values (more than {ATOL_WARN * 100:g} % of a state's "
                      f"scale){where}; use atol <= {ATOL_WARN:g} (default 1e-8)", HydronetWarning, stacklevel=3)
    if t_eval is None:
        if isinstance(n_points, bool) or not isinstance(n_points, numbers.Integral):
            raise ParameterError(f"n_points must be an integer >= 2, got {n_points!r}")
        if n_points < 2:
            raise ParameterError(f"n_points must be >= 2, got {n_points}")
    else:
        g = np.asarray(t_eval, dtype=float)
        if g.ndim != 1 or len(g) < 1 or not np.all(np.isfinite(g)) or np.any(np.diff(g) <= 0) \
                or g[0] < t0 or g[-1] > t1:
            raise ParameterError(f"t_eval must be a 1-D array of finite, strictly increasing times inside "
                                 f"[{t0:g}, {t1:g}] s")
    _number("max_step", max_step, positive=True, allow_none=True)
    _values("start", start)
    _values("inputs", inputs)
    # params: System.param_vector checks paths, numbers and ranges ("o.A: must be finite")
    for ev in events or ():
        system.output_index(ev.path)        # UnknownPathError naming the path, close names suggested
        _number(f"Event('{ev.path}').threshold", ev.threshold)
        if ev.direction not in (-1, 0, 1, -1.0, 0.0, 1.0):
            raise ParameterError(f"Event('{ev.path}').direction must be -1, 0 or +1, got {ev.direction!r}")
    if isinstance(max_steps, bool) or not isinstance(max_steps, numbers.Integral) or max_steps < 1:
        raise ParameterError(f"max_steps must be an integer >= 1, got {max_steps!r}")
    _number("max_wall", max_wall, positive=True, allow_none=True)
    return t0, t1


class Budget:
    """The work budget of one run: ``max_steps`` integrator steps in total, ``max_wall`` seconds.

    CVODES limits steps per output interval (``max_num_steps``): :meth:`cap` gives each interval
    its share of the total, ``max_steps * (longest interval) / (t_end - t_start)``, at least
    :data:`CAP_FLOOR`, so a plain run takes at most about ``max_steps`` steps. A run that needs
    more in one interval goes on *watched* (:meth:`__call__` sees every step and stops at the
    total or the deadline).
    """

    def __init__(self, max_steps: int, max_wall: float | None, t0: float, t1: float) -> None:
        self.max_steps, self.max_wall, self.t0, self.t1 = int(max_steps), max_wall, t0, t1
        self.start = _time.perf_counter()
        self.deadline = None if max_wall is None else self.start + max_wall
        self.used = 0.0          # steps of finished calls
        self.calls = 0           # watched steps of the call in progress
        self.reason: str | None = None
        self.progress = None     # _Progress.update or None
        self.per_step = 1        # RHS_PER_STEP for the scipy solvers

    def cap(self, grid: np.ndarray) -> int:
        """``max_num_steps`` per output interval for the output grid (with segment edges) ``grid``."""
        longest = float(np.max(np.diff(grid))) if len(grid) > 1 else self.t1 - self.t0
        share = math.ceil(self.max_steps * longest / (self.t1 - self.t0))
        return int(min(self.max_steps, max(CAP_FLOOR, share)))

    def add(self, steps: float) -> None:
        """Count the steps of a finished call."""
        self.used += steps
        self.calls = 0

    def spent(self) -> str | None:
        """"steps" or "wall" when the budget is spent (checked between calls), else None."""
        if self.used > self.max_steps:
            self.reason = "steps"
        elif self.deadline is not None and _time.perf_counter() > self.deadline:
            self.reason = "wall"
        return self.reason

    def __call__(self, t: float, xs: np.ndarray) -> bool:
        """The watch of an integrator: True (stop) when the budget is spent."""
        self.calls += 1
        if self.progress is not None:
            self.progress(t)
        if self.used + self.calls / self.per_step > self.max_steps:
            self.reason = "steps"
            return True
        if self.deadline is not None and _time.perf_counter() > self.deadline:
            self.reason = "wall"
            return True
        return False

    def describe(self, t: float) -> str:
        """Why the budget stopped the run at ``t`` [s] and what would get further."""
        done = max(t - self.t0, 1e-300)
        left = self.t1 - t
        if self.reason == "wall":
            return (f"the wall-time budget max_wall = {self.max_wall:g} s is spent ({self.t1 - self.t0:g} s of "
                    f"simulated time asked, {done:.4g} s done); raise max_wall or shorten t_end")
        steps = self.used + self.calls / self.per_step
        rate = steps / done
        need = rate * (self.t1 - self.t0)
        return (f"the work budget max_steps = {self.max_steps:g} steps is spent: about {rate:.3g} steps per "
                f"simulated second, so the run would need about {need:.3g} steps ({left:.4g} s still to go); "
                f"shorten t_end or raise max_steps (to at least {need * 1.2:.2g})")


# -- failure diagnosis -----------------------------------------------------------------------------
def fastest_mode(prob, t: float, xs: np.ndarray, p: np.ndarray, u: np.ndarray) -> str:
    """The fastest mode of the scaled Jacobian at (t, xs): its time constant and dominant state."""
    s = prob.system
    if s.nx > 1500 or not np.all(np.isfinite(xs)):
        return ""
    try:
        rhs, jac = prob.explicit_hoisted()
        w = prob.hoisted().w(p)
        J = np.array(jac(t, xs, w, u), dtype=float)
        f = np.array(rhs(t, xs, w, u), dtype=float).ravel()
    except Exception:     # a failed tear Newton at a broken state: no mode to report
        return ""
    if not np.all(np.isfinite(f)):
        i = int(np.flatnonzero(~np.isfinite(f))[0])
        path = s.states[i]
        return (f"the derivative of {path} (component {_owner(s, path)}) is {f[i]} there: the equations "
                "have no finite value at this state (division by zero, a root of a negative number)")
    if not np.all(np.isfinite(J)):
        return ""
    lam, vec = np.linalg.eig(J)
    k = int(np.argmax(np.abs(lam)))
    if abs(lam[k]) == 0:
        return ""
    i = int(np.argmax(np.abs(vec[:, k])))
    path = s.states[i]
    tau = 1.0 / abs(lam[k])
    return (f"the fastest mode has eigenvalue {lam[k]:.3g} 1/s (time constant {tau:.3g} s), dominated by "
            f"{path} (component {_owner(s, path)})")


def diagnose(report, prob, t_fail: float, xs: np.ndarray, p: np.ndarray, u: np.ndarray, seg_grid: np.ndarray,
             budget: Budget) -> str:
    """The likely cause of a failure (a phrase), from SUNDIALS' report and the state there.

    ``seg_grid`` holds the segment start and its output times [s].
    """
    s = prob.system
    mode = fastest_mode(prob, t_fail, xs, p, u)
    parts = []
    if report.kind == "steps":
        k = max(int(np.searchsorted(seg_grid, t_fail, side="right")) - 1, 0)
        a = float(seg_grid[k])
        b = float(seg_grid[min(k + 1, len(seg_grid) - 1)])
        cap = report.max_num_steps
        rate = cap / max(t_fail - a, 1e-300)
        parts.append(f"too little work per output interval: the interval {a:.6g} .. {b:.6g} s ({b - a:.3g} s) "
                     f"needs more than max_num_steps = {cap} steps (about {rate:.3g} steps/s); give more n_points "
                     f"or a larger max_steps (now {budget.max_steps:g}, for the whole run)")
    elif report.kind in ("error_test", "convergence"):
        h = report.h
        lam_txt = f" (step size h = {h:.3g} s)" if h is not None else ""
        what = "error test" if report.kind == "error_test" else "Newton iteration of the corrector"
        parts.append(f"the {what} failed repeatedly{lam_txt}: a discontinuity, a chattering component or a "
                     "solution that leaves the range of the equations")
    if mode:
        parts.append(mode)
    with np.errstate(invalid="ignore"):
        huge = np.flatnonzero(np.abs(xs) > 1e6)        # scaled states: a million nominal values
    if huge.size:
        i = int(huge[np.argmax(np.abs(xs[huge]))])
        path = s.states[i]
        parts.insert(0, f"{path} (component {_owner(s, path)}) grows without bound ({xs[i] * prob.xn[i]:.3g}, "
                        f"{abs(xs[i]):.2g} times its nominal value): a flow into a closed volume with no outlet, or "
                        "an unstable loop; give the node an outlet (a relief valve, a leakage)")
    bad = np.flatnonzero(~np.isfinite(xs))
    if bad.size:
        path = s.states[int(bad[0])]
        parts.insert(0, f"{path} (component {_owner(s, path)}) is {xs[bad[0]]} there")
    return "; ".join(parts)


def format_state(state: dict[str, float], limit: int = 10) -> str:
    """``a = 1, b = 2, ...`` for at most ``limit`` entries."""
    items = list(state.items())
    text = ", ".join(f"{k} = {v:.6g}" for k, v in items[:limit])
    return text + (f", ... ({len(items) - limit} more in SolverError.state)" if len(items) > limit else "")


# -- physical range --------------------------------------------------------------------------------
def start_violation(system: System, x0: np.ndarray, z0: np.ndarray, p: np.ndarray, y0: np.ndarray, t0: float,
                    steady: bool) -> None:
    """Refuse a start outside the physical range (InitializationError naming the variable); below
    vacuum at a steady start is only warned (as by ``steady_state``)."""
    v = first_violation(system, x0, z0, p, y0)
    if v is None:
        return
    if v.kind == "vacuum" and steady:
        warnings.warn(f"{system.name}: at the start t = {t0:g} s, {v.describe()}", CavitationWarning, stacklevel=3)
        return
    fix = {"nonfinite": "give finite start values, inputs and parameters",
           "bulk_modulus": "start at a pressure where the fluid is compressible (E0 + Kp*p > 0)",
           "vacuum": "pressures are absolute: 1e5 Pa is atmospheric, 0 Pa is vacuum",
           "pressure": "start above the fluid's vapour pressure p_vap"}[v.kind]
    same = [name for name, val in zip(system.outputs, y0)
            if name != v.path and val == v.value and system.units.get(name) == "Pa"] if v.kind != "nonfinite" else []
    node = f" (the node of {', '.join(same[:6])})" if same else ""
    raise InitializationError(f"{system.name}: the start at t = {t0:g} s is not physical: {v.describe()}{node}; {fix}")


def result_violations(system: System, t: np.ndarray, x: np.ndarray, p: np.ndarray,
                      end: tuple[np.ndarray, np.ndarray, np.ndarray] | None, quick: bool = False) -> None:
    """Check a finished run: every state along ``x`` (SI, shape (n, nx)) at times ``t`` [s], and
    every output at the end (``end = (x, z, y)`` there). Non-finite values, a vanishing bulk
    modulus and pressures below ``p_vap`` raise SolverError; below vacuum (no ``p_vap``) warns.
    ``quick``: the states already passed :func:`trajectory_in_range` (only the end is checked)."""
    error, vacuum = trajectory_violations(system, x, p) if x.size and not quick else (None, None)
    if error is None and end is not None:
        v = first_violation(system, end[0], end[1], p, end[2])
        if v is not None and v.kind != "vacuum":
            error = (len(t) - 1, v)
        elif v is not None and vacuum is None:
            vacuum = (len(t) - 1, v)
    if error is not None:
        row, v = error
        state = {s: float(val) for s, val in zip(system.states, x[row])} if x.size else {}
        fix = {"nonfinite": "a flow into a closed volume with no outlet, or a division by zero: give the node "
                            "an outlet (a relief valve, a leakage) or a finite parameter",
               "bulk_modulus": "the pressure left the range of the fluid model: a closed volume drained or "
                               "over-filled",
               "pressure": "the pressure fell below the vapour pressure although the fluid's gas release floors it "
                           "there: a source draws more fluid than the volume holds (a flow source or pump on a "
                           "closed volume); draw through a pressure-dependent element (an orifice, a pump with "
                           "a suction line) or give the volume an inlet"}.get(v.kind, "")
        raise SolverError(f"{system.name}: the result is not physical at t = {t[row]:.6g} s: {v.describe()}; {fix}",
                          float(t[row]), state)
    if vacuum is not None:
        row, v = vacuum
        warnings.warn(f"{system.name}: at t = {t[row]:.6g} s, {v.describe()}", CavitationWarning, stacklevel=4)
