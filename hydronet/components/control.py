"""Continuous-time control blocks: integrator, first-order lag, PI controllers, feedback junction.

All blocks are plain signal components (``RealInput`` / ``RealOutput``, unit "1": the signal carries
whatever unit the connected ports give it), so a controller can be built as a signal-only circuit,
compiled, simulated with a plant, or exported as an FMU.

Everything here is smooth: the output limits of :class:`LimPI` use a smooth saturation with a
documented rounding width and a smooth back-calculation anti-windup, so no events or solver
restarts are needed and the Jacobian stays continuous.
"""
from __future__ import annotations

from typing import Any, Iterable

from ..core import Component, Eq, Parameter, RealInput, RealOutput, Require, Variable, der, positive_part

__all__ = ["Integrator", "FirstOrder", "Feedback", "PI", "LimPI", "smooth_limit"]


def smooth_limit(v: Any, lo: Any, hi: Any, eps: Any) -> Any:
    """Smooth saturation of ``v`` to ``(lo, hi)``: ``lo + pp(v - lo) - pp(v - hi)``.

    ``pp(x) = (x + sqrt(x^2 + eps^2))/2`` is a smooth ``max(x, 0)``. The result is infinitely
    differentiable, strictly inside ``(lo, hi)``, symmetric about the middle of the range and differs
    from the hard clamp by at most ``eps/2`` (exactly ``eps/2`` at ``v = lo`` and ``v = hi``, then
    falling off like ``eps^2 / (4*d)`` at a distance ``d`` from a limit).

    Parameters
    ----------
    v : expression
        Unlimited value.
    lo, hi : expression
        Lower and upper limits, ``lo < hi``.
    eps : expression
        Rounding width, > 0, in the unit of ``v``.
    """
    return lo + positive_part(v - lo, eps) - positive_part(v - hi, eps)


class Integrator(Component):
    """Integrator ``y' = k*u``, ``y(0) = y0``.

    Ports
    -----
    u : RealInput
        Input.
    y : RealOutput
        Output (the state), in ``[unit of u] * [unit of k] * s``.

    Parameters
    ----------
    k : float
        Gain [1/s], default 1.
    y0 : float, optional
        Start value of ``y`` (constructor keyword, a start value, not a tunable parameter), default 0.
    """

    prefer_states = ("x",)
    u = RealInput("input")
    y = RealOutput("integral of k*u")
    k = Parameter(1.0, "1/s", description="integrator gain")
    x = Variable(0.0, description="integrator state (equals y)")

    def __init__(self, y0: float | None = None, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        if y0 is not None:
            self.set_start("x", y0)

    def equations(self) -> Iterable[Eq]:
        return [Eq(der(self.x), self.k * self.u), Eq(self.y, self.x)]


class FirstOrder(Component):
    """First-order lag ``T*y' + y = k*u``, ``y(0) = y0``.

    Step response from rest: ``y(t) = k*u0*(1 - exp(-t/T))``.

    Ports
    -----
    u : RealInput
        Input.
    y : RealOutput
        Output (the state).

    Parameters
    ----------
    k : float
        Static gain, default 1.
    T : float
        Time constant [s], > 0, default 1.
    y0 : float, optional
        Start value of ``y`` (constructor keyword), default 0.
    """

    prefer_states = ("x",)
    u = RealInput("input")
    y = RealOutput("lagged output")
    k = Parameter(1.0, description="static gain")
    T = Parameter(1.0, "s", positive=True, description="time constant")
    x = Variable(0.0, description="lag state (equals y)")

    def __init__(self, y0: float | None = None, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        if y0 is not None:
            self.set_start("x", y0)

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.T * der(self.x) + self.x, self.k * self.u), Eq(self.y, self.x)]


class Feedback(Component):
    """Feedback junction ``y = u1 - u2`` (setpoint minus measurement gives the control error).

    Ports
    -----
    u1 : RealInput
        Reference (setpoint).
    u2 : RealInput
        Feedback (measurement), same unit as ``u1``.
    y : RealOutput
        Difference ``u1 - u2``.
    """

    u1 = RealInput("reference")
    u2 = RealInput("feedback")
    y = RealOutput("u1 - u2")

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.y, self.u1 - self.u2)]


class PI(Component):
    """Proportional-integral controller ``y = K*(u + (1/Ti)*integral(u dt))`` (no output limits).

    Written with the integral part ``I`` as the state, in the unit of the output:
    ``I' = (K/Ti)*u``, ``y = K*u + I``, ``I(0) = y0``. The response to an input step ``u0`` from
    rest is ``y(t) = K*u0*(1 + t/Ti)``. Feed it the control error (see :class:`Feedback`). For output
    limits with anti-windup use :class:`LimPI`.

    Ports
    -----
    u : RealInput
        Control error (setpoint minus measurement).
    y : RealOutput
        Controller output, ``[unit of u] * [unit of K]``.

    Parameters
    ----------
    K : float
        Proportional gain [unit of y / unit of u], default 1.
    Ti : float
        Integral (reset) time [s], > 0, default 1.
    y0 : float, optional
        Start value of the integral part ``I`` (constructor keyword), default 0: the output at
        ``t = 0`` is ``K*u(0) + y0``.
    """

    prefer_states = ("I",)
    u = RealInput("control error")
    y = RealOutput("controller output")
    K = Parameter(1.0, description="proportional gain")
    Ti = Parameter(1.0, "s", positive=True, description="integral time")
    I = Variable(0.0, description="integral part of the output")  # noqa: E741

    def __init__(self, y0: float | None = None, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        if y0 is not None:
            self.set_start("I", y0)

    def unlimited(self) -> Any:
        """The output before any limiter: ``K*u + I``."""
        return self.K * self.u + self.I

    def equations(self) -> Iterable[Eq]:
        return [Eq(der(self.I), self.K / self.Ti * self.u), Eq(self.y, self.unlimited())]


class LimPI(PI):
    """PI controller with smooth output limits and back-calculation anti-windup.

    With ``v = K*u + I`` the unlimited output:

    * ``y = smooth_limit(v, y_min, y_max, eps)`` where ``eps = eps_rel*(y_max - y_min)``: the output
      is strictly inside ``(y_min, y_max)`` and differs from the hard clamp ``min(max(v, y_min), y_max)``
      by at most ``eps/2`` (at the limits; much less away from them, see :func:`smooth_limit`). There
      is no hard clamping anywhere.
    * ``I' = (K/Ti)*u + (y - v)/Tt`` with ``Tt = Ni*Ti``: while the limiter is active the integral
      part is pulled back towards ``y - K*u`` with time constant ``Tt`` instead of winding up, so the
      controller leaves saturation as soon as the error changes sign. Inside the limits ``y = v`` (to
      within the rounding) and this is the plain :class:`PI`.

    Ports
    -----
    u : RealInput
        Control error.
    y : RealOutput
        Limited controller output.

    Parameters
    ----------
    K : float
        Proportional gain, default 1.
    Ti : float
        Integral time [s], > 0, default 1.
    y_min, y_max : float
        Output limits, ``y_min < y_max``, defaults 0 and 1.
    Ni : float
        Anti-windup tracking time as a fraction of ``Ti`` (``Tt = Ni*Ti``), > 0, default 0.9.
    eps_rel : float
        Rounding width of the limiter as a fraction of ``y_max - y_min``, in (0, 0.1], default 1e-3.
    y0 : float, optional
        Start value of the integral part (constructor keyword), default 0.
    """

    y_min = Parameter(0.0, description="lower output limit")
    y_max = Parameter(1.0, description="upper output limit")
    Ni = Parameter(0.9, positive=True, description="anti-windup tracking time / Ti")
    eps_rel = Parameter(1e-3, bounds=(0.0, 0.1), positive=True,
                        description="limiter rounding width / (y_max - y_min)")

    def constraints(self) -> list[Require]:
        return [Require(self.y_max > self.y_min, "y_max", "must be > y_min = {y_min!r}, got {y_max!r}")]

    def equations(self) -> Iterable[Eq]:
        v = self.unlimited()
        eps = self.eps_rel * (self.y_max - self.y_min)
        y = smooth_limit(v, self.y_min, self.y_max, eps)
        return [Eq(der(self.I), self.K / self.Ti * self.u + (y - v) / (self.Ni * self.Ti)),
                Eq(self.y, y)]
