"""1-D rotational mechanics: inertias, torsion springs and dampers, fixed housings, torque and speed
sources, sensors -- the shaft side of hydraulic motors and pumps.

Sign convention (as for translation, README "Sign conventions"): a :class:`~hydronet.core.RotationalFlange`
carries the angle ``phi`` [rad] (across) and the torque ``tau`` [N m] (through), **positive into the
component**; angles and speeds ``w = dphi/dt`` [rad/s] are positive in the common axis direction.
A two-port element's torque is ``tau = b.tau = -a.tau`` (it twists what hangs at ``b`` back toward
``a``, Modelica's sign). Connections: angles equal, torques sum to zero; an unconnected shaft
flange is free (``tau = 0``).
"""
from __future__ import annotations

from typing import Any, Iterable

from ..core import Component, Eq, Parameter, RealInput, RealOutput, Require, RotationalFlange, Variable, der, time
from .friction import stribeck_friction

__all__ = ["RotationalTwoPort", "Inertia", "RotationalSpring", "RotationalDamper", "RotationalFriction", "FixedRotation", "Torque",
           "ConstantTorque", "ConstantSpeed", "SpeedSensor", "AngleSensor", "TorqueSensor"]


class RotationalTwoPort(Component):
    """Two shaft flanges with an element between them: torque ``tau = b.tau = -a.tau``, twist
    ``phi_b - phi_a`` (the rotational :class:`~hydronet.components.FlangeTwoPort`)."""

    partial = True
    a = RotationalFlange("flange a")
    b = RotationalFlange("flange b")

    def twist(self) -> Any:
        """Relative angle phi_b - phi_a [rad]."""
        return self.b.phi - self.a.phi

    def torque_equation(self) -> Eq:
        """The torque law of the concrete element (abstract: every subclass defines it)."""
        raise NotImplementedError(f"{type(self).__name__} must define torque_equation()")

    def equations(self) -> Iterable[Eq]:
        return [self.torque_equation(), Eq(self.a.tau + self.b.tau, 0)]


class Inertia(Component):
    """Rigid rotating inertia: ``J*dw/dt = a.tau + b.tau``, ``dphi/dt = w``, both flanges at ``phi``.

    Ports
    -----
    a, b : RotationalFlange
        The two shaft ends.

    Parameters
    ----------
    J : float
        Moment of inertia [kg m^2], > 0, default 1e-3.

    Other Parameters
    ----------------
    phi0, w0 : float, optional
        Constructor options: initial angle [rad] (start of ``a.phi``) and speed [rad/s] (start of ``w``).
    w : float
        Variable (state): angular speed [rad/s].
    """

    prefer_states = ("a.phi", "w")
    a = RotationalFlange("shaft end a")
    b = RotationalFlange("shaft end b")
    J = Parameter(1e-3, "kg*m^2", positive=True, description="moment of inertia")
    w = Variable(0.0, nominal=100.0, unit="rad/s", description="angular speed")

    def __init__(self, phi0: float | None = None, w0: float | None = None, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        if phi0 is not None:
            self.set_start("a.phi", phi0)
        if w0 is not None:
            self.set_start("w", w0)

    def equations(self) -> Iterable[Eq]:
        return [Eq(der(self.a.phi), self.w),
                Eq(self.J * der(self.w), self.a.tau + self.b.tau),
                Eq(self.b.phi, self.a.phi)]


class RotationalSpring(RotationalTwoPort):
    """Linear torsion spring ``tau = c*(phi_b - phi_a - phi_rel0) + tau0``.

    Parameters
    ----------
    c : float
        Torsional stiffness [N m/rad], > 0, default 1e3.
    phi_rel0 : float
        Unstrained twist [rad], default 0.
    tau0 : float
        Preload torque [N m] at the unstrained twist, default 0.
    """

    c = Parameter(1e3, "N*m/rad", positive=True, description="torsional stiffness")
    phi_rel0 = Parameter(0.0, "rad", description="unstrained twist")
    tau0 = Parameter(0.0, "N*m", description="preload torque")

    def torque_equation(self) -> Eq:
        return Eq(self.b.tau, self.c * (self.twist() - self.phi_rel0) + self.tau0)


class RotationalDamper(RotationalTwoPort):
    """Linear torsion damper ``tau = d*(w_b - w_a)``.

    Parameters
    ----------
    d : float
        Damping coefficient [N m s/rad], >= 0, default 0.1.
    """

    d = Parameter(0.1, "N*m*s/rad", bounds=(0.0, None), description="rotational damping coefficient")

    def torque_equation(self) -> Eq:
        return Eq(self.b.tau, self.d * der(self.twist()))


class RotationalFriction(RotationalTwoPort):
    """Bearing or seal friction between shafts ``a`` and ``b``: Coulomb, viscous and Stribeck with
    stiction, the smooth law of :func:`~hydronet.components.friction.stribeck_friction` in torques.

    ``tau = [tau_c + (tau_s - tau_c)*exp(-(w_rel/w_s)^2)]*tanh(w_rel/w_eps) + sigma*w_rel``,
    ``w_rel = d(phi_b - phi_a)/dt`` (reference ``fluid-power.md``, Stribeck friction; tanh
    regularization [R]). Connect ``a`` to a :class:`FixedRotation` for friction against the housing.

    Parameters
    ----------
    tau_c : float
        Coulomb friction torque [N m], >= 0, default 0.1.
    tau_s : float
        Static (breakaway) friction torque [N m], >= ``tau_c``, default 0.15.
    w_s : float
        Stribeck speed [rad/s], > 0, default 1.
    sigma : float
        Viscous friction coefficient [N m s/rad], >= 0, default 0.
    w_eps : float
        Regularization speed [rad/s], > 0, at most ``w_s`` (better ``w_s/30``), default 0.01.
    """

    tau_c = Parameter(0.1, "N*m", bounds=(0.0, None), description="Coulomb friction torque")
    tau_s = Parameter(0.15, "N*m", bounds=(0.0, None), description="static (breakaway) friction torque")
    w_s = Parameter(1.0, "rad/s", positive=True, description="Stribeck speed")
    sigma = Parameter(0.0, "N*m*s/rad", bounds=(0.0, None), description="viscous friction coefficient")
    w_eps = Parameter(0.01, "rad/s", positive=True, description="regularization speed of the friction sign")

    def constraints(self) -> list[Require]:
        return [Require(self.tau_s >= self.tau_c, "tau_s", "static friction {tau_s!r} N m is below the Coulomb "
                        "friction tau_c = {tau_c!r} N m; set tau_s >= tau_c"),
                Require(self.w_eps <= self.w_s, "w_eps", "regularization speed {w_eps!r} rad/s exceeds the "
                        "Stribeck speed w_s = {w_s!r} rad/s; use w_eps <= w_s/10")]

    def torque_equation(self) -> Eq:
        return Eq(self.b.tau, stribeck_friction(der(self.twist()), self.tau_c, self.tau_s, self.w_s, self.sigma,
                                                self.w_eps))


class FixedRotation(Component):
    """Fixed housing (rotational ground) at angle ``phi0``.

    Parameters
    ----------
    phi0 : float
        Angle [rad], default 0.
    """

    flange = RotationalFlange("housing")
    phi0 = Parameter(0.0, "rad", description="angle")

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.flange.phi, self.phi0)]


class ConstantTorque(Component):
    """Constant torque ``tau`` driving the connected shaft in the positive direction.

    Parameters
    ----------
    tau : float
        Torque [N m], default 0.
    """

    flange = RotationalFlange("driven shaft")
    tau = Parameter(0.0, "N*m", description="torque")

    def equations(self) -> Iterable[Eq]:
        # the torque on the connected component is -flange.tau (node sum)
        return [Eq(-self.flange.tau, self.tau)]


class Torque(Component):
    """Torque from a signal ``u`` [N m] driving the connected shaft in the positive direction."""

    flange = RotationalFlange("driven shaft")
    u = RealInput("torque [N m]", unit="N*m")

    def equations(self) -> Iterable[Eq]:
        return [Eq(-self.flange.tau, self.u)]


class ConstantSpeed(Component):
    """Speed source: the shaft turns at ``w`` whatever the torque, ``phi = phi0 + w*t``.

    An ideal drive (an electric motor with a stiff speed controller) for pumps and motors without
    inertia of their own. It prescribes a motion: connected directly to an :class:`Inertia` it
    would fix the inertia's states (an index > 1 system, refused); put a :class:`RotationalSpring`
    or :class:`RotationalDamper` between them, or drive the inertia with a torque.

    Parameters
    ----------
    w : float
        Angular speed [rad/s], default 157.08 (1500 rpm).
    phi0 : float
        Angle at t = 0 [rad], default 0.
    """

    flange = RotationalFlange("driven shaft")
    w = Parameter(157.07963267948966, "rad/s", description="angular speed")
    phi0 = Parameter(0.0, "rad", description="angle at t = 0")

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.flange.phi, self.phi0 + self.w * time)]


class SpeedSensor(Component):
    """Ideal speed sensor: ``w = d(flange.phi)/dt`` [rad/s], no torque.

    Ports
    -----
    flange : RotationalFlange
    w : RealOutput
        Angular speed [rad/s].
    """

    flange = RotationalFlange("measured shaft")
    w = RealOutput("angular speed [rad/s]", unit="rad/s", nominal=100.0)

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.flange.tau, 0), Eq(self.w, der(self.flange.phi))]


class AngleSensor(Component):
    """Ideal angle sensor: ``phi = flange.phi`` [rad], no torque.

    Ports
    -----
    flange : RotationalFlange
    phi : RealOutput
        Angle [rad].
    """

    flange = RotationalFlange("measured shaft")
    phi = RealOutput("angle [rad]", unit="rad")

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.flange.tau, 0), Eq(self.phi, self.flange.phi)]


class TorqueSensor(RotationalTwoPort):
    """Ideal torque sensor between shafts a and b (rigid): ``tau`` is the torque transmitted a -> b.

    ``a.phi = b.phi``; ``tau = b.tau`` (the sign of :class:`RotationalSpring`).

    Ports
    -----
    a, b : RotationalFlange
    tau : RealOutput
        Transmitted torque [N m].
    """

    tau = RealOutput("transmitted torque [N m]", unit="N*m")

    def torque_equation(self) -> Eq:
        return Eq(self.a.phi, self.b.phi)

    def equations(self) -> Iterable[Eq]:
        return [*super().equations(), Eq(self.tau, self.b.tau)]
