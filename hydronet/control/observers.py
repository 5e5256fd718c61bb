"""State observers for input-affine models as blocks (thesis chapters 7-8, thesis-models.md
section 8): the states a linearizing law needs but that are not measured are estimated from one
measured output ``y = h(x)`` and the plant input ``u``,

    x_hat' = f(x_hat) + g(x_hat) u + l(x_hat, u) (y - h(x_hat)),

with three choices of the gain ``l``:

* :class:`HighGainObserver` [R] (Gauthier/Hammouri/Othman): ``l = Q(x_hat)^-1 diag(chi, chi^2, ..,
  chi^n) k``, ``Q = d/dx (h, L_f h, .., L_f^{n-1} h)`` the observability map of the drift. In the
  coordinates ``xi = (h, L_f h, ..)`` the error obeys the Brunovsky chain ``xi_i' = xi_{i+1}`` with the
  output injection ``chi^i k_i``; the last row's nonlinearity ``L_f^n h`` is dominated by the high
  gain, so the error poles tend to ``chi`` times the roots of ``s^n + k_1 s^{n-1} + .. + k_n`` (exactly
  those roots of the *Brunovsky part*; for a linear plant the error matrix is
  ``Q A Q^-1 - diag(chi^i) k e_1^T``).
* :class:`ExtendedLuenberger` [R]: frozen-time pole placement on the linearization at the estimate,
  ``A = d(f + g u)/dx``, ``C = dh/dx`` at ``(x_hat, u)``: Ackermann's formula
  ``l = p(A) O^-1 e_n``, ``O = [C; CA; ..; CA^{n-1}]``. For a linear plant the error poles are exactly
  the roots of ``p``.
* :class:`TrackingObserver` [R] (time-varying pole placement along the trajectory, Zeitz/Birk):
  the LTV Ackermann formula ``l = sum_{i=0}^{n} p_i M^i v``, ``Q v = e_n``, where
  ``Q = d/dx (h, L_F h, .., L_F^{n-1} h)`` (``F = f + g u``, the input held) and
  ``M v = A v - (dv/dx) F``, which makes the error dynamics linearized along the estimate's
  trajectory equivalent (Lyapunov transformation) to a constant system with characteristic
  polynomial ``p``. Any measured variable for which ``Q`` is regular along the trajectory (the
  observability condition) may be used. The input's rate ``u'`` is neglected in ``d/dt``.

All three are SISO in the measurement (one output), any number of inputs. For a linear plant the
last two coincide with the Luenberger observer.

Known limitation (measured, tests/test_control_observers.py): the tracking observer's design
neglects ``u'``. Open loop (a smooth input) it keeps the designed rate along the moving
trajectory, better than the frozen-time design; inside a fast linearizing loop, where ``u`` reacts
to the estimate itself, the neglected term can destabilize the start from a large error (the
flow-driven cylinder measured by its pressure, 5 % position error, law poles -50..-70 1/s:
diverges, while ``ExtendedLuenberger`` converges). High-gain observers peak: from a wrong start the
estimate overshoots before it converges, and a law acting on it passes the peak to the plant.

Numerics (measured on the servo vane pump, ring position measured; TrackingObserver's notes):
CasADi's symbolic ``solve`` factorizes without numerical pivoting, and on a badly scaled ``Q`` (SI
units, rows 1 .. 1.7e9, condition 2e18) it returns ``Q^-1 e_n`` wrong by orders of magnitude (at the
pump's hold: ``(-1426, -2064, 2e-6, -3e-7)`` for ``(0.379, 0.547, 0, 0)``). Every observer here
therefore solves in scaled states and rows (:func:`observability_scales`, ``_scaled_solve``; the
same vector in exact arithmetic, identical to 1e-15 on the well-scaled test plants). Unscaled,
the high-gain injection ``Q^-1 (chi^i k_i)`` at the pump's hold came out ``(-2.8e13, -4.4e13,
3.0e5, 2.1e6)`` for the exact ``(1.6e14, 2.2e14, 2.4e3, 2.2e6)`` at ``chi`` = 600 (wrong sign on
both pressures): with the scaled solve the default chi converges there from 20 % off, where the
unscaled gain stalled.

Ports (every observer)
----------------------
y : RealInput
    The measurement (``model.outputs[0]``; ``closed_loop`` taps that plant variable).
u (``u_<j>``) : RealInput
    The plant input(s) ``model.inputs``.
x_hat_<state> : RealOutput
    The estimate of each model state (``x_hat_`` + the state path with ``.`` made ``_``).
"""
from __future__ import annotations

from typing import Any, Sequence

import casadi as ca
import numpy as np

from ..core import Eq, Parameter, RealInput, der
from ..errors import ModelError, ParameterError
from .blocks import EstimatePorts, ModelBlock
from .design import gains_from_poles, substitute

__all__ = ["HighGainObserver", "ExtendedLuenberger", "TrackingObserver", "ObserverBlock", "tracking_gain",
           "observability_scales"]


class ObserverBlock(EstimatePorts, ModelBlock):
    """Shared machinery of the observers (see the module docstring).

    Parameters
    ----------
    model : AffineModel
        One output (the measurement); its states are estimated.
    x0 : sequence of float, optional
        Start of the estimate (default ``model.x0``); also ``start={"observer.xh_<state>": ..}``.
    at : optional
        Point where observability is checked (``AffineModel.point``; default the start point): the
        observability map ``d/dx (h, L_f h, .., L_f^{n-1} h)`` must be regular there.
    """

    partial = True

    def _setup(self, model: Any, coeffs: np.ndarray, x0: Sequence[float] | None, what: str, at: Any = None) -> None:
        from .affine import AffineModel
        if not isinstance(model, AffineModel):
            raise ModelError(f"{what}: the first argument must be an AffineModel (hydronet.control.affine(...)), "
                             f"got {type(model).__name__}")
        if model.ny != 1:
            raise ModelError(f"{what}: one measured output is supported, the model has {model.ny} "
                             f"({model.outputs}); build the observer's model with the measured variable only")
        n = model.nx
        self.measured = list(model.outputs)
        self._begin_declarations()
        self._declare_model(model)
        self._declare_estimates(model, x0, what)
        self._y = self._declare("y", RealInput(f"measurement of {model.outputs[0]}"))
        self._c = [self._declare(f"c_{j}", Parameter(float(coeffs[j]), f"1/s^{n - j}", description=
                                 f"coefficient of s^{j} of the observer's characteristic polynomial"))
                   for j in range(n)]
        self._check_observable(what, at)
        self._scales = observability_scales(model, at)

    def _setup_poles(self, model: Any, poles: Sequence[complex], x0: Sequence[float] | None, what: str,
                     at: Any = None) -> None:
        """:meth:`_setup` for an observer designed by its ``n`` error poles [1/s] (one per model state):
        checks their number, then declares the coefficients of their polynomial."""
        if len(list(poles)) != model.nx:
            raise ParameterError(f"{what}: {model.nx} poles are needed (one per state), got "
                                 f"{len(list(poles))}")
        self._setup(model, gains_from_poles(poles, f"{what} poles"), x0, what, at)

    def _check_observable(self, what: str, at: Any) -> None:
        m = self.model
        n = m.nx
        iv = m.implicit
        rows = ca.vertcat(*[iv.jacobian(m.lie_expr(k, 0)) for k in range(n)])
        fun = iv.function("obsv", [rows])
        x, p = m.point(at)
        Q = np.asarray(fun(x, p), dtype=float).reshape(n, n)
        sv = np.linalg.svd(Q / np.maximum(np.abs(Q).max(axis=1, keepdims=True), 1e-300), compute_uv=False)
        if sv[-1] <= 1e-10 * sv[0]:
            raise ModelError(f"{what}: the states {m.states} are not observable from {m.outputs[0]} at "
                             f"{'the start point' if at is None else 'the point at='} (the observability map "
                             f"d/dx (h, L_f h, ..) is singular there); measure another variable, observe a "
                             f"smaller model, or check at another point (at=)")

    # -- ports by meaning ----------------------------------------------------------------------
    def measurement_port(self, k: int = 0):
        """The RealInput of measurement ``k`` (only 0)."""
        if k != 0:
            raise IndexError(f"{type(self).__name__}: one measurement only")
        return self.port(self._y)

    def input_port(self, j: int = 0):
        """The RealInput of plant input ``j``."""
        return self.port(self._u[j])

    # -- the gain ----------------------------------------------------------------------------
    def _char_coeffs(self) -> list[ca.SX]:
        return [self.sym(n) for n in self._c]

    def _gain(self, F: ca.SX, u: ca.SX) -> ca.SX:
        """The gain ``l`` (n x 1) in the model's symbols ``(x, z, p)`` and ``u`` (see subclasses)."""
        raise NotImplementedError(f"{type(self).__name__} must define _gain()")

    def equations(self) -> list[Eq]:
        m = self.model
        f, g, h = m.expressions
        u_sym = ca.SX.sym("u_obs", m.nu)
        F = f + ca.mtimes(g, u_sym)
        l = self._gain(F, u_sym)
        xh = self.syms(self._xh)
        u = self.sigs(self._u)
        (F_b, l_b, h_b), loops = self._model_exprs([F, l, h[0]], xh)
        F_b, l_b, h_b = substitute([F_b, l_b, h_b], [u_sym], [u])
        rhs = F_b + l_b * (self.sig(self._y) - h_b)
        eqs = [Eq(der(xh[k]), rhs[k]) for k in range(m.nx)]
        eqs += [Eq(res, 0) for res in loops]
        eqs += [Eq(self.sig(self._out[s]), xh[k]) for k, s in enumerate(m.states)]
        return eqs


def _scaled_solve(M: ca.SX, rhs: Any, scales: tuple[np.ndarray, np.ndarray] | None) -> ca.SX:
    """``v`` with ``M v = rhs`` (``M`` n x n symbolic), solved as ``d * solve(diag(r) M diag(d),
    diag(r) rhs)`` with the scales ``(d, r)`` of :func:`observability_scales` (the same vector in
    exact arithmetic): CasADi's symbolic ``solve`` does not pivot, and an observability matrix in SI
    units can span 18 decades (servo vane pump), where the unscaled solve is wrong by orders of
    magnitude. ``scales=None``: unscaled."""
    n = M.shape[0]
    if n == 1:
        return rhs / M
    if scales is None:
        return ca.solve(M, rhs)
    d, r = (ca.DM(np.asarray(a, dtype=float).ravel()) for a in scales)
    Ms = ca.mtimes(ca.mtimes(ca.diag(r), M), ca.diag(d))
    return d * ca.solve(Ms, r * rhs)


def _last_unit(n: int) -> ca.DM:
    e_n = ca.DM.zeros(n, 1)
    e_n[n - 1] = 1.0
    return e_n


def _observability(model: Any, field: ca.SX, n: int) -> ca.SX:
    """``d/dx (h, L_F h, .., L_F^{n-1} h)`` (n x n) for the vector field ``field`` (in ``(x, z, p)``)."""
    iv = model.implicit
    phi = model.expressions[2][0]
    rows = []
    for _ in range(n):
        grad = iv.jacobian(phi)
        rows.append(grad)
        phi = ca.mtimes(grad, field)
    return ca.vertcat(*rows)


def _along(model: Any, expr: ca.SX, direction: ca.SX) -> ca.SX:
    """Total directional derivative ``(d expr/dx) direction`` of an expression of ``(x, z, p)``
    (tear variables eliminated: ``dz = dz/dx direction``), by one forward-mode sweep (``jtimes``).

    The tracking observer's gain nests such derivatives ``2n`` deep; a directional derivative costs
    a small multiple of its argument's graph, where a full Jacobian followed by a product costs about
    ``n`` times that per level -- the difference between ~9e4 and ~1.1e6 SX nodes on the servo pump
    (TrackingObserver's notes)."""
    iv = model.implicit
    if iv.nz:
        return ca.jtimes(expr, ca.vertcat(iv.x, iv.z), ca.vertcat(direction, ca.mtimes(iv.dz_dx, direction)))
    return ca.jtimes(expr, iv.x, direction)


def observability_scales(model: Any, at: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Column and row scales ``(d, r)`` of the observability map ``Q = d/dx (h, L_f h, ..)`` [R]:
    ``d`` the states' nominal values (1 where a nominal is not positive), ``r_k`` the inverse of
    the largest entry of row ``k`` of ``Q diag(d)`` at ``at`` (default the start point; 1 for a
    zero row), so that ``diag(r) Q diag(d)`` has entries of order one there.

    Why: CasADi's symbolic ``solve`` factorizes without numerical pivoting, and the rows of ``Q``
    span the powers of the plant's rates (servo vane pump: 1 .. 1.7e9 in SI units, a condition of
    2e18 unscaled) -- there the unscaled symbolic solve returned ``Q^-1 e_n`` wrong by three orders of
    magnitude (module docstring; TrackingObserver's notes)."""
    iv = model.implicit
    n = model.nx
    d = np.asarray(model.x_nominal, dtype=float).copy()
    d[~(np.isfinite(d) & (d > 0))] = 1.0
    fun = iv.function("obsv_scales", [iv.jacobian(ca.vertcat(*[model.lie_expr(k, 0) for k in range(n)]))])
    x, p = model.point(at)
    Qd = np.asarray(fun(x, p), dtype=float).reshape(n, n) * d[None, :]
    big = np.abs(Qd).max(axis=1)
    r = np.where(np.isfinite(big) & (big > 0), 1.0 / np.where(big > 0, big, 1.0), 1.0)
    return d, r


def tracking_gain(model: Any, field: ca.SX, coeffs: Sequence[Any],
                  scales: tuple[np.ndarray, np.ndarray] | None = None) -> ca.SX:
    """The tracking observer's gain ``l = sum_{j=0}^{n} c_j M^j v`` (n x 1, ``c_n = 1``) in the
    model's symbols ``(x, z, p)`` (and whatever ``field`` and ``coeffs`` contain) [R].

    Parameters
    ----------
    model : AffineModel
        One output ``h``; ``n`` states.
    field : casadi.SX
        The vector field ``F = f + g u`` (n x 1) with the input held (its rate neglected).
    coeffs : sequence
        ``c_0 .. c_{n-1}``, the coefficients of ``s^0 .. s^{n-1}`` of the monic characteristic
        polynomial of the error (numbers or SX symbols) [1/s^(n-j)].
    scales : (array, array), optional
        Column and row scales ``(d, r)`` of ``Q`` (:func:`observability_scales`): ``v`` is solved as
        ``d * solve(diag(r) Q diag(d), r_n e_n)``, the same vector in exact arithmetic. Default: no
        scaling.

    Notes
    -----
    ``Q = d/dx (h, L_F h, .., L_F^{n-1} h)``, ``Q v = e_n``, ``M w = A w - (dw/dx) F`` with
    ``A = dF/dx``. Every product ``A w``, ``(dw/dx) F`` and ``L_F phi`` is formed as one
    directional (forward-mode) derivative (:func:`_along`) rather than a full Jacobian times a
    vector, and the graph is merged (``casadi.cse``) after each level, so that the ``2n`` nested
    derivatives grow about 2.2 times per level instead of ~5 times (servo vane pump, n = 4: 2.9e4 SX
    nodes instead of 1.1e6; TrackingObserver's notes). The values are those of the Jacobian form
    (within rounding: below 1e-14 relative on the plants of tests/test_control_observers.py).
    """
    iv = model.implicit
    n = model.nx
    lie = [model.expressions[2][0]]
    for _ in range(n - 1):
        lie.append(ca.cse(_along(model, lie[-1], field)))
    Q = ca.cse(iv.jacobian(ca.vertcat(*lie)))
    v = ca.cse(_scaled_solve(Q, _last_unit(n), scales))
    c = list(coeffs) + [1.0]
    total = c[0] * v
    w = v
    for j in range(1, n + 1):
        w = ca.cse(_along(model, field, w) - _along(model, w, field))     # M w = A w - (dw/dx) F
        total = total + c[j] * w
    return ca.cse(total)


class HighGainObserver(ObserverBlock):
    """High-gain observer on the Brunovsky part (module docstring).

    Parameters
    ----------
    model : AffineModel
        One output.
    chi : float
        High-gain factor [1/s] (> 0; a tunable parameter ``chi``): the error poles tend to
        ``chi * poles`` as ``chi`` grows.
    poles : sequence of complex, optional
        Base poles of ``s^n + k_1 s^{n-1} + .. + k_n`` (n = model states), default all ``-1``.
    x0 : optional
        Start of the estimate (default ``model.x0``).
    at : optional
        Point of the observability check (default the model's start point).

    Notes
    -----
    The injection is ``Q(x_hat)^-1 (chi k_1, chi^2 k_2, .., chi^n k_n)`` with the observability map of
    the drift ``f`` only (the input is assumed not to affect observability: uniform observability).
    """

    def __init__(self, model: Any, *, chi: float, poles: Sequence[complex] | None = None,
                 x0: Sequence[float] | None = None, at: Any = None, **kwargs: Any) -> None:
        n = model.nx
        base = [-1.0] * n if poles is None else list(poles)
        if len(base) != n:
            raise ParameterError(f"HighGainObserver: {n} base poles are needed (one per state), got {len(base)}")
        coeffs = gains_from_poles(base, "HighGainObserver poles")
        if not (np.isfinite(chi) and chi > 0):
            raise ParameterError(f"HighGainObserver: chi must be a finite number > 0 [1/s], got {chi!r}")
        self._setup(model, coeffs, x0, "HighGainObserver", at)
        self._declare("chi", Parameter(float(chi), "1/s", positive=True, description="high-gain factor"))
        super().__init__(**kwargs)

    def _gain(self, F: ca.SX, u: ca.SX) -> ca.SX:
        m = self.model
        n = m.nx
        Q = _observability(m, m.expressions[0], n)
        c = self._char_coeffs()              # c_j: coefficient of s^j; k_i = c_{n-i}
        chi = self.sym("chi")
        inj = ca.vertcat(*[chi ** i * c[n - i] for i in range(1, n + 1)])
        return _scaled_solve(Q, inj, self._scales)


class ExtendedLuenberger(ObserverBlock):
    """Extended Luenberger observer: frozen-time Ackermann on the linearization at the estimate
    (module docstring).

    Parameters
    ----------
    model : AffineModel
        One output.
    poles : sequence of complex
        The ``n`` error poles [1/s] (conjugate pairs, left half plane); the coefficients of their
        polynomial are tunable parameters ``c_0 .. c_{n-1}``.
    x0 : optional
        Start of the estimate.
    at : optional
        Point of the observability check (default the model's start point).
    """

    def __init__(self, model: Any, *, poles: Sequence[complex], x0: Sequence[float] | None = None,
                 at: Any = None, **kwargs: Any) -> None:
        self._setup_poles(model, poles, x0, "ExtendedLuenberger", at)
        super().__init__(**kwargs)

    def _gain(self, F: ca.SX, u: ca.SX) -> ca.SX:
        m = self.model
        n = m.nx
        iv = m.implicit
        A = iv.jacobian(F)
        C = iv.jacobian(m.expressions[2][0])
        rows, r = [], C
        for _ in range(n):
            rows.append(r)
            r = ca.mtimes(r, A)
        O = ca.vertcat(*rows)
        c = self._char_coeffs()
        pA = ca.SX.eye(n) * c[0]
        power = ca.SX.eye(n)
        for j in range(1, n + 1):
            power = ca.mtimes(power, A)
            pA = pA + power * (c[j] if j < n else 1.0)
        v = _scaled_solve(O, _last_unit(n), self._scales)
        return ca.mtimes(pA, v)


class TrackingObserver(ObserverBlock):
    """Observer with time-varying pole placement along the trajectory (module docstring).

    Parameters
    ----------
    model : AffineModel
        One output: any measured variable that meets the observability condition.
    poles : sequence of complex
        The ``n`` poles of the error dynamics linearized along the trajectory [1/s].
    x0 : optional
        Start of the estimate.
    at : optional
        Point of the observability check and of the scales of the gain's linear solve
        (:func:`observability_scales`; default the model's start point).

    Notes
    -----
    The gain is :func:`tracking_gain` (directional derivatives, merged graph, scaled solve).
    Measured on the thesis' servo vane pump (``vane_pump_servo_loop("flc", "tracking",
    poles=column_poles(), filter_pole=-300, observer_poles=(-2475.68 +- 13529.8j, -5000, -5001))``,
    ring position measured, 4 states; a shared 2-core machine) against the earlier form (full
    Jacobians times vectors, nested, unscaled ``solve``):

    ========================================  ==================  ===================
    quantity                                  before              now
    ========================================  ==================  ===================
    SX nodes of the gain ``l``                1.12e6              2.9e4
    nodes of the loop's ``f_ode`` (beside)    3.74e6              9.9e4
    one ``f_ode`` evaluation                  16 ms               0.56 ms
    compiling the loop                        8.5 s (33-38 s      0.6 s
                                              reported earlier)
    simulating                                2 ms not in 60 s    10 ms in 1.8 s, 30 ms
                                                                  in 2.0 s (with setup)
    ========================================  ==================  ===================

    Beside the law (``observer_in_loop=False``) and with the law on the estimate, from 20 % off
    (pressures 1.2 times, velocity 2e-3 m/s): every state's error below 1e-2 of its range from
    1.35 ms, below 2.4e-3 after 2 ms, and a floor of ~4e-4 on the pressures from 3 ms on (the ideal
    model's missing valve leakage); tests/test_control_tracking_servo.py. At the hold the error
    matrix ``A - l C`` has the designed poles to 1e-6 (before, with the unscaled solve: the column
    pair, -352 1/s and +4.1e9 1/s, i.e. nothing placed, and the error decayed at ~-370 1/s).
    Four poles at -600 1/s (beside, from 20 % off) do not run through: the estimated pressures fall
    to ~1e5 Pa by 0.7 ms and the step size collapses (a 30 s wall budget spent there); four at
    -3000 1/s run (10 ms in 17.7 s, 1659 steps against 258) but do not converge: the estimate
    leaves the trajectory (relative errors 0.9 on the pressures, 1.0 on the ring position from
    1 ms on). A gain that must move the oil column (1.36e4 rad/s) acts through the model's
    nonlinearity far from the estimate; the poles above keep the column where it is.

    What does not work on that plant: a flow step. Along the 24 -> 36 l/min increase the ring
    position stops observing the state: ``det Q`` (``F`` with the valve open, scaled as above)
    changes sign at 24.7 ms of a 10 ms ramp from 20 ms (rise-edge opening 6.7e-5 m past the
    overlap; scaled condition 104 at the hold, 5.5e4 next to the crossing), so the gain, ``~ Q^-1``,
    passes through a pole. Beside the law the estimate survives that 10 ms ramp (errors <= 3.4e-4
    throughout, 60 ms in 3.8 s) but not a 3 ms or 1 ms ramp (diverges at 22.8 / 21.9 ms); with
    the law on the estimate the 10 ms ramp fails too (24.98 ms). This is the measurement's
    observability, not the implementation; the two-output observer (line pressure measured as
    well) is the one for steps.
    """

    def __init__(self, model: Any, *, poles: Sequence[complex], x0: Sequence[float] | None = None,
                 at: Any = None, **kwargs: Any) -> None:
        self._setup_poles(model, poles, x0, "TrackingObserver", at)
        super().__init__(**kwargs)

    def _gain(self, F: ca.SX, u: ca.SX) -> ca.SX:
        return tracking_gain(self.model, F, self._char_coeffs(), self._scales)
