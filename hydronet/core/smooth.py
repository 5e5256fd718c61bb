"""Smooth (C1 or better) replacements for the non-smooth functions of hydraulics.

Stiff solvers need continuous Jacobians; these kernels keep the default models event-free.
"""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = ["reg_root", "smooth_abs", "smooth_max", "smooth_min", "smooth_sign", "smooth_step",
           "positive_part"]


def reg_root(dp: Any, dp_t: Any) -> Any:
    """Signed square root regularized at zero: ``dp / (dp^2 + dp_t^2)^(1/4)``.

    Equals ``sign(dp)*sqrt(|dp|)`` for ``|dp| >> dp_t`` and is linear (slope ``1/sqrt(dp_t)``)
    near zero: the laminar transition of an orifice. Odd in ``dp`` and infinitely smooth. A floor of
    1e-6 Pa^2 under ``dp_t^2`` keeps it finite for ``dp_t = 0``.

    Parameters
    ----------
    dp : expression
        Pressure difference [Pa].
    dp_t : expression
        Transition pressure [Pa], > 0.
    """
    # the 1e-6 Pa^2 floor keeps 0/0 away when dp_t = 0 (an inviscid fluid has no laminar range);
    # it changes the flow only within ~1 mPa of dp = 0
    return dp / (dp * dp + dp_t * dp_t + 1e-6) ** 0.25


def _sqrt(x: Any) -> Any:
    # CasADi for symbolic or DM values, numpy for floats and arrays (plots, sizing, tests)
    return ca.sqrt(x) if isinstance(x, (ca.SX, ca.MX, ca.DM)) else np.sqrt(x)


def smooth_abs(x: Any, eps: Any) -> Any:
    """``sqrt(x^2 + eps^2)``: ``|x|`` rounded within ``eps`` of zero (numpy or CasADi values)."""
    return _sqrt(x * x + eps * eps)


def smooth_max(a: Any, b: Any, eps: Any) -> Any:
    """Smooth ``max(a, b)`` with rounding width ``eps``."""
    return 0.5 * (a + b + smooth_abs(a - b, eps))


def smooth_min(a: Any, b: Any, eps: Any) -> Any:
    """Smooth ``min(a, b)`` with rounding width ``eps``."""
    return 0.5 * (a + b - smooth_abs(a - b, eps))


def positive_part(x: Any, eps: Any) -> Any:
    """Smooth ``max(x, 0)``."""
    return 0.5 * (x + smooth_abs(x, eps))


def smooth_sign(x: Any, eps: Any) -> Any:
    """``x / sqrt(x^2 + eps^2)``: sign(x) rounded within ``eps``."""
    return x / smooth_abs(x, eps)


def smooth_step(x: Any, eps: Any) -> Any:
    """Smooth Heaviside step from 0 to 1 over a width of about ``eps`` around ``x = 0``."""
    return 0.5 * (1 + smooth_sign(x, eps))
