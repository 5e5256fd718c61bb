"""Displacement pumps: fixed displacement and the translatory variable-displacement vane pump
(reference sections 5 and 6)."""
from __future__ import annotations

import math
from typing import Any, Iterable

import casadi as ca

from ..core import Component, Eq, Flange, HydraulicPort, Parameter, Require, Variable, der
from ..errors import ParameterError
from .mechanics_extra import contact_damping, contact_force, contact_stiffness
from .edges import require_integer
from .resistances import require_viscosity

__all__ = ["FixedDisplacementPump", "VariableDisplacementVanePump", "VaneCamRing", "vane_displacement"]


def vane_displacement(b: Any, R: Any, e: Any, z: Any) -> Any:
    """Displacement per revolution of a vane pump [m^3], reference section 6 [R]:
    ``V_g = 4*b*R*e*z*sin(pi/z)`` (tends to ``2*pi*(2R)*e*b`` for many vanes).

    Parameters
    ----------
    b : float
        Ring (rotor) width [m].
    R : float
        Cam ring radius [m].
    e : float
        Eccentricity [m]; negative reverses the delivery.
    z : float
        Number of vanes.
    """
    sin = ca.sin if isinstance(z, (ca.SX, ca.MX, ca.DM)) else math.sin
    return 4.0 * b * R * e * z * sin(math.pi / z)


class _DisplacementPump(Component):
    """Delivers ``q = n*V_g - C_leak*(p_out - p_in)/eta`` from ``inlet`` to ``outlet``.

    The internal leakage is laminar (gap flow), so it scales with 1/viscosity: a hot, thin oil
    leaks more. Subclasses give the displacement.
    """

    partial = True
    uses_fluid = True
    inlet = HydraulicPort("suction side (flow enters here)")
    outlet = HydraulicPort("delivery side")
    n = Parameter(50.0, "1/s", description="shaft speed [rev/s]")
    C_leak = Parameter(1e-14, "m^3", bounds=(0.0, None), description="laminar leakage coefficient, "
                       "q_leak = C_leak*dp/eta")

    def displacement(self) -> Any:
        """Displacement per revolution [m^3] (abstract: each pump defines it)."""
        raise NotImplementedError(f"{type(self).__name__} must define displacement()")

    def delivery_pressure(self) -> Any:
        """Pressure rise outlet - inlet [Pa]."""
        return self.outlet.p - self.inlet.p

    def leakage(self) -> Any:
        """Internal leakage outlet -> inlet [m^3/s]; none without a leakage coefficient (also for eta = 0)."""
        eta = self.fluid.viscosity()
        safe = ca.if_else(eta > 0, eta, 1.0)     # C_leak = 0 with an inviscid fluid: no 0/0
        return ca.if_else(self.C_leak > 0, self.C_leak * self.delivery_pressure() / safe, 0.0)

    def constraints(self) -> list[Require]:
        return [require_viscosity(self, "C_leak", "laminar pump leakage", unless=self.C_leak <= 0)]

    def pump_equations(self) -> list[Eq]:
        q = self.n * self.displacement() - self.leakage()
        return [Eq(-self.outlet.q, q), Eq(self.inlet.q + self.outlet.q, 0)]

    def equations(self) -> Iterable[Eq]:
        return self.pump_equations()


class FixedDisplacementPump(_DisplacementPump):
    """Fixed displacement pump (reference section 5 [R]): ``q = V_g*n - C_leak*(p_out - p_in)/eta``.

    Ports
    -----
    inlet, outlet : HydraulicPort
        Suction and delivery; the flow ``q`` enters at ``inlet`` and leaves at ``outlet``.

    Parameters
    ----------
    V_g : float
        Displacement [m^3/rev], >= 0, default 1e-5 (10 cm^3).
    n : float
        Speed [rev/s], default 50.
    C_leak : float
        Laminar leakage coefficient [m^3], >= 0, default 1e-14 (``q_leak = C_leak*dp/eta``; with
        eta = 0.01 Pa s, 1e-6 m^3/s per 10 bar).
    """

    V_g = Parameter(1e-5, "m^3", bounds=(0.0, None), description="displacement per revolution")

    def displacement(self) -> Any:
        return self.V_g


class VariableDisplacementVanePump(_DisplacementPump):
    """Translatory variable-displacement vane pump with its cam ring on a flange (reference section 6 [R]).

    Eccentricity ``e = e0 + stroke*s`` (``s``: flange position, ``stroke`` = +1 or -1), displacement
    ``V_g(e) = 4*b*R*e*z*sin(pi/z)``, delivered flow ``q = n*V_g(e) - C_leak*(p_out - p_in)/eta``.
    The pressures on the inner ring surface push the ring along the stroke axis with

        F_e = -2*(p_out - p_in)*b*R*cos(delta)*sin(alpha)     (in +e direction)

    the stroke component of ``p*b*R*[sin th2 - sin th1, ...]`` for a delivery arc from
    ``th1 = delta + alpha`` to ``th2 = pi - delta + alpha`` (angles from the stroke axis; the
    suction arc opposite at ``p_in``); ``alpha`` is the port-plate rotation, ``alpha > 0`` pushes
    towards smaller eccentricity (direct pressure compensation). On the flange (along +s) the
    pump exerts ``stroke*F_e``.

    ``stroke=-1`` makes ``s`` the actuator stroke of the thesis, ``x_S = e0 - e`` (the ring held by
    its spring at full eccentricity ``e0`` at ``x_S = 0``, pushed by the pressures towards
    ``x_S = e0``, zero displacement).

    The cam ring *is* the body on ``flange``: its mass, spring, damper, end stops and actuator
    pistons are the separate components connected there (thesis: cam ring and actuator move as one
    mass), so that actuator chambers (:class:`PistonVolume`), :class:`PressureForce` and sensors
    compose freely. :class:`VaneCamRing` bundles the pump with the ring mass, spring, damper and
    stops in one component.

    Ports
    -----
    inlet, outlet : HydraulicPort
        Suction and delivery.
    flange : Flange
        Cam ring; position ``s`` [m], ``e = e0 + stroke*s``.

    Parameters
    ----------
    b : float
        Ring width [m], > 0, default 0.02.
    R : float
        Cam ring radius [m], > 0, default 0.03.
    z : float
        Number of vanes (integer >= 2), default 10.
    e0 : float
        Eccentricity at ``s = 0`` [m], default 3e-3.
    delta : float
        Angle from the stroke axis to the ends of the delivery arc [rad], default 0.3.
    alpha : float
        Port-plate rotation [rad], default 0 (no stroke force).
    n, C_leak : float
        Speed [rev/s] (default 50) and leakage coefficient [m^3] (default 1e-14), as for
        :class:`FixedDisplacementPump`.

    Other Parameters
    ----------------
    stroke : {1, -1}
        Constructor option, default +1: +1 the eccentricity grows with ``s``, -1 it shrinks.
    """

    flange = Flange("cam ring")
    b = Parameter(0.02, "m", positive=True, description="ring width")
    R = Parameter(0.03, "m", positive=True, description="cam ring radius")
    z = Parameter(10.0, "1", bounds=(2.0, None), description="number of vanes")
    e0 = Parameter(3e-3, "m", description="eccentricity at flange position 0")
    delta = Parameter(0.3, "rad", description="angle from the stroke axis to the delivery arc ends")
    alpha = Parameter(0.0, "rad", description="port plate rotation")

    def __init__(self, *, stroke: int = 1, **kwargs: Any) -> None:
        if isinstance(stroke, bool) or stroke not in (1, -1):
            raise ParameterError(f"{type(self).__name__}: stroke must be +1 or -1, got {stroke!r}")
        self.stroke = int(stroke)
        super().__init__(**kwargs)

    def eccentricity(self) -> Any:
        """Eccentricity ``e0 + stroke*flange.s`` [m]."""
        return self.e0 + self.stroke * self.flange.s

    def displacement(self) -> Any:
        return vane_displacement(self.b, self.R, self.eccentricity(), self.z)

    def ring_force(self) -> Any:
        """Pressure force on the cam ring along +e [N]."""
        return -2.0 * self.delivery_pressure() * self.b * self.R * ca.cos(self.delta) * ca.sin(self.alpha)

    def constraints(self) -> list[Require]:
        return [*super().constraints(), require_integer(self.z, "z", "vanes"),
                Require(ca.fabs(self.e0) < self.R, "e0",
                        "eccentricity {e0!r} m must be smaller than the ring radius R = {R!r} m")]

    def equations(self) -> Iterable[Eq]:
        # -flange.f is the force on the ring's body (node sum); +e is stroke*(+s)
        return [*self.pump_equations(), Eq(-self.flange.f, self.stroke * self.ring_force())]


class VaneCamRing(VariableDisplacementVanePump):
    """Vane pump with its cam ring as one body: ring mass, spring with preload, damper and end stops
    (thesis chapter 5, reference section 6 [R]).

    The pump of :class:`VariableDisplacementVanePump` (``e = e0 + stroke*s``) whose ring (with the
    actuator piston, one mass ``m``) is held at full eccentricity ``e0`` by a spring (preload
    ``F0`` at ``s = 0``, stiffness ``c``) and stopped at ``e = e0`` and ``e = e_min``::

        s' = v
        m*v' = stroke*(F_e + F0 + c*(e0 - e)) - d*v + F_stop + flange.f
        F_e = -2*(p_out - p_in)*b*R*cos(delta)*sin(alpha)            (along +e)

    ``F_stop``: the penalty stops of :func:`~hydronet.components.mechanics_extra.contact_force`
    (stiffness ``m*(2*pi*f_stop)^2``) at the two ends of the travel; ``flange.f``: the force of
    what is connected at ``flange`` (actuator chambers, :class:`PressureForce`), as on a
    :class:`Mass`. Equivalent to ``VariableDisplacementVanePump`` + ``Mass`` + ``Spring`` +
    ``Damper`` + ``EndStop`` on one flange (the ``vane_pump`` circuit's assembly), in one component
    with states ``flange.s`` and ``v``.

    Ports
    -----
    inlet, outlet : HydraulicPort
        Suction and delivery.
    flange : Flange
        Cam ring; position ``s`` [m] (``e = e0 + stroke*s``), takes external forces.

    Parameters
    ----------
    b, R, z, e0, delta, alpha, n, C_leak : float
        Pump geometry, speed and leakage, as for :class:`VariableDisplacementVanePump`
        (``e0``: full eccentricity at ``s = 0`` [m], default 3e-3, > e_min).
    m : float
        Ring and actuator mass [kg], > 0, default 0.32 (Table 6.2 [F]).
    d : float
        Viscous damping [N s/m], >= 0, default 10 (Table 6.2 [F]).
    c : float
        Spring stiffness [N/m], >= 0, default 5000 (Table 6.2 [F]).
    F0 : float
        Spring preload at ``s = 0`` [N], towards larger eccentricity, default 25 (Table 6.2 [F]).
    e_min : float
        Eccentricity at the second stop [m], < e0, default 0 (zero displacement).
    f_stop, zeta_stop, eps_stop : float
        Contact frequency [Hz] (2000), damping ratio (0.7) and smoothing width [m] (1e-6) of the stops.

    Other Parameters
    ----------------
    stroke : {1, -1}
        Constructor option, default -1 (``s`` is the actuator stroke ``e0 - e`` of the thesis).
    v : float
        Variable (state): ring velocity [m/s].
    """

    prefer_states = ("flange.s", "v")
    e0 = Parameter(3e-3, "m", positive=True, description="full eccentricity, at flange position 0")
    m = Parameter(0.32, "kg", positive=True, description="ring and actuator mass")
    d = Parameter(10.0, "N*s/m", bounds=(0.0, None), description="viscous damping")
    c = Parameter(5000.0, "N/m", bounds=(0.0, None), description="spring stiffness")
    F0 = Parameter(25.0, "N", description="spring preload at s = 0, towards larger eccentricity")
    e_min = Parameter(0.0, "m", description="eccentricity at the second stop")
    f_stop = Parameter(2000.0, "Hz", positive=True, description="contact frequency on the stops")
    zeta_stop = Parameter(0.7, "1", bounds=(0.0, None), description="damping ratio in contact")
    eps_stop = Parameter(1e-6, "m", positive=True, description="contact smoothing width")
    v = Variable(0.0, nominal=0.1, unit="m/s", description="ring velocity")

    def __init__(self, *, stroke: int = -1, **kwargs: Any) -> None:
        super().__init__(stroke=stroke, **kwargs)

    def stop_force(self) -> Any:
        """Force of the stops at ``e = e0`` and ``e = e_min`` on the ring along +s [N]."""
        k = contact_stiffness(self.m, self.f_stop)
        dc = contact_damping(self.m, self.f_stop, self.zeta_stop)
        e = self.eccentricity()
        e_rate = self.stroke * self.v
        # penetration beyond full eccentricity pushes towards -e, below e_min towards +e
        full = contact_force(e - self.e0, e_rate, k, dc, self.eps_stop)
        empty = contact_force(self.e_min - e, -e_rate, k, dc, self.eps_stop)
        return self.stroke * (empty - full)

    def constraints(self) -> list[Require]:
        return [*super().constraints(),
                Require(self.e_min < self.e0, "e_min", "must be below the full eccentricity e0 = {e0!r} m, "
                                                       "got {e_min!r} m"),
                Require(ca.logic_or(self.e_min >= self.e0, self.eps_stop <= 0.1 * (self.e0 - self.e_min)),
                        "eps_stop", "smoothing width {eps_stop!r} m is more than a tenth of the travel "
                                    "e0 - e_min = {e0-e_min!r} m", show={"e0-e_min": self.e0 - self.e_min})]

    def equations(self) -> Iterable[Eq]:
        e = self.eccentricity()
        force = (self.stroke * (self.ring_force() + self.F0 + self.c * (self.e0 - e)) - self.d * self.v
                 + self.stop_force() + self.flange.f)
        return [*self.pump_equations(), Eq(der(self.flange.s), self.v), Eq(self.m * der(self.v), force)]
