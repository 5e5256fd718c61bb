"""scipy ``solve_ivp`` integrators (BDF, Radau, LSODA) with exact sparse Jacobians and state events."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from scipy.integrate import solve_ivp

from .problem import FastCall, ScaledProblem

__all__ = ["ScipyBackend"]

_METHOD = {"bdf": "BDF", "radau": "Radau", "lsoda": "LSODA"}


class ScipyBackend:
    """Integrate a :class:`ScaledProblem` with ``scipy.integrate.solve_ivp``."""

    def __init__(self, prob: ScaledProblem, solver: str, rtol: float, atol: float, max_step: float | None,
                 events: list | None = None) -> None:
        self.prob, self.method = prob, _METHOD[solver]
        self.rtol, self.atol, self.max_step = rtol, atol, max_step
        # right-hand side and Jacobian of the hoisted problem: parameter vector w = pre(p)
        rhs, jac = prob.explicit_hoisted()
        self._rhs, self._jac = FastCall(rhs), FastCall(jac)
        self._hoisted = prob.hoisted()
        self._y = None
        if events:      # outputs y(t, xs, p, u) for the event functions
            _, _, y = prob.system.cache.get("explicit_scaled", prob.explicit_scaled)
            self._y = FastCall(y)
        sp = jac.sparsity_out(0)
        self._jshape = (sp.size1(), sp.size2())
        self._jrow, self._jcol = np.array(sp.row()), np.array(sp.colind())
        self.events = events or []
        self.stats: dict[str, float] = {}
        self.found: list[tuple[str, float]] = []
        self.has_z = False
        self.stopped_at: float | None = None
        #: when set, ``on_time(t)`` is called at every right-hand-side evaluation (progress)
        self.on_time = None

    def _set_pu(self, p: np.ndarray, u: np.ndarray) -> None:
        w = self._hoisted.w(p)
        for fc in (self._rhs, self._jac):
            fc.set(2, w)
            fc.set(3, u)
        if self._y is not None:
            self._y.set(2, p)
            self._y.set(3, u)

    def _fun(self, t: float, xs: np.ndarray) -> np.ndarray:
        if self.on_time is not None:
            self.on_time(t)
        return self._rhs(t, xs)[0].copy()

    def _jacobian(self, t: float, xs: np.ndarray):
        data = self._jac(t, xs)[0].copy()
        m = sps.csc_matrix((data, self._jrow, self._jcol), shape=self._jshape)
        return m.toarray() if self.method == "LSODA" else m

    def _event_functions(self) -> list:
        sysm = self.prob.system
        fns = []
        for ev in self.events:
            idx = sysm.output_index(ev.path)

            def g(t, xs, idx=idx, thr=ev.threshold):
                return float(self._y(t, xs)[0][idx] - thr)
            g.terminal = bool(ev.terminal)
            g.direction = float(ev.direction)
            fns.append(g)
        return fns

    def run(self, ta: float, tb: float, t_out: np.ndarray, xs0: np.ndarray, zs0: np.ndarray,
            p: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._set_pu(p, u)
        kw = {"method": self.method, "rtol": self.rtol, "atol": self.atol, "jac": self._jacobian,
              "t_eval": t_out, "events": self._event_functions() or None}
        if self.max_step:
            kw["max_step"] = self.max_step
        sol = solve_ivp(self._fun, (ta, tb), xs0, **kw)
        for k in ("nfev", "njev", "nlu"):
            self.stats[k] = self.stats.get(k, 0) + float(getattr(sol, k, 0))
        if sol.t_events is not None:
            for ev, times in zip(self.events, sol.t_events):
                self.found.extend((ev.path, float(t)) for t in times)
        if sol.status == -1:
            from .casadi_backend import _Failure
            raise _Failure(f"{self.method}: {sol.message}", float(sol.t[-1]) if len(sol.t) else ta)
        xs = sol.y.T
        if sol.status == 1:  # terminal event: output stops there
            self.stopped_at = float(sol.t_events and max((t[-1] for t in sol.t_events if len(t)), default=tb))
        return xs, np.zeros((len(xs), self.prob.system.nz))
