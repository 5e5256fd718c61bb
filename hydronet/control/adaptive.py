"""Adaptive feedback linearization for one uncertain plant parameter [R] (certainty equivalence
with a Lyapunov update; the thesis adapts only the pump damping ``d_PS``, chapter 8).

The law is :class:`~hydronet.control.FeedbackLinearization` with the uncertain parameter ``theta``
replaced by its estimate ``theta_hat``, a state of the block. With the true ``theta`` the output
obeys ``y^(r) = b(x, theta) + a(x, theta) u``; the law makes ``b(x, theta_hat) + a(x, theta_hat) u = v``,
so to first order in ``theta_tilde = theta - theta_hat``

    eps' = A_c eps + e_r W theta_tilde,   W = d/dtheta (b + a u) at theta_hat,

with ``eps = (e, e', .., e^(r-1))`` and ``A_c`` the companion matrix of the placed polynomial. The
Lyapunov function ``V = eps^T P eps + theta_tilde^2 / gamma`` (``A_c^T P + P A_c = -I``) decreases,
``V' = -|eps|^2``, under the update

    theta_hat' = gamma W (P eps)_r.

The argument is exact when ``theta`` enters only ``L_f^r h`` and ``L_g L_f^{r-1} h`` (matched
uncertainty; a damping in the last mechanical equation of a position output of relative degree
2 is of this kind) and affinely; otherwise the error derivatives ``L_f^j h(x, theta_hat)`` carry
the estimate too and the update is a gradient heuristic. The estimate converges to the true value
when the trajectory excites ``W`` persistently (a sine or repeated steps; a constant reference
leaves it where ``W eps = 0``).
"""
from __future__ import annotations

from typing import Any, Sequence

import casadi as ca
import numpy as np
import scipy.linalg

from ..core import Eq, Parameter, RealOutput, Variable, der
from ..errors import ModelError, ParameterError, UnknownPathError
from ..util import suggest
from .feedback import LinearizingLaw

__all__ = ["AdaptiveFeedbackLinearization"]


class AdaptiveFeedbackLinearization(LinearizingLaw):
    """Adaptive exact linearization (SISO) with one estimated plant parameter (module docstring).

    Parameters
    ----------
    model : AffineModel
        One input, one output.
    parameter : str
        Path of the uncertain plant parameter (``model.system.parameters``), e.g. ``"d.d"``.
    gamma : float
        Adaptation gain (> 0, tunable ``gamma``) [(unit of theta)^2 / (s * error unit^2)].
    poles, gains, reference, filter_poles, at :
        As for :class:`~hydronet.control.FeedbackLinearization`.
    theta0 : float, optional
        Start of the estimate (default: the model's value of the parameter).

    Ports
    -----
    As :class:`~hydronet.control.FeedbackLinearization`, plus ``theta`` (RealOutput): the estimate.

    Notes
    -----
    ``P`` is solved once from the construction gains (``scipy.linalg.solve_continuous_lyapunov``);
    tuning the gains ``k_*`` later leaves it as it was (still positive definite, the update still a
    descent direction for nearby gains).
    """

    def __init__(self, model: Any, *, parameter: str, gamma: float, poles: Sequence[complex] | None = None,
                 gains: Sequence[float] | None = None, reference: str = "filter", filter_poles: Any = None,
                 at: Any = None, theta0: float | None = None, **kwargs: Any) -> None:
        if model.nu != 1 or model.ny != 1:
            raise ModelError(f"AdaptiveFeedbackLinearization: one input and one output are supported, the model has "
                             f"{model.nu} and {model.ny}")
        params = list(model.system.parameters)
        if parameter not in params:
            raise UnknownPathError(f"AdaptiveFeedbackLinearization: '{parameter}' is not a plant parameter"
                                   f"{suggest(parameter, params)}")
        if not (np.isfinite(gamma) and gamma > 0):
            raise ParameterError(f"AdaptiveFeedbackLinearization: gamma must be a finite number > 0, got {gamma!r}")
        self._setup(model, poles, gains, reference, filter_poles, at, "AdaptiveFeedbackLinearization")
        self.parameter = parameter
        self._theta_index = params.index(parameter)
        r = self.degrees[0]
        k = np.array([self._param_default(n) for n in self._k_names[0]])
        Ac = np.zeros((r, r))
        Ac[:-1, 1:] = np.eye(r - 1)
        Ac[-1, :] = -k
        P = scipy.linalg.solve_continuous_lyapunov(Ac.T, -np.eye(r))
        self.P = P
        value = float(model.p_default[self._theta_index]) if theta0 is None else float(theta0)
        if not np.isfinite(value):
            raise ParameterError(f"AdaptiveFeedbackLinearization: theta0 must be finite, got {theta0!r}")
        self._declare("theta_hat", Variable(value, nominal=max(abs(value), 1e-12),
                                            description=f"estimate of {parameter}"))
        self._declare("theta", RealOutput(f"estimate of {parameter}"))
        self._declare("gamma", Parameter(float(gamma), positive=True, description="adaptation gain"))
        super().__init__(**kwargs)

    def _param_default(self, name: str) -> float:
        return float(self.__dict__["_parameters"][name].value)

    def equations(self) -> list[Eq]:
        m = self.model
        iv = m.implicit
        r = self.degrees[0]
        eqs, refs = self._reference_equations()
        u_model = self._law_model(refs)
        theta = iv.p[self._theta_index]
        # W = d/dtheta (L_f^r h + L_g L_f^{r-1} h u): total derivative (tear variables follow theta)
        u_applied = ca.SX.sym("u_applied")
        y_r = m.lie_expr(r, 0) + m.lie_g_expr(r - 1, 0)[0] * u_applied
        W = ca.jacobian(y_r, theta)
        if iv.nz:
            gz = ca.jacobian(iv.residual, iv.z)
            dz = -ca.solve(gz, ca.jacobian(iv.residual, theta))
            W = W + ca.mtimes(ca.jacobian(y_r, iv.z), dz)
        eps = [m.lie_expr(j, 0) - refs[0][j] for j in range(r)]
        exprs, loops = self._at_block([u_model, W] + eps, self._state())
        u, W_b, eps_b = exprs[0], exprs[1], exprs[2:]
        th = self.sym("theta_hat")
        p_theta = self.sym(self._p_names[self._theta_index])
        u, W_b, *eps_b = list(ca.substitute([u, W_b] + eps_b, [p_theta], [th]))
        W_b = ca.substitute(W_b, u_applied, u)
        P_eps_r = sum(float(self.P[r - 1, j]) * eps_b[j] for j in range(r))
        eqs += loops
        eqs += [Eq(der(th), self.sym("gamma") * W_b * P_eps_r), Eq(self.sig("theta"), th)]
        # the block's copy of the uncertain parameter is not used by the law (theta_hat replaces it)
        return eqs + self._output_equations(u, refs)
