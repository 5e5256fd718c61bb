"""scipy ``solve_ivp`` integrators (BDF, Radau, LSODA) with exact sparse Jacobians and state events."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sps
from scipy.integrate import BDF, Radau, solve_ivp

from .casadi_backend import FailureReport, _Failure
from .problem import FastCall, ScaledProblem, newton_scale

__all__ = ["ScipyBackend"]



def _tight_newton(base: type) -> type:
    """``base`` (scipy BDF or Radau) with its Newton tolerance no looser than ``NEWTON_RTOL`` allows.

    scipy sets ``newton_tol = max(10*EPS/rtol, min(0.03, sqrt(rtol)))`` relative to ``rtol*|y|``:
    0.03*rtol at rtol=1e-3, the corrector slack that makes the step size collapse on narrow kernels;
    capped like CVODES' coefficient (0.1, scaled by ``newton_scale``).
    """
    class Solver(base):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.newton_tol = max(min(self.newton_tol, 0.1 * newton_scale(self.rtol)),
                                  10 * np.finfo(float).eps / self.rtol)
    Solver.__name__ = base.__name__
    return Solver


_METHOD = {"bdf": _tight_newton(BDF), "radau": _tight_newton(Radau), "lsoda": "LSODA"}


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
        #: when set, ``on_time(t, xs)`` is called at every right-hand-side evaluation (progress,
        #: work budget); a true return value stops the integration (``stopped`` is then set)
        self.on_time = None
        self.stopped: tuple[float, np.ndarray] | None = None
        self._message = ""
        # Model Exchange FMU components with event indicators (hydronet.fmu.FMUComponent): their
        # state, time and step events need a stepped loop instead of solve_ivp (see fmu.state_events)
        self._fmu_events = None
        if getattr(prob.system, "external", None):
            from ..fmu.state_events import FMUEventDriver, handled_components
            self._fmu_events = FMUEventDriver(self) if handled_components(prob.system) else None
            # tear variables recorded at each output point, with the FMUs in that time's discrete state
            self.has_z = self._fmu_events is not None

    def _set_pu(self, p: np.ndarray, u: np.ndarray) -> None:
        w = self._hoisted.w(p)
        for fc in (self._rhs, self._jac):
            fc.set(2, w)
            fc.set(3, u)
        if self._y is not None:
            self._y.set(2, p)
            self._y.set(3, u)

    def _fun(self, t: float, xs: np.ndarray) -> np.ndarray:
        if self.on_time is not None and self.on_time(t, xs):
            self.stopped = (t, np.array(xs, dtype=float))
            raise _Stop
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
        if self._fmu_events is not None:      # FMU events: stepped and restarted in fmu.state_events
            return self._fmu_events.run(ta, tb, t_out, xs0, p, u)
        kw = {"method": self.method, "rtol": self.rtol, "atol": self.atol, "jac": self._jacobian,
              "t_eval": t_out, "events": self._event_functions() or None}
        if self.max_step:
            kw["max_step"] = self.max_step
        self.stopped = None
        try:
            sol = solve_ivp(self._fun, (ta, tb), xs0, **kw)
        except _Stop:
            raise _Failure("stopped by the work budget", self.stopped[0], "budget") from None
        for k in ("nfev", "njev", "nlu"):
            self.stats[k] = self.stats.get(k, 0) + float(getattr(sol, k, 0))
        if sol.t_events is not None:
            for ev, times in zip(self.events, sol.t_events):
                self.found.extend((ev.path, float(t)) for t in times)
        if sol.status == -1:
            self._message = f"{getattr(self.method, '__name__', self.method)}: {sol.message}"
            raise _Failure(self._message, float(sol.t[-1]) if len(sol.t) else ta)
        xs = sol.y.T
        if sol.status == 1:  # terminal event: output stops there
            self.stopped_at = float(sol.t_events and max((t[-1] for t in sol.t_events if len(t)), default=tb))
        return xs, np.zeros((len(xs), self.prob.system.nz))

    def diagnose(self, ta: float, tb: float, t_out: np.ndarray, xs0: np.ndarray, zs0: np.ndarray,
                 p: np.ndarray, u: np.ndarray) -> FailureReport:
        """The failure of the last call (scipy reports its time itself)."""
        low = self._message.lower()
        kind = "error_test" if "step size" in low else "other"
        return FailureReport(kind, None, None, self._message, 0)


class _Stop(Exception):
    """Raised inside the right-hand side to stop ``solve_ivp`` (work budget)."""
