"""Variable volumes: a compressible chamber whose volume follows a piston (reference section 1)."""
from __future__ import annotations

from typing import Iterable

from ..core import Component, Eq, Flange, HydraulicPort, Parameter, der
from ..errors import ParameterError

__all__ = ["PistonVolume"]


class PistonVolume(Component):
    """Chamber of volume ``V0 + direction*A*x`` closed by a piston on a flange.

    Capacitance with a moving boundary, reference section 1 [T]:

        (V0 + direction*A*x)/E(p) * dp/dt = port.q - direction*A*dx/dt

    and the force on the piston in the +x direction (``x = flange.s``), the chamber pressure on the
    wet face less the pressure ``p_amb`` on the dry face of the same area::

        F = -flange.f = direction*A*(p - p_amb)

    Pressures in hydronet are absolute: with the default ``p_amb = 0`` the force is the absolute
    pressure force (the behaviour before ``p_amb`` existed; put a second chamber or a constant force
    on the other side); ``p_amb = 1e5`` gives the gauge force of a piston with the atmosphere behind
    it. For a rod, the atmosphere acts on the rod cross-section only: see
    :class:`~hydronet.components.cylinders.Cylinder`, which has both chambers and the rod.
    Keep ``x`` inside ``V0 + direction*A*x > 0`` (an :class:`EndStop` does).

    Ports
    -----
    port : HydraulicPort
        The chamber; its pressure is a state.
    flange : Flange
        The piston; position ``x`` [m].

    Parameters
    ----------
    V0 : float
        Volume at ``x = 0`` [m^3], > 0, default 1e-5.
    A : float
        Piston area [m^2], > 0, default 1e-4.
    p_amb : float
        Pressure on the dry side of the piston [Pa], default 0 (absolute force).

    Other Parameters
    ----------------
    direction : {1, -1}
        Constructor option: +1 (default) the chamber grows with +x (pressure pushes +x); -1 it
        shrinks (the rod side of a cylinder whose other chamber has direction +1).
    p0 : float, optional
        Initial pressure [Pa].
    """

    uses_fluid = True
    prefer_states = ("port.p",)
    port = HydraulicPort("chamber", start=1e5)
    flange = Flange("piston")
    V0 = Parameter(1e-5, "m^3", positive=True, description="volume at x = 0")
    A = Parameter(1e-4, "m^2", positive=True, description="piston area")
    p_amb = Parameter(0.0, "Pa", description="pressure on the dry side of the piston")

    def __init__(self, *, direction: int = 1, p0: float | None = None, **kwargs) -> None:
        if isinstance(direction, bool) or direction not in (1, -1):
            raise ParameterError(f"PistonVolume: direction must be +1 or -1, got {direction!r}")
        self.direction = direction
        super().__init__(**kwargs)
        if p0 is not None:
            self.set_start("port.p", p0)

    def equations(self) -> Iterable[Eq]:
        p, x = self.port.p, self.flange.s
        sa = self.direction * self.A
        volume = self.V0 + sa * x
        return [Eq(volume / self.fluid.bulk_modulus(p) * der(p), self.port.q - sa * der(x)),
                # -flange.f is the force on the piston's body (node sum)
                Eq(-self.flange.f, sa * (p - self.p_amb))]
