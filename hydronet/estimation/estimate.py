"""``Estimate``: the trajectory of a Kalman filter run (means, covariances, innovations, NEES, NIS)."""
from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import ParameterError, UnknownPathError
from ..util import suggest
from .model import StepModel
from .stats import chi2_band

__all__ = ["Estimate"]


class Estimate:
    """Filtered estimates at every sample time.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times [s], shape (n,).
    method : str
        "EKF", "IEKF" or "UKF".
    outputs, params : list of str
        Measured outputs and estimated parameters.
    innovations : dict of str -> numpy.ndarray
        ``y - y_predicted`` per measured output [its unit], NaN where the sample was missing.
    innovation_sigma : dict of str -> numpy.ndarray
        Predicted standard deviation of each innovation (square root of the diagonal of S).
    nis : numpy.ndarray
        Normalized innovation squared ``nu' S^-1 nu`` per sample (NaN where all outputs were missing).
    nis_dof : numpy.ndarray
        Number of outputs measured at each sample (the NIS's degrees of freedom).
    wall_time : float
        Seconds the run took.
    repairs : int
        (UKF) updates whose covariance lost positive semi-definiteness by round-off and was
        projected back (negative eigenvalues set to zero). 0 for a well-posed problem.

    Notes
    -----
    ``est[path]`` is the filtered mean of a state (or any alias of one), of an estimated
    parameter, or of any other output path (evaluated at the filtered state and parameters);
    ``est.sigma(path)`` its standard deviation (outputs through the exact output Jacobian).
    """

    def __init__(self, *, method: str, model: StepModel, t: np.ndarray, z: np.ndarray, P: np.ndarray,
                 p_base: np.ndarray, u: np.ndarray, y: np.ndarray, innovations: np.ndarray, s_diag: np.ndarray,
                 nis: np.ndarray, nis_dof: np.ndarray, wall_time: float, repairs: int = 0) -> None:
        self.method = method
        self._model = model
        self.t = t
        self._z, self._P = z, P
        self._p_base, self._u, self._y = p_base, u, y
        self.outputs = list(model.output_paths)
        self.params = list(model.param_paths)
        self.innovations = {p: innovations[:, j] for j, p in enumerate(self.outputs)}
        self.innovation_sigma = {p: np.sqrt(s_diag[:, j]) for j, p in enumerate(self.outputs)}
        self.nis = nis
        self.nis_dof = nis_dof
        self.wall_time = float(wall_time)
        self.repairs = int(repairs)
        self._cache: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    # -- lookups --------------------------------------------------------------------------
    @property
    def system(self):
        return self._model.system

    def _index(self, path: str) -> tuple[int, float] | None:
        """(augmented index, sign) of a state or estimated parameter, else None."""
        m = self._model
        if path in m.param_paths:
            return m.nx + m.param_paths.index(path), 1.0
        hit = m.system.state_of(path)
        if hit is not None:
            return hit[0], float(hit[1])
        return None

    def _map(self, i: int, zcol: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Physical value and d value / d coordinate of augmented component ``i``."""
        m = self._model
        if i < m.nx:
            return zcol * m.xn[i], np.full_like(zcol, m.xn[i])
        j = i - m.nx
        th = np.zeros((len(zcol), m.nth))
        th[:, j] = zcol
        return m.theta(th)[:, j], m.dtheta(th)[:, j]

    def __getitem__(self, path: str) -> np.ndarray:
        hit = self._index(path)
        if hit is not None:
            i, sign = hit
            return sign * self._map(i, self._z[:, i])[0]
        return self._output(path)[0]

    def sigma(self, path: str) -> np.ndarray:
        """Standard deviation of ``est[path]`` at every sample [unit of ``path``] (first order for
        parameters estimated as logarithms)."""
        hit = self._index(path)
        if hit is not None:
            i, _ = hit
            return np.abs(self._map(i, self._z[:, i])[1]) * np.sqrt(np.maximum(self._P[:, i, i], 0.0))
        return self._output(path)[1]

    def covariance(self, paths: Sequence[str]) -> np.ndarray:
        """Covariance of the states/parameters ``paths`` at every sample, shape (n, k, k), SI units
        (first order for parameters estimated as logarithms)."""
        idx = [self._require(p) for p in paths]
        ii = [i for i, _ in idx]
        d = np.stack([sign * self._map(i, self._z[:, i])[1] for i, sign in idx], axis=1)
        return self._P[:, ii][:, :, ii] * d[:, :, None] * d[:, None, :]

    def final(self, path: str) -> float:
        """Value of ``path`` at the last sample."""
        return float(self[path][-1])

    def _require(self, path: str) -> tuple[int, float]:
        hit = self._index(path)
        if hit is None:
            m = self._model
            raise UnknownPathError(f"estimate: '{path}' is neither a state nor an estimated parameter"
                                   f"{suggest(path, m.system.states + m.param_paths)}")
        return hit

    def _output(self, path: str) -> tuple[np.ndarray, np.ndarray]:
        if path in self._cache:
            return self._cache[path]
        m = self._model
        if path not in m.system._output_index:
            raise UnknownPathError(f"estimate: unknown path '{path}'"
                                   f"{suggest(path, m.system.outputs + m.param_paths)}")
        row = m.system.output_index(path)
        n = len(self.t)
        val, sig = np.empty(n), np.empty(n)
        for k in range(n):
            zk = self._z[k]
            y, H = m.outputs([row], self.t[k], zk[:m.nx], zk[m.nx:], self._p_base, self._u[k])
            val[k] = y[0]
            sig[k] = np.sqrt(max(float(H[0] @ self._P[k] @ H[0]), 0.0))
        self._cache[path] = (val, sig)
        return val, sig

    # -- consistency ---------------------------------------------------------------------
    def nees(self, truth: Mapping[str, Any]) -> np.ndarray:
        """Normalized estimation error squared ``e' P^-1 e`` per sample over the paths of ``truth``.

        Parameters
        ----------
        truth : dict of str -> float or array
            True values of states and/or estimated parameters (a constant or one value per sample).

        Returns
        -------
        numpy.ndarray
            Shape (n,); chi-square with ``len(truth)`` degrees of freedom for a consistent filter
            (see :meth:`nees_band`). Samples where the covariance of these paths is singular
            (e.g. a start known exactly) are NaN. Computed in the filter's coordinates (the
            logarithm for parameters estimated so), where the filter's Gaussian lives.
        """
        if not truth:
            raise ParameterError("estimate.nees: truth is empty; give {path: true value(s)}")
        m = self._model
        paths = list(truth)
        n = len(self.t)
        err = np.empty((n, len(paths)))
        ii = []
        for j, p in enumerate(paths):
            i, sign = self._require(p)
            ii.append(i)
            val = np.broadcast_to(np.asarray(truth[p], dtype=float), (n,)) if np.ndim(truth[p]) == 0 else \
                np.asarray(truth[p], dtype=float)
            if val.shape != (n,):
                raise ParameterError(f"estimate.nees: truth['{p}'] has shape {val.shape}, expected () or ({n},)")
            if i < m.nx:
                err[:, j] = self._z[:, i] - sign * val / m.xn[i]
            else:
                th = np.zeros((n, m.nth))
                th[:, i - m.nx] = val
                err[:, j] = self._z[:, i] - m.coordinate(th)[:, i - m.nx]
        C = self._P[:, ii][:, :, ii]
        out = np.full(n, np.nan)
        for k in range(n):
            try:
                L = np.linalg.cholesky(C[k])
            except np.linalg.LinAlgError:
                continue
            v = np.linalg.solve(L, err[k])
            out[k] = float(v @ v)
        return out

    @staticmethod
    def nees_band(dof: int, runs: int = 1, confidence: float = 0.95) -> tuple[float, float]:
        """Band of the NEES of ``dof`` paths averaged over ``runs`` runs (:func:`chi2_band`)."""
        lo, hi = chi2_band(dof, runs, confidence)
        return float(lo), float(hi)

    def nis_band(self, confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
        """Per-sample band of the NIS (degrees of freedom ``nis_dof``); NaN where nothing was measured."""
        return chi2_band(self.nis_dof, 1, confidence)

    def nis_mean(self) -> tuple[float, tuple[float, float]]:
        """Time average of the NIS over the measured samples and its band: the sum of the NIS is
        chi-square with ``sum(nis_dof)`` degrees of freedom, so the average lies in
        ``chi2.ppf((0.025, 0.975), sum(dof)) / N`` for a consistent filter (N measured samples)."""
        ok = self.nis_dof > 0
        N = int(ok.sum())
        if N == 0:
            return float("nan"), (float("nan"), float("nan"))
        lo, hi = chi2_band(float(self.nis_dof[ok].sum()), 1, 0.95)
        return float(np.mean(self.nis[ok])), (float(lo) / N, float(hi) / N)

    # -- export ----------------------------------------------------------------------------
    def to_pandas(self):
        """DataFrame indexed by ``t``: states, parameters and their sigmas (``sigma(<path>)``), the
        innovations (``innovation(<path>)``) and the NIS."""
        import pandas as pd
        cols: dict[str, np.ndarray] = {}
        for p in self.system.states + self.params:
            cols[p] = self[p]
            cols[f"sigma({p})"] = self.sigma(p)
        for p in self.outputs:
            cols[f"innovation({p})"] = self.innovations[p]
        cols["nis"] = self.nis
        cols["nis_dof"] = self.nis_dof
        return pd.DataFrame(cols, index=pd.Index(self.t, name="t"))

    def plot(self, *paths: str, truth: Mapping[str, Any] | None = None, file: Any = None, n_sigma: float = 3.0):
        """Estimates with their ``n_sigma`` bands (default: the estimated parameters, then the
        measured outputs with the measurements); ``truth`` adds dashed true values; the last
        panel is the NIS with its 95 % band. Returns the figure (written to ``file`` if given)."""
        import matplotlib
        if file is not None:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
        paths = list(paths) or (self.params + self.outputs)
        fig, axes = plt.subplots(len(paths) + 1, 1, figsize=(8, 2.0 * (len(paths) + 1)), sharex=True, squeeze=False)
        for ax, p in zip(axes[:, 0], paths):
            m, s = self[p], self.sigma(p)
            ax.plot(self.t, m, label=f"{self.method} estimate")
            ax.fill_between(self.t, m - n_sigma * s, m + n_sigma * s, alpha=0.25, label=f"±{n_sigma:g} sigma")
            if p in self.outputs:
                ax.plot(self.t, self._y[:, self.outputs.index(p)], ".", ms=2, alpha=0.5, label="measured")
            if truth and p in truth:
                ax.plot(self.t, np.broadcast_to(np.asarray(truth[p], dtype=float), self.t.shape), "k--", label="true")
            ax.set_ylabel(f"{p} [{self.system.units.get(p, '')}]", fontsize=8)
            ax.legend(fontsize=7, loc="best")
        ax = axes[-1, 0]
        lo, hi = self.nis_band()
        ax.semilogy(self.t, self.nis, ".", ms=2, label="NIS")
        ax.plot(self.t, hi, "r-", lw=0.8, label="95 % band")
        ax.plot(self.t, lo, "r-", lw=0.8)
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=7)
        fig.tight_layout()
        if file is not None:
            from ..util import atomic_write
            with atomic_write(file, "plot") as tmp:
                fig.savefig(tmp, dpi=110, format="png")
            plt.close(fig)
        return fig

    def __repr__(self) -> str:
        vals = ", ".join(f"{p} = {self.final(p):.4g} ± {self.sigma(p)[-1]:.2g}" for p in self.params)
        return f"<Estimate {self.method}: {len(self.t)} samples; {vals or 'no parameters'}>"
