"""Initialization: consistent tear variables and steady-state operating points."""
from __future__ import annotations

import copy
import time
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from ..errors import InitializationError
from ..system import System
from .operating_range import CavitationWarning, batch_physical, first_violation
from .problem import FastCall, ScaledProblem

__all__ = ["OperatingPoint", "steady_state", "pseudo_transient", "BatchSolution", "newton_batch"]


@dataclass
class OperatingPoint:
    """A steady state: ``x`` (physical units), tear variables ``z``, the parameters and inputs used,
    and every output by path (``op["vol.port.p"]``)."""

    system: System
    t: float
    x: np.ndarray
    z: np.ndarray
    p: np.ndarray
    u: np.ndarray
    residual: float                        # largest row-scaled residual (scaled-state units)
    rank_deficiency: int = 0               # > 0: a family of equilibria (neutral directions)
    free_directions: list[list[str]] = field(default_factory=list)
    values: dict[str, float] = field(default_factory=dict)

    def __getitem__(self, path: str) -> float:
        return self.values[self.system.outputs[self.system.output_index(path)]]

    @property
    def params(self) -> dict[str, float]:
        return dict(zip(self.system.parameters, self.p))


def _steady_functions(system: System):
    """``(prob, F, J)``: the scaled residual of a steady state in w = (xs, zs) and its Jacobian (cached)."""
    def build():
        prob = system.cache.get("scaled_problem", lambda: ScaledProblem(system))
        t, xs, zs, p, u = prob.sym
        w = ca.vertcat(xs, zs)
        F = ca.vertcat(prob.ode_s, prob.alg_s)
        return prob, ca.Function("F", [w, t, p, u], [F]), ca.Function("J", [w, t, p, u], [ca.jacobian(F, w)])
    return system.cache.get("steady_functions", build)


def free_mask(system: System, hold: list[str] | None = None) -> np.ndarray:
    """Unknowns of a steady state in ``w = (xs, zs)``: False for held states (declared
    ``fixed=True`` or named in ``hold``); also the residual rows kept."""
    held = system.fixed_mask()
    for path in hold or []:
        hit = system.state_of(path)
        if hit is None:
            raise InitializationError(f"initialization: cannot hold '{path}': not a state")
        held[hit[0]] = True
    return np.concatenate([~held, np.ones(system.nz, dtype=bool)])


#: work budget of the pseudo-transient stage of :func:`steady_state`: steps, wall time [s] (the
#: registered circuits settle in 30..50 steps)
_PTC_STEPS = 500
_PTC_WALL = 5.0


class _Setup:
    """One steady-state problem: scaled unknowns ``w = (xs, zs)``, the free ones (held states
    dropped) and the residual rows kept, with ``fun``/``jac`` of the free unknowns."""

    def __init__(self, system: System, params, start, inputs, guess, t: float, hold) -> None:
        self.system = system
        self.prob, self._F, self._J = _steady_functions(system)
        self.p = system.param_vector(params)
        self.u = system.input_vector(inputs)
        self.t = float(t)
        if isinstance(guess, OperatingPoint):
            x0, z0 = guess.x.copy(), guess.z.copy()
        else:
            x0 = np.asarray(guess, dtype=float) if guess is not None else system.x_start(params, start)
            z0 = system.z_guess(start)
        self.w0 = np.concatenate([x0 / self.prob.xn, z0 / self.prob.zn])
        bad = np.flatnonzero(~np.isfinite(self.w0))
        if bad.size:
            i = int(bad[0])
            path = (system.states + system.algebraics)[i]
            value = x0[i] if i < system.nx else z0[i - system.nx]
            raise InitializationError(f"initialization (steady state): the start value of {path} is {value}; give a "
                                      f"finite start (start={{'{path}': ...}}) or a finite guess")
        self.free = free_mask(system, hold)
        self.rows = self.free.copy()                 # derivative rows of held states are dropped
        self.is_state = self.free[:system.nx].sum()  # the first ``is_state`` free unknowns are states
        labels = [f"der({s})" for s in system.states] + [f"loop residual for {a}" for a in system.algebraics]
        self.labels = [lab for lab, keep in zip(labels, self.rows) if keep]
        self.unknowns = [n for n, keep in zip(system.states + system.algebraics, self.free) if keep]

    def full(self, wf: np.ndarray) -> np.ndarray:
        w = self.w0.copy()
        w[self.free] = wf
        return w

    def fun(self, wf: np.ndarray) -> np.ndarray:
        return np.array(self._F(self.full(wf), self.t, self.p, self.u)).ravel()[self.rows]

    def jac(self, wf: np.ndarray) -> np.ndarray:
        return np.array(self._J(self.full(wf), self.t, self.p, self.u))[np.ix_(self.rows, self.free)]

    def scaled(self, wf: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(r, J, s)``: residual, Jacobian and row-scaled residual ``|r_i| / |J_i|`` at ``wf``."""
        r, Jm = self.fun(wf), self.jac(wf)
        rn = np.linalg.norm(Jm, axis=1)
        with np.errstate(invalid="ignore"):
            s = np.abs(r) / np.where(rn > 0, rn, 1.0)
        return r, Jm, np.where(np.isfinite(s), s, np.inf)

    def point(self, wf: np.ndarray, Jm: np.ndarray, residual: float) -> OperatingPoint:
        """The operating point at the free unknowns ``wf`` (neutral directions from ``Jm``)."""
        system, nx = self.system, self.system.nx
        w = self.full(wf)
        deficiency, free_dirs = 0, []
        if Jm.size:
            sv = np.linalg.svd(Jm, compute_uv=True)
            s_vals = sv[1]
            smax = s_vals.max(initial=0.0)
            deficiency = int(np.sum(s_vals <= 1e-10 * max(smax, 1e-300))) + max(0, Jm.shape[1] - Jm.shape[0])
            if deficiency:
                names = [n for n, keep in zip(system.states + system.algebraics, self.free) if keep]
                for vec in sv[2][-deficiency:]:
                    big = np.abs(vec) > 0.1 * np.abs(vec).max()
                    free_dirs.append([n for n, b in zip(names, big) if b])
        x = w[:nx] * self.prob.xn
        z = w[nx:] * self.prob.zn
        y = np.array(system.f_out(self.t, x, z, self.p, self.u)).ravel()
        return OperatingPoint(system, self.t, x, z, self.p, self.u, residual, deficiency, free_dirs,
                              dict(zip(system.outputs, y)))


@dataclass
class _Attempt:
    """What one method reached: the free unknowns, residual, Jacobian, row-scaled residual."""

    method: str
    wf: np.ndarray
    r: np.ndarray
    J: np.ndarray
    s: np.ndarray
    note: str = ""
    steps: int = 0

    @property
    def worst(self) -> float:
        return float(self.s.max(initial=0.0))


def _newton(setup: _Setup, wf0: np.ndarray, method: str = "Newton") -> _Attempt:
    """Least-squares Newton (Levenberg-Marquardt, exact Jacobian) from ``wf0``."""
    if wf0.size == 0:
        r, Jm, s = setup.scaled(wf0)
        return _Attempt(method, wf0, r, Jm, s)
    with np.errstate(all="ignore"):
        try:
            sol = least_squares(setup.fun, wf0, jac=setup.jac, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                                max_nfev=2000)
            wf = sol.x
        except ValueError:                           # residual not finite at the start
            wf = wf0
        r, Jm, s = setup.scaled(wf)
    return _Attempt(method, wf, r, Jm, s)


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(A, b, rcond=None)[0]


def _pseudo_transient(setup: _Setup, wf0: np.ndarray, *, switch: float = 1e-6, max_steps: int = 3000,
                      max_wall: float = 20.0) -> _Attempt:
    """Pseudo-transient continuation: implicit Euler in (frozen-input) time with growing steps.

    Integrates ``xs' = F(xs, zs)``, ``0 = G(xs, zs)`` (the scaled system, inputs held at ``t``) by
    implicit Euler steps ``(v - w)/dtau = F(v)``, each solved by Newton's method, until the
    row-scaled residual is below ``switch``; the step grows by switched evolution relaxation
    (``dtau_{k+1} = dtau_k * |F_k| / |F_{k+1}|``, at most x4 per step) and is cut by 4 where an
    implicit step fails. As ``dtau`` grows the step becomes a Newton step. A work budget bounds it:
    ``max_steps`` pseudo-time steps and ``max_wall`` seconds.
    """
    n_state = int(setup.is_state)
    mass = np.zeros(len(wf0))
    mass[:n_state] = 1.0
    w = np.array(wf0, dtype=float)
    with np.errstate(all="ignore"):
        r, Jm, s = setup.scaled(w)
    if not np.all(np.isfinite(r)):
        return _Attempt("pseudo-transient continuation", w, r, Jm, s, "the residual is not finite at the start")
    rate = np.abs(r[:n_state]).max(initial=0.0)
    dtau = min(1e-2, 1e-2 / rate) if rate > 0 else 1e-2
    norm = np.linalg.norm(r[:n_state]) + 1e-300
    tau, t0, steps = 0.0, time.perf_counter(), 0
    note = ""
    while s.max(initial=0.0) > switch:
        if steps >= max_steps or time.perf_counter() - t0 > max_wall:
            note = (f"stopped after {steps} pseudo-time steps ({time.perf_counter() - t0:.3g} s), pseudo-time "
                    f"{tau:.3g} s, step {dtau:.3g} s")
            break
        if tau > 1e9:
            note = f"reached pseudo-time {tau:.3g} s without settling (no equilibrium in reach)"
            break
        big = np.flatnonzero(np.abs(w) > 1e9)
        if big.size:
            path = setup.unknowns[int(big[0])]
            note = (f"{path} grows without bound ({w[big[0]]:.3g} times its nominal value at pseudo-time "
                    f"{tau:.3g} s)")
            if setup.system.units.get(path) == "Pa":
                owner = setup.system.variables[path].owner if path in setup.system.variables else path
                note += (f": the pressure of '{owner}' rises without bound, as a flow into a closed volume does; "
                         "it has no equilibrium")
            break
        if dtau < 1e-14:
            note = f"the implicit step shrank below 1e-14 s at pseudo-time {tau:.3g} s"
            break
        steps += 1
        v, ok = w.copy(), False
        with np.errstate(all="ignore"):
            for it in range(8):                     # Newton on (v - w)*M - dtau*F(v) = 0
                g = mass * (v - w) - dtau * setup.fun(v)
                A = np.diag(mass) - dtau * setup.jac(v)
                if not (np.all(np.isfinite(g)) and np.all(np.isfinite(A))):
                    break
                dv = _solve(A, -g)
                v = v + dv
                if not np.all(np.isfinite(v)):
                    break
                if np.abs(dv).max(initial=0.0) <= 1e-10 * (1.0 + np.abs(v).max(initial=0.0)):
                    ok = True
                    break
            if ok:
                r_new = setup.fun(v)
                ok = bool(np.all(np.isfinite(r_new)))
        if not ok:
            dtau *= 0.25
            continue
        w, tau = v, tau + dtau
        new_norm = np.linalg.norm(r_new[:n_state]) + 1e-300
        growth = 2.0 if it <= 2 else (1.2 if it <= 4 else 1.0)     # easy implicit steps: longer ones
        dtau = min(dtau * max(growth, float(np.clip(norm / new_norm, 0.25, 4.0))), 1e12)
        norm = new_norm
        with np.errstate(all="ignore"):
            r, Jm, s = setup.scaled(w)
    return _Attempt("pseudo-transient continuation", w, r, Jm, s, note, steps)


def _violation(setup: _Setup, att: _Attempt):
    """The first physical-range violation at an attempt's point (None: physical)."""
    system = setup.system
    w = setup.full(att.wf)
    x = w[:system.nx] * setup.prob.xn
    z = w[system.nx:] * setup.prob.zn
    with np.errstate(all="ignore"):
        y = np.array(system.f_out(setup.t, x, z, setup.p, setup.u)).ravel()
    return first_violation(system, x, z, setup.p, y), y


def _net_inflow(system: System, owner: str, y: np.ndarray) -> str:
    """``" (net inflow q = ... m^3/s)"`` from the through variables of ``owner``'s ports."""
    flows = [path for path, info in system.variables.items()
             if getattr(info, "owner", None) == owner and getattr(info, "kind", None) == "through"
             and getattr(info, "unit", None) == "m^3/s" and path in system._output_index]
    if not flows:
        return ""
    q = sum(float(y[system.output_index(path)]) for path in flows)
    return f", where the net flow into {owner} is q = {q:.4g} m^3/s"


def _refusal(setup: _Setup, att: _Attempt, bad, y: np.ndarray, tol: float) -> str:
    """Message for a root outside the physical range."""
    system = setup.system
    where = f"at t = {setup.t:g} s"
    if bad.kind == "bulk_modulus" and bad.state is not None:
        return (f"initialization (steady state): no equilibrium: the only root found ({att.method}) {where} has "
                f"{bad.describe()}. There der({bad.path}) = E(p)/V*q vanishes because the bulk modulus E "
                f"does, not because the flows balance{_net_inflow(system, bad.owner, y)}: a flow into a closed "
                f"volume has no equilibrium (the pressure of '{bad.owner}' rises without bound). Give "
                f"'{bad.owner}' an outlet (an Orifice to a Tank, a relief valve) or simulate the transient instead")
    return (f"initialization (steady state): the root found ({att.method}) {where} is not physical: "
            f"{bad.describe()}; refused. Give start values near the physical operating point "
            "(start={...}), check the sources and the fluid parameters, or check that an equilibrium exists")


def gas_release_parameters(system: System) -> np.ndarray:
    """Indices of the fluids' ``air_release`` parameters in the parameter vector (cached)."""
    return system.cache.get("gas_release_parameters", lambda: np.array(
        [i for i, n in enumerate(system.parameters) if n == "fluid.air_release" or n.endswith(".fluid.air_release")],
        dtype=int))


def gas_free(system: System, p: np.ndarray) -> np.ndarray | None:
    """``p`` with every fluid's gas release turned off, or None where none is on.

    The steady states of capacitances (``V/E(p) * p' = q``) do not depend on the bulk modulus, so
    the roots of the model without gas release are roots of the model with it; but below the
    release pressure ``E`` falls by orders of magnitude and ``p' = E*q/V`` flattens, which stalls
    Newton's method where an iterate overshoots below atmospheric pressure. Solving without it
    first and polishing with it keeps the steady state as robust as for the thesis' oil law.
    """
    idx = gas_release_parameters(system)
    p = np.asarray(p, dtype=float)
    if not idx.size or not np.any(p[..., idx] != 0.0):
        return None
    q = p.copy()
    q[..., idx] = 0.0
    return q


def _gas_free_start(setup: "_Setup", wf0: np.ndarray, tol: float) -> np.ndarray:
    """The root of the problem without gas release as the start of Newton on the real one (or
    ``wf0`` where there is no gas release or that root is not found)."""
    p0 = gas_free(setup.system, setup.p)
    if p0 is None:
        return wf0
    alt = copy.copy(setup)
    alt.p = p0
    att = _newton(alt, wf0)
    return att.wf if att.worst <= tol else wf0


def steady_state(system: System, *, params: dict[str, float] | None = None, start: dict[str, float] | None = None,
                 inputs: dict[str, float] | None = None, guess: "OperatingPoint | np.ndarray | None" = None,
                 t: float = 0.0, tol: float = 1e-9, hold: list[str] | None = None) -> OperatingPoint:
    """Operating point with every state derivative and loop residual zero, inside the physical range.

    Newton's method (least squares with the exact Jacobian) from the guess first; where it does
    not converge, or lands outside the physical range, pseudo-transient continuation from the
    guess (:func:`pseudo_transient`: implicit Euler in time with the inputs frozen at ``t`` and
    growing steps, until ``x'`` vanishes) and Newton from where it stops. A root is refused
    when it is outside the physical range (see :mod:`hydronet.solvers.operating_range`): a value
    is NaN or infinite, the bulk modulus ``E0 + Kp*p`` at a pressure is <= 0, or an absolute
    pressure is below the vapour pressure ``p_vap`` of a fluid that declares one. A fluid without
    a cavitation model (the default ``Fluid``) has 0 Pa absolute as its limit: a root below vacuum
    is returned only when no physical one is found, with a
    :class:`~hydronet.solvers.operating_range.CavitationWarning` naming the variable.

    Parameters
    ----------
    system : System
    params, inputs : dict, optional
        Parameter and input overrides by path.
    start : dict, optional
        Start guesses by path (any alias of a state).
    guess : OperatingPoint or array, optional
        Previous solution to start from (continuation); overrides the start values. From a guess
        the pseudo-transient stage (which may reach an equilibrium far from it, on another branch)
        runs only where Newton's root is refused; call :func:`pseudo_transient` for it.
    t : float
        Time at which the (time-dependent) inputs are evaluated [s].
    tol : float
        Convergence limit on the row-scaled residual (in nominal units of the states).
    hold : list of str, optional
        States kept at their start (their derivative equation dropped); default: states declared
        ``fixed=True``.

    Raises
    ------
    InitializationError
        No physical steady state found from the guess: names the states whose equations stay
        unbalanced, or the variable and component outside the physical range (a flow into a
        closed volume is named as having no equilibrium).
    """
    refuse = getattr(system, "refuse_sampled_blocks", None)
    if refuse is not None:
        refuse("a steady state")
    setup = _Setup(system, params, start, inputs, guess, t, hold)
    wf0 = setup.w0[setup.free]
    refused = None                                   # (attempt, violation, outputs) of a refused root
    below_vacuum = None                              # the same for a root only below vacuum (a warning)
    newton = _newton(setup, _gas_free_start(setup, wf0, tol))
    if newton.worst <= tol:
        bad, y = _violation(setup, newton)
        if bad is None:
            return setup.point(newton.wf, newton.J, newton.worst)
        if bad.kind == "vacuum":
            below_vacuum = (newton, bad, y)
        else:
            refused = (newton, bad, y)
    # From a warm start (continuation, sweeps) the caller asks for the root near the guess: the
    # pseudo-transient stage, which goes wherever the dynamics settle (maybe another branch),
    # runs only when that root is refused. pseudo_transient() runs it on request.
    final, ptc = newton, None
    if guess is None or refused is not None:
        ptc = _pseudo_transient(setup, wf0, max_steps=_PTC_STEPS, max_wall=_PTC_WALL)
        final = _newton(setup, ptc.wf, "pseudo-transient continuation, then Newton")
        if final.worst <= tol:
            bad, y = _violation(setup, final)
            if bad is None:
                return setup.point(final.wf, final.J, final.worst)
            if bad.kind == "vacuum":
                below_vacuum = below_vacuum or (final, bad, y)
            else:
                refused = refused or (final, bad, y)
    if below_vacuum is not None:
        att, bad, _ = below_vacuum
        warnings.warn(CavitationWarning(
            f"steady state of {system.name} at t = {setup.t:g} s ({att.method}): {bad.describe()}. The result is "
            "kept; give the fluid a vapour pressure (p_vap) to refuse it, or check the sources (a pump drawing "
            "more than its inlet delivers)"), stacklevel=2)
        return setup.point(att.wf, att.J, att.worst)
    if refused is not None:
        raise InitializationError(_refusal(setup, *refused, tol))
    best = min((newton, final), key=lambda a: a.worst)
    worst = np.argsort(-best.s)[:3]
    if ptc is None:
        how = "from the guess by Newton's method (pseudo-transient continuation is not tried from a guess: " \
              "hydronet.solvers.initialization.pseudo_transient)"
    else:
        how = "from the start values by Newton's method or pseudo-transient continuation" + \
              (f" ({ptc.note})" if ptc.note else "")
    raise InitializationError(
        f"initialization (steady state) failed at t = {setup.t:g} s: no equilibrium found {how}; largest residuals: " +
        ", ".join(f"{setup.labels[i]} = {best.r[i]:.3g}" for i in worst) +
        ". Give better start values (start={...}), hold a state (hold=[...]), or check that an "
        "equilibrium exists (a free mass under a constant force has none)")


def pseudo_transient(system: System, *, params: dict[str, float] | None = None,
                     start: dict[str, float] | None = None, inputs: dict[str, float] | None = None,
                     guess: "OperatingPoint | np.ndarray | None" = None, t: float = 0.0, tol: float = 1e-9,
                     hold: list[str] | None = None, max_steps: int = 3000, max_wall: float = 20.0) -> OperatingPoint:
    """Steady state by pseudo-transient continuation only (then Newton), physical range checked.

    The second stage of :func:`steady_state`, callable on its own: the scaled system is integrated
    by implicit Euler with the inputs frozen at ``t`` and steps growing by switched evolution
    relaxation until the row-scaled residual is below 1e-6, then Newton's method polishes to
    ``tol``. For a stable equilibrium this is the point a simulation settles at.

    Parameters
    ----------
    system, params, start, inputs, guess, t, tol, hold
        As for :func:`steady_state`.
    max_steps : int
        Pseudo-time steps at most.
    max_wall : float
        Wall-time budget of the continuation [s].

    Raises
    ------
    InitializationError
        Not converged within the budget, or the root is outside the physical range.
    """
    setup = _Setup(system, params, start, inputs, guess, t, hold)
    ptc = _pseudo_transient(setup, setup.w0[setup.free], max_steps=max_steps, max_wall=max_wall)
    final = _newton(setup, ptc.wf, "pseudo-transient continuation, then Newton")
    if final.worst > tol:
        worst = np.argsort(-final.s)[:3]
        raise InitializationError(
            f"initialization (pseudo-transient continuation) failed at t = {setup.t:g} s"
            + (f": {ptc.note}" if ptc.note else "") + "; largest residuals: " +
            ", ".join(f"{setup.labels[i]} = {final.r[i]:.3g}" for i in worst) +
            ". Raise max_steps/max_wall, give better start values, or check that an equilibrium exists")
    bad, y = _violation(setup, final)
    if bad is not None and bad.kind == "vacuum":
        warnings.warn(CavitationWarning(f"steady state of {system.name} at t = {setup.t:g} s (pseudo-transient "
                                        f"continuation): {bad.describe()}"), stacklevel=2)
    elif bad is not None:
        raise InitializationError(_refusal(setup, final, bad, y, tol))
    return setup.point(final.wf, final.J, final.worst)


# --------------------------------------------------------------------------------------------
# many steady states at once (stability maps, continuation of many branches)


@dataclass
class BatchSolution:
    """Result of :func:`newton_batch` for ``N`` problems.

    Attributes
    ----------
    w : numpy.ndarray
        Scaled unknowns ``(xs, zs)`` per problem, shape ``(N, nx + nz)`` (the last iterate where
        not converged).
    ok : numpy.ndarray of bool
        Converged: row-scaled residual <= ``tol`` (as :func:`steady_state` accepts) and every state
        finite, every pressure state at or above its fluid's limit with a positive bulk modulus
        (:func:`hydronet.solvers.operating_range.batch_physical`).
    residual : numpy.ndarray
        Largest row-scaled residual (scaled-state units), NaN where not finite.
    rank_deficiency : numpy.ndarray of int
        Singular values of the Jacobian <= 1e-10 of the largest, as in ``steady_state``.
    iterations : numpy.ndarray of int
        Newton iterations per problem.
    """

    w: np.ndarray
    ok: np.ndarray
    residual: np.ndarray
    rank_deficiency: np.ndarray
    iterations: np.ndarray

    def x(self, system: System) -> np.ndarray:
        """States in physical units, shape ``(N, nx)``."""
        return self.w[:, :system.nx] * _scales(system)[:system.nx]

    def z(self, system: System) -> np.ndarray:
        """Tear variables in physical units, shape ``(N, nz)``."""
        return self.w[:, system.nx:] * _scales(system)[system.nx:]


def _scales(system: System) -> np.ndarray:
    xn = np.where(np.asarray(system.x_nominal) > 0, system.x_nominal, 1.0)
    zn = np.where(np.asarray(system.z_nominal) > 0, system.z_nominal, 1.0)
    return np.concatenate([xn, zn])


def _mapped_residual(system: System, n: int) -> FastCall:
    """``F`` and dense ``J`` of the scaled steady-state problem mapped over ``n`` points
    (a buffered caller, one per thread: its buffers are state)."""
    def build() -> FastCall:
        prob = system.cache.get("scaled_problem", lambda: ScaledProblem(system))
        t, xs, zs, p, u = prob.sym
        w = ca.vertcat(xs, zs)
        expr = ca.vertcat(prob.ode_s, prob.alg_s)
        fj = ca.Function("FJ", [w, t, p, u], [expr, ca.densify(ca.jacobian(expr, w))])
        return FastCall(fj.map(n) if n > 1 else fj)
    return system.cache.get(("steady_residual_map", n), build, per_thread=True)


def _solve_stack(J: np.ndarray, F: np.ndarray) -> np.ndarray:
    """``-J^-1 F`` per problem; NaN rows where ``J`` is singular."""
    try:
        return -np.linalg.solve(J, F[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full(F.shape, np.nan)
        for k in range(len(F)):
            try:
                out[k] = -np.linalg.solve(J[k], F[k])
            except np.linalg.LinAlgError:
                pass
        return out


def newton_batch(system: System, w0: np.ndarray, p: np.ndarray, u: np.ndarray, *, t: float = 0.0,
                 tol: float = 1e-9, hold: list[str] | None = None, max_iter: int = 20,
                 step_tol: float = 1e-11) -> BatchSolution:
    """Newton's method on ``N`` independent steady-state problems at once.

    All problems are evaluated in one call of the CasADi residual and Jacobian mapped over ``N``
    points, and stepped by one stacked ``numpy.linalg.solve``; each problem stops on its own
    (a problem's result does not depend on the others in the batch). A problem is accepted when
    its row-scaled residual is <= ``tol`` (the test of :func:`steady_state`) after a step smaller
    than ``step_tol``, so that it lands on the root to rounding, as the least-squares solve of
    ``steady_state`` does. No globalization: a problem that fails here (singular Jacobian,
    divergence) should be retried with ``steady_state``.

    Parameters
    ----------
    system : System
    w0 : numpy.ndarray
        Start guesses of the scaled unknowns ``(x / x_nominal, z / z_nominal)``, shape
        ``(N, nx + nz)``; held states stay at their guess.
    p, u : numpy.ndarray
        Parameter and input vectors per problem, shapes ``(N, n_p)`` and ``(N, n_u)``.
    t : float
        Time at which the inputs are evaluated [s].
    tol : float
        Limit on the row-scaled residual (nominal units of the states).
    hold : list of str, optional
        States held at their guess (besides those declared ``fixed=True``).
    max_iter : int
        Newton iterations at most.
    step_tol : float
        The last step (infinity norm, scaled units) must be below this for early acceptance.

    Returns
    -------
    BatchSolution
    """
    p_free = gas_free(system, p)
    if p_free is not None:                     # solve without gas release first (see gas_free)
        pre = newton_batch(system, w0, p_free, u, t=t, tol=tol, hold=hold, max_iter=max_iter, step_tol=step_tol)
        w0 = np.where(pre.ok[:, None], pre.w, np.asarray(w0, dtype=float))
    w = np.array(w0, dtype=float, copy=True)
    n, nw = w.shape
    free = free_mask(system, hold)
    nf = int(free.sum())
    fc = _mapped_residual(system, n)
    fc.set(1, np.full(n, float(t)))
    fc.set(2, np.asarray(p, dtype=float).ravel())
    fc.set(3, np.asarray(u, dtype=float).ravel())
    active = np.ones(n, dtype=bool)
    ok = np.zeros(n, dtype=bool)
    res = np.full(n, np.nan)
    iters = np.zeros(n, dtype=int)
    last = np.full(n, np.inf)
    J_ok = np.zeros((n, nf, nf))
    for it in range(max_iter + 1):
        F_all, J_all = fc(w.ravel())
        F = F_all.reshape(n, nw)[:, free]
        J = J_all.reshape(n, nw, nw).transpose(0, 2, 1)[:, free][:, :, free]
        finite = np.isfinite(F).all(axis=1) & np.isfinite(J).all(axis=(1, 2))
        rn = np.linalg.norm(J, axis=2)
        with np.errstate(invalid="ignore"):
            sc = (np.abs(F) / np.where(rn > 0, rn, 1.0)).max(axis=1, initial=0.0)
        active &= finite
        good = active & (sc <= tol)
        stop = good & (last <= step_tol) if it < max_iter else good
        if stop.any():
            ok |= stop
            res[stop] = sc[stop]
            J_ok[stop] = J[stop]
            iters[stop] = it
        active &= ~stop
        if it == max_iter or not active.any():
            break
        idx = np.flatnonzero(active)
        dw = _solve_stack(J[idx], F[idx])
        bad = ~np.isfinite(dw).all(axis=1)
        if bad.any():                          # singular: keep the point if it already meets tol
            keep = idx[bad & good[idx]]
            ok[keep] = True
            res[keep] = sc[keep]
            J_ok[keep] = J[keep]
            iters[keep] = it
            active[idx[bad]] = False
            idx, dw = idx[~bad], dw[~bad]
        wf = w[idx][:, free] + dw
        w[np.ix_(idx, np.flatnonzero(free))] = wf
        last[idx] = np.abs(dw).max(axis=1, initial=0.0)
    if ok.any():                               # roots outside the physical range do not count
        phys = batch_physical(system, w[ok, :system.nx] * _scales(system)[:system.nx], np.asarray(p, dtype=float)[ok])
        ok[np.flatnonzero(ok)[~phys]] = False
    rd = np.full(n, -1, dtype=int)
    if ok.any() and nf:
        s_vals = np.linalg.svd(J_ok[ok], compute_uv=False)
        smax = s_vals.max(axis=1, initial=0.0)
        rd[ok] = np.sum(s_vals <= 1e-10 * np.maximum(smax, 1e-300)[:, None], axis=1)
    elif ok.any():
        rd[ok] = 0
    return BatchSolution(w, ok, res, rd, iters)
