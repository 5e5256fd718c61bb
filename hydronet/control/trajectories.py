"""Smooth reference trajectories with their exact time derivatives, for laws that take the
reference's derivatives as inputs (``FeedbackLinearization(..., reference="derivatives")``) and
for feedforward linearization (which evaluates the linearizing terms on the desired trajectory).
"""
from __future__ import annotations

from math import comb
from typing import Any

import casadi as ca

from ..core import Eq, Parameter, RealOutput, time
from ..errors import ParameterError
from .blocks import DynamicBlock

__all__ = ["SmoothStep", "smoothstep_polynomial"]


def smoothstep_polynomial(tau: Any, n: int) -> Any:
    """The polynomial transition of degree ``2n+1`` from 0 at ``tau = 0`` to 1 at ``tau = 1`` whose
    first ``n`` derivatives vanish at both ends:
    ``S_n(tau) = tau^(n+1) sum_{k=0}^{n} C(n+k, k) C(2n+1, n-k) (-tau)^k``."""
    total = 0.0
    for k in range(n + 1):
        total = total + comb(n + k, k) * comb(2 * n + 1, n - k) * (-tau) ** k
    return tau ** (n + 1) * total


class SmoothStep(DynamicBlock):
    """A step from ``offset`` to ``offset + height`` spread over ``[t0, t0 + T]`` by the polynomial
    :func:`smoothstep_polynomial` of degree ``2*order + 1``, so ``y`` and its first ``order``
    derivatives are continuous; the derivatives are outputs, exact (symbolic in time).

    Ports
    -----
    y : RealOutput
        The trajectory.
    d1 .. d<order> : RealOutput
        Its time derivatives ``y^(j)`` [unit of y / s^j].

    Parameters
    ----------
    order : int
        Number of derivatives (the relative degree of the output it feeds), >= 1 (constructor
        argument; default 3).
    offset, height : float
        Start value and total change (tunable), defaults 0 and 1.
    t0 : float
        Start of the transition [s] (tunable), default 0.
    T : float
        Duration of the transition [s], > 0 (tunable), default 0.05. Both ends are breakpoints.
    """

    def __init__(self, order: int = 3, **kwargs: Any) -> None:
        if not isinstance(order, int) or isinstance(order, bool) or order < 1:
            raise ParameterError(f"SmoothStep: order must be an integer >= 1 (derivatives to supply), got {order!r}")
        self.order = order
        self._begin_declarations()
        self._declare("y", RealOutput("smooth step"))
        for j in range(1, order + 1):
            self._declare(f"d{j}", RealOutput(f"derivative {j} of y"))
        self._declare("offset", Parameter(0.0, description="value before the transition"))
        self._declare("height", Parameter(1.0, description="total change"))
        self._declare("t0", Parameter(0.0, "s", description="start of the transition"))
        self._declare("T", Parameter(0.05, "s", positive=True, description="duration of the transition"))
        super().__init__(**kwargs)

    def equations(self) -> list[Eq]:
        t0, T = self.sym("t0"), self.sym("T")
        tau = (time - t0) / T
        inside = self.sym("height") * smoothstep_polynomial(tau, self.order)
        eqs = [Eq(self.sig("y"), self.sym("offset") + ca.if_else(tau <= 0, 0.0,
                                                                   ca.if_else(tau >= 1, self.sym("height"), inside)))]
        d = inside
        for j in range(1, self.order + 1):
            d = ca.jacobian(d, time)
            eqs.append(Eq(self.sig(f"d{j}"), ca.if_else(tau <= 0, 0.0, ca.if_else(tau >= 1, 0.0, d))))
        return eqs

    def breakpoints(self) -> list:
        return [self.sym("t0"), self.sym("t0") + self.sym("T")]
