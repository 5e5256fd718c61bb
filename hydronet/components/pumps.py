"""Displacement pumps: fixed displacement and the translatory variable-displacement vane pump
(reference sections 5 and 6)."""
from __future__ import annotations

import math
from typing import Any, Iterable

import casadi as ca

from ..core import Component, Eq, Flange, HydraulicPort, Parameter
from .resistances import require_viscosity

__all__ = ["FixedDisplacementPump", "VariableDisplacementVanePump", "vane_displacement"]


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
        raise NotImplementedError

    def delivery_pressure(self) -> Any:
        """Pressure rise outlet - inlet [Pa]."""
        return self.outlet.p - self.inlet.p

    def leakage(self) -> Any:
        """Internal leakage outlet -> inlet [m^3/s]; none without a leakage coefficient (also for eta = 0)."""
        eta = self.fluid.viscosity()
        safe = ca.if_else(eta > 0, eta, 1.0)     # C_leak = 0 with an inviscid fluid: no 0/0
        return ca.if_else(self.C_leak > 0, self.C_leak * self.delivery_pressure() / safe, 0.0)

    def check(self, values: dict[str, float]) -> None:
        if values["C_leak"] > 0:
            require_viscosity(self, "C_leak", "laminar pump leakage", values)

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

    Eccentricity ``e = e0 + s`` (``s``: flange position), displacement
    ``V_g(e) = 4*b*R*e*z*sin(pi/z)``, delivered flow ``q = n*V_g(e) - C_leak*(p_out - p_in)/eta``.
    The pressures on the inner ring surface push the ring along the stroke axis with

        F = -2*(p_out - p_in)*b*R*cos(delta)*sin(alpha)     (in +e direction)

    the stroke component of ``p*b*R*[sin th2 - sin th1, ...]`` for a delivery arc from
    ``th1 = delta + alpha`` to ``th2 = pi - delta + alpha`` (angles from the stroke axis; the
    suction arc opposite at ``p_in``); ``alpha`` is the port-plate rotation, ``alpha > 0`` pushes
    towards smaller eccentricity (direct pressure compensation). The ring mass, its spring and
    actuator are separate components on ``flange`` (thesis: cam ring and actuator move as one mass).

    Ports
    -----
    inlet, outlet : HydraulicPort
        Suction and delivery.
    flange : Flange
        Cam ring; position ``s`` [m] adds to the eccentricity.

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
    """

    flange = Flange("cam ring")
    b = Parameter(0.02, "m", positive=True, description="ring width")
    R = Parameter(0.03, "m", positive=True, description="cam ring radius")
    z = Parameter(10.0, "1", bounds=(2.0, None), description="number of vanes")
    e0 = Parameter(3e-3, "m", description="eccentricity at flange position 0")
    delta = Parameter(0.3, "rad", description="angle from the stroke axis to the delivery arc ends")
    alpha = Parameter(0.0, "rad", description="port plate rotation")

    def eccentricity(self) -> Any:
        return self.e0 + self.flange.s

    def displacement(self) -> Any:
        return vane_displacement(self.b, self.R, self.eccentricity(), self.z)

    def ring_force(self) -> Any:
        """Pressure force on the cam ring along +e [N]."""
        return -2.0 * self.delivery_pressure() * self.b * self.R * ca.cos(self.delta) * ca.sin(self.alpha)

    def check(self, values: dict[str, float]) -> None:
        super().check(values)
        if values["z"] != round(values["z"]):
            self.refuse("z", f"the number of vanes must be an integer, got {values['z']!r}")
        if abs(values["e0"]) >= values["R"]:
            self.refuse("e0", f"eccentricity {values['e0']!r} m must be smaller than the ring radius "
                              f"R = {values['R']!r} m")

    def equations(self) -> Iterable[Eq]:
        # -flange.f is the force on the ring's body (node sum)
        return [*self.pump_equations(), Eq(-self.flange.f, self.ring_force())]
