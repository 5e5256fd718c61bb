"""Iterated extended Kalman filter that re-predicts: Gauss-Newton over each sample interval.

Why a variant of the EKF is needed on the thesis' clutch case (chapter 10, reconstructed [R]):
the measured output is the clutch pressure, which *is a state*, so the measurement function is
linear and the textbook iterated EKF (which only re-linearizes ``h`` at the updated state
[Simon 2006, sec. 13.2.1]) is exactly the EKF. The nonlinearity that makes the EKF diverge sits
in the prediction: across the kiss point the pressure is a steep function of the fill stroke and
the one-interval transition Jacobian, taken at the prior mean, predicts an update that overshoots
by orders of magnitude (F_K0 driven from 260 N to 5600 N, G_leak by x1000).

This filter re-linearizes the whole interval instead. With ``z`` the augmented state at the
previous sample (prior ``z_a``, ``P_a``), ``w`` the process-noise increment of the interval
(covariance ``Q = diag(q) dt``) and ``F`` the integrator, the measurement is
``y_k = h(F(z) + w) + v``; the update is the maximum a posteriori estimate of ``(z, w)``,

    J(z, w) = |z - z_a|^2_(P_a^-1) + |w|^2_(Q^-1) + |y_k - h(F(z) + w)|^2_(R^-1),

found by Gauss-Newton in the covariance form of the iterated EKF [Bell and Cathey 1993, eq. 13]
with a backtracking line search on ``J`` (a full Gauss-Newton step on the steep kiss-point edge can
increase it). The first iterate is the EKF's prediction, so with one iteration this filter is the
EKF exactly. After convergence the state at ``t_k`` is ``F(z*) + w*`` and its covariance the
Joseph-form update of ``Phi* P_a Phi*' + Q`` with the Jacobians at the solution.

Cost: one sensitivity integration of the interval per iteration and per line-search trial.

Where it helps, measured (``tests/test_estimation.py``, a 0.1 l volume drained by a laminar leak,
conductance from a 30 % log-normal prior, 12 seeded draws): the EKF's first updates linearize too
far from the truth and it is overconfident (run-averaged NEES 2.8, inside its 95 % band at 10 % of
the samples); this filter is consistent (NEES 0.91, 98 % inside), like the UKF.

What it does *not* fix, measured on ``thesis_case`` (F_K0, x_fill, G_leak, E0 from ±30 %, 500 Hz
pressure): it diverges like the EKF (F_K0 -> 4000 N). The cause is not the linearization of the
prediction but the kiss point itself: while the model's piston has not reached its (too late)
x_fill, the exact sensitivity of every output to x_fill is zero (x_fill only enters the contact
force), so neither the EKF nor any Gauss-Newton iterate can move x_fill, and the one-interval MAP
puts the 70-sigma innovation of the real contact into the preload and the bulk modulus. The EKF
converges only with the kiss-point guess within about ±2 % (one sample interval is 12 % of the
stroke at the fill speed); sigma points (the UKF) or a multi-start fit see past that step.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ParameterError, SolverError
from .kalman import ExtendedKalmanFilter

__all__ = ["IteratedExtendedKalmanFilter"]


class IteratedExtendedKalmanFilter(ExtendedKalmanFilter):
    """Extended Kalman filter with Gauss-Newton iterations over each sample interval ([R] ch. 10).

    Same parameters as :class:`~hydronet.estimation.ExtendedKalmanFilter`, plus

    Parameters
    ----------
    max_iterations : int
        Linearizations per sample, >= 1 (default 8; 1 is the EKF to rounding).
    tolerance : float
        Stop when a step changes the augmented state by less than ``tolerance`` prior standard
        deviations (default 1e-4).

    Notes
    -----
    The iterations re-run the integrator from the previous sample with the current iterate's
    start state and parameters, so the Jacobians used for the gain are those at the posterior,
    not at the prior; the posterior is the linearized update of the last linearization, so with
    ``max_iterations=1`` it is the EKF's. ``Estimate.repairs`` counts the samples where the line
    search could not lower the cost and the last accepted linearization was kept (0 on a well-posed
    problem); ``iterations`` lists the linearizations used at each sample of the last run.
    """

    method = "IEKF"

    def __init__(self, *args: Any, max_iterations: int = 8, tolerance: float = 1e-4, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if int(max_iterations) != max_iterations or max_iterations < 1:
            raise ParameterError(f"IteratedExtendedKalmanFilter: max_iterations must be an integer >= 1, "
                                 f"got {max_iterations!r}")
        if not (np.isfinite(tolerance) and tolerance > 0):
            raise ParameterError(f"IteratedExtendedKalmanFilter: tolerance must be finite and > 0, got {tolerance!r}")
        self.max_iterations = int(max_iterations)
        self.tolerance = float(tolerance)
        self._prior: tuple | None = None
        self.iterations: list[int] = []

    def run(self, t: Any, y: Any, u: Any = None):
        self._prior = None
        self.iterations = []
        return super().run(t, y, u)

    def _predict(self, z, P, ta, tb, u, breaks):
        m = self.model
        xs, J = m.advance(z[:m.nx], z[m.nx:], self.p_base, u, ta, tb, breaks, jacobian=True)
        Phi = np.eye(m.n)
        Phi[:m.nx, :] = J
        # the prior of the interval, and the first iterate (the EKF's prediction) to start from
        self._prior = (z.copy(), P.copy(), ta, tb, u.copy(), breaks, np.concatenate([xs, z[m.nx:]]), Phi)
        Pp = Phi @ P @ Phi.T
        return np.concatenate([xs, z[m.nx:]]), 0.5 * (Pp + Pp.T)

    def _propagate(self, zi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Augmented state at the end of the interval from ``zi`` at its start, and ``Phi``."""
        m = self.model
        _, _, ta, tb, u, breaks, _, _ = self._prior
        xs, J = m.advance(zi[:m.nx], zi[m.nx:], self.p_base, u, ta, tb, breaks, jacobian=True)
        Phi = np.eye(m.n)
        Phi[:m.nx, :] = J
        return np.concatenate([xs, zi[m.nx:]]), Phi

    def _update(self, z, P, t, y, u):
        m = self.model
        ok = np.isfinite(y)
        if self._prior is None or not ok.any():
            # the first sample (no interval to iterate over) or nothing measured: the EKF update
            self._prior = None
            self.iterations.append(1)
            return super()._update(z, P, t, y, u)
        za, Pa, ta, tb, _, _, x0, Phi0 = self._prior
        Q = np.diag(self.q * (tb - ta))               # the increment run() added to P
        noise = self.noise[ok]
        yk = y[ok]
        # pseudo-inverses of the prior covariances: the steps stay in their ranges
        Pa_pinv = np.linalg.pinv(0.5 * (Pa + Pa.T), rcond=1e-12, hermitian=True)
        qd = np.diag(Q)
        Q_pinv = np.diag(np.where(qd > 0, 1.0 / np.where(qd > 0, qd, 1.0), 0.0))

        def measure(x):
            yh, H = m.measure(t, x[:m.nx], x[m.nx:], self.p_base, u, jacobian=True)
            return yh, H

        def cost(zi, wi, yh):
            dz = zi - za
            r = (yk - yh[ok]) / noise
            return float(dz @ Pa_pinv @ dz + wi @ Q_pinv @ wi + r @ r)

        zi, wi = za.copy(), np.zeros(m.n)
        xi, Phi = x0, Phi0
        yh, H = measure(xi + wi)
        Ji = cost(zi, wi, yh)
        # innovation, its predicted covariance and the NIS at the EKF's prediction (P), so they
        # are those of the predicted sample, comparable with the EKF's
        Hw0 = H / self.noise[:, None]
        s_diag = (np.einsum("ij,jk,ik->i", Hw0, P, Hw0) + 1.0) * self.noise ** 2
        nu = y - yh
        S0 = Hw0[ok] @ P @ Hw0[ok].T + np.eye(int(ok.sum()))
        num = nu[ok] / noise
        nis = float(num @ np.linalg.solve(S0, num))
        sd = np.sqrt(np.maximum(np.diag(Pa), 0.0) + qd)
        sd = np.where(sd > 0, sd, 1.0)
        for it in range(1, self.max_iterations + 1):
            Hw = H[ok] / noise[:, None]
            Pm = Phi @ Pa @ Phi.T + Q
            Pm = 0.5 * (Pm + Pm.T)
            S = Hw @ Pm @ Hw.T + np.eye(int(ok.sum()))
            # Gauss-Newton step of (z, w) from the prior (Bell-Cathey form of the iterated EKF)
            r = (yk - yh[ok]) / noise - Hw @ (Phi @ (za - zi) - wi)
            a = np.linalg.solve(S, r)
            z_gn = za + Pa @ Phi.T @ Hw.T @ a
            w_gn = Q @ Hw.T @ a
            step_z, step_w = z_gn - zi, w_gn - wi
            full = float(np.max(np.abs(Phi @ step_z + step_w) / sd)) if m.n else 0.0
            if it == self.max_iterations or full < self.tolerance:
                break                        # the last linearization: its update is the posterior
            # re-linearize at a point that lowers the MAP cost (backtracking line search)
            alpha, accepted = 1.0, False
            while alpha > 1e-3:
                zt, wt = zi + alpha * step_z, wi + alpha * step_w
                try:
                    xt, Phit = self._propagate(zt)
                    yht, Ht = measure(xt + wt)
                    Jt = cost(zt, wt, yht)
                except SolverError:
                    Jt = np.inf
                if np.isfinite(Jt) and Jt <= Ji:
                    accepted = True
                    break
                alpha *= 0.5
            if not accepted:
                self.repairs += 1            # keep the last linearization and its update
                break
            zi, wi, xi, Phi, yh, H, Ji = zt, wt, xt, Phit, yht, Ht, Jt
        self.iterations.append(it)
        # the posterior at t_k: the linearized update of the last linearization (with one
        # iteration: the EKF's), covariance in Joseph form with its Jacobians
        x = xi + Phi @ step_z + w_gn
        K = np.linalg.solve(S, (Pm @ Hw.T).T).T
        IKH = np.eye(m.n) - K @ Hw
        Pk = IKH @ Pm @ IKH.T + K @ K.T
        return x, 0.5 * (Pk + Pk.T), nu, s_diag, nis
