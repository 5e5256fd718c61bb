"""Design helpers shared by the control blocks: gains from poles, reference-filter coefficients,
symbolic substitution of a model's expressions into a block's symbols.

Pole placement for the linear error dynamics of exact linearization (thesis chapter 7,
thesis-models.md section 8): with ``e = y - y_ref`` and ``v = y_ref^(r) - sum_j k_j e^(j)`` the
error obeys ``e^(r) + k_{r-1} e^(r-1) + ... + k_0 e = 0``, whose characteristic polynomial
``prod_j (s - lambda_j)`` fixes ``k_j`` (the coefficient of ``s^j``).
"""
from __future__ import annotations

from math import comb
from typing import Any, Sequence

import casadi as ca
import numpy as np

from ..errors import ParameterError

__all__ = ["gains_from_poles", "split_per_output", "filter_coefficients", "check_real_poles"]


def gains_from_poles(poles: Sequence[complex], what: str) -> np.ndarray:
    """Coefficients ``k_0 .. k_{r-1}`` of ``prod (s - lambda_j) = s^r + sum_j k_j s^j``.

    Complex poles must come in conjugate pairs (real coefficients); every pole must have a
    negative real part (a stable error dynamics), otherwise a ``ParameterError`` naming ``what``.
    """
    lam = np.asarray(poles, dtype=complex).ravel()
    if lam.size == 0:
        raise ParameterError(f"{what}: no poles given")
    if not np.all(np.isfinite(lam)):
        raise ParameterError(f"{what}: poles must be finite, got {list(lam)}")
    if np.any(lam.real >= 0):
        raise ParameterError(f"{what}: every pole needs a negative real part (stable error dynamics), got "
                             f"{[complex(v) if v.imag else float(v.real) for v in lam]}")
    coeffs = np.poly(lam)                       # [1, a_{r-1}, ..., a_0]
    scale = np.max(np.abs(coeffs))
    if np.max(np.abs(coeffs.imag)) > 1e-9 * scale:
        raise ParameterError(f"{what}: complex poles must come in conjugate pairs, got {list(lam)}")
    return coeffs.real[::-1][:-1].copy()        # k_0 .. k_{r-1}


def split_per_output(values: Any, degrees: Sequence[int], what: str) -> list[list[Any]]:
    """Split poles or gains into one list per output: a flat list of ``sum(r_i)`` entries (in
    output order) or a list of lists with ``r_i`` entries each; wrong counts are refused."""
    degrees = list(degrees)
    seq = list(values) if not np.isscalar(values) else [values]
    nested = bool(seq) and all(not np.isscalar(v) for v in seq)
    if nested:
        if len(seq) != len(degrees) or any(len(list(v)) != r for v, r in zip(seq, degrees)):
            raise ParameterError(f"{what}: one list per output with r_i entries each is needed, relative degrees "
                                 f"{tuple(degrees)}; got lengths {[len(list(v)) for v in seq]}")
        return [list(v) for v in seq]
    if len(seq) != sum(degrees):
        raise ParameterError(f"{what}: {sum(degrees)} values are needed (the relative degrees {tuple(degrees)} "
                             f"summed), got {len(seq)}")
    out, k = [], 0
    for r in degrees:
        out.append(seq[k:k + r])
        k += r
    return out


def check_real_poles(poles: Sequence[float], what: str) -> list[float]:
    """Real, negative poles (for filters whose poles are tunable parameters)."""
    out = []
    for v in poles:
        if isinstance(v, complex) or not np.isreal(v) or not np.isfinite(float(np.real(v))) or float(np.real(v)) >= 0:
            raise ParameterError(f"{what}: a real negative pole [1/s] is needed, got {v!r}")
        out.append(float(np.real(v)))
    return out


def filter_coefficients(pole: Any, r: int) -> list[Any]:
    """Coefficients ``c_0 .. c_{r-1}`` of ``(s - pole)^r = s^r + sum_j c_j s^j`` (symbolic in ``pole``):
    ``c_j = C(r, j) (-pole)^(r-j)``."""
    return [comb(r, j) * (-pole) ** (r - j) for j in range(r)]


def substitute(exprs: Sequence[ca.SX], old: Sequence[ca.SX], new: Sequence[ca.SX]) -> list[ca.SX]:
    """``exprs`` with the symbol columns ``old`` replaced by the expression columns ``new``."""
    pairs = [(o, n) for o, n in zip(old, new) if o.numel()]
    if not pairs:
        return list(exprs)
    return list(ca.substitute(list(exprs), [o for o, _ in pairs], [n for _, n in pairs]))
