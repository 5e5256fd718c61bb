"""CasADi SUNDIALS integrators: ``cvodes`` (ODE, tear variables eliminated by Newton) and ``idas`` (DAE).

Each segment between breakpoints is integrated in normalized time tau in [0, 1]
(t = t_a + tau*L), so one integrator object serves every segment with the same relative output
grid; the segment start and length are parameters.
"""
from __future__ import annotations

import contextlib
import io
import re
import sys
import threading
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from .problem import FastCall, ScaledProblem, newton_scale

__all__ = ["CasadiBackend", "FailureReport"]


class CasadiBackend:
    """Integrate a :class:`ScaledProblem` with CasADi's ``cvodes`` or ``idas``.

    The integrators see the hoisted problem (:meth:`ScaledProblem.hoisted`): their parameter
    vector is ``[w; u; t_a; L]`` with ``w = pre(p)`` computed once per run, so parameter-only
    subexpressions never enter the right-hand side. Integrators are called through
    ``Function.buffer`` (no DM conversion of the dense output).
    """

    def __init__(self, prob: ScaledProblem, solver: str, rtol: float, atol: float, max_step: float | None,
                 options: dict | None = None, max_num_steps: int = 200000) -> None:
        self.prob, self.solver = prob, solver
        s = prob.system
        # the one place where the SUNDIALS options are built; max_num_steps is per output interval
        # the Newton test is relative to rtol (CVODES' coefficient 0.1): tighten it at loose rtol so
        # the corrector stays within the smooth kernels (see problem.NEWTON_RTOL)
        self.opts = {"abstol": atol, "reltol": rtol, "max_num_steps": int(max_num_steps), "show_eval_warnings": False,
                     "nonlin_conv_coeff": 0.1 * newton_scale(rtol)}
        self.opts.update(options or {})        # further SUNDIALS options (part of the cache key)
        self.max_step = max_step
        self.stats: dict[str, float] = {}
        self.dae, self._xdot0 = s.cache.get(("segment_dae", solver), lambda: _segment_dae(prob, solver))
        self.has_z = "z" in self.dae
        self._hoisted = prob.hoisted()
        self._w: tuple[bytes, np.ndarray] | None = None
        #: when set, ``on_time(t, xs)`` is called at every step with the time reached [s] and the
        #: scaled states there; a true return value stops the integration (a work budget). The
        #: integrators are then watched ones (same steps, same result; see :class:`_Probe`)
        self.on_time: Callable[[float, np.ndarray], bool | None] | None = None
        #: (t [s], scaled states) where ``on_time`` last stopped an integration, else None
        self.stopped: tuple[float, np.ndarray] | None = None

    def _integrator(self, taus: np.ndarray, length: float, xdot0: list[float] | None = None,
                    cached: bool = True):
        """(integrator, its FastCall, its progress probe or None) for the relative output grid
        ``taus``: cached per thread (keyed by the grid's bytes, quick to hash) unless idas needs a
        start derivative or ``cached`` is false (the one-off grids of failure location)."""
        rel_step = round(self.max_step / length, 12) if self.max_step else None
        opts = dict(self.opts)
        if rel_step:
            opts["max_step_size"] = rel_step
        watched = self.on_time is not None

        def build():
            probe = _Probe(self.prob.system.nx) if watched else None
            dae = _watched(self.dae, probe) if watched else self.dae
            f = ca.integrator("segment", self.solver, dae, 0.0, taus.tolist(), opts)
            return f, FastCall(f), probe
        if xdot0 is not None:      # idas: the start derivative is an option, so no reuse
            opts["init_xdot"] = xdot0
            opts["calc_ic"] = self.prob.system.nz > 0
            return build()
        if not cached:
            return build()
        key = ("integrator", self.solver, tuple(sorted(self.opts.items())), rel_step, taus.tobytes(), watched)
        return self.prob.system.cache.get(key, build, per_thread=True)

    def _w_of(self, p: np.ndarray) -> np.ndarray:
        key = p.tobytes()
        if self._w is None or self._w[0] != key:
            self._w = (key, self._hoisted.w(p))
        return self._w[1]

    def run(self, ta: float, tb: float, t_out: np.ndarray, xs0: np.ndarray, zs0: np.ndarray,
            p: np.ndarray, u: np.ndarray, cached: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """States (and tear variables) at ``t_out`` (all in (ta, tb], last == tb): views of the
        integrator's output buffers, valid until the next call.

        Raises ``_Failure`` when SUNDIALS fails or ``on_time`` stops the run (``stopped`` is then set).
        """
        L = tb - ta
        taus = np.round((t_out - ta) / L, 13)
        P = np.concatenate([self._w_of(p), u, [ta, L]])
        xdot0 = np.array(self._xdot0(xs0, zs0, P)).ravel().tolist() if self.solver == "idas" else None
        f, fc, probe = self._integrator(taus, L, xdot0, cached)
        self.stopped = None
        if probe is not None:
            on_time = self.on_time

            def sink(tau: float, xs: np.ndarray) -> bool:
                t = ta + tau * L
                if on_time(t, xs):
                    self.stopped = (t, xs.copy())
                    return True
                return False
            probe.sink = sink
        fc.set(f.index_in("x0"), xs0)
        fc.set(f.index_in("p"), P)
        if self.has_z:
            fc.set(f.index_in("z0"), zs0)
        try:
            out = fc()
        except RuntimeError as exc:
            if self.stopped is not None:
                raise _Failure("stopped by the work budget", self.stopped[0], "budget") from exc
            raise _Failure(str(exc), ta + _tau_of(str(exc)) * L) from exc
        st = fc.stats()
        for k in ("nsteps", "nfevals", "nlinsetups", "netfails", "njevals"):
            if k in st:
                self.stats[k] = self.stats.get(k, 0) + float(st[k])
        nx, nz, n = self.prob.system.nx, self.prob.system.nz, len(t_out)
        # column-major (nx, n) buffers: point k is the k-th block of nx values
        xs = out[f.index_out("xf")].reshape(n, nx)
        zs = out[f.index_out("zf")].reshape(n, nz) if self.has_z else np.zeros((n, nz))
        return xs, zs

    def diagnose(self, ta: float, tb: float, t_out: np.ndarray, xs0: np.ndarray, zs0: np.ndarray,
                 p: np.ndarray, u: np.ndarray) -> "FailureReport":
        """Run a failed call again with SUNDIALS' messages captured (they go to ``sys.stderr``):
        the kind of failure, its time [s] and the step size there. The messages are echoed."""
        on_time, self.on_time = self.on_time, None
        text = io.StringIO()
        try:
            with _CAPTURE, contextlib.redirect_stderr(text), contextlib.redirect_stdout(text):
                try:
                    self.run(ta, tb, t_out, xs0, zs0, p, u, cached=False)
                    failed = ""
                except _Failure as exc:
                    failed = str(exc)
        finally:
            self.on_time = on_time
        captured = text.getvalue()
        if captured:
            sys.stderr.write(captured)
        return FailureReport.parse(captured + "\n" + failed, ta, tb - ta, int(self.opts["max_num_steps"]))


@dataclass(frozen=True)
class FailureReport:
    """What SUNDIALS said about a failure.

    ``kind``: "steps" (``max_num_steps`` reached before the next output time), "error_test"
    (error test failed repeatedly or at the smallest step), "convergence" (Newton corrector),
    "rhs" (the right-hand side failed, e.g. NaN), else "other". ``t`` [s] is the time reached
    (None when not reported), ``h`` [s] the step size there.
    """

    kind: str
    t: float | None
    h: float | None
    text: str
    max_num_steps: int

    @staticmethod
    def parse(text: str, ta: float, L: float, max_num_steps: int) -> "FailureReport":
        low = text.lower()
        if "mxstep" in low or "too_much_work" in low:
            kind = "steps"
        elif "error test failed" in low or "err_failure" in low:
            kind = "error_test"
        elif "convergence" in low or "conv_fail" in low:
            kind = "convergence"
        elif "rhs" in low or "right-hand" in low or "rhsfunc" in low:
            kind = "rhs"
        else:
            kind = "other"
        m = re.search(r"At t\s*=\s*([-+0-9.eE]+)", text)
        t = None
        if m:
            try:
                t = min(max(ta + float(m.group(1)) * L, ta), ta + L)
            except ValueError:
                t = None
        m = re.search(r"h\s*=\s*([-+0-9.eE]+)", text)
        h = None
        if m:
            try:
                h = abs(float(m.group(1))) * L
            except ValueError:
                h = None
        return FailureReport(kind, t, h, text.strip(), max_num_steps)


#: one failure diagnosis at a time captures the (process-wide) Python streams
_CAPTURE = threading.Lock()


def _segment_dae(prob: ScaledProblem, solver: str) -> tuple[dict, ca.Function | None]:
    """The hoisted DAE of one segment in normalized time, and (idas) its exact start derivative."""
    s, h = prob.system, prob.hoisted()
    nw, nu = h.sym[3].numel(), len(s.inputs)
    if solver == "cvodes" and s.nz:
        rhs, _ = prob.explicit_hoisted()
        tau, xs = ca.MX.sym("tau"), ca.MX.sym("xs", s.nx)
        P = ca.MX.sym("P", nw + nu + 2)
        w, u, ta, L = P[:nw], P[nw:nw + nu], P[nw + nu], P[nw + nu + 1]
        return {"x": xs, "p": P, "t": tau, "ode": L * rhs(ta + tau * L, xs, w, u)}, None
    t, xs, zs, w, u = h.sym
    ode_h, alg_h, _ = h.exprs
    tau = ca.SX.sym("tau")
    ta, L = ca.SX.sym("ta"), ca.SX.sym("L")
    ode = ca.substitute(ode_h, t, ta + tau * L) * L
    P = ca.vertcat(w, u, ta, L)
    dae = {"x": xs, "p": P, "t": tau, "ode": ode}
    xdot0 = None
    if solver == "idas":
        if s.nz:
            dae["z"] = zs
            dae["alg"] = ca.substitute(alg_h, t, ta + tau * L)
        # IDAS needs the initial state derivative: IDACalcIC alone fails on the steep
        # start-up transients of hydraulics, so it is given exactly (option init_xdot)
        xdot0 = ca.Function("xdot0", [xs, zs, P], [ca.substitute(ode, tau, 0)])
    return dae, xdot0


class _Probe(ca.Callback):
    """``(tau, xs) -> 0``, calling ``sink(tau, xs)``: the quadrature of a watched integrator.

    Quadratures are outside the error control (``quad_err_con`` false) and feed nothing back,
    so a watched integrator takes exactly the steps of the plain one and returns the same states.
    A true return value of ``sink`` makes the evaluation fail, which ends the integration.
    """

    def __init__(self, nx: int) -> None:
        ca.Callback.__init__(self)
        self.nx = nx
        self.sink: Callable[[float, np.ndarray], bool] | None = None
        self.construct("progress_probe", {})

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(1, 1) if i == 0 else ca.Sparsity.dense(self.nx, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(1, 1)

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg, res) -> int:
        memoryview(res[0]).cast("d")[0] = 0.0
        if self.sink is not None:
            xs = np.frombuffer(memoryview(arg[1]).cast("B"), dtype=float, count=self.nx)
            if self.sink(memoryview(arg[0]).cast("d")[0], xs):
                return 1
        return 0


def _watched(dae: dict, probe: _Probe) -> dict:
    """``dae`` as MX expressions with the probe of (tau, x) as quadrature (same values, same steps)."""
    names = [k for k in ("x", "z", "p") if k in dae]
    outs = [k for k in ("ode", "alg") if k in dae]
    f = ca.Function("segment_dae", [dae["t"]] + [dae[k] for k in names], [dae[k] for k in outs])
    tau = ca.MX.sym("tau")
    sym = {k: ca.MX.sym(k, dae[k].sparsity()) for k in names}
    res = f(tau, *[sym[k] for k in names])
    res = res if isinstance(res, (list, tuple)) else [res]
    out = {"t": tau, **sym, **dict(zip(outs, res))}
    out["quad"] = probe(tau, sym["x"])
    return out


class _Failure(RuntimeError):
    """An integrator call failed at (or, ``t`` == segment start, somewhere after) time ``t`` [s];
    ``kind`` "budget": stopped by the work budget (see ``CasadiBackend.stopped``)."""

    def __init__(self, message: str, t: float, kind: str = "solver") -> None:
        super().__init__(message)
        self.t = t
        self.kind = kind


def _tau_of(message: str) -> float:
    m = re.search(r"t\s*=\s*([-+0-9.eE]+)", message)
    try:
        return float(m.group(1)) if m else 0.0
    except ValueError:
        return 0.0
