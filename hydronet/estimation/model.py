"""The discrete-time model behind the estimators: one sample interval of the compiled integrator,
with its exact Jacobian in the start state and in the estimated parameters.

Everything is expressed in the solvers' scaled coordinates (``xs = x / x_nominal``) and with the
estimated parameters scaled by their guesses (``th = theta / |guess|``), so that pressures of
1e7 Pa, positions of 1e-3 m and conductances of 1e-12 m^3/(s Pa) all live near 1 and the
covariance matrices stay well conditioned.

The Jacobians are forward sensitivities: the variational equations of the compiled right-hand
side (its exact symbolic Jacobians) integrated together with the states by SUNDIALS CVODES, so
they are as accurate as the states (both in the error test) -- never finite differences.
"""
from __future__ import annotations

from typing import Sequence

import casadi as ca
import numpy as np

from ..errors import SolverError
from ..solvers.casadi_backend import _segment_dae
from ..solvers.problem import FastCall, ScaledProblem, newton_scale
from ..system import System

__all__ = ["StepModel"]


class StepModel:
    """Propagation and measurement functions of a System for estimation.

    Parameters
    ----------
    system : System
        Compiled circuit (tear variables are eliminated by Newton inside the right-hand side).
    param_paths : sequence of str
        Estimated parameters (already checked to exist), in this order.
    scale : numpy.ndarray
        Scale of each estimated parameter (its unit in the scaled coordinates), > 0.
    output_paths : sequence of str
        Measured outputs (already checked to exist), in this order.
    log : numpy.ndarray of bool, optional
        Per estimated parameter: the coordinate is ``th = log(theta/scale)`` (a positive parameter
        stays positive whatever the filter does) instead of ``th = theta/scale``.
    rtol, atol : float
        Integrator tolerances (atol on the scaled states); the sensitivities are in the error
        test too (CVODES' default in CasADi), so the Jacobians are as accurate as the states.

    Notes
    -----
    Integrators and rootfinders keep state between calls and CasADi releases the GIL while they
    run, so every CasADi function built here is cached per thread in ``system.cache``.
    """

    def __init__(self, system: System, param_paths: Sequence[str], scale: np.ndarray,
                 output_paths: Sequence[str], *, log: np.ndarray | None = None, rtol: float = 1e-8,
                 atol: float = 1e-10, max_num_steps: int = 100000, options: dict | None = None) -> None:
        self.system = system
        self.param_paths = list(param_paths)
        self.scale = np.asarray(scale, dtype=float)
        self.log = np.zeros(len(self.param_paths), dtype=bool) if log is None else np.asarray(log, dtype=bool)
        self.output_paths = list(output_paths)
        self.rows = [system.output_index(p) for p in self.output_paths]
        self.p_index = [system.parameters.index(p) for p in self.param_paths]
        self.rtol, self.atol, self.max_num_steps = float(rtol), float(atol), int(max_num_steps)
        self.options = dict(options or {})
        self.prob: ScaledProblem = system.cache.get("scaled_problem", lambda: ScaledProblem(system))
        self.xn = self.prob.xn
        self.nx, self.nth = system.nx, len(self.param_paths)
        self.n = self.nx + self.nth
        self._key = (tuple(self.p_index), tuple(self.scale.tolist()), tuple(self.log.tolist()), self.rtol,
                     self.atol, self.max_num_steps, tuple(sorted(self.options.items())))

    # -- parameter vector ------------------------------------------------------------------
    def theta(self, th: np.ndarray) -> np.ndarray:
        """Parameter values [SI] of the coordinates ``th`` (last axis: the estimated parameters)."""
        th = np.asarray(th, dtype=float)
        return self.scale * np.where(self.log, np.exp(np.where(self.log, th, 0.0)), th)

    def coordinate(self, theta: np.ndarray) -> np.ndarray:
        """Coordinates ``th`` of the parameter values ``theta`` [SI] (inverse of :meth:`theta`)."""
        ratio = np.asarray(theta, dtype=float) / self.scale
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.log, np.log(np.where(self.log, ratio, 1.0)), ratio)

    def dtheta(self, th: np.ndarray) -> np.ndarray:
        """``d theta / d th`` per parameter (diagonal of the coordinate map's Jacobian)."""
        return np.where(self.log, self.theta(th), self.scale)

    def p_full(self, p_base: np.ndarray, th: np.ndarray) -> np.ndarray:
        """Full parameter vector [SI] with the estimated entries set from the coordinates ``th``."""
        p = np.array(p_base, dtype=float)
        p[self.p_index] = self.theta(th)
        return p

    def _symbols(self):
        s = self.system
        xs = ca.MX.sym("xs", s.nx)
        th = ca.MX.sym("th", self.nth)
        pb = ca.MX.sym("p", len(s.parameters))
        u = ca.MX.sym("u", len(s.inputs))
        mask = np.ones(len(s.parameters))
        E = np.zeros((len(s.parameters), self.nth))
        for j, i in enumerate(self.p_index):
            mask[i] = 0.0
            E[i, j] = 1.0
        vals = ca.vertcat(*[self.scale[j] * (ca.exp(th[j]) if self.log[j] else th[j]) for j in range(self.nth)])
        p = pb * ca.DM(mask) + ca.mtimes(ca.DM(E), vals) if self.nth else pb
        return xs, th, pb, u, p

    # -- one interval of the integrator -----------------------------------------------------
    def _opts(self) -> dict:
        return {"abstol": self.atol, "reltol": self.rtol, "max_num_steps": self.max_num_steps,
                "show_eval_warnings": False, "nonlin_conv_coeff": 0.1 * newton_scale(self.rtol), **self.options}

    def _build_step(self):
        """The plain one-interval integrator (UKF) and the sensitivity one (EKF)."""
        dae, _ = self.system.cache.get(("segment_dae", "cvodes"), lambda: _segment_dae(self.prob, "cvodes"))
        integ = ca.integrator("estimation_step", "cvodes", dae, 0.0, [1.0], self._opts())
        xs, th, pb, u, p = self._symbols()
        ta, L = ca.MX.sym("ta"), ca.MX.sym("L")
        xf = integ(x0=xs, p=ca.vertcat(self.prob.hoisted().pre(p), u, ta, L))["xf"]
        step = ca.Function("estimation_step", [xs, th, pb, u, ta, L], [xf])
        return FastCall(step), self._build_sensitivity(np.array([1.0]).tobytes())

    def _build_sensitivity(self, taus: bytes):
        """Integrator of the states and their sensitivities on the relative grid ``taus``.

        The sensitivities ``S = d xs / d [xs0; th]`` obey the variational equations
        ``S' = (df/dxs) S + [0, (df/dw) (dw/dth)]`` (w: the hoisted parameter vector), integrated
        with the states in one CVODES run from ``S(0) = [I, 0]``. Exact (symbolic Jacobians of the
        right-hand side), and about 8x cheaper here than CasADi's generic forward derivative of
        the integrator on the stiff clutch circuit (0.9 s against 7 s for a 20 ms fast-fill interval
        with the same tolerances, agreeing to 2e-8).
        """
        s, h = self.system, self.prob.hoisted()
        dae, _ = s.cache.get(("segment_dae", "cvodes"), lambda: _segment_dae(self.prob, "cvodes"))
        xs_s, P_s, tau, ode = dae["x"], dae["p"], dae["t"], dae["ode"]
        sym = type(xs_s).sym
        nx, nth, n = self.nx, self.nth, self.n
        nw = h.sym[3].numel()
        S = sym("S", nx, n)
        D = sym("D", nw, nth)
        dS = ca.mtimes(ca.jacobian(ode, xs_s), S)
        if nth:
            dS = dS + ca.horzcat(type(xs_s).zeros(nx, nx), ca.mtimes(ca.jacobian(ode, P_s[:nw]), D))
        aug = {"x": ca.vertcat(xs_s, ca.vec(S)), "p": ca.vertcat(P_s, ca.vec(D)), "t": tau,
               "ode": ca.vertcat(ode, ca.vec(dS))}
        grid = np.frombuffer(taus, dtype=float).tolist()
        integ = ca.integrator("estimation_sensitivity", "cvodes", aug, 0.0, grid, self._opts())
        xs, th, pb, u, p = self._symbols()
        ta, L = ca.MX.sym("ta"), ca.MX.sym("L")
        w = self.prob.hoisted().pre(p)
        Dm = ca.jacobian(w, th) if nth else ca.MX(nw, 0)
        S0 = np.hstack([np.eye(nx), np.zeros((nx, nth))]).ravel(order="F")
        xf = integ(x0=ca.vertcat(xs, ca.DM(S0)), p=ca.vertcat(w, u, ta, L, ca.vec(ca.densify(Dm))))["xf"]
        return FastCall(ca.Function("estimation_sensitivity", [xs, th, pb, u, ta, L], [xf]))

    def _steps(self):
        return self.system.cache.get(("estimation_step",) + self._key, self._build_step, per_thread=True)

    def advance(self, xs: np.ndarray, th: np.ndarray, p_base: np.ndarray, u: np.ndarray, ta: float, tb: float,
                breaks: Sequence[float] = (), jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Scaled state at ``tb`` from ``xs`` at ``ta`` (inputs ``u`` held), and the Jacobian
        ``d xs(tb) / d [xs(ta); th]`` (shape ``(nx, nx + nth)``) when ``jacobian``.

        The interval is split at the breakpoints inside it (the integrator restarts there, as
        :func:`hydronet.simulate` does); the Jacobians of the pieces are chained exactly.

        Raises
        ------
        SolverError
            The integrator failed; the message names the interval and the parameter values.
        """
        step, step_jac = self._steps()
        cuts = [ta] + [b for b in breaks if ta < b < tb] + [tb]
        J = np.hstack([np.eye(self.nx), np.zeros((self.nx, self.nth))]) if jacobian else None
        x = np.asarray(xs, dtype=float)
        for a, b in zip(cuts[:-1], cuts[1:]):
            fc = step_jac if jacobian else step
            try:
                out = fc(x, th, p_base, u, a, b - a)
            except RuntimeError as exc:
                values = dict(zip(self.param_paths, self.theta(th)))
                raise SolverError(
                    f"{self.system.name}: the integrator failed on [{a:.6g}, {b:.6g}] s with the estimated "
                    f"parameters {_fmt(values)}: {str(exc).splitlines()[0]}. A guess or a filter update far "
                    "from physical values: give closer guesses, a smaller parameter sigma or bounds",
                    a, {p: float(v) for p, v in zip(self.system.states, x * self.xn)}) from exc
            x_new = np.array(out[0][:self.nx])
            if jacobian:
                Jk = out[0][self.nx:].reshape(self.n, self.nx).T     # column-major (nx, nx + nth)
                # chain: d x_b/d[x_a; th] = Jx_k @ J + [0, Jth_k]
                J = Jk[:, :self.nx] @ J
                J[:, self.nx:] += Jk[:, self.nx:]
            if not np.all(np.isfinite(x_new)):
                raise SolverError(f"{self.system.name}: non-finite state after [{a:.6g}, {b:.6g}] s with the "
                                  f"estimated parameters {_fmt(dict(zip(self.param_paths, self.theta(th))))}",
                                  b, {p: float(v) for p, v in zip(self.system.states, x_new * self.xn)})
            x = x_new
        return x, J

    # -- many start points at once (the UKF's sigma points) -----------------------------------
    def _build_batch(self, count: int, threads: int):
        """``count`` copies of the one-interval integrator, evaluated by ``Function.map`` on
        ``threads`` threads (one integrator memory per thread, so each copy computes exactly what
        the single-point function computes)."""
        step = self._steps()[0].f
        xs = ca.MX.sym("XS", self.nx, count)
        th = ca.MX.sym("TH", self.nth, count)
        pb = ca.MX.sym("p", len(self.system.parameters))
        u = ca.MX.sym("u", len(self.system.inputs))
        ta, L = ca.MX.sym("ta"), ca.MX.sym("L")
        many = step.map(count, "thread", threads) if threads > 1 else step.map(count)
        xf = many(xs, th, ca.repmat(pb, 1, count), ca.repmat(u, 1, count), ca.repmat(ta, 1, count),
                  ca.repmat(L, 1, count))
        return FastCall(ca.Function("estimation_step_batch", [xs, th, pb, u, ta, L], [xf]))

    def advance_many(self, XS: np.ndarray, TH: np.ndarray, p_base: np.ndarray, u: np.ndarray, ta: float,
                     tb: float, breaks: Sequence[float] = (), threads: int = 2) -> np.ndarray:
        """Scaled states at ``tb`` of the start points ``XS`` (shape ``(N, nx)``) with the parameter
        coordinates ``TH`` (``(N, nth)``): :meth:`advance` of every row in one CasADi call.

        Equal to calling :meth:`advance` (``jacobian=False``) row by row (the same integrator
        function; only the loop moves from Python into CasADi's map, run on ``threads``
        threads). If the batch fails, the rows are integrated one by one so that the error names
        the failing point.
        """
        XS = np.asarray(XS, dtype=float)
        TH = np.asarray(TH, dtype=float).reshape(len(XS), self.nth)
        N = len(XS)
        fc = self.system.cache.get(("estimation_step_batch", N, int(threads)) + self._key,
                                   lambda: self._build_batch(N, int(threads)), per_thread=True)
        cuts = [ta] + [b for b in breaks if ta < b < tb] + [tb]
        X = XS.T.copy()                                   # (nx, N): column i is point i
        th = TH.ravel()                                   # = (nth, N) column-major
        for a, b in zip(cuts[:-1], cuts[1:]):
            try:
                out = fc(X.ravel(order="F"), th, p_base, u, a, b - a)
            except RuntimeError:
                out = None
            X_new = None if out is None else out[0].reshape(N, self.nx).T.copy()
            if X_new is None or not np.all(np.isfinite(X_new)):
                # one by one: the failing point raises its own SolverError with its parameters
                for i in range(N):
                    X[:, i] = self.advance(X[:, i], TH[i], p_base, u, a, b, (), jacobian=False)[0]
                continue
            X = X_new
        return X.T.copy()

    # -- a whole record with the inputs constant (batch fits) ---------------------------------
    def trajectory(self, xs0: np.ndarray, th: np.ndarray, p_base: np.ndarray, u: np.ndarray, t: np.ndarray,
                   breaks: Sequence[float] = ()) -> tuple[np.ndarray, np.ndarray]:
        """Scaled states at every time of ``t`` (from ``xs0`` at ``t[0]``, inputs ``u`` constant) and
        their sensitivities ``d xs(t_k) / d th``, shapes ``(n, nx)`` and ``(n, nx, nth)``.

        One integrator call per piece between breakpoints, with the sample times as its output
        grid: the integrator does not restart at every sample (a stiff start-up costs many tiny
        steps), and its forward sensitivities give the whole record's Jacobian.
        """
        n, nx, nth = len(t), self.nx, self.nth
        X, S = np.empty((n, nx)), np.empty((n, nx, nth))
        X[0], S[0] = xs0, 0.0
        edges = [t[0]] + [b for b in breaks if t[0] < b < t[-1]] + [t[-1]]
        x, Sx = np.asarray(xs0, dtype=float), np.zeros((nx, nth))
        for a, b in zip(edges[:-1], edges[1:]):
            idx = np.flatnonzero((t > a) & (t <= b))
            times = np.union1d(t[idx], [b])
            L = b - a
            taus = np.round((times - a) / L, 13)
            taus[-1] = 1.0
            fc = self.system.cache.get(("estimation_sensitivity", taus.tobytes()) + self._key,
                                       lambda: self._build_sensitivity(taus.tobytes()), per_thread=True)
            try:
                out = fc(x, th, p_base, u, a, L)
            except RuntimeError as exc:
                raise SolverError(
                    f"{self.system.name}: the integrator failed on [{a:.6g}, {b:.6g}] s with the parameters "
                    f"{_fmt(dict(zip(self.param_paths, self.theta(th))))}: {str(exc).splitlines()[0]}",
                    a, {p: float(v) for p, v in zip(self.system.states, x * self.xn)}) from exc
            m = len(times)
            blocks = out[0].reshape(m, nx * (1 + self.n))          # one column per output time
            xf = blocks[:, :nx]
            J = blocks[:, nx:].reshape(m, self.n, nx).transpose(0, 2, 1)
            Sk = J[:, :, :nx] @ Sx + J[:, :, nx:]
            pos = np.searchsorted(times, t[idx])
            X[idx], S[idx] = xf[pos], Sk[pos]
            x, Sx = xf[-1].copy(), Sk[-1].copy()
        return X, S

    # -- outputs ------------------------------------------------------------------------------
    def _build_outputs(self, rows: tuple[int, ...], with_jac: bool):
        s, h = self.system, self.prob.hoisted()
        xs, th, pb, u, p = self._symbols()
        t = ca.MX.sym("t")
        w = h.pre(p)
        if s.nz:
            rf = self.prob.tear_rootfinder_hoisted(max_iter=100)
            zs = rf(ca.DM(s.z_guess()) / ca.DM(self.prob.zn), ca.vertcat(t, xs, w, u))
        else:
            zs = ca.MX(0, 1)
        y = h.out(t, xs, zs, w, u)
        y = ca.vertcat(*[y[r] for r in rows]) if rows else ca.MX(0, 1)
        outs = [y]
        if with_jac:
            outs.append(ca.densify(ca.jacobian(y, ca.vertcat(xs, th))))
        return FastCall(ca.Function("estimation_outputs", [t, xs, th, pb, u], outs))

    def outputs(self, rows: Sequence[int], t: float, xs: np.ndarray, th: np.ndarray, p_base: np.ndarray,
                u: np.ndarray, jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Values of the output rows ``rows`` at ``(t, xs, th)`` and (``jacobian``) their exact
        Jacobian in ``[xs; th]``, shape ``(len(rows), nx + nth)``."""
        rows = tuple(int(r) for r in rows)
        fc = self.system.cache.get(("estimation_outputs", rows, jacobian) + self._key,
                                   lambda: self._build_outputs(rows, jacobian), per_thread=True)
        out = fc(t, xs, th, p_base, u)
        y = np.array(out[0])
        if not jacobian:
            return y, None
        return y, out[1].reshape(self.n, len(rows)).T.copy()

    def measure(self, t: float, xs: np.ndarray, th: np.ndarray, p_base: np.ndarray, u: np.ndarray,
                jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """The measured outputs (``output_paths``) and their Jacobian in ``[xs; th]``."""
        return self.outputs(self.rows, t, xs, th, p_base, u, jacobian)


def _fmt(values: dict[str, float]) -> str:
    return ", ".join(f"{k} = {v:.6g}" for k, v in values.items()) or "(none)"
