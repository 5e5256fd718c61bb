"""Fluid lines: the inertance of a fluid column and a distributed line with frequency-dependent friction.

``Inductance`` is the lumped inertia of a column (reference section 1). ``Line`` is a pipe of length
``L`` and diameter ``D`` with wave propagation, frequency-dependent laminar friction and turbulent
friction, written for the equation-based DAE.

Why a modal model (and not a ladder, not characteristics)
---------------------------------------------------------
The reference model is the exact laminar dissipative line (``../shared/reference/fluid-power.md``,
section Lines): propagation operator ``Gamma(s) = (L/c) s / sqrt(B(s))`` and characteristic
impedance ``Z_c = Z0 / sqrt(B)`` with ``B(s) = 1 - 2 J1(x)/(x J0(x))``, ``x = j r0 sqrt(s/nu)``.

* The method of characteristics and transmission-line elements need time delays, which a DAE does
  not have (``../shared/design.md``).
* A ladder of N lumped segments is a dispersive discrete wave equation: its mode k sits at
  ``(2N c/L) sin(omega_k L/(2 N c))`` instead of ``omega_k``, a step front rings (measured, lossless:
  the symmetric pi ladder overshoots 2 dP by 25-30 % for N = 10..40, the naive one by 45 %) and the
  cost grows with N.
* A modal model (Hullender-Healey 1981, Yang-Tobler 1991, Makinen et al. 2000) expands the transfer
  matrix into its resonances. Each mode is one damped oscillator whose frequency is the exact one of
  the line, so the period ``4L/c`` and the first resonances are right by construction with a few
  states, and the truncation (Gibbs) ringing is removed by windowing the modal residues.

The causality chosen is the one of the common hydraulic line: port ``a`` sees a pressure (pump
outlet volume, supply, tank, accumulator), port ``b`` a flow (valve, closed end, actuator). With
``p_a`` and ``q_b`` as inputs the transfer matrix reads ([R], from the reference transfer matrix)

    q_a = tanh(Gamma)/Z_c p_a + q_b/cosh(Gamma),     p_b = p_a/cosh(Gamma) - Z_c tanh(Gamma) q_b

whose poles are the open-closed resonances ``cosh Gamma(s_k) = 0``, ``Gamma(s_k) = j(k + 1/2) pi``:
exactly the resonances of the blocked-end transfer ``p_b/p_a`` and of the water-hammer period
``4L/c``. Expanding ``1/cosh`` and ``tanh`` in partial fractions (lossless residues) gives, per
mode ``k = 0..n-1``, a line-like L-C oscillator ([R])

    L_k dQ_k/dt = p_a - P_k - F_k(Q_k),      C_k/s_k^2 dP_k/dt = Q_k - q_b/s_k,
    q_a = sum Q_k,   p_b = sum P_k/s_k,
    L_k = rho L/(2 A w_k),  C_k = A L/(2 K w_k),  s_k = (-1)^k (2k+1) pi/(4 w_k)

(``w_k = 1`` reproduces the partial fractions exactly; ``omega_k = |s_k|/sqrt(L_k C_k) =
(2k+1) pi c/(2L)`` for every ``w_k``). ``P_k`` is ``s_k`` times the share of mode k in ``p_b``, so
every ``P_k`` equals ``p_a`` at rest and swings like a pressure of the line; it is still a modal
coordinate, not the pressure at a place, and carries the unit text ``N/m^2`` so that the
operating-range guard (which reads states in ``Pa`` as absolute pressures) leaves it alone.

Other boundary conditions (a closed ``a``, a flow source on ``a``, a pressure source or a Volume on
``b``) compile too, because the port variables ``a.q`` and ``b.p`` are themselves states (the last
mode is written in terms of them): the engine fixes them as it fixes a Volume's pressure on a
source, or merges ``b.p`` with a Volume's pressure. Steady flow is then still exact, but the modal
basis is not the natural one of that line and the transient accuracy drops (the modal coordinates
swing several times more): put the pressure-like end on ``a``.

Friction
--------
* Frequency-dependent laminar friction. Per unit length the exact series impedance is
  ``(rho/A) s / B(s) = (rho/A) s + R' + Z_f(s)``, ``R' = 8 eta/(pi r0^4)`` (Hagen-Poiseuille);
  ``Z_f`` is Zielke's (1968) unsteady friction. Each mode gets the steady ``R'`` and one first-order
  state ``F = kappa_k (Q_k - Y_k)``, ``dY_k/dt = lambda_k (Q_k - Y_k)`` (a one-term Trikha-type
  weighting function, Trikha 1975, Johnston 2012), tuned so that ``kappa_k s/(s + lambda_k)`` equals
  the exact ``Z_f`` at the mode's frequency: every mode has the damping and the frequency shift of
  the dissipative model, and the unsteady term vanishes at steady flow. ``Z_f(j omega)`` in the
  dimensionless frequency ``omega r0^2/nu`` is evaluated symbolically (parameters stay tunable)
  through a sum of exponentials fitted once to the exact Bessel expression (Zielke's weighting
  function in the Trikha form, ``_friction_fit``; relative error of ``Z_f`` 0.12 % for
  ``omega r0^2/nu`` in [1e-2, 1e6]; above, the fitted friction falls off too fast).
* Turbulent friction, quasi-steady: the steady resistance of every mode is multiplied by
  ``phi(Re) = 1`` for ``Re <= Re_lam`` and Blasius over laminar, ``(0.316 Re^-0.25)/(64/Re)``, for
  ``Re >= Re_turb``, blended by a cubic (C1) between them; ``Re = |q_m| D/(A nu)`` with the mean
  flow ``q_m = (q_a + q_b)/2``. At steady flow the drop is exactly Hagen-Poiseuille (laminar) or
  Darcy-Weisbach with Blasius (turbulent).

Window and steady state
-----------------------
A truncated modal sum of a travelling front shows Gibbs ringing (9 % of the jump without window).
``window="lanczos2"`` (default) weights the residues by Lanczos' sigma factors squared,
``w_k = sinc((2k+1)/(2n+1))^2``: the lossless step overshoot is 0.4 % and the plateau (Joukowsky)
within 0.2 % for n >= 10, at the price of resonance peaks lowered by ``w_k`` (mode 5: 0.78 at
n = 16) and a front smeared over about ``4L/c / n``; ``window="none"`` keeps the exact residues
(peaks within 1.3 % at n = 16, 9 % Gibbs overshoot at fronts); ``"lanczos"`` is in between
(``sinc^1``, 2.4 % overshoot). The last mode takes the remainder of the DC sum, ``sum 1/s_k = 1``
exactly (for "none" that halves the last term, the classic acceleration of an alternating series):
at rest ``p_b = p_a``, at steady flow ``q_a = q_b``, and the stored volume
``V_c = sum C_k P_k/s_k^2`` obeys ``dV_c/dt = q_a - q_b`` identically (constant bulk modulus). The
steady resistance is scaled by ``rho_R = 2/sum(w_k/s0_k^2)`` (``s0_k = s_k w_k``) so that the steady
drop is exactly Hagen-Poiseuille; the line's static compliance and inertance are ``1/rho_R`` of
the exact ones (the residual of the truncated modes; 0.96 for the defaults). [R]

Measured against the exact model (``tests/test_components_line.py``, 10 m x 10 mm oil line, 16
modes): the first five resonances of ``p_b/p_a`` and of the input admittance within 0.2 % in
frequency (the exact ones lie 1-3 % below ``(2k+1) c/4L``: the viscous shift is reproduced); a
valve closure with friction within 1.06 % of ``rho c v0`` of the exact response on the first
plateau (the late, low-frequency part of the line packing is underestimated: each mode's unsteady
friction is right at its own frequency only, and is tuned at the wave speed of ``p_nom``). Not modelled: unsteady turbulent friction (the
turbulent part is quasi-steady), column separation (the bulk modulus is the fluid's at the mean
pressure; the mode shapes are those of a uniform line).

The wave speed is ``c = sqrt(K_eff/rho)`` with ``1/K_eff = 1/K(p_m) + c_wall``, ``K(p)`` the fluid's
bulk modulus (``Fluid.bulk_modulus``) at the mean line pressure ``p_m`` (the mean over the modes
that the stored volume defines, ``V_c = A L/(rho_R K) p_m``) and
``c_wall = D/(E_wall e)`` the wall compliance of a thin-walled pipe (default 0: rigid).
"""
from __future__ import annotations

import functools
import math
from typing import Any, Iterable

import casadi as ca
import numpy as np

from ..core import Component, Eq, HydraulicPort, Parameter, Require, Variable, der, smooth_abs
from ..core.context import binding
from ..errors import ParameterError
from .base import HydraulicTwoPort
from .resistances import require_viscosity

__all__ = ["Inductance", "Line", "WINDOWS", "modal_weights", "friction_impedance", "friction_impedance_exact",
           "exact_line_matrix", "steady_drop"]


class Inductance(HydraulicTwoPort):
    """Inertia of a fluid column (reference section 1 [T]): ``L*dq/dt = p_a - p_b``, ``L = rho*l/A``.

    The flow ``q`` (a -> b) is a state; no storage, no friction (put a resistance in series for it).
    The thesis usually neglects this term; it matters for long lines and fast valves. For wave
    propagation and friction use :class:`Line`.

    Ports
    -----
    a, b : HydraulicPort
        Flow positive from a to b.

    Parameters
    ----------
    l : float
        Column length [m], > 0, default 1.
    A : float
        Flow cross-section [m^2], > 0, default 1e-4.

    Other Parameters
    ----------------
    q : float
        Variable: flow a -> b [m^3/s], start 0.
    """

    prefer_states = ("q",)
    l = Parameter(1.0, "m", positive=True, description="column length")  # noqa: E741 - reference name
    A = Parameter(1e-4, "m^2", positive=True, description="flow cross-section")
    q = Variable(0.0, nominal=1e-4, unit="m^3/s", description="flow a -> b")

    def inductance(self):
        """Hydraulic inductance rho*l/A [kg/m^4]."""
        return self.fluid.rho * self.l / self.A

    def flow_equation(self) -> Eq:
        return Eq(self.inductance() * der(self.q), self.dp())

    def equations(self) -> Iterable[Eq]:
        return [*super().equations(), Eq(self.q, self.flow())]


# --------------------------------------------------------------------------------------------
# numbers of the modal expansion (depend only on the number of modes and the window)

#: residue windows: name -> exponent a of w_k = sinc((2k+1)/(2n+1))^a
WINDOWS = {"none": 0.0, "lanczos": 1.0, "lanczos2": 2.0}


def modal_weights(n_modes: int, window: str = "lanczos2") -> tuple[np.ndarray, np.ndarray, float]:
    """Normalized residue weights of the modal line.

    Parameters
    ----------
    n_modes : int
        Number of modes, >= 1.
    window : {"none", "lanczos", "lanczos2"}
        Residue window (see the module docstring).

    Returns
    -------
    w : numpy.ndarray
        Weights ``w_k`` scaled so that ``sum w_k/s0_k = 1``.
    s : numpy.ndarray
        Coupling numbers ``s_k = s0_k/w_k``, ``s0_k = (-1)^k (2k+1) pi/4`` [-].
    rho_R : float
        Factor on the steady resistance that makes the steady drop exact, ``2/sum(w_k/s0_k^2)``.
    """
    k = np.arange(n_modes)
    s0 = (-1.0) ** k * (2 * k + 1) * np.pi / 4
    w = np.sinc((2 * k + 1) / (2 * n_modes + 1)) ** WINDOWS[window]
    # the last mode takes the remainder of the DC sum (for "none": half the last term, the classic
    # acceleration of an alternating series), so the others keep their windowed residues
    w[-1] = (1.0 - np.sum(w[:-1] / s0[:-1])) * s0[-1]
    if not 0.0 < w[-1] < 2.0:          # cannot happen for the windows above (checked for n <= 200)
        raise ParameterError(f"Line: no consistent modal weights for n_modes = {n_modes}, window = {window!r}")
    return w, s0 / w, float(2.0 / np.sum(w / s0 ** 2))


@functools.lru_cache(maxsize=None)
def _friction_fit() -> tuple[np.ndarray, np.ndarray]:
    """Exponents ``n_i`` and weights ``m_i`` of ``W(sigma) ~ sum m_i/(sigma + n_i)`` [R].

    ``W(sigma) = (sigma/B - sigma - 8)/(4 sigma)`` is the Laplace transform of Zielke's weighting
    function in the dimensionless variable ``sigma = s r0^2/nu``; ``B`` from the reference (with
    ``J0(j z) = I0(z)``, ``J1(j z) = j I1(z)``: ``B = 1 - 2 I1(z)/(z I0(z))``, ``z = sqrt(sigma)``).
    The ``n_i`` are geometric from Zielke's slowest exponent 26.3744 (as Trikha's terms are); the
    ``m_i >= 0`` (a passive friction) minimize the relative error of the friction impedance
    ``4 sigma W`` on ``sigma = j w``, ``w`` in [1e-2, 1e6]. Deterministic, computed once.
    """
    from scipy.optimize import nnls
    w = np.logspace(-2, 6, 500)
    sig = 1j * w
    zf = friction_impedance_exact(w)                       # 4 sigma W, the dimensionless Z_f
    n = np.geomspace(26.3744, 8e6, 12)
    basis = 4 * sig[:, None] / (sig[:, None] + n[None, :])
    weight = 1.0 / np.abs(zf)
    M = basis * weight[:, None]
    m, _ = nnls(np.vstack([M.real, M.imag]), np.concatenate([(zf * weight).real, (zf * weight).imag]))
    return n, m


def friction_impedance_exact(w: np.ndarray) -> np.ndarray:
    """Exact dimensionless unsteady friction impedance ``sigma/B(sigma) - sigma - 8`` at ``sigma = j w``.

    Multiply by ``(rho/A)(nu/r0^2)`` for Pa s/m^3 per metre; ``w = omega r0^2/nu``. The large-argument
    ratio ``I1/I0`` uses exponentially scaled Bessel functions (``scipy.special.ive``), valid for
    complex arguments.
    """
    from scipy.special import ive
    sig = 1j * np.asarray(w, dtype=float)
    z = np.sqrt(sig)
    B = 1 - 2 * ive(1, z) / (z * ive(0, z))
    return sig / B - sig - 8.0


def friction_impedance(w: Any) -> tuple[Any, Any]:
    """Fitted dimensionless unsteady friction impedance at ``sigma = j w``: (real, imaginary) parts.

    ``4 sum m_i (w^2 + j w n_i)/(n_i^2 + w^2)`` from :func:`_friction_fit`; works on numbers and on
    CasADi symbols (parameters stay symbolic). Both parts are >= 0: extra resistance and inertance.
    """
    n, m = _friction_fit()
    re, im = 0.0, 0.0
    for ni, mi in zip(n, m):
        if mi == 0.0:
            continue
        den = ni * ni + w * w
        re = re + 4 * mi * w * w / den
        im = im + 4 * mi * w * ni / den
    return re, im


def exact_line_matrix(omega: np.ndarray, *, L: float, D: float, rho: float, nu: float, c: float
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Exact dissipative line at ``s = j omega``: propagation ``Gamma`` and impedance ``Z_c``.

    Reference section Lines: ``Gamma = (L/c) s/sqrt(B)``, ``Z_c = (rho c/A)/sqrt(B)``; ``B`` through
    ``scipy.special.jv`` of the complex argument ``x = j r0 sqrt(s/nu)`` (exponentially scaled, ``jve``).

    Parameters
    ----------
    omega : array_like
        Angular frequencies [rad/s], > 0.
    L, D : float
        Length and inner diameter [m].
    rho, nu, c : float
        Density [kg/m^3], kinematic viscosity [m^2/s], wave speed [m/s].

    Returns
    -------
    Gamma, Zc : numpy.ndarray of complex
        Blocked-end transfer ``p_b/p_a = 1/cosh(Gamma)``, input impedance ``Z_c coth(Gamma)``.
    """
    from scipy.special import jve
    s = 1j * np.asarray(omega, dtype=float)
    r0 = D / 2
    x = 1j * r0 * np.sqrt(s / nu)
    # jve = jv * exp(-|Im x|): the same ratio J1/J0 without overflow at large Womersley numbers
    B = 1 - 2 * jve(1, x) / (x * jve(0, x))
    A = math.pi * r0 ** 2
    return (L / c) * s / np.sqrt(B), (rho * c / A) / np.sqrt(B)


def steady_drop(q: float, *, L: float, D: float, rho: float, eta: float, Re_lam: float = 2000.0,
                Re_turb: float = 4000.0) -> float:
    """Steady pressure drop [Pa] of a :class:`Line` at flow ``q`` [m^3/s] (numbers only).

    Hagen-Poiseuille ``128 eta L q/(pi D^4)`` times the turbulence factor of
    :meth:`Line.turbulence_factor` (Blasius above ``Re_turb``, C1 blend from ``Re_lam``); odd in ``q``.
    """
    area = math.pi * D ** 2 / 4
    re = abs(q) * D * rho / (area * eta)
    u = min(max((re - Re_lam) / (Re_turb - Re_lam), 0.0), 1.0)
    phi = 1 + u * u * (3 - 2 * u) * (0.316 / 64 * re ** 0.75 - 1)
    return 128 * eta * L * q / (math.pi * D ** 4) * phi


# --------------------------------------------------------------------------------------------


class Line(Component):
    """Hydraulic line with wave propagation, frequency-dependent laminar and turbulent friction.

    Modal approximation of the exact dissipative line model (see the module docstring for the
    equations, the reasons and what is reconstructed [R]): ``n_modes`` damped oscillators at the
    open-closed resonances ``omega_k ~ (2k+1) pi c/(2L)``, each with the steady (Hagen-Poiseuille,
    Blasius above ``Re_turb``) friction and one unsteady-friction state matched to the exact
    dissipative model at its frequency. ``3*n_modes`` states, among them ``a.q`` and ``b.p``.

    Ports
    -----
    a : HydraulicPort
        Pressure-side end (supply, tank, volume); its flow ``a.q`` (into the line) is a state.
    b : HydraulicPort
        Flow-side end (valve, closed end, actuator); its pressure ``b.p`` is a state.

    Parameters
    ----------
    L : float
        Length [m], > 0, default 1 (also the first positional argument).
    D : float
        Inner diameter [m], > 0, default 0.01 (second positional argument).
    c_wall : float
        Wall compliance ``D/(E_wall*e)`` [1/Pa] of a thin-walled pipe (wall modulus ``E_wall``,
        thickness ``e``), >= 0, default 0 (rigid); ``1/K_eff = 1/K + c_wall``.
    Re_lam, Re_turb : float
        Reynolds numbers [-] up to which friction is laminar and from which it is Blasius, defaults
        2000 and 4000 (C1 blend between).
    p_nom : float
        Pressure [Pa] whose wave speed sets the modal frequencies at which the unsteady friction is
        tuned, > 0, default ``p0`` (the wave speed of the modes themselves follows the mean pressure).

    Other Parameters
    ----------------
    p0 : float
        Constructor option: initial pressure at a [Pa], default 1e5; ``init="steady"`` starts from
        the operating point instead.
    q0 : float
        Constructor option: initial steady flow a -> b [m^3/s], default 0 (at rest). The start
        values are the steady flow profile computed with the line's own fluid, or the default
        ``Fluid()`` when it has none (the circuit's fluid is known only while compiling).
    n_modes : int
        Constructor option: number of modes, >= 2, default 16.
    window : {"lanczos2", "lanczos", "none"}
        Constructor option: window of the modal residues, default "lanczos2" (no Gibbs ringing;
        resonance peaks lowered by ``w_k``); "none" for exact residues (frequency-domain work).

    Raises
    ------
    ParameterError
        ``n_modes`` not an integer >= 2, an unknown ``window``, or a ``p0``/``q0`` that is not a
        finite number.

    Notes
    -----
    ``V_c`` [m^3] is the fluid volume stored by compression (``sum C_k P_k/s_k^2``); with a constant
    bulk modulus ``dV_c/dt = a.q + b.q`` holds identically (mass conservation). Variables ``Q<k>``
    (modal flows at a, m^3/s) and ``P<k>`` (modal pressures, ``s_k`` times the mode's share of
    ``b.p``, unit text N/m^2) for ``k < n_modes - 1``, ``Y<k>`` (low-passed modal flows of the
    unsteady friction, m^3/s) for every k; the last mode's flow and pressure are ``a.q - sum Q_k``
    and ``s_{n-1} (b.p - sum P_k/s_k)``.
    """

    uses_fluid = True
    prefer_states = ("a.q", "b.p")
    a = HydraulicPort("pressure-side end (flow into the line is a state)")
    b = HydraulicPort("flow-side end (pressure is a state)")
    L = Parameter(1.0, "m", positive=True, description="line length")
    D = Parameter(0.01, "m", positive=True, description="inner diameter")
    c_wall = Parameter(0.0, "1/Pa", bounds=(0.0, None), description="wall compliance D/(E_wall*e)")
    Re_lam = Parameter(2000.0, "1", positive=True, description="Reynolds number up to which friction is laminar")
    Re_turb = Parameter(4000.0, "1", positive=True, description="Reynolds number from which friction is Blasius")
    p_nom = Parameter(1e5, "Pa", positive=True,
                      description="pressure of the wave speed at which the unsteady friction is tuned")
    V_c = Variable(0.0, nominal=1e-6, unit="m^3",
                   description="fluid volume stored by compression, sum C_k P_k/s_k^2 (d/dt = a.q + b.q)")

    def __init__(self, L: float | None = None, D: float | None = None, *, p0: float = 1e5, q0: float = 0.0,
                 n_modes: int = 16, window: str = "lanczos2", **kwargs: Any) -> None:
        if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 2:
            raise ParameterError(f"Line.n_modes: expected an integer >= 2 (number of modes), got {n_modes!r}")
        if window not in WINDOWS:
            raise ParameterError(f"Line.window: expected one of {', '.join(WINDOWS)}, got {window!r}")
        checked = []
        for name, value, what in (("p0", p0, "initial pressure [Pa]"), ("q0", q0, "initial flow [m^3/s]")):
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ParameterError(f"Line.{name}: {what} must be a number, got {value!r}") from None
            if not math.isfinite(value):
                raise ParameterError(f"Line.{name}: {what} must be finite, got {value!r}")
            checked.append(value)
        p0, q0 = checked
        self.n_modes, self.window = int(n_modes), window
        self.weights, self.coupling, self.rho_R = modal_weights(self.n_modes, window)
        # instance-level variables: their number follows n_modes
        extra: dict[str, Variable] = {}
        for k in range(self.n_modes - 1):
            extra[f"Q{k}"] = Variable(0.0, nominal=1e-4, unit="m^3/s", description=f"modal flow {k} at a")
            # unit spelled N/m^2, not Pa: the operating-range guard takes states in "Pa" for absolute
            # pressures at a place, which modal coordinates are not (they may dip below vacuum while
            # every pressure in the line stays above it)
            extra[f"P{k}"] = Variable(p0, nominal=1e5, unit="N/m^2",
                                      description=f"pressure of mode {k} (s_k times its share of b.p)")
        for k in range(self.n_modes):
            extra[f"Y{k}"] = Variable(0.0, nominal=1e-4, unit="m^3/s",
                                      description=f"low-passed modal flow {k} (unsteady friction)")
        self._variables = {**type(self)._variables, **extra}
        super().__init__(**kwargs)
        if L is not None:
            self.set_parameter("L", L)
        if D is not None:
            self.set_parameter("D", D)
        if "p_nom" not in kwargs:
            self.set_parameter("p_nom", max(p0, 1e3))
        self.p0, self.q0 = p0, q0
        self._steady_starts(p0, q0)

    def _steady_starts(self, p0: float, q0: float) -> None:
        """Start values of the steady flow ``q0`` from a at ``p0``: ``Q_k = Y_k = q0/s_k``,
        ``P_k = p0 - R/(2 w_k) Q_k``, ``b.p = p0 - R_HP phi q0``, with the numbers of the line's own
        fluid (or the default :class:`Fluid`: the circuit's fluid is not known before compiling)."""
        from .fluid import Fluid
        fluid = self._own_fluid if self._own_fluid is not None else Fluid()
        drop = steady_drop(q0, L=self.L, D=self.D, rho=fluid.rho, eta=fluid.viscosity(),
                           Re_lam=self.Re_lam, Re_turb=self.Re_turb)
        R = self.rho_R * drop / q0 if q0 != 0.0 else 0.0
        for k in range(self.n_modes):
            qk = q0 / self.coupling[k]
            self.set_start(f"Y{k}", qk)
            if k < self.n_modes - 1:
                self.set_start(f"Q{k}", qk)
                self.set_start(f"P{k}", p0 - R / (2 * self.weights[k]) * qk)
        self.set_start("a.q", q0)
        self.set_start("a.p", p0)
        self.set_start("b.p", p0 - drop)

    # -- derived quantities (symbolic while compiling, numeric otherwise) ---------------------
    def mean_weights(self) -> np.ndarray:
        """Weights ``beta_k = rho_R w_k/(2 s0_k^2)`` (sum 1, all > 0) of the mean line pressure
        ``p_m = sum beta_k P_k``: the stored volume is ``V_c = (A L/K)/rho_R * p_m``."""
        s0 = self.coupling * self.weights
        return self.rho_R * self.weights / (2 * s0 ** 2)

    def area(self) -> Any:
        """Flow cross-section pi D^2/4 [m^2]."""
        return math.pi * self.D ** 2 / 4

    def wave_speed(self, p: Any) -> Any:
        """Wave speed [m/s] at pressure ``p``: ``sqrt(K_eff/rho)``, ``1/K_eff = 1/K(p) + c_wall``."""
        k_eff = 1.0 / (1.0 / self.fluid.bulk_modulus(p) + self.c_wall)
        return (k_eff / self.fluid.rho) ** 0.5

    def resistance(self) -> Any:
        """Hagen-Poiseuille resistance 128 eta L/(pi D^4) [Pa s/m^3]."""
        return 128 * self.fluid.viscosity() * self.L / (math.pi * self.D ** 4)

    def turbulence_factor(self, q: Any) -> Any:
        """Steady friction over laminar friction at flow ``q`` [m^3/s]: 1 (laminar), Blasius (turbulent).

        ``phi = 1`` for ``Re <= Re_lam``; ``0.316 Re^0.75/64`` (Blasius ``f = 0.316 Re^-0.25`` over
        ``64/Re``) for ``Re >= Re_turb``; a cubic smoothstep blend in between (C1).
        """
        nu = self.fluid.viscosity() / self.fluid.rho
        re = smooth_abs(q, 1e-15) * self.D / (self.area() * nu)
        u = (re - self.Re_lam) / (self.Re_turb - self.Re_lam)
        blend = ca.if_else(u <= 0, 0.0, ca.if_else(u >= 1, 1.0, u * u * (3 - 2 * u)))
        return 1 + blend * (0.316 / 64 * re ** 0.75 - 1)

    # -- equations ---------------------------------------------------------------------------
    def constraints(self) -> list[Require]:
        return [require_viscosity(self, "D", "the line's laminar friction"),
                Require(self.Re_turb > self.Re_lam, "Re_turb",
                        "Re_turb = {Re_turb!r} must exceed Re_lam = {Re_lam!r} (laminar up to Re_lam, "
                        "Blasius from Re_turb)")]

    def equations(self) -> Iterable[Eq]:
        sym = binding(self).symbols
        n, w, s = self.n_modes, self.weights, self.coupling
        fl = self.fluid
        rho, A = fl.rho, self.area()
        nu = fl.viscosity() / rho
        r0 = self.D / 2
        p_a, q_a, p_b = self.a.p, self.a.q, self.b.p
        q_b = -self.b.q
        phi = self.turbulence_factor(0.5 * (q_a + q_b))
        R = self.rho_R * self.resistance() * phi           # steady resistance of the whole line
        Q = [sym[f"Q{k}"] for k in range(n - 1)]
        P = [sym[f"P{k}"] for k in range(n - 1)]            # P_k = s_k * (share of mode k in p_b)
        Q.append(q_a - sum(Q))                               # last mode in terms of the port states
        P.append(s[n - 1] * (p_b - sum(P[k] / s[k] for k in range(n - 1))))
        # the bulk modulus at the line's mean pressure, a convex combination of the modal pressures
        # (states only: a loop through a.p, e.g. a flow source on a, stays linear)
        c = self.wave_speed(sum(b * P[k] for k, b in enumerate(self.mean_weights())))
        # the unsteady friction is tuned at the wave speed of p_nom: parameters only, so its
        # coefficients stay out of the state Jacobian (friction varies like sqrt(omega): a 2 %
        # change of c changes it by 1 %)
        c_nom = self.wave_speed(self.p_nom)
        eqs = [Eq(self.V_c, sum(A * self.L / (2 * w[k] * rho * c * c * s[k] ** 2) * P[k] for k in range(n)))]
        for k in range(n):
            half = self.L / (2 * w[k])                       # modal share of the line
            omega = (2 * k + 1) * math.pi * c_nom / (2 * self.L)
            fre, fim = friction_impedance(omega * r0 ** 2 / nu)
            scale = rho / A * nu / r0 ** 2 * half            # dimensionless -> Pa s/m^3 of mode k
            x, y = scale * fre, scale * fim                  # resistance, reactance of Z_f at omega_k
            lam = omega * y / x
            kappa = (x * x + y * y) / x                      # kappa s/(s + lam) = x + j y at j omega_k
            Yk = sym[f"Y{k}"]
            eqs.append(Eq(rho * half / A * der(Q[k]),
                          p_a - P[k] - R / (2 * w[k]) * Q[k] - kappa * (Q[k] - Yk)))
            eqs.append(Eq(der(Yk), lam * (Q[k] - Yk)))
            eqs.append(Eq(A * half / (rho * c * c * s[k] ** 2) * der(P[k]), Q[k] - q_b / s[k]))
        return eqs
