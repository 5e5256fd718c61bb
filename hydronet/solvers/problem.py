"""Scaled numerical problem of a System: states divided by their nominal values.

Solvers integrate ``xs = x / x_nominal`` so that one absolute tolerance suits pressures (1e7 Pa)
and positions (1e-3 m) alike. Everything here is a CasADi function plus a fast caller.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..system import System

__all__ = ["ScaledProblem", "FastCall", "Hoisted", "NEWTON_RTOL", "newton_scale"]

#: Relative accuracy to which the implicit integrators' Newton iteration is always solved, however
#: loose ``rtol`` is. The models' smooth kernels are narrow in absolute terms (an orifice's laminar
#: transition ``dp_t`` is ~0.6 Pa at 3e-5 m^2, kernel widths ~1e-6 m), while the Newton test scales
#: with ``rtol*|p|`` (370 Pa at rtol=1e-3 and 15 bar). A corrector left that far off lies across the
#: kernel, where the reused Jacobian is wrong by several times; the stiff mode (lambda ~ -1e8..-1e9
#: 1/s) then chatters step to step with an amplitude ~ the Newton slack, the error test sees that
#: chatter at the tolerance level and the step size sticks at ~1e-8 s (clutch_actuation at rtol 1e-3:
#: 15M steps). 1e-8*|p| keeps the corrector inside the linear part of every kernel; ``rtol`` still
#: governs the error test. Above ~1e-7 the chatter returns, far below it Newton fails to converge.
NEWTON_RTOL = 1e-8


def newton_scale(rtol: float) -> float:
    """Factor (<= 1) on an integrator's Newton tolerance so it is no looser than ``NEWTON_RTOL``."""
    return min(1.0, NEWTON_RTOL / rtol)


class FastCall:
    """Call a CasADi function through ``Function.buffer()`` (about 1 us instead of 27 us per call).

    Inputs are float arrays; ``set(i, array)`` copies into the bound input buffer, ``__call__``
    evaluates and returns the output arrays (reused between calls: copy if you keep them).
    """

    def __init__(self, f: ca.Function, dense_outputs: bool = True) -> None:
        self.f = f
        self._buf, self._trigger = f.buffer()
        self._in = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self._out = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        for i, a in enumerate(self._in):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self._out):
            self._buf.set_res(i, memoryview(a))

    def set(self, i: int, value) -> None:
        """Copy ``value`` into input ``i`` (kept for later calls)."""
        self._in[i][:] = value

    def __call__(self, *args) -> list[np.ndarray]:
        for i, a in enumerate(args):
            if a is not None:
                self._in[i][:] = a
        self._trigger()
        return self._out

    def stats(self) -> dict:
        """Statistics of the last call (integrators: steps, function evaluations)."""
        return self._buf.stats()


@dataclass(frozen=True)
class Hoisted:
    """The scaled problem with its parameter-only part split off (computed once per run).

    ``w = pre(p)`` holds the parameters followed by every purely parametric subexpression of the
    ODE, the loop residuals and the outputs (transition pressures, fluid factors, areas, ...);
    ``ode``, ``alg`` and ``out`` are the scaled functions of ``(t, xs, zs, w, u)``, equal in value
    to those of ``(t, xs, zs, p, u)`` with ``w = pre(p)``.
    """

    pre: ca.Function
    ode: ca.Function
    alg: ca.Function
    out: ca.Function
    sym: tuple          # SX symbols (t, xs, zs, w, u)
    exprs: tuple        # SX expressions (ode, alg, out) of sym

    def w(self, p: np.ndarray) -> np.ndarray:
        """Precomputed parameter vector of ``p``."""
        return np.asarray(self.pre(p), dtype=float).ravel()


@dataclass
class ScaledProblem:
    """CasADi functions of the scaled problem for one System."""

    system: System

    def __post_init__(self) -> None:
        s = self.system
        self.xn = np.where(s.x_nominal > 0, s.x_nominal, 1.0)
        self.zn = np.where(s.z_nominal > 0, s.z_nominal, 1.0)
        # a System with Model Exchange FMUs (FMUComponent) calls CasADi callbacks: MX, not SX
        self.external = bool(getattr(s, "external", None))
        sym = ca.MX if self.external else ca.SX
        t = sym.sym("t")
        xs, zs = sym.sym("xs", s.nx), sym.sym("zs", s.nz)
        p, u = sym.sym("p", len(s.parameters)), sym.sym("u", len(s.inputs))
        x, z = xs * ca.DM(self.xn), zs * ca.DM(self.zn)
        self.sym = (t, xs, zs, p, u)
        self.ode_s = s.f_ode(t, x, z, p, u) / ca.DM(self.xn)
        self.alg_s = s.g_alg(t, x, z, p, u)
        self.out = s.f_out(t, x, z, p, u)

    # -- functions of (t, xs, zs, p, u) --------------------------------------------------------
    def dae_functions(self) -> tuple[ca.Function, ca.Function]:
        """Scaled ``ode_s(t, xs, zs, p, u)`` and ``alg_s(...)``."""
        t, xs, zs, p, u = self.sym
        return (ca.Function("ode_s", [t, xs, zs, p, u], [self.ode_s]),
                ca.Function("alg_s", [t, xs, zs, p, u], [self.alg_s]))

    def output_function(self) -> ca.Function:
        """Outputs ``y(t, xs, zs, p, u)`` (physical units) of the scaled problem."""
        t, xs, zs, p, u = self.sym
        return ca.Function("out_s", [t, xs, zs, p, u], [self.out])

    # -- explicit (z eliminated) functions of (t, xs, p, u) ----------------------------------------
    def explicit_scaled(self) -> tuple[ca.Function, ca.Function, ca.Function]:
        """``rhs(t, xs, p, u)``, its Jacobian in xs, and outputs ``y(t, xs, p, u)``."""
        s = self.system
        if s.nz == 0:
            t, xs, zs, p, u = self.sym
            rhs = ca.Function("rhs", [t, xs, p, u], [self.ode_s])
            jac = ca.Function("jac_rhs", [t, xs, p, u], [ca.jacobian(self.ode_s, xs)])
            y = ca.Function("y", [t, xs, p, u], [self.out])
            return rhs, jac, y
        f = s.explicit()
        t, xs = ca.MX.sym("t"), ca.MX.sym("xs", s.nx)
        p, u = ca.MX.sym("p", len(s.parameters)), ca.MX.sym("u", len(s.inputs))
        xdot, y = f(t, xs * ca.DM(self.xn), p, u)
        rhs_e = xdot / ca.DM(self.xn)
        rhs = ca.Function("rhs", [t, xs, p, u], [rhs_e])
        jac = ca.Function("jac_rhs", [t, xs, p, u], [ca.jacobian(rhs_e, xs)])
        yf = ca.Function("y", [t, xs, p, u], [y])
        return rhs, jac, yf

    # -- the parameter-only part precomputed (what the integrators use) ---------------------
    def hoisted(self) -> Hoisted:
        """The hoisted split of the scaled problem (``system.cache["hoisted"]``)."""
        return self.system.cache.get("hoisted", self._build_hoisted)

    def _build_hoisted(self) -> Hoisted:
        t, xs, zs, p, u = self.sym
        (ode, alg, out), extracted, values = ca.extract_parametric([self.ode_s, self.alg_s, self.out], p)
        w = ca.vertcat(p, *extracted)
        args, names = [t, xs, zs, w, u], ["t", "xs", "zs", "w", "u"]
        exprs = _NoSymbolic(self.system) if self.external else (ode, alg, out)
        return Hoisted(pre=ca.Function("hoist_pre", [p], [ca.vertcat(p, *values)], ["p"], ["w"]),
                       ode=ca.Function("ode_h", args, [ode], names, ["xsdot"]),
                       alg=ca.Function("alg_h", args, [alg], names, ["res"]),
                       out=ca.Function("out_h", args, [out], names, ["y"]),
                       sym=(t, xs, zs, w, u), exprs=exprs)

    def explicit_hoisted(self) -> tuple[ca.Function, ca.Function]:
        """``rhs(t, xs, w, u)`` (tear variables eliminated by Newton) and its Jacobian in xs."""
        return self.system.cache.get("explicit_hoisted", self._build_explicit_hoisted)

    def _build_explicit_hoisted(self) -> tuple[ca.Function, ca.Function]:
        s, h = self.system, self.hoisted()
        tears = self.fmu_tears()     # Model Exchange FMUs: evaluated first when nothing loops through them
        if tears is not None:
            return self._explicit_with_fmus(tears)
        if s.nz == 0:
            t, xs, _, w, u = h.sym
            ode = h.exprs[0]
            return (ca.Function("rhs", [t, xs, w, u], [ode]),
                    ca.Function("jac_rhs", [t, xs, w, u], [ca.jacobian(ode, xs)]))
        t, xs = ca.MX.sym("t"), ca.MX.sym("xs", s.nx)
        w, u = ca.MX.sym("w", h.sym[3].numel()), ca.MX.sym("u", len(s.inputs))
        zs = self.tear_rootfinder_hoisted()(ca.DM(s.z_guess()) / ca.DM(self.zn), ca.vertcat(t, xs, w, u))
        rhs_e = h.ode(t, xs, zs, w, u)
        return (ca.Function("rhs", [t, xs, w, u], [rhs_e]),
                ca.Function("jac_rhs", [t, xs, w, u], [ca.jacobian(rhs_e, xs)]))

    def fmu_tears(self) -> ca.Function | None:
        """``(t, xs, w, u) -> zs`` for a System with Model Exchange FMUs when nothing loops through
        them: their unknowns (the last tear variables, see :mod:`hydronet.fmu.embed`) straight from
        the FMUs, Newton only on the circuit's own tear variables. None otherwise (and without FMUs)."""
        if not self.external:
            return None
        return self.system.cache.get("fmu_tears", self._build_fmu_tears)

    def _build_fmu_tears(self) -> ca.Function | None:
        from ..fmu.embed import explicit_unknowns
        direct = explicit_unknowns(self.system)
        if direct is None:
            return None
        s, h = self.system, self.hoisted()
        nw = sum(len(c.hidden_inputs()) for c in s.external.values())
        nz0, npar = s.nz - nw, len(s.parameters)
        t, xs = ca.MX.sym("t"), ca.MX.sym("xs", s.nx)
        w, u = ca.MX.sym("w", h.sym[3].numel()), ca.MX.sym("u", len(s.inputs))
        # the hoisted parameter vector starts with p itself (see _build_hoisted)
        ws = direct(t, xs * ca.DM(self.xn), w[:npar], u) / ca.DM(self.zn[nz0:])
        if nz0:
            z0 = ca.MX.sym("z0", nz0)
            res = h.alg(t, xs, ca.vertcat(z0, ws), w, u)[:nz0]
            g = ca.Function("g_circuit", [z0, ca.vertcat(t, xs, w, u)], [res])
            rf = ca.rootfinder("loops_circuit", "newton", g, {"abstol": 1e-12, "max_iter": 50,
                                                               "error_on_fail": False})
            zs = ca.vertcat(rf(ca.DM(s.z_guess()[:nz0]) / ca.DM(self.zn[:nz0]), ca.vertcat(t, xs, w, u)), ws)
        else:
            zs = ws
        return ca.Function("fmu_tears", [t, xs, w, u], [zs], ["t", "xs", "w", "u"], ["zs"])

    def _explicit_with_fmus(self, tears: ca.Function) -> tuple[ca.Function, ca.Function]:
        """``rhs`` and its Jacobian with the tear variables from :meth:`fmu_tears`."""
        s, h = self.system, self.hoisted()
        t, xs = ca.MX.sym("t"), ca.MX.sym("xs", s.nx)
        w, u = ca.MX.sym("w", h.sym[3].numel()), ca.MX.sym("u", len(s.inputs))
        rhs_e = h.ode(t, xs, tears(t, xs, w, u), w, u)
        return (ca.Function("rhs", [t, xs, w, u], [rhs_e]),
                ca.Function("jac_rhs", [t, xs, w, u], [ca.jacobian(rhs_e, xs)]))

    def tear_rootfinder_hoisted(self, abstol: float = 1e-12, max_iter: int = 50) -> ca.Function:
        """Newton ``(zs_guess, [t; xs; w; u]) -> zs`` on the hoisted loop residuals (a new object:
        callers cache it, per thread where it runs)."""
        h = self.hoisted()
        t, xs, zs, w, u = h.sym
        # through the function, not h.exprs: the same expression in SX, and available in MX
        g = ca.Function("g_h", [zs, ca.vertcat(t, xs, w, u)], [h.alg(t, xs, zs, w, u)])
        return ca.rootfinder("loops_h", "newton", g, {"abstol": abstol, "max_iter": max_iter,
                                                       "error_on_fail": False})

    def solve_z(self, t: float, xs: np.ndarray, p: np.ndarray, u: np.ndarray, z0: np.ndarray) -> np.ndarray:
        """Consistent scaled tear variables at (t, xs) by Newton from ``z0`` (scaled)."""
        s = self.system
        if s.nz == 0:
            return np.zeros(0)
        solver = s.cache.get("tear_rootfinder", self._tear_rootfinder, per_thread=True)
        return np.array(solver(z0, np.concatenate([[t], xs, p, u]))).ravel()

    def _tear_rootfinder(self) -> ca.Function:
        tt, xx, zz, pp, uu = self.sym
        g = ca.Function("g", [zz, ca.vertcat(tt, xx, pp, uu)], [self.alg_s])
        return ca.rootfinder("z0", "newton", g, {"abstol": 1e-12, "max_iter": 100, "error_on_fail": False})


class _NoSymbolic:
    """``Hoisted.exprs`` of a System with Model Exchange FMU components: refused on use.

    Their DAE calls the FMU through CasADi callbacks, so it exists only as MX functions; code that
    needs the SX expressions (the ``idas`` integrator's DAE) gets a clear error instead of a CasADi
    type error. The hoisted functions (``Hoisted.ode`` / ``alg`` / ``out``) work as usual.
    """

    def __init__(self, system: System) -> None:
        self.system = system

    def _refuse(self, *_args) -> None:
        from ..fmu.errors import UnsupportedFeatureError
        raise UnsupportedFeatureError(
            f"{self.system.name}: this solver needs the DAE as symbolic SX expressions, which a System with the "
            f"Model Exchange FMU component(s) {', '.join(self.system.external)} does not have (the FMU is a CasADi "
            "callback); use solver='cvodes' (default), 'bdf', 'radau' or 'lsoda'")

    __iter__ = __getitem__ = __len__ = _refuse


class Trajectory:
    """States along an output grid and all that the outputs there need, evaluated on demand.

    The source of a lazy :class:`~hydronet.result.Result`: ``outputs()`` evaluates every output at
    every point through the hoisted output function mapped over chunks of points (one buffered
    call per chunk); tear variables not returned by the integrator are found first, by Newton
    warm-started from the previous point (one buffered rootfinder call per point).

    Parameters
    ----------
    prob : ScaledProblem
    t : numpy.ndarray
        Output times [s], shape (n,).
    xs : numpy.ndarray
        Scaled states, shape (n, nx).
    zs : numpy.ndarray or None
        Scaled tear variables, shape (n, nz); None: solve them (from ``zs_guess``) when needed.
    p, u_rows : numpy.ndarray
        Parameter vector (SI) and the inputs at each point, shape (n, nu).
    zs_guess : numpy.ndarray
        Scaled tear variables consistent at the start (first Newton guess).
    """

    CHUNK = 16                 # points per mapped output call

    def __init__(self, prob: ScaledProblem, t: np.ndarray, xs: np.ndarray, zs: np.ndarray | None,
                 p: np.ndarray, u_rows: np.ndarray, zs_guess: np.ndarray) -> None:
        self.prob, self.t, self.xs, self.zs = prob, t, xs, zs
        self.p, self.u_rows, self.zs_guess = p, u_rows, zs_guess

    def state_column(self, path: str) -> np.ndarray | None:
        """The trajectory of ``path`` straight from the states when it is (an alias of) one."""
        hit = self.prob.system.state_of(path)
        if hit is None:
            return None
        i, sign = hit
        return sign * (self.xs[:, i] * self.prob.xn[i])

    def tears(self) -> np.ndarray:
        """Scaled tear variables at every point, shape (n, nz)."""
        if self.zs is None:
            self.zs = self._solve_tears()
        return self.zs

    def _solve_tears(self) -> np.ndarray:
        s, n = self.prob.system, len(self.t)
        if s.nz == 0:
            return np.zeros((n, 0))
        w, out = self.prob.hoisted().w(self.p), np.empty((n, s.nz))
        direct = self.prob.fmu_tears()
        if direct is not None:     # Model Exchange FMUs without a loop through them: no Newton on w
            fc = FastCall(direct)
            for k in range(n):
                out[k] = fc(self.t[k], self.xs[k], w, self.u_rows[k])[0]
            return out
        rf = s.cache.get("tear_rootfinder_hoisted", lambda: self.prob.tear_rootfinder_hoisted(max_iter=100),
                         per_thread=True)
        fc = FastCall(rf)
        z = self.zs_guess
        for k in range(n):
            z = fc(z, np.concatenate([[self.t[k]], self.xs[k], w, self.u_rows[k]]))[0]
            out[k] = z
        return out

    def outputs(self) -> np.ndarray:
        """Every output at every point, shape (n, ny), physical units."""
        n, h = len(self.t), self.prob.hoisted()
        zs, ny = self.tears(), h.out.nnz_out(0)
        m = min(self.CHUNK, n)
        fmap = self.prob.system.cache.get(("out_map", m), lambda: h.out.map(m, [False, False, False, True, False],
                                                                           [False]))
        fc = FastCall(fmap)
        fc.set(3, h.w(self.p))
        y = np.empty((n, ny))
        for a in range(0, n, m):
            b = min(a + m, n)
            idx = np.minimum(np.arange(a, a + m), n - 1)      # the last chunk repeats its last point
            res = fc(self.t[idx], self.xs[idx].ravel(), zs[idx].ravel(), None, self.u_rows[idx].ravel())[0]
            y[a:b] = res.reshape(m, ny)[:b - a]
        return y
