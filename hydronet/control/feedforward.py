"""Feedforward linearization [R] (after Hagenmeyer and Delaleau; thesis chapter 8 compares it with
feedback linearization under measurement noise): the linearizing terms are evaluated on the
desired trajectory instead of on the measured state, and the measured state enters only through
a linear (time-varying) feedback on the deviation from that trajectory.

The desired state ``x_d(t)`` and input ``u_d(t)`` come from an internal copy of the model inside
the block, exactly linearized on itself (``x_d' = f(x_d) + g(x_d) u_d``, ``u_d = u_FL(x_d)``), so
that ``h(x_d)`` follows the (filtered) reference with the placed error poles; with a consistent
start it *is* the desired trajectory (also with internal dynamics, which the copy integrates).
The applied input is the first-order expansion of the feedback-linearizing law about ``x_d``:

    u = u_FL(x_d) + (d u_FL/dx)(x_d) (x - x_d),

so for a linear plant it equals the feedback-linearizing law exactly (the closed loop has the
placed poles, twice: once for the internal copy, once for the deviation ``x - x_d``), and for a
nonlinear plant the tracking error linearized along the trajectory has the placed poles. Noise on
the measured state passes only the linear gain ``d u_FL/dx`` evaluated on the trajectory, never a
nonlinear term.

That linear gain is the feedback-linearizing law's own: to first order in the noise both laws put
the same input into the plant, so feedforward linearization is *not* less sensitive to small
measurement noise; it removes only the noise's second-order effects (through the curvature of
``u_FL``) and the dependence of the gain on the noisy state. Where a law is noise sensitive its
poles are the cause: measured on the servo-valve vane pump (``hydronet.circuits.vane_pump_servo_loop``,
tests/test_control_noise.py), poles at (-300)^3 1/s make both laws fail under 1 kPa pressure
noise (the oil column is cancelled), poles that keep the plant's oil column make both track with
~0.3 um RMS ring error.
"""
from __future__ import annotations

from typing import Any, Sequence

import casadi as ca
import numpy as np

from ..core import Eq, RealOutput, Variable, der
from .blocks import mangle
from .feedback import LinearizingLaw

__all__ = ["FeedforwardLinearization"]


class FeedforwardLinearization(LinearizingLaw):
    """Feedforward linearization as a block (module docstring).

    Parameters and ports are those of :class:`~hydronet.control.FeedbackLinearization` (``poles``
    or ``gains``, ``reference``, ``filter_poles``, ``at``; inputs ``x_<state>``, ``ref``; outputs
    ``u``, ``y_ref``), plus:

    Ports
    -----
    x_d_<state> : RealOutput
        The desired state (the internal model copy), one per model state.

    Other Parameters
    ----------------
    xd0 : sequence of float, optional
        Start of the internal model (default ``model.x0``); its states are ``xd_<state>``.
    """

    def __init__(self, model: Any, *, poles: Sequence[complex] | None = None, gains: Sequence[float] | None = None,
                 reference: str = "filter", filter_poles: Any = None, at: Any = None,
                 xd0: Sequence[float] | None = None, **kwargs: Any) -> None:
        self._setup(model, poles, gains, reference, filter_poles, at, "FeedforwardLinearization")
        start = np.asarray(model.x0 if xd0 is None else xd0, dtype=float).ravel()
        if start.size != model.nx:
            from ..errors import ParameterError
            raise ParameterError(f"FeedforwardLinearization: xd0 needs {model.nx} values, got {start.size}")
        self._xd = [self._declare("xd_" + mangle(s), Variable(float(start[k]), nominal=float(model.x_nominal[k])
                                                              if model.x_nominal[k] > 0 else 1.0,
                                                              description=f"desired {s} (internal model)"))
                    for k, s in enumerate(model.states)]
        self._xd_out = [self._declare("x_d_" + mangle(s), RealOutput(f"desired {s}")) for s in model.states]
        super().__init__(**kwargs)

    def equations(self) -> list[Eq]:
        m = self.model
        iv = m.implicit
        f, g, _ = m.expressions
        eqs, refs = self._reference_equations()
        u_fl = self._law_model(refs)
        jac = iv.jacobian(u_fl)                          # d u_FL / dx along the tear variables
        xdot = f + ca.mtimes(g, u_fl)                    # the internal copy, linearized on itself
        xd = self.syms(self._xd)
        (u_d, K, xd_dot), loops = self._at_block([u_fl, jac, xdot], xd)
        u = u_d + ca.mtimes(K, self._state() - xd)
        eqs += loops
        eqs += [Eq(der(xd[k]), xd_dot[k]) for k in range(m.nx)]
        eqs += [Eq(self.sig(n), xd[k]) for k, n in enumerate(self._xd_out)]
        return eqs + self._output_equations(u, refs)
