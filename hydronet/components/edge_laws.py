"""Flow laws of hydraulic resistances and valve control edges (thesis chapters 1 and 2).

Plain functions, written once for two backends:

* numpy: arguments are floats or arrays (vectorized, broadcast); every regime switch is exact;
* CasADi: as soon as one argument is a CasADi expression (``SX``, ``MX``, ``DM`` or an object with
  ``__SX__``, e.g. a signal port), the same code builds an expression; the regime switches become
  ``casadi.if_else``, so components call these laws inside their equations, with symbolic
  parameters (parameter checks then apply only to the numeric arguments).

Conventions (reference ``thesis-models.md``; equation numbers are the thesis'):

* SI units throughout: m, m^2, Pa, Pa s, m^3/s.
* ``dp = p_high - p_low``; ``q > 0`` flows from ``p_high`` to ``p_low``. Every law is odd in ``dp``
  (flow reversal, reference 2.5): swapping the pressures flips the sign of the flow.
* Edge position ``x`` is the spool displacement; the notch laws are evaluated at the opening
  coordinate ``s = direction*x - u`` (overlap ``u``; ``direction=-1`` is an edge that opens towards
  the other side, ``x -> -x - u``, reference 2.5). ``s < 0`` is covered (closed), ``s >= 0`` open.
* ``dp_t`` (transition pressure) > 0 replaces ``sign(dp)*sqrt(|dp|)`` by the regularized root
  ``reg_root(dp, dp_t) = dp/(dp^2 + dp_t^2)^(1/4)`` (finite slope at ``dp = 0``, needed by stiff
  solvers); ``dp_t = 0`` (default) is the exact law. This is a hydronet extension: the thesis
  regularizes only the opening (through leakage), not ``dp -> 0`` (reference section 1).

Tags as in the reference: [T] stated in the thesis, [I] inferred by the reference authors,
[R] reconstructed from textbooks.
"""
from __future__ import annotations

import math
from types import MappingProxyType, SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np

from ..core.smooth import reg_root
from ..errors import ParameterError

__all__ = [
    "GAMMA_F_DEFAULT", "TABLE_2_1", "gamma_f",
    "orifice_flow", "throttle_flow", "laminar_gap_flow", "annular_gap_flow", "leakage_flow",
    "rectangular_area", "rectangular_flow",
    "triangular_area", "triangular_flow",
    "circular_area", "circular_flow",
]

#: ``gamma_F = alpha_d*sqrt(2/rho)`` with alpha_d = 0.6, rho = 850 kg/m^3 [sqrt(m^3/kg)]: the value
#: that reproduces the thesis' Figures 2.4/2.7/2.9 (reference 2.6, [I]).
GAMMA_F_DEFAULT: float = 0.6 * math.sqrt(2.0 / 850.0)

#: Control-edge parameters of thesis Table 2.1 [T] (SI); the figures use dp = 20e5 Pa [T] and,
#: inferred by the reference [I], n_N = 4 notches and ``GAMMA_F_DEFAULT``.
TABLE_2_1 = MappingProxyType({
    "u": 0.0005, "d": 0.01, "a4": 0.002, "b4": 0.002, "r": 0.001, "dr": 15e-6, "eta": 0.01,
    "dp": 20e5, "n_N": 4,
})

# --------------------------------------------------------------------------------------------
# backend switch: numpy or CasADi, chosen from the argument types


def _np_where(cond: Any, a: Any, b: Any) -> Any:
    return np.where(cond, a, b)


def _ca_where(cond: Any, a: Any, b: Any) -> Any:
    # a comparison of two numbers is a plain bool even in CasADi mode
    if isinstance(cond, (bool, np.bool_)):
        return a if cond else b
    return ca.if_else(cond, a, b)


_NP = SimpleNamespace(symbolic=False, sqrt=np.sqrt, sin=np.sin, cos=np.cos, asin=np.arcsin,
                      fabs=np.abs, sign=np.sign, fmax=np.maximum, fmin=np.minimum, where=_np_where)
_CA = SimpleNamespace(symbolic=True, sqrt=ca.sqrt, sin=ca.sin, cos=ca.cos, asin=ca.asin,
                      fabs=ca.fabs, sign=ca.sign, fmax=ca.fmax, fmin=ca.fmin, where=_ca_where)
_CA_TYPES = (ca.SX, ca.MX, ca.DM)


def _backend(*args: Any) -> tuple[SimpleNamespace, list[Any]]:
    """Pick the backend from the arguments and bring them into its form (``None`` passes through)."""
    args = [a.__SX__() if hasattr(a, "__SX__") else a for a in args]
    if any(isinstance(a, _CA_TYPES) for a in args):
        return _CA, [ca.DM(a) if isinstance(a, (np.ndarray, list, tuple)) else a for a in args]
    return _NP, [None if a is None else np.asarray(a, dtype=float) for a in args]


def _result(bk: SimpleNamespace, q: Any) -> Any:
    if bk.symbolic:
        return q
    q = np.asarray(q, dtype=float)
    return float(q) if q.ndim == 0 else q


# --------------------------------------------------------------------------------------------
# parameter checks (numeric values only: symbolic parameters are range-checked by the engine)


def _numeric(v: Any, name: str = "") -> np.ndarray | None:
    """The numeric value of ``v``, or None where it is symbolic."""
    if hasattr(v, "__SX__"):
        v = v.__SX__()
    if isinstance(v, ca.DM):
        return np.asarray(v.full(), dtype=float)
    if isinstance(v, ca.SX):
        return np.asarray(ca.DM(v).full(), dtype=float) if v.is_constant() else None
    if isinstance(v, ca.MX):
        return None
    try:
        return np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"parameter {name or 'value'} = {v!r} is not a number") from None


def _check(func: str, name: str, value: Any, what: str, fix: str, *, positive: bool = True) -> None:
    """Raise ParameterError unless ``value`` is finite and > 0 (``positive``) or >= 0."""
    if value is None:
        raise ParameterError(f"{func}: parameter {name} ({what}) is required; {fix}")
    v = _numeric(value, f"{func}: {name}")
    if v is None:
        return
    bad = (v <= 0) if positive else (v < 0)
    if not np.all(np.isfinite(v)) or np.any(bad):
        rel = "> 0" if positive else ">= 0"
        raise ParameterError(f"{func}: parameter {name} ({what}) must be finite and {rel}, got {value!r}; {fix}")


def _check_direction(func: str, direction: Any) -> None:
    if not isinstance(direction, (int, float, np.integer, np.floating)) or direction not in (1, -1):
        raise ParameterError(f"{func}: parameter direction must be +1 or -1, got {direction!r}; use +1 for "
                             "an edge that opens with increasing x, -1 for one that opens towards the "
                             "other side (x -> -x - u)")


def _check_n_notches(func: str, n_N: Any) -> None:
    v = _numeric(n_N)
    if v is None:
        return
    if not np.all(np.isfinite(v)) or np.any(v < 1) or np.any(v != np.round(v)):
        raise ParameterError(f"{func}: parameter n_N (number of notches) must be an integer >= 1, got {n_N!r}; "
                             "count the notches around the spool circumference")


def _check_fit(func: str, width_name: str, total: Any, d: Any) -> None:
    """The notches must fit on the spool circumference pi*d."""
    t, dv = _numeric(total), _numeric(d)
    if t is None or dv is None:
        return
    if np.any(t > math.pi * dv * (1 + 1e-12)):
        raise ParameterError(f"{func}: the notches do not fit on the circumference: n_N*{width_name} = {t} m "
                             f"> pi*d = {math.pi * dv} m; reduce n_N or {width_name}, or check the bore "
                             "diameter d")


def _check_common(func: str, u: Any, direction: Any, gamma_F: Any, dp_t: Any) -> None:
    _check(func, "u", u, "overlap [m]", "give the overlap as a length >= 0; an edge that opens to the "
           "other side takes direction=-1, not a negative u", positive=False)
    _check_direction(func, direction)
    _check(func, "gamma_F", gamma_F, "flow coefficient alpha_d*sqrt(2/rho) [sqrt(m^3/kg)]",
           "use gamma_f(alpha_d, rho), e.g. 0.6*sqrt(2/850) = 0.0291")
    _check(func, "dp_t", dp_t, "transition pressure [Pa]", "use 0 for the exact law or a positive "
           "transition pressure for simulation", positive=False)


def _check_gap(func: str, dr: Any, eta: Any, ecc: Any) -> None:
    _check(func, "dr", dr, "radial clearance (gap height) [m]",
           "give the radial clearance, e.g. dr=15e-6 (Table 2.1), or use leakage=False")
    _check(func, "eta", eta, "dynamic viscosity [Pa s]",
           "a zero viscosity makes the laminar gap resistance vanish; give the fluid's dynamic viscosity, "
           "e.g. eta=0.01 (Table 2.1), or use leakage=False")
    _check(func, "ecc", ecc, "eccentricity of the spool in the bore [m]",
           "use 0 for a centred spool (the thesis' case)", positive=False)
    ev, dv = _numeric(ecc), _numeric(dr)
    if ev is not None and dv is not None and np.any(ev > dv):
        raise ParameterError(f"{func}: parameter ecc = {ecc!r} m exceeds the radial clearance dr = {dr!r} m; "
                             "the eccentricity must lie in [0, dr]")


def _check_flags(func: str, leakage: Any) -> None:
    if not isinstance(leakage, (bool, np.bool_)):
        raise ParameterError(f"{func}: parameter leakage must be True or False, got {leakage!r}")


# --------------------------------------------------------------------------------------------
# kernels shared by the laws


def _is_zero(v: Any) -> bool:
    n = _numeric(v)
    return n is not None and bool(np.all(n == 0))


def _signed_root(bk: SimpleNamespace, dp: Any, dp_t: Any) -> Any:
    """``sign(dp)*sqrt(|dp|)``, or ``reg_root(dp, dp_t)`` where ``dp_t > 0``."""
    exact = bk.sign(dp) * bk.sqrt(bk.fabs(dp))
    if _is_zero(dp_t):
        return exact
    n = _numeric(dp_t)
    if n is not None and np.all(n > 0):
        return reg_root(dp, dp_t)
    # dp_t symbolic (or partly zero): stay exact where it is 0; the safe value keeps 0/0 out of
    # the branch that is not taken
    pos = dp_t > 0
    return bk.where(pos, reg_root(dp, bk.where(pos, dp_t, 1.0)), exact)


def _abs_dp(bk: SimpleNamespace, dp: Any, dp_t: Any) -> Any:
    """``|dp|``, rounded to ``sqrt(dp^2 + dp_t^2)``: then ``dp/sqrt(_abs_dp) == reg_root(dp, dp_t)``."""
    if _is_zero(dp_t):
        return bk.fabs(dp)
    return bk.sqrt(dp * dp + dp_t * dp_t)


def _series_flow(bk: SimpleNamespace, G: Any, Kl: Any, dp: Any, dp_t: Any) -> Any:
    """Orifice (``G = (gamma_F*A_TL)^2``) in series with a laminar gap (``Kl = K*l_LL``), eq. (2.1).

    ``q = G*dp / (Kl + sqrt(Kl^2 + G*|dp|))``: the root of ``dp = q^2/G + 2*Kl/G*q`` without the
    subtraction of the textbook form. Odd in ``dp``; ``D = 0`` only where ``G*|dp| = Kl = 0``, where
    the flow is 0.
    """
    den = Kl + bk.sqrt(Kl * Kl + G * _abs_dp(bk, dp, dp_t))
    pos = den > 0
    return bk.where(pos, G * dp / bk.where(pos, den, 1.0), 0.0)


def _gap_Kl(gamma_F: Any, eta: Any, dr: Any, ecc: Any, W: Any) -> Any:
    """``K*l_LL`` for ``A_TL = b_LL*dr``: ``6*gamma_F^2*eta*(b_LL*l_LL)/(dr*(1 + 1.5*(ecc/dr)^2))``.

    Only the land area ``W = b_LL*l_LL`` enters, so no ``l_LL = W/b_LL`` division (0/0 where
    ``b_LL -> 0``) is ever formed.
    """
    return 6.0 * gamma_F * gamma_F * eta * W / (dr * (1.0 + 1.5 * (ecc / dr) ** 2))


def _opening(bk: SimpleNamespace, x: Any, u: Any, direction: int) -> Any:
    """Opening coordinate ``s = direction*x - u`` (reference 2.5)."""
    return (x if direction == 1 else -x) - u


# --------------------------------------------------------------------------------------------
# basic resistances (reference section 1, thesis chapter 1)


def gamma_f(alpha_d: Any, rho: Any) -> Any:
    """Orifice flow coefficient ``gamma_F = alpha_d*sqrt(2/rho)`` [sqrt(m^3/kg)], reference section 1 [T].

    Parameters
    ----------
    alpha_d : float
        Discharge coefficient [-], > 0.
    rho : float
        Density [kg/m^3], > 0.
    """
    _check("gamma_f", "alpha_d", alpha_d, "discharge coefficient [-]", "typical sharp-edged value 0.6")
    _check("gamma_f", "rho", rho, "density [kg/m^3]", "mineral oil is about 850")
    bk, (a, r) = _backend(alpha_d, rho)
    return _result(bk, a * bk.sqrt(2.0 / r))


def orifice_flow(area: Any, p_high: Any, p_low: Any, *, gamma_F: Any = GAMMA_F_DEFAULT,
                 dp_t: Any = 0.0) -> Any:
    """Sharp-edged (turbulent) orifice, reference section 1 [T].

    ``q = gamma_F*A*sign(dp)*sqrt(|dp|) = alpha_d*A*sqrt(2/rho*|dp|)*sign(dp)``, regularized to
    ``gamma_F*A*reg_root(dp, dp_t)`` when ``dp_t > 0``.

    Parameters
    ----------
    area : float or array or casadi expression
        Flow area A [m^2], >= 0.
    p_high, p_low : float or array or casadi expression
        Pressures [Pa]; ``q > 0`` from ``p_high`` to ``p_low``.
    gamma_F : float
        ``alpha_d*sqrt(2/rho)`` [sqrt(m^3/kg)], > 0; default ``GAMMA_F_DEFAULT`` (0.029104).
    dp_t : float
        Transition pressure [Pa], >= 0; 0 = exact law (infinite slope at ``dp = 0``).

    Returns
    -------
    float or ndarray or casadi expression
        Volume flow q [m^3/s].
    """
    f = "orifice_flow"
    _check(f, "area", area, "flow area [m^2]", "a closed orifice has area 0", positive=False)
    _check(f, "gamma_F", gamma_F, "flow coefficient [sqrt(m^3/kg)]", "use gamma_f(alpha_d, rho)")
    _check(f, "dp_t", dp_t, "transition pressure [Pa]", "use 0 for the exact law", positive=False)
    bk, (A, ph, pl, gF, dpt) = _backend(area, p_high, p_low, gamma_F, dp_t)
    return _result(bk, gF * A * _signed_root(bk, ph - pl, dpt))


def throttle_flow(p_high: Any, p_low: Any, *, D: Any, l: Any, eta: Any) -> Any:
    """Laminar throttle (Hagen-Poiseuille), reference section 1 [T].

    ``q = pi*D^4/(128*eta*l)*dp``.

    Parameters
    ----------
    p_high, p_low : float or array or casadi expression
        Pressures [Pa].
    D : float
        Channel diameter [m], > 0.
    l : float
        Channel length [m], > 0.
    eta : float
        Dynamic viscosity [Pa s], > 0.

    Returns
    -------
    Volume flow q [m^3/s].
    """
    f = "throttle_flow"
    _check(f, "D", D, "channel diameter [m]", "give the bore of the channel in metres")
    _check(f, "l", l, "channel length [m]", "a channel of zero length is an orifice: use orifice_flow")
    _check(f, "eta", eta, "dynamic viscosity [Pa s]", "give the fluid's viscosity, e.g. 0.01")
    bk, (ph, pl, Dv, lv, ev) = _backend(p_high, p_low, D, l, eta)
    return _result(bk, math.pi * Dv ** 4 / (128.0 * ev * lv) * (ph - pl))


def laminar_gap_flow(p_high: Any, p_low: Any, *, b: Any, dr: Any, l: Any, eta: Any,
                     ecc: Any = 0.0) -> Any:
    """Laminar flow through a gap of width b, height dr, length l (thesis section 2.2 / eq. (1.15), [T]).

    ``q = b*dr^3/(12*eta*l)*(1 + 1.5*(ecc/dr)^2)*dp``; the eccentricity factor applies to an
    annular gap (``b = pi*D``), ``ecc = 0`` for a plane slot.

    Parameters
    ----------
    p_high, p_low : float or array or casadi expression
        Pressures [Pa].
    b : float
        Gap width [m], > 0 (the circumference for an annular gap).
    dr : float
        Gap height (radial clearance) [m], > 0.
    l : float
        Gap length in the flow direction [m], > 0.
    eta : float
        Dynamic viscosity [Pa s], > 0.
    ecc : float
        Eccentricity [m], 0 <= ecc <= dr.

    Returns
    -------
    Volume flow q [m^3/s].
    """
    f = "laminar_gap_flow"
    _check(f, "b", b, "gap width [m]", "give the wetted width (pi*D for an annular gap)")
    _check(f, "l", l, "gap length [m]", "a gap of zero length has no laminar resistance: use leakage_flow, "
           "which tends to the orifice law as l -> 0")
    _check_gap(f, dr, eta, ecc)
    bk, (ph, pl, bv, drv, lv, ev, ec) = _backend(p_high, p_low, b, dr, l, eta, ecc)
    return _result(bk, bv * drv ** 3 / (12.0 * ev * lv) * (1.0 + 1.5 * (ec / drv) ** 2) * (ph - pl))


def annular_gap_flow(p_high: Any, p_low: Any, *, D: Any, dr: Any, l: Any, eta: Any,
                     ecc: Any = 0.0) -> Any:
    """Annular gap around a piston of diameter D, reference section 1, thesis eq. (1.15) [T].

    ``q = pi*D*dr^3/(12*eta*l)*(1 + 1.5*(ecc/dr)^2)*dp`` (narrow gap, ``dr << D``).

    Parameters
    ----------
    p_high, p_low : float or array or casadi expression
        Pressures [Pa].
    D : float
        Piston (bore) diameter [m], > 0.
    dr : float
        Radial clearance [m], > 0.
    l : float
        Gap length [m], > 0.
    eta : float
        Dynamic viscosity [Pa s], > 0.
    ecc : float
        Eccentricity of the piston [m], 0 <= ecc <= dr.

    Returns
    -------
    Volume flow q [m^3/s].
    """
    _check("annular_gap_flow", "D", D, "piston diameter [m]", "give the bore diameter in metres")
    _, (Dv,) = _backend(D)
    return laminar_gap_flow(p_high, p_low, b=math.pi * Dv, dr=dr, l=l, eta=eta, ecc=ecc)


def leakage_flow(p_high: Any, p_low: Any, *, l_gap: Any, b_gap: Any, dr: Any, eta: Any,
                 area: Any = None, gamma_F: Any = GAMMA_F_DEFAULT, ecc: Any = 0.0,
                 dp_t: Any = 0.0) -> Any:
    """Generic leakage: laminar gap in series with a turbulent orifice, thesis eq. (2.1) [T].

    Eliminating the intermediate pressure of ``q = gamma_F*A_TL*sqrt(p_H - p_HL)`` and
    ``q = b_LL*dr^3/(12*eta*l_LL)*(p_HL - p_L)`` gives

        q_L = -K*l_LL + sqrt(gamma_F^2*A_TL^2*dp + (K*l_LL)^2),  K = 6*gamma_F^2*A_TL^2*eta/(b_LL*dr^3),

    evaluated here as ``gamma_F^2*A_TL^2*dp / (K*l_LL + sqrt((K*l_LL)^2 + gamma_F^2*A_TL^2*|dp|))``,
    which has no subtractive cancellation for large ``K*l_LL`` (reference 2.1) and is odd in ``dp``.
    It tends to the orifice law for ``l_gap -> 0`` and to the laminar gap law for large ``K*l_gap``.
    The thesis takes a centred spool; ``ecc > 0`` scales the laminar conductance by
    ``1 + 1.5*(ecc/dr)^2`` (hydronet extension).

    Parameters
    ----------
    p_high, p_low : float or array or casadi expression
        Pressures [Pa].
    l_gap : float
        Laminar gap length l_LL [m], >= 0.
    b_gap : float
        Gap width b_LL [m], > 0.
    dr : float
        Gap height (radial clearance) [m], > 0.
    eta : float
        Dynamic viscosity [Pa s], > 0.
    area : float, optional
        Orifice area A_TL [m^2], > 0; default ``b_gap*dr`` (the thesis' choice, eq. (2.3)).
    gamma_F : float
        Orifice flow coefficient [sqrt(m^3/kg)], > 0.
    ecc : float
        Eccentricity [m], 0 <= ecc <= dr.
    dp_t : float
        Transition pressure [Pa], >= 0; matters only where ``l_gap = 0`` (the law is laminar,
        hence smooth, at ``dp = 0`` for ``l_gap > 0``).

    Returns
    -------
    Leakage flow q_L [m^3/s].
    """
    f = "leakage_flow"
    _check(f, "l_gap", l_gap, "laminar gap length [m]", "use 0 for a pure orifice", positive=False)
    _check(f, "b_gap", b_gap, "gap width [m]", "give the wetted gap width")
    _check_gap(f, dr, eta, ecc)
    _check(f, "gamma_F", gamma_F, "flow coefficient [sqrt(m^3/kg)]", "use gamma_f(alpha_d, rho)")
    _check(f, "dp_t", dp_t, "transition pressure [Pa]", "use 0 for the exact law", positive=False)
    if area is not None:
        _check(f, "area", area, "orifice area A_TL [m^2]", "omit it to use b_gap*dr")
    bk, (ph, pl, lv, bv, drv, ev, A, gF, ec, dpt) = _backend(
        p_high, p_low, l_gap, b_gap, dr, eta, area, gamma_F, ecc, dp_t)
    if A is None:
        A = bv * drv
    G = (gF * A) ** 2
    Kl = 6.0 * G * ev * lv / (bv * drv ** 3 * (1.0 + 1.5 * (ec / drv) ** 2))
    return _result(bk, _series_flow(bk, G, Kl, ph - pl, dpt))


# --------------------------------------------------------------------------------------------
# rectangular notch: full circumferential edge (reference 2.2, thesis eqs. (2.2)-(2.7)) [T]


def _rect_vo(bk: SimpleNamespace, s: Any, b: Any, dr: Any, tilted: bool) -> Any:
    if not tilted:
        return bk.where(s < 0, 0.0, b * s)                       # eq. (2.2)
    return bk.where(s < 0, 0.0, b * bk.sqrt(s * s + dr * dr))   # truncated cone, eq. (2.4)


def rectangular_area(x: Any, *, d: Any, u: Any = 0.0, direction: int = 1, dr: Any = 0.0) -> Any:
    """Opening area of a rectangular (full circumferential) control edge [m^2], reference 2.2 [T].

    ``dr = 0``: ideal area ``b_Reg*s`` (eq. (2.2)); ``dr > 0``: the truncated-cone surface
    ``A_VO = b_Reg*sqrt(s^2 + dr^2)`` (eq. (2.4)); 0 for ``s < 0``. ``b_Reg = pi*d``,
    ``s = direction*x - u``.

    Parameters
    ----------
    x : float or array or casadi expression
        Spool displacement [m].
    d : float
        Bore diameter [m], > 0.
    u : float
        Overlap [m], >= 0.
    direction : {1, -1}
        Opening direction (-1: ``x -> -x - u``).
    dr : float
        Radial clearance [m], >= 0.
    """
    f = "rectangular_area"
    _check(f, "d", d, "bore diameter, b_Reg = pi*d [m]", "give the bore diameter, e.g. d=0.01")
    _check_common(f, u, direction, 1.0, 0.0)
    _check(f, "dr", dr, "radial clearance [m]", "use 0 for the ideal area", positive=False)
    bk, (xv, dv, uv, drv) = _backend(x, d, u, dr)
    s = _opening(bk, xv, uv, direction)
    return _result(bk, _rect_vo(bk, s, math.pi * dv, drv, not _is_zero(dr)))


def rectangular_flow(x: Any, p_high: Any, p_low: Any, *, d: Any, u: Any = 0.0, direction: int = 1,
                     gamma_F: Any = GAMMA_F_DEFAULT, leakage: bool = False, dr: Any = None,
                     eta: Any = None, ecc: Any = 0.0, dp_t: Any = 0.0) -> Any:
    """Flow across a rectangular (full circumferential) control edge, reference 2.2 [T].

    Ideal, eq. (2.2): ``q = 0`` for ``s < 0``, ``gamma_F*b_Reg*s*sqrt(dp)`` for ``s >= 0``.
    With leakage, eq. (2.7): for ``s < 0`` the generic leakage (2.6) with ``l_LL = -s``,
    ``b_LL = b_Reg``, ``A_TL = b_Reg*dr`` (2.3); for ``s >= 0`` ``gamma_F*A_VO(s)*sqrt(dp)`` with
    the truncated cone ``A_VO = b_Reg*sqrt(s^2 + dr^2)`` (2.4). Continuous at ``s = 0``; the slope in
    ``x`` jumps there (from ``6*gamma_F^2*b_Reg*eta/dr`` to 0).

    Parameters
    ----------
    x : float or array or casadi expression
        Spool displacement [m].
    p_high, p_low : float or array or casadi expression
        Pressures [Pa]; the flow reverses with ``p_high - p_low`` (reference 2.5).
    d : float
        Bore diameter [m], > 0; ``b_Reg = pi*d``.
    u : float
        Overlap [m], >= 0: the laws are evaluated at ``s = direction*x - u``.
    direction : {1, -1}
        Opening direction.
    gamma_F : float
        ``alpha_d*sqrt(2/rho)`` [sqrt(m^3/kg)], > 0.
    leakage : bool
        Use the leakage model (thesis) instead of the ideal edge.
    dr : float
        Radial clearance [m], > 0; required with ``leakage=True``.
    eta : float
        Dynamic viscosity [Pa s], > 0; required with ``leakage=True``.
    ecc : float
        Spool eccentricity [m] in [0, dr] (extension; thesis: 0).
    dp_t : float
        Transition pressure [Pa], >= 0 (0: exact root).

    Returns
    -------
    Volume flow q [m^3/s], ``q > 0`` from ``p_high`` to ``p_low``.
    """
    f = "rectangular_flow"
    _check(f, "d", d, "bore diameter, b_Reg = pi*d [m]", "give the bore diameter, e.g. d=0.01")
    _check_common(f, u, direction, gamma_F, dp_t)
    _check_flags(f, leakage)
    if leakage:
        _check_gap(f, dr, eta, ecc)
    bk, (xv, ph, pl, dv, uv, gF, drv, ev, ec, dpt) = _backend(
        x, p_high, p_low, d, u, gamma_F, dr, eta, ecc, dp_t)
    s = _opening(bk, xv, uv, direction)
    dp = ph - pl
    b = math.pi * dv
    root = _signed_root(bk, dp, dpt)
    if not leakage:
        return _result(bk, gF * _rect_vo(bk, s, b, None, False) * root)
    W = b * bk.fmax(-s, 0.0)                       # b_LL*l_LL with l_LL = -s
    q_gap = _series_flow(bk, (gF * b * drv) ** 2, _gap_Kl(gF, ev, drv, ec, W), dp, dpt)
    q_open = gF * b * bk.sqrt(s * s + drv * drv) * root
    return _result(bk, bk.where(s < 0, q_gap, q_open))


# --------------------------------------------------------------------------------------------
# triangular notches (reference 2.3, thesis eqs. (2.8)-(2.14)) [T]


def _check_triangle(f: str, d: Any, a4: Any, b4: Any, n_N: Any) -> None:
    _check(f, "d", d, "bore diameter, b_Reg = pi*d [m]", "give the bore diameter, e.g. d=0.01")
    _check(f, "a4", a4, "notch width at the base [m]", "give the width of one notch, e.g. 0.002")
    _check(f, "b4", b4, "axial notch length [m]", "give the length of one notch, e.g. 0.002")
    _check_n_notches(f, n_N)
    na, av = _numeric(n_N), _numeric(a4)
    if na is not None and av is not None:
        _check_fit(f, "a4", na * av, d)


def _tri_vo(bk: SimpleNamespace, s: Any, b: Any, a4: Any, b4: Any, n: Any, dr: Any, tilted: bool) -> Any:
    w = n * a4                       # total notch width at the base
    m = w / b4                       # uncovered notch width per unit opening
    if not tilted:                   # eq. (2.8)
        inner = 0.5 * m * s * s
        outer = 0.5 * w * b4 + b * (s - b4)
    else:                            # tilted triangle, then plus truncated cone, eq. (2.12)
        inner = 0.5 * m * s * bk.sqrt(s * s + dr * dr)
        t = s - b4
        outer = 0.5 * w * bk.sqrt(b4 * b4 + dr * dr) + w * t + (b - w) * bk.sqrt(t * t + dr * dr)
    return bk.where(s < 0, 0.0, bk.where(s < b4, inner, outer))


def triangular_area(x: Any, *, d: Any, a4: Any, b4: Any, n_N: Any = 1, u: Any = 0.0,
                    direction: int = 1, dr: Any = 0.0) -> Any:
    """Opening area of an edge with ``n_N`` triangular notches [m^2], reference 2.3 [T].

    ``dr = 0``: ideal, eq. (2.8): ``0.5*n_N*(a4/b4)*s^2`` for ``0 <= s < b4``, then
    ``b_Reg*(s - b4) + 0.5*n_N*a4*b4``. ``dr > 0``: the tilted-triangle area ``A_VO`` of eq. (2.12)
    (it jumps by ``(b_Reg - n_N*a4)*dr`` at ``s = b4``; in the flow the vanishing leakage makes up
    for it).

    Parameters
    ----------
    x : float or array or casadi expression
        Spool displacement [m].
    d : float
        Bore diameter [m], > 0.
    a4 : float
        Notch width at its base [m], > 0; ``n_N*a4 <= pi*d``.
    b4 : float
        Axial notch length [m], > 0.
    n_N : int
        Number of notches, >= 1.
    u : float
        Overlap [m], >= 0.
    direction : {1, -1}
        Opening direction.
    dr : float
        Radial clearance [m], >= 0.
    """
    f = "triangular_area"
    _check_triangle(f, d, a4, b4, n_N)
    _check_common(f, u, direction, 1.0, 0.0)
    _check(f, "dr", dr, "radial clearance [m]", "use 0 for the ideal area", positive=False)
    bk, (xv, dv, av, bv, nv, uv, drv) = _backend(x, d, a4, b4, n_N, u, dr)
    s = _opening(bk, xv, uv, direction)
    return _result(bk, _tri_vo(bk, s, math.pi * dv, av, bv, nv, drv, not _is_zero(dr)))


def triangular_flow(x: Any, p_high: Any, p_low: Any, *, d: Any, a4: Any, b4: Any, n_N: Any = 1,
                    u: Any = 0.0, direction: int = 1, gamma_F: Any = GAMMA_F_DEFAULT,
                    leakage: bool = False, dr: Any = None, eta: Any = None, ecc: Any = 0.0,
                    dp_t: Any = 0.0) -> Any:
    """Flow across an edge with ``n_N`` triangular notches, reference 2.3 [T].

    Ideal, eq. (2.8): ``gamma_F*A(s)*sqrt(dp)`` with the area of ``triangular_area`` (dr = 0).
    With leakage, eq. (2.14): ``q_L`` for ``s < 0``; ``q_L + gamma_F*A_VO*sqrt(dp)`` for
    ``0 <= s < b4``; ``gamma_F*A_VO*sqrt(dp)`` for ``s >= b4``; ``q_L`` is eq. (2.13) with the
    circumference-averaged gap of eqs. (2.9)-(2.11):

    * ``s < 0``: ``b_LL = b_Reg``, ``l_LL = ((b_Reg - n_N*a4)*(b4 - s) + n_N*a4*(b4/2 - s))/b_Reg``;
    * ``0 <= s < b4``: ``b_LL = b_Reg - n_N*(a4/b4)*s``,
      ``l_LL = (b4 - s)*(b_Reg - 0.5*n_N*a4*(1 + s/b4))/b_LL``;
    * ``A_TL = b_LL*dr``.

    Continuous at ``s = 0`` and ``s = b4``.

    Parameters
    ----------
    x : float or array or casadi expression
        Spool displacement [m].
    p_high, p_low : float or array or casadi expression
        Pressures [Pa].
    d : float
        Bore diameter [m], > 0; ``b_Reg = pi*d``.
    a4 : float
        Notch width at its base [m], > 0; ``n_N*a4 <= pi*d``.
    b4 : float
        Axial notch length [m], > 0.
    n_N : int
        Number of notches, >= 1.
    u : float
        Overlap [m], >= 0.
    direction : {1, -1}
        Opening direction.
    gamma_F : float
        ``alpha_d*sqrt(2/rho)`` [sqrt(m^3/kg)], > 0.
    leakage : bool
        Use the leakage model.
    dr, eta : float
        Radial clearance [m] and dynamic viscosity [Pa s], > 0; required with ``leakage=True``.
    ecc : float
        Spool eccentricity [m] in [0, dr] (extension; thesis: 0).
    dp_t : float
        Transition pressure [Pa], >= 0.

    Returns
    -------
    Volume flow q [m^3/s].
    """
    f = "triangular_flow"
    _check_triangle(f, d, a4, b4, n_N)
    _check_common(f, u, direction, gamma_F, dp_t)
    _check_flags(f, leakage)
    if leakage:
        _check_gap(f, dr, eta, ecc)
    bk, (xv, ph, pl, dv, av, bv, nv, uv, gF, drv, ev, ec, dpt) = _backend(
        x, p_high, p_low, d, a4, b4, n_N, u, gamma_F, dr, eta, ecc, dp_t)
    s = _opening(bk, xv, uv, direction)
    dp = ph - pl
    b = math.pi * dv
    root = _signed_root(bk, dp, dpt)
    if not leakage:
        return _result(bk, gF * _tri_vo(bk, s, b, av, bv, nv, None, False) * root)
    w = nv * av
    # circumference-averaged gap, written as land area W = b_LL*l_LL (eqs. (2.9), (2.10));
    # s_g <= b4 keeps b_LL >= b_Reg - n_N*a4 >= 0 and W >= 0 in the branch not taken
    s_g = bk.fmin(s, bv)
    b_ll = bk.where(s < 0, b, b - w / bv * s_g)
    W = bk.where(s < 0, b * (bv - s) - 0.5 * w * bv,
                 (bv - s_g) * (b - 0.5 * w * (1.0 + s_g / bv)))
    q_gap = _series_flow(bk, (gF * b_ll * drv) ** 2, _gap_Kl(gF, ev, drv, ec, W), dp, dpt)
    q_open = gF * _tri_vo(bk, s, b, av, bv, nv, drv, True) * root
    return _result(bk, bk.where(s < bv, q_gap, 0.0) + q_open)


# --------------------------------------------------------------------------------------------
# circular notches (reference 2.4, thesis eqs. (2.15)-(2.23); two factors corrected [I])


def _seg_g(bk: SimpleNamespace, phi: Any) -> Any:
    """``phi - sin(phi)*cos(phi)``: a circular segment of half-angle phi has area ``r^2*g``.

    Below phi = 0.1 the difference cancels; the Taylor series (in 2*phi) is then used, both agree
    to about 1e-14 relative at the switch.
    """
    t = 2.0 * phi
    t2 = t * t
    series = t * t2 * (1.0 / 12 - t2 * (1.0 / 240 - t2 * (1.0 / 10080 - t2 * (1.0 / 725760
                                                                           - t2 / 79833600))))
    return bk.where(phi < 0.1, series, phi - 0.5 * bk.sin(t))


def _circ_parts(bk: SimpleNamespace, s: Any, r: Any, dr: Any, tilted: bool, leak: bool) -> tuple[Any, Any, Any]:
    """Per notch: opening area (ideal or tilted), and gap width b_LL and land area W for s < r.

    The half-angle ``phi`` of the uncovered segment (``s = r*(1 - cos(phi))``) carries every
    formula, so that nothing is ill-conditioned near s = 0, r, 2r: the half chord is
    ``c = r*sin(phi)``, the segment ``A_seg = r^2*(phi - sin(phi)*cos(phi))`` (eq. (2.16)).
    """
    two_r = 2.0 * r
    # an interior point where s is outside (0, 2r): keeps asin/sqrt and the 1/s of the tilt finite
    s_in = bk.where(s > 0, bk.where(s < two_r, s, r), r)
    phi = 2.0 * bk.asin(bk.sqrt(s_in / two_r))
    g = _seg_g(bk, phi)
    full = math.pi * r * r
    if tilted:   # tilted segment A_seg*sqrt(s^2 + dr^2)/s, eqs. (2.20), (2.21); A_VO(0) = 0
        inner = r * r * g * bk.sqrt(s_in * s_in + dr * dr) / s_in
        outer = full * bk.sqrt(two_r * two_r + dr * dr) / two_r
    else:        # eqs. (2.15), (2.16)
        inner = r * r * g
        outer = full
    area = bk.where(s <= 0, 0.0, bk.where(s < two_r, inner, outer))
    if not leak:
        return area, None, None
    # gap only under the hole's projection, eqs. (2.17)-(2.19) with the corrected factors [I]:
    # b_LL = 2*(r - c) = 4*r*sin^2(pi/4 - phi/2); b_LL*l_LL = r^2*(g + 2*cos(phi) - pi/2)
    b_in = 4.0 * r * bk.sin(0.25 * math.pi - 0.5 * phi) ** 2
    W_in = bk.fmax(r * r * (g + 2.0 * bk.cos(phi) - 0.5 * math.pi), 0.0)  # >= 0 exactly; rounding
    b_ll = bk.where(s <= 0, two_r, b_in)
    W = bk.where(s <= 0, two_r * (r - s - 0.25 * math.pi * r), W_in)
    return area, b_ll, W


def _check_circle(f: str, r: Any, n_N: Any, d: Any) -> None:
    _check(f, "r", r, "notch radius [m]", "give the radius of one circular notch, e.g. 0.001")
    _check_n_notches(f, n_N)
    if d is not None:
        _check(f, "d", d, "bore diameter [m]", "give the bore diameter, or omit d")
        na, rv = _numeric(n_N), _numeric(r)
        if na is not None and rv is not None:
            _check_fit(f, "2*r", na * 2.0 * rv, d)


def circular_area(x: Any, *, r: Any, n_N: Any = 1, d: Any = None, u: Any = 0.0, direction: int = 1,
                  dr: Any = 0.0) -> Any:
    """Opening area of an edge with ``n_N`` circular notches of radius r [m^2], reference 2.4 [T].

    ``dr = 0``: ideal segment area ``n_N*A_seg(s)``, eq. (2.16), ``n_N*pi*r^2`` for ``s >= 2r``.
    ``dr > 0``: the tilted segment ``A_VO = A_seg(s)*sqrt(s^2 + dr^2)/s`` of eq. (2.21) (limit 0 at
    ``s = 0``), constant from ``s = 2r``.

    Parameters
    ----------
    x : float or array or casadi expression
        Spool displacement [m].
    r : float
        Notch radius [m], > 0.
    n_N : int
        Number of notches, >= 1.
    d : float, optional
        Bore diameter [m]; only used to check ``n_N*2r <= pi*d``.
    u : float
        Overlap [m], >= 0.
    direction : {1, -1}
        Opening direction.
    dr : float
        Radial clearance [m], >= 0.
    """
    f = "circular_area"
    _check_circle(f, r, n_N, d)
    _check_common(f, u, direction, 1.0, 0.0)
    _check(f, "dr", dr, "radial clearance [m]", "use 0 for the ideal area", positive=False)
    bk, (xv, rv, nv, uv, drv) = _backend(x, r, n_N, u, dr)
    s = _opening(bk, xv, uv, direction)
    area, _, _ = _circ_parts(bk, s, rv, drv, not _is_zero(dr), False)
    return _result(bk, nv * area)


def circular_flow(x: Any, p_high: Any, p_low: Any, *, r: Any, n_N: Any = 1, d: Any = None,
                  u: Any = 0.0, direction: int = 1, gamma_F: Any = GAMMA_F_DEFAULT,
                  leakage: bool = False, dr: Any = None, eta: Any = None, ecc: Any = 0.0,
                  dp_t: Any = 0.0) -> Any:
    """Flow across an edge with ``n_N`` circular notches (holes) of radius r, reference 2.4.

    Ideal, eq. (2.15) [T]: ``n_N*gamma_F*A_seg(s)*sqrt(dp)``, ``A_seg(2r) = pi*r^2``.
    With leakage, eq. (2.23) [T]: per notch ``q_L`` for ``s < 0``, ``q_L + gamma_F*A_VO*sqrt(dp)``
    for ``0 <= s < r``, ``gamma_F*A_VO*sqrt(dp)`` for ``s >= r``; ``q_L`` is eq. (2.22) with
    ``A_TL = b_LL*dr`` and the gap under the hole's projection (``c = sqrt(s*(2r - s))``):

    * ``s < 0``: ``b_LL = 2r``, ``l_LL = r - s - pi*r/4`` (eq. (2.17));
    * ``0 <= s < r``: ``b_LL = 2*(r - c)``,
      ``l_LL = (2*(s - r)*c + 2*r^2*asin(c/r) - 4*r*(s - r) - pi*r^2)/(4*(r - c))``.

    The extracted thesis text reads ``b_LL = 2r - c`` and a denominator ``4r - c``; the two
    factors used here are the reference's corrections [I] (the averaged land geometry; they make
    the flow continuous at ``s = 0`` and the leakage vanish continuously at ``s = r``).
    ``l_LL`` is 0/0 at ``s = r``: only the land area ``b_LL*l_LL`` is formed, which is regular.

    The flow is continuous at ``s = 0, r, 2r``. With leakage its slope in ``x`` is unbounded
    just after ``s = 0`` (the chord ``c`` grows like ``sqrt(s)``); see the module's tests.

    Parameters
    ----------
    x : float or array or casadi expression
        Spool displacement [m].
    p_high, p_low : float or array or casadi expression
        Pressures [Pa].
    r : float
        Notch radius [m], > 0.
    n_N : int
        Number of notches, >= 1.
    d : float, optional
        Bore diameter [m]; only used to check ``n_N*2r <= pi*d``.
    u : float
        Overlap [m], >= 0.
    direction : {1, -1}
        Opening direction.
    gamma_F : float
        ``alpha_d*sqrt(2/rho)`` [sqrt(m^3/kg)], > 0.
    leakage : bool
        Use the leakage model.
    dr, eta : float
        Radial clearance [m] and dynamic viscosity [Pa s], > 0; required with ``leakage=True``.
    ecc : float
        Spool eccentricity [m] in [0, dr] (extension; thesis: 0).
    dp_t : float
        Transition pressure [Pa], >= 0.

    Returns
    -------
    Volume flow q [m^3/s] through all ``n_N`` notches.
    """
    f = "circular_flow"
    _check_circle(f, r, n_N, d)
    _check_common(f, u, direction, gamma_F, dp_t)
    _check_flags(f, leakage)
    if leakage:
        _check_gap(f, dr, eta, ecc)
    bk, (xv, ph, pl, rv, nv, uv, gF, drv, ev, ec, dpt) = _backend(
        x, p_high, p_low, r, n_N, u, gamma_F, dr, eta, ecc, dp_t)
    s = _opening(bk, xv, uv, direction)
    dp = ph - pl
    root = _signed_root(bk, dp, dpt)
    if not leakage:
        area, _, _ = _circ_parts(bk, s, rv, None, False, False)
        return _result(bk, nv * gF * area * root)
    area, b_ll, W = _circ_parts(bk, s, rv, drv, True, True)
    q_gap = _series_flow(bk, (gF * b_ll * drv) ** 2, _gap_Kl(gF, ev, drv, ec, W), dp, dpt)
    return _result(bk, nv * (bk.where(s < rv, q_gap, 0.0) + gF * area * root))
