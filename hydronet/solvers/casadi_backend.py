"""CasADi SUNDIALS integrators: ``cvodes`` (ODE, tear variables eliminated by Newton) and ``idas`` (DAE).

Each segment between breakpoints is integrated in normalized time tau in [0, 1]
(t = t_a + tau*L), so one integrator object serves every segment with the same relative output
grid; the segment start and length are parameters.
"""
from __future__ import annotations

import re

import casadi as ca
import numpy as np

from .problem import ScaledProblem

__all__ = ["CasadiBackend"]


class CasadiBackend:
    """Integrate a :class:`ScaledProblem` with CasADi's ``cvodes`` or ``idas``."""

    def __init__(self, prob: ScaledProblem, solver: str, rtol: float, atol: float, max_step: float | None) -> None:
        self.prob, self.solver = prob, solver
        s = prob.system
        self.opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 200000, "show_eval_warnings": False}
        self.max_step = max_step
        self.stats: dict[str, float] = {}
        self.dae, self._xdot0 = s.cache.get(("segment_dae", solver), lambda: _segment_dae(prob, solver))
        self.has_z = "z" in self.dae

    def _integrator(self, taus: tuple[float, ...], length: float, xdot0: list[float] | None = None) -> ca.Function:
        rel_step = round(self.max_step / length, 12) if self.max_step else None
        opts = dict(self.opts)
        if rel_step:
            opts["max_step_size"] = rel_step
        if xdot0 is not None:      # idas: the start derivative is an option, so no reuse
            opts["init_xdot"] = xdot0
            opts["calc_ic"] = self.prob.system.nz > 0
            return ca.integrator("segment", self.solver, self.dae, 0.0, list(taus), opts)
        key = ("integrator", self.solver, self.opts["reltol"], self.opts["abstol"], rel_step, taus)
        return self.prob.system.cache.get(
            key, lambda: ca.integrator("segment", self.solver, self.dae, 0.0, list(taus), opts), per_thread=True)

    def run(self, ta: float, tb: float, t_out: np.ndarray, xs0: np.ndarray, zs0: np.ndarray,
            p: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States (and tear variables) at ``t_out`` (all in (ta, tb], last == tb)."""
        L = tb - ta
        taus = tuple(float(v) for v in np.round((t_out - ta) / L, 13))
        P = np.concatenate([p, u, [ta, L]])
        xdot0 = np.array(self._xdot0(xs0, zs0, P)).ravel().tolist() if self.solver == "idas" else None
        f = self._integrator(taus, L, xdot0)
        args = {"x0": xs0, "p": P}
        if self.has_z:
            args["z0"] = zs0
        try:
            out = f(**args)
        except RuntimeError as exc:
            raise _Failure(str(exc), ta + _tau_of(str(exc)) * L) from exc
        st = f.stats()
        for k in ("nsteps", "nfevals", "nlinsetups", "netfails", "njevals"):
            if k in st:
                self.stats[k] = self.stats.get(k, 0) + float(st[k])
        xs = np.array(out["xf"]).reshape(self.prob.system.nx, len(t_out)).T
        nz = self.prob.system.nz
        zs = (np.array(out["zf"]).reshape(nz, len(t_out)).T if self.has_z else np.zeros((len(t_out), nz)))
        return xs, zs


def _segment_dae(prob: ScaledProblem, solver: str) -> tuple[dict, ca.Function | None]:
    """The DAE of one segment in normalized time, and (idas) its exact start derivative."""
    s = prob.system
    np_, nu = len(s.parameters), len(s.inputs)
    if solver == "cvodes" and s.nz:
        rhs, _, _ = prob.explicit_scaled()
        tau, xs = ca.MX.sym("tau"), ca.MX.sym("xs", s.nx)
        P = ca.MX.sym("P", np_ + nu + 2)
        p, u, ta, L = P[:np_], P[np_:np_ + nu], P[np_ + nu], P[np_ + nu + 1]
        return {"x": xs, "p": P, "t": tau, "ode": L * rhs(ta + tau * L, xs, p, u)}, None
    t, xs, zs, p, u = prob.sym
    tau = ca.SX.sym("tau")
    ta, L = ca.SX.sym("ta"), ca.SX.sym("L")
    ode = ca.substitute(prob.ode_s, t, ta + tau * L) * L
    P = ca.vertcat(p, u, ta, L)
    dae = {"x": xs, "p": P, "t": tau, "ode": ode}
    xdot0 = None
    if solver == "idas":
        if s.nz:
            dae["z"] = zs
            dae["alg"] = ca.substitute(prob.alg_s, t, ta + tau * L)
        # IDAS needs the initial state derivative: IDACalcIC alone fails on the steep
        # start-up transients of hydraulics, so it is given exactly (option init_xdot)
        xdot0 = ca.Function("xdot0", [xs, zs, P], [ca.substitute(ode, tau, 0)])
    return dae, xdot0


class _Failure(RuntimeError):
    def __init__(self, message: str, t: float) -> None:
        super().__init__(message)
        self.t = t


def _tau_of(message: str) -> float:
    m = re.search(r"t\s*=\s*([-+0-9.eE]+)", message)
    try:
        return float(m.group(1)) if m else 0.0
    except ValueError:
        return 0.0
