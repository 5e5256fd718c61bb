"""Chi-square consistency bands of Kalman filters (NEES, NIS) [Bar-Shalom, Li, Kirubarajan 2001, ch. 5.4]."""
from __future__ import annotations

import numpy as np
from scipy import stats

__all__ = ["chi2_band"]


def chi2_band(dof: float | np.ndarray, runs: int = 1, confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Two-sided band of an averaged normalized squared error.

    For a consistent filter the NEES of an ``n``-dimensional estimate (the NIS of an ``m``-dimensional
    innovation) is chi-square with ``n`` (``m``) degrees of freedom; averaged over ``runs``
    independent runs (or samples), ``runs`` times the average is chi-square with ``runs*dof``
    degrees of freedom. The band is ``chi2.ppf((1 -+ confidence)/2, runs*dof) / runs``.

    Parameters
    ----------
    dof : float or array
        Degrees of freedom of one term (a zero gives the band (nan, nan)).
    runs : int
        Number of terms averaged, >= 1 (default 1).
    confidence : float
        Probability inside the band, in (0, 1) (default 0.95).

    Returns
    -------
    (low, high) : numpy.ndarray
    """
    if not 0 < confidence < 1:
        raise ValueError(f"chi2_band: confidence must be in (0, 1), got {confidence!r}")
    if runs < 1:
        raise ValueError(f"chi2_band: runs must be >= 1, got {runs!r}")
    d = np.asarray(dof, dtype=float) * runs
    tail = (1.0 - confidence) / 2.0
    with np.errstate(invalid="ignore"):
        lo = np.where(d > 0, stats.chi2.ppf(tail, np.maximum(d, 1e-300)), np.nan) / runs
        hi = np.where(d > 0, stats.chi2.ppf(1.0 - tail, np.maximum(d, 1e-300)), np.nan) / runs
    return lo, hi
