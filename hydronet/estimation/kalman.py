"""Extended and unscented Kalman filters on a compiled System with random-walk parameters.

Thesis chapter 10 (reconstructed [R], reference section 10): the state of the circuit is augmented
with the unknown parameters, each modelled as a random walk ``theta' = w_theta`` (a constant when
its process noise is zero), and the augmented state is estimated from sampled, noisy measurements
of some outputs. The filters themselves are the textbook ones [Simon 2006, ch. 13-14]:

* prediction over each sample interval by the compiled CVODES integrator (inputs held from the
  previous sample, interval split at the input breakpoints like :func:`hydronet.simulate`);
* EKF: covariance propagated with the exact transition Jacobian ``d x(t_k+1) / d [x(t_k); theta]``
  from CasADi's forward sensitivities of the integrator, updated with the exact output Jacobian,
  Joseph form;
* UKF: the scaled unscented transform (``alpha``, ``beta``, ``kappa``) of the augmented state
  through the same integrator and the output function.

Process noise ``{path: sigma}`` on a state or a parameter is a Wiener process of intensity
``sigma^2`` [unit^2/s]: each interval of length ``dt`` adds a zero-mean increment of covariance
``sigma^2*dt`` at its end (the Euler-Maruyama discretization). Measurement noise ``{path: sigma}``
is white, independent between outputs and samples. A NaN sample is a missing measurement: that
output is left out of the update at that sample (the other outputs still update); a sample with
every output missing is a pure prediction.
"""
from __future__ import annotations

import time as _time
from typing import Any, Mapping

import numpy as np

from ..errors import ParameterError, UnknownPathError
from ..util import suggest
from .checks import (check_inputs, check_outputs, check_params, check_series, check_sigmas, check_system,
                     check_time, _number)
from .estimate import Estimate
from .model import StepModel

__all__ = ["ExtendedKalmanFilter", "UnscentedKalmanFilter"]


class _KalmanFilter:
    """Common set-up of the EKF and the UKF (see the module docstring)."""

    method = ""

    def __init__(self, system: Any, outputs: Any, params: Mapping[str, tuple[float, float]] | None = None,
                 measurement_noise: Mapping[str, float] | None = None,
                 process_noise: Mapping[str, float] | None = None, inputs: Mapping[str, float] | None = None, *,
                 start: Mapping[str, float] | None = None, start_sigma: Mapping[str, float] | None = None,
                 fixed: Mapping[str, float] | None = None, log_params: bool | Any = True, rtol: float = 1e-8,
                 atol: float = 1e-10) -> None:
        what = type(self).__name__
        self.system = check_system(system, what)
        self.outputs = check_outputs(system, outputs, what)
        if measurement_noise is None:
            raise ParameterError(f"{what}: measurement_noise is required: {{output path: sigma}} for "
                                 f"{', '.join(self.outputs)}")
        self.noise = check_sigmas(self.outputs, measurement_noise, what)
        self.param_paths, self.guess, self.param_sigma = check_params(system, params, what, with_sigma=True)
        for name, tol in (("rtol", rtol), ("atol", atol)):
            if not (np.isfinite(tol) and tol > 0):
                raise ParameterError(f"{what}: {name} must be finite and > 0, got {tol!r}")
        # unit of each estimated parameter in the scaled coordinates: its guess (its sigma for a 0 guess)
        scale = np.where(self.guess != 0, np.abs(self.guess), self.param_sigma)
        log = _log_mask(system, self.param_paths, self.guess, log_params, what)
        self.model = StepModel(system, self.param_paths, scale, self.outputs, log=log, rtol=rtol, atol=atol)
        guesses = dict(zip(self.param_paths, self.guess))
        fixed = dict(fixed or {})
        both = set(fixed) & set(guesses)
        if both:
            raise ParameterError(f"{what}: {sorted(both)[0]} is both estimated (params) and held (fixed)")
        guesses = {**fixed, **guesses}
        self.p_base = system.param_vector(guesses)
        self.inputs = dict(inputs or {})
        system.input_vector(self.inputs)                  # refuse unknown inputs now
        x0 = system.x_start(guesses, dict(start or {}))
        m = self.model
        self.z0 = np.concatenate([x0 / m.xn, m.coordinate(self.guess)])
        var0 = np.zeros(m.n)
        # the prior sigma in the coordinates: first order (a relative sigma for log coordinates)
        var0[m.nx:] = (self.param_sigma / m.dtheta(self.z0[m.nx:])) ** 2
        for path, sig in (start_sigma or {}).items():
            i = self._aug_index(path, what, "start_sigma", states_only=True)
            var0[i] = (_number(sig, f"{what}: start_sigma['{path}']") / m.xn[i]) ** 2
            if var0[i] < 0 or not np.isfinite(var0[i]):
                raise ParameterError(f"{what}: start_sigma['{path}'] must be >= 0")
        self.P0 = np.diag(var0)
        # process noise intensity per augmented component, scaled units^2 per second
        self.q = np.zeros(m.n)
        for path, sig in (process_noise or {}).items():
            i = self._aug_index(path, what, "process_noise")
            s = _number(sig, f"{what}: process_noise['{path}']")
            if s < 0:
                raise ParameterError(f"{what}: process_noise['{path}'] must be >= 0, got {s!r}")
            unit = m.xn[i] if i < m.nx else m.dtheta(self.z0[m.nx:])[i - m.nx]
            self.q[i] = (s / unit) ** 2

    def _aug_index(self, path: str, what: str, arg: str, states_only: bool = False) -> int:
        if not states_only and path in self.param_paths:
            return self.model.nx + self.param_paths.index(path)
        hit = self.system.state_of(path)
        if hit is None:
            known = self.system.states + ([] if states_only else self.param_paths)
            raise UnknownPathError(f"{what}: {arg} names '{path}', which is neither a state"
                                   f"{'' if states_only else ' nor an estimated parameter'}{suggest(path, known)}")
        return hit[0]

    # -- the run -------------------------------------------------------------------------
    def run(self, t: Any, y: Mapping[str, Any], u: Mapping[str, Any] | None = None) -> Estimate:
        """Filter the measurements ``y`` taken at the times ``t``.

        Parameters
        ----------
        t : array of float
            Sample times [s], strictly increasing; the filter starts at ``t[0]`` from the start
            state (``start``) and the parameter guesses, and updates with the sample at ``t[0]``.
        y : dict of str -> array
            One series per measured output, each of ``len(t)`` values in the output's unit; NaN
            marks a missing sample (skipped in the update).
        u : dict of str -> array, optional
            External inputs per sample (held constant until the next sample); inputs not named
            keep the constant values given to the filter.

        Returns
        -------
        Estimate

        Raises
        ------
        ParameterError, UnknownPathError
            Non-monotonic or non-finite times, a series of the wrong length, an unknown path.
        SolverError
            The integrator failed (parameter estimates driven far from physical values).
        """
        what = f"{type(self).__name__}.run"
        tt = check_time(t, what)
        n = len(tt)
        Y = check_series(y, self.outputs, n, what, known=self.system.outputs)
        U = check_inputs(self.system, self.inputs, u, n, what)
        breaks = self.system.breakpoints(self.p_base)
        m = self.model
        Z = np.empty((n, m.n))
        Ps = np.empty((n, m.n, m.n))
        innov = np.full((n, len(self.outputs)), np.nan)
        sdiag = np.empty((n, len(self.outputs)))
        nis = np.full(n, np.nan)
        dof = np.zeros(n, dtype=int)
        z, P = self.z0.copy(), self.P0.copy()
        self.repairs = 0
        t0 = _time.perf_counter()
        for k in range(n):
            if k:
                z, P = self._predict(z, P, tt[k - 1], tt[k], U[k - 1], breaks)
                P = P + np.diag(self.q * (tt[k] - tt[k - 1]))
            z, P, nu, s, e = self._update(z, P, tt[k], Y[k], U[k])
            Z[k], Ps[k] = z, P
            innov[k], sdiag[k] = nu, s
            dof[k] = int(np.isfinite(Y[k]).sum())
            nis[k] = e if dof[k] else np.nan
        wall = _time.perf_counter() - t0
        return Estimate(method=self.method, model=m, t=tt, z=Z, P=Ps, p_base=self.p_base, u=U, y=Y,
                        innovations=innov, s_diag=sdiag, nis=nis, nis_dof=dof, wall_time=wall,
                        repairs=self.repairs)

    def _predict(self, z, P, ta, tb, u, breaks):  # pragma: no cover - abstract
        raise NotImplementedError(f"{type(self).__name__} must define _predict()")

    def _update(self, z, P, t, y, u):  # pragma: no cover - abstract
        raise NotImplementedError(f"{type(self).__name__} must define _update()")


def _log_mask(system: Any, paths: list[str], guess: np.ndarray, log_params: Any, what: str) -> np.ndarray:
    """Which parameters are estimated as logarithms: True -> every one that cannot be negative
    (declared positive or with a lower bound >= 0) and has a positive guess; False -> none; a
    list of paths -> those (each must have a positive guess)."""
    if log_params is True or log_params is False:
        if not log_params:
            return np.zeros(len(paths), dtype=bool)
        out = []
        for p, g in zip(paths, guess):
            d = system.declarations[p]
            out.append(bool(g > 0 and (d.positive or (d.bounds[0] is not None and d.bounds[0] >= 0))))
        return np.array(out, dtype=bool)
    chosen = [log_params] if isinstance(log_params, str) else list(log_params)
    for p in chosen:
        if p not in paths:
            raise UnknownPathError(f"{what}: log_params names '{p}', which is not an estimated parameter"
                                   f"{suggest(str(p), paths)}")
        if not guess[paths.index(p)] > 0:
            raise ParameterError(f"{what}: log_params: {p} needs a positive guess to be estimated as a logarithm")
    return np.array([p in chosen for p in paths], dtype=bool)


class ExtendedKalmanFilter(_KalmanFilter):
    """Extended Kalman filter on the parameter-augmented state of a compiled System ([R] ch. 10).

    Parameters
    ----------
    system : System
        Compiled circuit (``hn.compile``).
    outputs : list of str
        Measured output paths (any path of ``system.outputs``).
    params : dict of str -> (guess, sigma), optional
        Estimated parameters: prior mean and standard deviation [the parameter's unit]. The guess
        is range-checked like ``simulate(params=...)``. Empty: a pure state estimator.
    measurement_noise : dict of str -> float
        Standard deviation of each measured output's noise [its unit], > 0; required.
    process_noise : dict of str -> float, optional
        Wiener-process intensity [unit/sqrt(s)] per state or estimated parameter (default none:
        the model is trusted and the parameters are constants).
    inputs : dict of str -> float, optional
        Constant external inputs (per-sample values go to :meth:`run`).
    start : dict of str -> float, optional
        Start values of states (any alias path), as in ``simulate(start=...)``.
    start_sigma : dict of str -> float, optional
        Standard deviation of the start of states [unit]; default 0 (start known).
    fixed : dict of str -> float, optional
        Values of parameters that are not estimated (as ``simulate(params=...)``).
    log_params : bool or list of str
        Estimate parameters as logarithms ``log(theta/guess)``: True (default) for every parameter
        that cannot be negative (declared positive or lower bound >= 0) with a positive guess, or
        the listed paths, or False for none. The filter then keeps them positive, and a relative
        error is as likely up as down; the prior sigma and a process-noise sigma of such a
        parameter count relative to its guess to first order (sigma/guess in the logarithm), and
        ``Estimate.sigma`` reports the first-order sigma ``theta * sigma_log``. A choice of this
        implementation, not of the thesis.
    rtol, atol : float
        Integrator tolerances (default 1e-8, and 1e-10 on the states scaled by their nominals).

    Notes
    -----
    Prediction ``z(k+1) = [F(x_k, theta_k); theta_k]`` by the integrator, ``P = Phi P Phi' + Q dt``
    with ``Phi`` the exact sensitivity matrix; update with ``H = dh/d[x; theta]`` (exact) in Joseph
    form ``P = (I - K H) P (I - K H)' + K R K'`` [Simon 2006, eqs. 13.47-13.49]. On a linear
    system this is exactly the discrete Kalman filter of the sampled system.

    Limit (measured on :mod:`~hydronet.estimation.thesis_case`): a parameter that only acts past a
    switching point -- the clutch's kiss point ``x_fill`` -- has an exactly zero sensitivity
    until the model crosses it, so a guess on the wrong side gives the filter no information on it
    and the innovation of the real switch goes into the other parameters (there: F_K0 200 -> 5585 N
    from a kiss point guessed 30 % late; converges only within about ±2 %). Covariance
    propagation over sub-steps changes nothing (``Phi`` is already the exact sensitivity over the
    interval) and neither do Gauss-Newton iterations
    (:class:`~hydronet.estimation.IteratedExtendedKalmanFilter`); use the UKF there.
    """

    method = "EKF"

    def _predict(self, z, P, ta, tb, u, breaks):
        m = self.model
        xs, J = m.advance(z[:m.nx], z[m.nx:], self.p_base, u, ta, tb, breaks, jacobian=True)
        Phi = np.eye(m.n)
        Phi[:m.nx, :] = J
        z = np.concatenate([xs, z[m.nx:]])
        P = Phi @ P @ Phi.T
        return z, 0.5 * (P + P.T)

    def _update(self, z, P, t, y, u):
        m = self.model
        yh, H = m.measure(t, z[:m.nx], z[m.nx:], self.p_base, u, jacobian=True)
        # whitened: innovations and rows of H divided by the noise sigma, so R = I
        Hw = H / self.noise[:, None]
        s_diag = (np.einsum("ij,jk,ik->i", Hw, P, Hw) + 1.0) * self.noise ** 2
        nu = y - yh
        ok = np.isfinite(y)
        if not ok.any():
            return z, P, nu, s_diag, np.nan
        Hm, num = Hw[ok], nu[ok] / self.noise[ok]
        S = Hm @ P @ Hm.T + np.eye(int(ok.sum()))
        PHt = P @ Hm.T
        K = np.linalg.solve(S, PHt.T).T
        z = z + K @ num
        IKH = np.eye(m.n) - K @ Hm
        P = IKH @ P @ IKH.T + K @ K.T
        nis = float(num @ np.linalg.solve(S, num))
        return z, 0.5 * (P + P.T), nu, s_diag, nis


class UnscentedKalmanFilter(_KalmanFilter):
    """Unscented Kalman filter on the parameter-augmented state of a compiled System ([R] ch. 10).

    Same parameters as :class:`ExtendedKalmanFilter`, plus the scaled unscented transform's
    ``alpha`` (spread, default 0.5), ``beta`` (default 2, Gaussian prior) and ``kappa`` (default 0)
    [Wan and van der Merwe 2000]: ``lambda = alpha^2 (n + kappa) - n`` for the ``n``-dimensional
    augmented state, sigma points ``z +- sqrt(n + lambda) * columns of sqrt(P)``.

    Notes
    -----
    The square root of ``P`` is taken by its eigendecomposition, so a singular covariance (a start
    known exactly, parameters without process noise) is fine: directions of zero variance give
    sigma points equal to the mean, which are integrated once. The default ``alpha = 0.5`` keeps
    the sigma points within about ``0.5*sqrt(n)`` standard deviations of the mean, so a ±30 %
    parameter prior does not put them at non-physical (negative) values. Sigma points are drawn
    again after the prediction (the process noise is additive). Round-off that makes the updated
    covariance indefinite is projected away (negative eigenvalues set to 0) and counted in
    ``Estimate.repairs``.

    ``batched`` (default True) integrates the distinct sigma points of a prediction in one call of
    the integrator mapped over them (``casadi.Function.map`` on ``threads`` threads, default 2);
    ``batched=False`` loops over them in Python. Both evaluate the same integrator function per
    point, so they give the same estimates to rounding.
    """

    method = "UKF"

    def __init__(self, *args: Any, alpha: float = 0.5, beta: float = 2.0, kappa: float = 0.0,
                 batched: bool = True, threads: int = 2, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        n = self.model.n
        if int(threads) != threads or threads < 1:
            raise ParameterError(f"UnscentedKalmanFilter: threads must be an integer >= 1, got {threads!r}")
        self.batched, self.threads = bool(batched), int(threads)
        if not 0 < alpha <= 1:
            raise ParameterError(f"UnscentedKalmanFilter: alpha must be in (0, 1], got {alpha!r}")
        if not n + kappa > 0:
            raise ParameterError(f"UnscentedKalmanFilter: kappa must be > -n = {-n}, got {kappa!r}")
        lam = alpha ** 2 * (n + kappa) - n
        self.gamma = np.sqrt(n + lam)
        self.wm = np.full(2 * n + 1, 0.5 / (n + lam))
        self.wc = self.wm.copy()
        self.wm[0] = lam / (n + lam)
        self.wc[0] = lam / (n + lam) + 1.0 - alpha ** 2 + beta

    def _sigma_points(self, z, P):
        """Sigma points (2n+1, n) and the indices of those that differ from the mean."""
        n = self.model.n
        w, V = np.linalg.eigh(0.5 * (P + P.T))
        if w.min() < -1e-9 * max(w.max(), 1e-300):
            self.repairs += 1
        w = np.maximum(w, 0.0)
        cols = V * np.sqrt(w)                                   # P = cols @ cols.T
        live = np.flatnonzero(w > 1e-14 * max(w.max(), 1e-300))
        pts = np.tile(z, (2 * n + 1, 1))
        pts[1:n + 1] += self.gamma * cols.T
        pts[n + 1:] -= self.gamma * cols.T
        distinct = np.concatenate([[0], 1 + live, 1 + n + live])
        return pts, distinct

    def _transform(self, pts, distinct, fn):
        """``fn`` applied to the distinct sigma points (the others share the mean's image)."""
        first = fn(pts[0])
        out = np.tile(first, (len(pts), 1))
        for i in distinct[1:]:
            out[i] = fn(pts[i])
        return out

    def _moments(self, A, B=None):
        ma = self.wm @ A
        da = A - ma
        if B is None:
            return ma, (self.wc[:, None] * da).T @ da
        mb = self.wm @ B
        return ma, mb, da, B - mb

    def _predict(self, z, P, ta, tb, u, breaks):
        m = self.model
        pts, distinct = self._sigma_points(z, P)

        if self.batched:
            # the distinct sigma points in one CasADi call (Function.map over threads)
            Zp = pts.copy()
            sel = pts[distinct]
            Zp[distinct, :m.nx] = m.advance_many(sel[:, :m.nx], sel[:, m.nx:], self.p_base, u, ta, tb, breaks,
                                                 threads=self.threads)
            others = np.setdiff1d(np.arange(len(pts)), distinct)
            Zp[others] = Zp[0]                           # points equal to the mean share its image
        else:
            def step(zi):
                xs, _ = m.advance(zi[:m.nx], zi[m.nx:], self.p_base, u, ta, tb, breaks, jacobian=False)
                return np.concatenate([xs, zi[m.nx:]])
            Zp = self._transform(pts, distinct, step)
        zm, Pp = self._moments(Zp)
        return zm, 0.5 * (Pp + Pp.T)

    def _update(self, z, P, t, y, u):
        m = self.model
        pts, distinct = self._sigma_points(z, P)
        Yp = self._transform(pts, distinct, lambda zi: m.measure(t, zi[:m.nx], zi[m.nx:], self.p_base, u,
                                                                 jacobian=False)[0] / self.noise)
        zm, ym, dz, dy = self._moments(pts, Yp)
        Pyy = (self.wc[:, None] * dy).T @ dy + np.eye(len(ym))
        s_diag = np.diag(Pyy) * self.noise ** 2
        nu = y - ym * self.noise
        ok = np.isfinite(y)
        # the mean of the sigma points is z itself (symmetric points), so z is updated in place
        if not ok.any():
            return z, P, nu, s_diag, np.nan
        Pzy = (self.wc[:, None] * dz).T @ dy[:, ok]
        S = Pyy[np.ix_(ok, ok)]
        num = nu[ok] / self.noise[ok]
        K = np.linalg.solve(S, Pzy.T).T
        z = z + K @ num
        P = P - K @ S @ K.T
        nis = float(num @ np.linalg.solve(S, num))
        return z, 0.5 * (P + P.T), nu, s_diag, nis
