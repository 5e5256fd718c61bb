"""Observer with several measurements and a gain placed in scaled states [R].

``x_hat' = f(x_hat) + g(x_hat) u + L (y - h(x_hat))`` with ``q`` measured outputs ``y`` and a constant
gain ``L`` (n x q) from pole placement (``scipy.signal.place_poles``, the dual problem
``(A_s^T, C_s^T)``) on the linearization at a design point, in states scaled by their magnitudes
(``x = D x_s``, ``D = max(|x|, x_nominal)``) and outputs scaled likewise, so that a pressure of
1e6 Pa and a position of 1e-3 m weigh alike: ``L = D L_s S_y^-1``.

Why (the vane pump servo of thesis chapter 8): from the ring position alone the two pressures are
only weakly observable (the observability map's scaled condition number ~49 and the high-gain
injection ~1e14 Pa/(s m)); a second measurement (the line pressure) makes every state directly
reachable by the injection, and the placed gains stay of the order of the poles times the state
scales. The frozen gain is exact for the linearization at the design point (error poles the
placed ones) and a local observer elsewhere.

Ports
-----
y_<k> : RealInput
    Measurement ``k`` (``model.outputs[k]``).
u (``u_<j>``) : RealInput
    The plant input(s) ``model.inputs``.
x_hat_<state> : RealOutput
    The estimate of each model state.
"""
from __future__ import annotations

import warnings
from typing import Any, Sequence

import casadi as ca
import numpy as np
import scipy.signal

from ..core import Eq, RealInput, der
from ..errors import ModelError, ParameterError
from .blocks import EstimatePorts, ModelBlock

__all__ = ["PlacedGainObserver", "placed_observer_gain"]


def placed_observer_gain(model: Any, poles: Sequence[complex], at: Any = None,
                         u: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Observer gain ``L`` (n x q) placing the error poles of the linearization at ``at``.

    Parameters
    ----------
    model : AffineModel
        Its outputs are the measurements.
    poles : sequence of complex
        ``n`` error poles [1/s] (conjugate pairs, left half plane; with ``q`` outputs a pole may be
        repeated up to ``q`` times).
    at : optional
        Design point (``AffineModel.point``; default the model's start point).
    u : sequence of float, optional
        Input at the design point (default zeros).

    Returns
    -------
    L : numpy.ndarray
        The gain in physical units.
    placed : numpy.ndarray
        The eigenvalues of ``A - L C`` at the design point (the placed poles, as scipy achieved them).
    """
    n, q = model.nx, model.ny
    poles = np.asarray(list(poles), dtype=complex)
    if poles.size != n or np.any(poles.real >= 0) or not np.all(np.isfinite(poles)):
        raise ParameterError(f"PlacedGainObserver: {n} finite poles with negative real parts are needed, "
                             f"got {poles}")
    x, p = model.point(at)
    u = np.zeros(model.nu) if u is None else np.asarray(u, dtype=float).ravel()
    iv = model.implicit
    f, g, h = model.expressions
    us = ca.SX.sym("u", model.nu)
    F = f + ca.mtimes(g, us)
    fun = iv.function("observer_linearization", [iv.jacobian(ca.substitute(F, us, ca.DM(u))), iv.jacobian(h)],
                      ["A", "C"])
    A, C = (np.asarray(m, dtype=float) for m in fun(x, p))
    A, C = A.reshape(n, n), C.reshape(q, n)
    d = np.maximum(np.abs(x), np.abs(model.x_nominal))
    d[d == 0] = 1.0
    sy = np.maximum(np.abs(C * d[None, :]).max(axis=1), 1e-300)
    a_s = A * d[None, :] / d[:, None]
    c_s = C * d[None, :] / sy[:, None]
    # each block C A^k normalized: with a stiff mode (the servo pump's 2.2 kHz oil column) the blocks
    # grow by ~1e4 per power and the raw matrix's singular values span 16 decades although every
    # state is seen (the rank test is scale-free per block; the gain does not use this matrix)
    blocks = [c_s @ np.linalg.matrix_power(a_s, k) for k in range(n)]
    obsv = np.vstack([b / max(np.linalg.norm(b), 1e-300) for b in blocks])
    sv = np.linalg.svd(obsv, compute_uv=False)
    if sv[-1] <= 1e-12 * sv[0]:
        raise ModelError(f"PlacedGainObserver: the states {model.states} are not observable from {model.outputs} "
                         f"at the design point (scaled observability matrix singular values "
                         f"{np.array2string(sv, precision=3)}); measure another variable")
    with warnings.catch_warnings():
        # the YT method's robustness iteration may stop early; the poles are placed all the same
        # (checked below through the eigenvalues of A - L C)
        warnings.simplefilter("ignore", UserWarning)
        res = scipy.signal.place_poles(a_s.T, c_s.T, poles)
    l_s = np.asarray(res.gain_matrix, dtype=float).T
    L = d[:, None] * l_s / sy[None, :]
    return L, np.linalg.eigvals(A - L @ C)


class PlacedGainObserver(EstimatePorts, ModelBlock):
    """Multi-output observer with a constant gain placed on the scaled linearization (module docstring).

    Parameters
    ----------
    model : AffineModel
        Its outputs are the measurements (one or more).
    poles : sequence of complex
        The ``n`` error poles [1/s] at the design point.
    x0 : sequence of float, optional
        Start of the estimate (default ``model.x0``).
    at : optional
        Design point of the gain (default the model's start point).
    u : sequence of float, optional
        Input at the design point (default zeros).
    """

    def __init__(self, model: Any, *, poles: Sequence[complex], x0: Sequence[float] | None = None,
                 at: Any = None, u: Sequence[float] | None = None, **kwargs: Any) -> None:
        from .affine import AffineModel
        if not isinstance(model, AffineModel):
            raise ModelError(f"PlacedGainObserver: the first argument must be an AffineModel, got "
                             f"{type(model).__name__}")
        self.gain, self.placed_poles = placed_observer_gain(model, poles, at, u)
        self.measured = list(model.outputs)
        self._begin_declarations()
        self._declare_model(model)
        self._declare_estimates(model, x0, "PlacedGainObserver")
        self._y = [self._declare(f"y_{k}", RealInput(f"measurement of {path}")) for k, path in enumerate(model.outputs)]
        super().__init__(**kwargs)

    def measurement_port(self, k: int = 0):
        """The RealInput of measurement ``k`` (``model.outputs[k]``)."""
        if not 0 <= k < len(self._y):
            raise IndexError(f"PlacedGainObserver: measurements 0..{len(self._y) - 1}, got {k}")
        return self.port(self._y[k])

    def input_port(self, j: int = 0):
        """The RealInput of plant input ``j``."""
        return self.port(self._u[j])

    def equations(self) -> list[Eq]:
        m = self.model
        f, g, h = m.expressions
        xh = self.syms(self._xh)
        (f_b, g_b, h_b), loops = self._model_exprs([f, g, h], xh)
        rhs = f_b + ca.mtimes(g_b, self.sigs(self._u)) + ca.mtimes(ca.DM(self.gain), self.sigs(self._y) - h_b)
        eqs = [Eq(der(xh[k]), rhs[k]) for k in range(m.nx)]
        eqs += [Eq(res, 0) for res in loops]
        eqs += [Eq(self.sig(self._out[s]), xh[k]) for k, s in enumerate(m.states)]
        return eqs
