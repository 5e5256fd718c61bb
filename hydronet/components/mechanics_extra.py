"""Contact and sensing for 1-D translational mechanics: end stops, a mass with built-in stops,
position/velocity/force sensors and a pressure force on a flange.

The contact law is shared by every component with stops (``EndStop``, ``StoppedMass``,
``SpoolBody``, ``PressureControlValve``, ``Clutch``, ``Cylinder``): a penalty spring with damping
only while penetrating, C1 in the position and exactly zero away from the stop (no spurious force
outside contact), with its stiffness set from a contact frequency and the stopped mass rather than
from a time step (or given directly).

Which mass sets the stiffness: a component's equations see only its own parameters, so an
:class:`EndStop` on a separate :class:`~hydronet.components.Mass` holds its own copy ``m`` of the
body's mass; sweeping ``mass.m`` alone leaves the stop stiffness (and so the contact frequency) of
the old mass. :class:`StoppedMass` -- the mass with its stops in one component -- sets the stiffness
from the very parameter that sets the inertia, so it follows every sweep; ``EndStop(law="stiffness")``
takes the contact stiffness and damping directly (a stop property that needs no mass at all).
"""
from __future__ import annotations

import math
from typing import Any, Iterable

import casadi as ca

from ..core import Component, Eq, Flange, HydraulicPort, Parameter, RealOutput, Require, der
from ..errors import ParameterError
from .base import FlangeTwoPort
from .mechanics import Mass

__all__ = ["smooth_ramp", "smooth_unit_step", "clip_negative", "contact_force", "contact_stiffness", "contact_damping",
           "StopParameters",
           "EndStop", "StoppedMass", "PositionSensor", "VelocitySensor", "ForceSensor", "PressureForce"]


def smooth_unit_step(x: Any, eps: Any) -> Any:
    """C1 step: 0 for ``x <= -eps``, 1 for ``x >= eps``, cubic ``t^2*(3 - 2t)`` in between.

    ``t = (x + eps)/(2*eps)``. Exactly 0 or 1 outside the band, unlike a sigmoid.
    """
    t = ca.fmin(ca.fmax((x + eps) / (2 * eps), 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


def smooth_ramp(x: Any, eps: Any) -> Any:
    """C2 ``max(x, 0)``: the integral of :func:`smooth_unit_step`; exact for ``|x| >= eps``.

    In the band it is ``2*eps*(t^3 - t^4/2)``, which meets 0 at ``x = -eps`` and ``x`` at ``x = eps``
    with matching first and second derivatives.
    """
    t = ca.fmin(ca.fmax((x + eps) / (2 * eps), 0.0), 1.0)
    band = 2.0 * eps * t ** 3 * (1.0 - 0.5 * t)
    return ca.if_else(x >= eps, x, band)


def clip_negative(x: Any, w: Any) -> Any:
    """C1 ``max(x, 0)`` that is exact outside ``(0, w)``: 0 for ``x <= 0``, ``x`` for ``x >= w``,
    ``2*x^2/w - x^3/w^2`` in between (monotonic, below ``x``)."""
    t = ca.fmin(ca.fmax(x, 0.0), w)
    return ca.if_else(x >= w, x, t * t * (2.0 - t / w) / w)


def contact_force(pen: Any, pen_rate: Any, k: Any, d: Any, eps: Any) -> Any:
    """Compressive contact force [N] of a penalty stop, never pulling.

    ``F = clip(k*ramp(pen) + d*step(pen)*pen_rate)``: a spring ``k`` on the penetration ``pen`` [m]
    and a damper ``d`` on its rate, the damper active only in contact (both exactly zero for
    ``pen <= -eps``); the clip (:func:`clip_negative`) removes the adhesive force a damper would exert
    while the bodies separate. Its width, ``1e-3*k*eps`` (the spring force of a thousandth of the
    smoothing width), leaves any contact force above it exact.

    Parameters
    ----------
    pen : expression
        Penetration depth [m], > 0 in contact.
    pen_rate : expression
        d(pen)/dt [m/s].
    k, d : expression
        Contact stiffness [N/m] and damping [N s/m].
    eps : expression
        Smoothing width [m], > 0.
    """
    raw = k * smooth_ramp(pen, eps) + d * smooth_unit_step(pen, eps) * pen_rate
    return clip_negative(raw, 1e-3 * k * eps)


def contact_stiffness(m: Any, f: Any) -> Any:
    """Stiffness [N/m] that makes mass ``m`` [kg] ring at ``f`` [Hz] on the stop: ``m*(2*pi*f)^2``."""
    return m * (2.0 * math.pi * f) ** 2


def contact_damping(m: Any, f: Any, zeta: Any) -> Any:
    """Damping [N s/m] giving damping ratio ``zeta`` in contact: ``2*zeta*m*2*pi*f``."""
    return 2.0 * zeta * m * 2.0 * math.pi * f


class StopParameters:
    """Mixin: two smooth end stops at ``x_min`` and ``x_max`` for a body of mass ``stop_mass()``.

    Parameters
    ----------
    x_min, x_max : float
        Stop positions [m], ``x_min < x_max``; defaults -1e-3 and 1e-3.
    f_stop : float
        Contact frequency [Hz] of the mass on a stop, > 0, default 2000.
    zeta_stop : float
        Damping ratio in contact [-], >= 0, default 0.7.
    eps_stop : float
        Smoothing width of the contact [m], > 0, default 1e-6.
    """

    x_min = Parameter(-1e-3, "m", description="lower end stop position")
    x_max = Parameter(1e-3, "m", description="upper end stop position")
    f_stop = Parameter(2000.0, "Hz", positive=True, description="contact frequency on the stops")
    zeta_stop = Parameter(0.7, "1", bounds=(0.0, None), description="damping ratio in contact")
    eps_stop = Parameter(1e-6, "m", positive=True, description="contact smoothing width")

    def stop_mass(self) -> Any:
        """Mass [kg] that sets the contact stiffness (abstract: the class using the stops defines it)."""
        raise NotImplementedError(f"{type(self).__name__} must define stop_mass()")

    def stop_coefficients(self) -> tuple[Any, Any]:
        """Contact stiffness [N/m] and damping [N s/m]: ``m*(2*pi*f_stop)^2`` and
        ``2*zeta_stop*m*2*pi*f_stop`` with ``m = stop_mass()``."""
        m = self.stop_mass()
        return contact_stiffness(m, self.f_stop), contact_damping(m, self.f_stop, self.zeta_stop)

    def stop_force(self, x: Any, v: Any) -> Any:
        """Net force [N] of both stops on the body at position ``x`` moving at ``v`` (+ pushes +x)."""
        k, d = self.stop_coefficients()
        lower = contact_force(self.x_min - x, -v, k, d, self.eps_stop)
        upper = contact_force(x - self.x_max, v, k, d, self.eps_stop)
        return lower - upper

    def stop_constraints(self) -> list[Require]:
        travel = self.x_max - self.x_min
        return [Require(self.x_min < self.x_max, "x_max", "must be above x_min = {x_min!r} m, got {x_max!r} m"),
                Require(self.eps_stop <= 0.1 * travel, "eps_stop", "smoothing width {eps_stop!r} m is more than a "
                        "tenth of the travel x_max - x_min = {x_max-x_min!r} m", show={"x_max-x_min": travel})]


class EndStop(StopParameters, Component):
    """Two smooth end stops acting on the connected flange (penalty contact, reference section 1).

    Force on the body: ``F = F_c(x_min - s, -v) - F_c(s - x_max, v)`` with the penalty law of
    :func:`contact_force`, stiffness ``k = m*(2*pi*f_stop)^2``, damping ``2*zeta_stop*m*2*pi*f_stop``
    (only while in contact); ``s``, ``v``: flange position and velocity. With ``law="stiffness"``
    the stiffness and damping are the parameters ``k_contact`` and ``d_contact`` instead.

    ``m`` is this component's own copy of the stopped body's mass (it cannot read the parameter of
    the :class:`~hydronet.components.Mass` it touches): when you sweep the body's mass, sweep
    ``m`` with it, use :class:`StoppedMass` (one parameter for both), or give the stiffness
    directly with ``law="stiffness"``.

    Ports
    -----
    flange : Flange
        The stopped body.

    Parameters
    ----------
    m : float
        Mass of the stopped body [kg], > 0, default 0.01 (sets the contact stiffness; ``law="frequency"``).
    x_min, x_max : float
        Stop positions [m], ``x_min < x_max``; defaults -1e-3 and 1e-3.
    f_stop : float
        Contact frequency [Hz], > 0, default 2000 (``law="frequency"``).
    zeta_stop : float
        Damping ratio in contact [-], >= 0, default 0.7 (``law="frequency"``).
    eps_stop : float
        Smoothing width of the contact [m], > 0, default 1e-6 (at most a tenth of the travel).
    k_contact : float
        Contact stiffness [N/m], > 0, default 1e6 (``law="stiffness"``).
    d_contact : float
        Contact damping [N s/m], >= 0, default 0 (``law="stiffness"``).

    Other Parameters
    ----------------
    law : {"frequency", "stiffness"}
        Constructor option: stiffness and damping from ``m``, ``f_stop``, ``zeta_stop`` (default),
        or given as ``k_contact``, ``d_contact``.
    """

    flange = Flange("stopped body")
    m = Parameter(0.01, "kg", positive=True, description="mass of the stopped body")
    k_contact = Parameter(1e6, "N/m", positive=True, description="contact stiffness (law='stiffness')")
    d_contact = Parameter(0.0, "N*s/m", bounds=(0.0, None), description="contact damping (law='stiffness')")

    def __init__(self, *, law: str = "frequency", **kwargs: Any) -> None:
        if law not in ("frequency", "stiffness"):
            raise ParameterError(f"EndStop: law must be 'frequency' or 'stiffness', got {law!r}")
        self.law = law
        super().__init__(**kwargs)

    def stop_mass(self) -> Any:
        return self.m

    def stop_coefficients(self) -> tuple[Any, Any]:
        if self.law == "stiffness":
            return self.k_contact, self.d_contact
        return super().stop_coefficients()

    def constraints(self) -> list[Require]:
        return self.stop_constraints()

    def equations(self) -> Iterable[Eq]:
        s = self.flange.s
        # the force on the body is -flange.f (sum at the node)
        return [Eq(-self.flange.f, self.stop_force(s, der(s)))]


class StoppedMass(StopParameters, Mass):
    """Sliding mass with two smooth end stops, its contact stiffness set by its own mass.

    ``m*dv/dt = a.f + b.f + F_stop(s, v)``, ``ds/dt = v``, both flanges at ``s``; ``F_stop`` the
    :class:`EndStop` law with ``k = m*(2*pi*f_stop)^2`` and ``d = 2*zeta_stop*m*2*pi*f_stop``. Because
    one parameter ``m`` sets inertia and stiffness, a sweep of ``m`` keeps the contact frequency at
    ``f_stop`` (a :class:`~hydronet.components.Mass` with a separate :class:`EndStop` keeps the
    stiffness of the stop's copy of the mass).

    Ports
    -----
    a, b : Flange
        The two sides of the body.

    Parameters
    ----------
    m : float
        Mass [kg], > 0, default 1.
    x_min, x_max : float
        Stop positions [m], ``x_min < x_max``; defaults -1e-3 and 1e-3.
    f_stop : float
        Contact frequency [Hz], > 0, default 2000.
    zeta_stop : float
        Damping ratio in contact [-], >= 0, default 0.7.
    eps_stop : float
        Smoothing width [m], > 0, default 1e-6 (at most a tenth of the travel).

    Other Parameters
    ----------------
    s0, v0 : float, optional
        Constructor options: initial position [m] and velocity [m/s].
    v : float
        Variable (state): velocity [m/s].
    """

    def stop_mass(self) -> Any:
        return self.m

    def constraints(self) -> list[Require]:
        return self.stop_constraints()

    def equations(self) -> Iterable[Eq]:
        s = self.a.s
        return [Eq(der(s), self.v),
                Eq(self.m * der(self.v), self.a.f + self.b.f + self.stop_force(s, self.v)),
                Eq(self.b.s, s)]


class PositionSensor(Component):
    """Ideal position sensor: ``s = flange.s`` [m], no force.

    Ports
    -----
    flange : Flange
    s : RealOutput
        Position [m].
    """

    flange = Flange("measured flange")
    s = RealOutput("position [m]", unit="m", nominal=1e-3)

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.flange.f, 0), Eq(self.s, self.flange.s)]


class VelocitySensor(Component):
    """Ideal velocity sensor: ``v = d(flange.s)/dt`` [m/s], no force.

    Ports
    -----
    flange : Flange
    v : RealOutput
        Velocity [m/s].
    """

    flange = Flange("measured flange")
    v = RealOutput("velocity [m/s]", unit="m/s")

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.flange.f, 0), Eq(self.v, der(self.flange.s))]


class ForceSensor(FlangeTwoPort):
    """Ideal force sensor between flanges a and b (rigid): ``f`` is the force transmitted from a to b.

    ``a.s = b.s``; ``f = b.f`` (tension positive, the sign of :class:`Spring`).

    Ports
    -----
    a, b : Flange
    f : RealOutput
        Transmitted force [N].
    """

    f = RealOutput("transmitted force [N]", unit="N")

    def force_equation(self) -> Eq:
        return Eq(self.a.s, self.b.s)

    def equations(self) -> Iterable[Eq]:
        return [*super().equations(), Eq(self.f, self.b.f)]


class PressureForce(Component):
    """A pressure pushing on a flange through an area, without displacing fluid (reference section 7 [R]).

    Force on the body along +s and no flow::

        F = direction*A*port.p,    port.q = 0

    (absolute pressure, as :class:`~hydronet.components.PistonVolume`; a constant force of the
    surrounding pressure, :class:`~hydronet.components.ConstantForce`, makes it relative). It is a
    pressure tap on a piston whose swept volume is negligible against the volume at ``port``, e.g.
    the vane pump reference's ``-A_S2*p_1`` term of eq. (7.2) with the line equation (7.3) leaving
    out the displacement ``A_S2*x_S'``; a :class:`~hydronet.components.PistonVolume` gives the
    mass-conserving alternative.

    Ports
    -----
    port : HydraulicPort
        Where the pressure is taken (no flow).
    flange : Flange
        The body pushed.

    Parameters
    ----------
    A : float
        Area [m^2], > 0, default 1e-4.

    Other Parameters
    ----------------
    direction : {1, -1}
        Constructor option: +1 (default) the pressure pushes towards +s, -1 towards -s.
    """

    port = HydraulicPort("pressure tap (no flow)")
    flange = Flange("pushed body")
    A = Parameter(1e-4, "m^2", positive=True, description="area")

    def __init__(self, *, direction: int = 1, **kwargs: Any) -> None:
        if isinstance(direction, bool) or direction not in (1, -1):
            raise ParameterError(f"PressureForce: direction must be +1 or -1, got {direction!r}")
        self.direction = int(direction)
        super().__init__(**kwargs)

    def equations(self) -> Iterable[Eq]:
        # -flange.f is the force on the connected body (node sum)
        return [Eq(self.port.q, 0), Eq(-self.flange.f, self.direction * self.A * self.port.p)]
