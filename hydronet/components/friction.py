"""Sliding friction: Coulomb, viscous and Stribeck with stiction, smoothed for stiff solvers.

One law, :func:`stribeck_friction`, serves every component with friction (:class:`Friction`
between two flanges, the seals of :class:`~hydronet.components.cylinders.Cylinder`). It is the
Stribeck curve of ``../shared/reference/fluid-power.md`` (section "Actuators and accumulators")::

    F(v) = [F_c + (F_s - F_c)*exp(-(v/v_s)^2)] * tanh(v/v_eps) + sigma*v

with the sign function replaced by ``tanh(v/v_eps)`` (a smooth, event-free law; [R], the usual
regularization of Simscape's translational friction and of Hopsan). Properties the tests check:
odd in ``v``, infinitely differentiable, ``F(0) = 0``; for ``v_eps << v << v_s`` it equals the
breakaway (static) force ``F_s`` -- the limit ``v -> 0+`` of the unsmoothed law --, for
``v >> v_s`` it tends to the Coulomb force plus viscous friction ``F_c + sigma*v``; and
``|F - sigma*v| <= max(F_s, F_c)`` everywhere.

What the smoothing costs: below ``v_eps`` friction is a steep viscous damper of slope
``F_s/v_eps`` [N s/m] instead of sticking, so a body held by static friction against a force
``F < F_s`` creeps at about ``v_eps*artanh(F/F_s)``. Keep ``v_eps`` well under ``v_s``: the peak of
the smoothed law lies within 8 % of ``F_s`` for ``v_eps = v_s/10``, 1.5 % for ``v_s/30`` and 0.3 %
for ``v_s/100`` (the defaults; worst case ``F_c = 0``, :func:`breakaway_peak`); a smaller ``v_eps``
sticks better and is stiffer.
"""
from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

from ..core import Eq, Parameter, Require, der
from .base import FlangeTwoPort

__all__ = ["stribeck_friction", "breakaway_peak", "FrictionParameters", "Friction"]


def _symbolic(*xs: Any) -> bool:
    return any(isinstance(x, (ca.SX, ca.MX, ca.DM)) for x in xs)


def stribeck_friction(v: Any, F_c: Any, F_s: Any, v_s: Any, sigma: Any, v_eps: Any) -> Any:
    """Smooth Stribeck friction force [N] opposing a sliding velocity ``v`` (positive with ``v``).

    ``F = [F_c + (F_s - F_c)*exp(-(v/v_s)^2)]*tanh(v/v_eps) + sigma*v`` (reference
    ``fluid-power.md``, Stribeck friction; tanh regularization [R]). Works on numbers, numpy arrays
    and CasADi expressions (CasADi's ``tanh``/``exp`` for symbols, numpy's otherwise).

    Parameters
    ----------
    v : float, array or expression
        Sliding velocity [m/s] (or [rad/s] for a rotational use, with torques for forces).
    F_c : float or expression
        Coulomb (kinetic) friction force [N], >= 0.
    F_s : float or expression
        Static (breakaway) friction force [N], >= ``F_c``; ``F_s = F_c`` gives plain Coulomb friction.
    v_s : float or expression
        Stribeck velocity [m/s], > 0: the width of the fall from ``F_s`` to ``F_c``.
    sigma : float or expression
        Viscous friction coefficient [N s/m], >= 0.
    v_eps : float or expression
        Regularization velocity [m/s], > 0: the width of the smoothed sign.

    Returns
    -------
    float, array or expression
        The friction force; the force on the sliding body is its negative.
    """
    if _symbolic(v, F_c, F_s, v_s, sigma, v_eps):
        tanh, exp = ca.tanh, ca.exp
    else:
        tanh, exp = np.tanh, np.exp
    level = F_c + (F_s - F_c) * exp(-(v / v_s) ** 2)
    return level * tanh(v / v_eps) + sigma * v


class FrictionParameters:
    """Mixin: the five parameters of :func:`stribeck_friction` and their checks.

    Parameters
    ----------
    F_c : float
        Coulomb friction force [N], >= 0, default 0.
    F_s : float
        Static (breakaway) friction force [N], >= ``F_c``, default 0.
    v_s : float
        Stribeck velocity [m/s], > 0, default 0.01.
    sigma : float
        Viscous friction coefficient [N s/m], >= 0, default 0.
    v_eps : float
        Regularization velocity of the smoothed sign [m/s], > 0, at most ``v_s`` (better ``v_s/30``
        or less); default 1e-4.
    """

    F_c = Parameter(0.0, "N", bounds=(0.0, None), description="Coulomb friction force")
    F_s = Parameter(0.0, "N", bounds=(0.0, None), description="static (breakaway) friction force")
    v_s = Parameter(0.01, "m/s", positive=True, description="Stribeck velocity")
    sigma = Parameter(0.0, "N*s/m", bounds=(0.0, None), description="viscous friction coefficient")
    v_eps = Parameter(1e-4, "m/s", positive=True, description="regularization velocity of the friction sign")

    def friction(self, v: Any) -> Any:
        """Friction force [N] at sliding velocity ``v`` [m/s] (:func:`stribeck_friction`)."""
        return stribeck_friction(v, self.F_c, self.F_s, self.v_s, self.sigma, self.v_eps)

    def friction_constraints(self) -> list[Require]:
        """``F_s >= F_c`` and ``v_eps <= v_s``."""
        return [Require(self.F_s >= self.F_c, "F_s", "static friction {F_s!r} N is below the Coulomb friction "
                        "F_c = {F_c!r} N; set F_s >= F_c (F_s = F_c for plain Coulomb friction)"),
                Require(self.v_eps <= self.v_s, "v_eps", "regularization velocity {v_eps!r} m/s exceeds the "
                        "Stribeck velocity v_s = {v_s!r} m/s, which hides the stiction peak; use v_eps <= v_s/10")]


class Friction(FrictionParameters, FlangeTwoPort):
    """Sliding friction between flanges ``a`` and ``b`` (Coulomb, viscous, Stribeck with stiction).

    ``b.f = F(v_b - v_a)``, ``a.f = -b.f`` with ``F`` the smooth Stribeck law
    :func:`stribeck_friction`; the sign of :class:`~hydronet.components.Damper`: the element drags
    the body at ``b`` back when it slides ahead of ``a``. Connect ``a`` to a ``Fixed`` point for
    friction against the housing.

    Ports
    -----
    a, b : Flange
        The two sliding surfaces.

    Parameters
    ----------
    F_c : float
        Coulomb friction force [N], >= 0, default 100.
    F_s : float
        Static (breakaway) friction force [N], >= ``F_c``, default 150.
    v_s : float
        Stribeck velocity [m/s], > 0, default 0.01.
    sigma : float
        Viscous friction coefficient [N s/m], >= 0, default 0.
    v_eps : float
        Regularization velocity [m/s], > 0, at most ``v_s``, default 1e-4 (see the module notes on
        creep below it).

    Other Parameters
    ----------------
    f : float
        Variable: friction force [N] (``b.f``).
    """

    F_c = Parameter(100.0, "N", bounds=(0.0, None), description="Coulomb friction force")
    F_s = Parameter(150.0, "N", bounds=(0.0, None), description="static (breakaway) friction force")

    def constraints(self) -> list[Require]:
        return self.friction_constraints()

    def force_equation(self) -> Eq:
        return Eq(self.b.f, self.friction(der(self.stretch())))


def breakaway_peak(F_c: float, F_s: float, v_s: float, v_eps: float) -> tuple[float, float]:
    """Numerical peak ``(v_peak, F_peak)`` of the friction law for ``v > 0`` without viscous part.

    A sizing aid: how close the smoothed law comes to ``F_s`` for given ``v_eps`` and ``v_s``
    (golden-section search on ``(0, 3*v_s + 10*v_eps)``; the law is unimodal there when
    ``F_s > F_c``).
    """
    lo, hi = 0.0, 3.0 * v_s + 10.0 * v_eps
    g = (math.sqrt(5.0) - 1.0) / 2.0

    def f(v: float) -> float:
        return float(stribeck_friction(v, F_c, F_s, v_s, 0.0, v_eps))

    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    for _ in range(200):
        if f(a) > f(b):
            hi, b = b, a
            a = hi - g * (hi - lo)
        else:
            lo, a = a, b
            b = lo + g * (hi - lo)
    v = 0.5 * (lo + hi)
    return v, f(v)
