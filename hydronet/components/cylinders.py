"""Double-acting hydraulic cylinder (reference ``fluid-power.md``, "Actuators and accumulators")."""
from __future__ import annotations

import math
from typing import Any, Iterable

from ..core import Component, Eq, Flange, HydraulicPort, Parameter, Require, Variable, der, reg_root
from ..errors import ParameterError
from .friction import FrictionParameters
from .mechanics_extra import contact_force, smooth_unit_step

__all__ = ["Cylinder"]


class Cylinder(FrictionParameters, Component):
    """Double-acting differential cylinder: two compressible chambers, a rod flange, seal friction,
    end stops, optional end cushions and internal leakage.

    Geometry (reference ``fluid-power.md``, Actuators): piston position ``x = flange.s`` [m], 0 with
    the piston at the cap end (retracted), ``stroke`` fully extended; the housing is fixed.

    * areas ``A_cap = pi*bore^2/4`` (port ``a``), ``A_rod = pi*(bore^2 - rod^2)/4`` (port ``b``)
    * chamber volumes ``V_A = V_dead_a + A_cap*x``, ``V_B = V_dead_b + A_rod*(stroke - x)``
    * continuity (volume flow, bulk modulus ``K(p)`` of the fluid, ``v = dx/dt``)::

          V_A/K(p_A) * dp_A/dt = q_A - A_cap*v - q_int
          V_B/K(p_B) * dp_B/dt = q_B + A_rod*v + q_int,      q_int = G_int*(p_A - p_B)

      ``q_A``, ``q_B``: flows into the chambers (the port flows ``a.q``, ``b.q``). ``K(p)`` is the
      circuit fluid's ``bulk_modulus``: with the default fluid's cavitation law a chamber that is
      sucked empty stays above the vapour pressure instead of going below vacuum.
    * force balance on the piston and rod. Pressures in hydronet are absolute; the piston face of
      chamber A sees ``p_A`` on ``A_cap``, the annulus of chamber B ``p_B`` on ``A_rod``, and the rod's
      cross-section ``A_cap - A_rod = pi*rod^2/4`` sees the ambient pressure ``p_amb`` outside::

          F = p_A*A_cap - p_B*A_rod - p_amb*(A_cap - A_rod) - F_fric(v) + F_stop
            = (p_A - p_amb)*A_cap - (p_B - p_amb)*A_rod - F_fric(v) + F_stop

      i.e. the reference's ``F = p_cap*A_cap - p_rod*A_rod - F_friction`` in gauge pressures. ``F`` is
      the force the cylinder exerts on the body at ``flange`` in the +x (extending) direction,
      ``F = -flange.f``.
    * ``F_fric``: the smooth Stribeck law :func:`~hydronet.components.friction.stribeck_friction`
      (Coulomb ``F_c``, static ``F_s``, Stribeck velocity ``v_s``, viscous ``sigma``, regularization
      ``v_eps``); off by default (all forces 0). Seal friction of a few per cent of the maximum force
      is typical.
    * ``F_stop``: penalty end stops at ``x = 0`` and ``x = stroke``, the contact law of
      :func:`~hydronet.components.mechanics_extra.contact_force` (stiffness ``k_stop``, damping
      ``d_stop`` only in contact, smoothed over ``eps_stop``; exactly zero away from the ends).

    The piston and rod have no mass here: the flange drives a :class:`~hydronet.components.Mass`
    that carries piston, rod and load together (connect one; an unconnected flange has no force
    balance to move). This keeps one position/velocity state pair per rigid body, as in Modelica,
    and lets the load mass be swept without touching the cylinder.

    End cushioning (``cushion=True``): each chamber reaches its port through an orifice of area
    ``A_port`` that a cushion spear closes down to the bleed area ``A_cush`` over the last ``L_cush``
    of travel towards that chamber's end (cap cushion for ``x < L_cush``, rod cushion for
    ``x > stroke - L_cush``)::

        a.q = gamma*A_a(x)*reg_root(a.p - p_A, dp_t),  A_a(x) = A_cush + (A_port - A_cush)*S(x/L_cush)

    with ``S`` the C1 cubic step from 0 at the end to 1 at ``L_cush`` (``A_b`` alike in
    ``stroke - x``), the orifice law of :class:`~hydronet.components.Orifice` [R]. The cushion throttles
    both directions (no check-valve bypass), so starting out of a cushioned end is slow as well.
    Without cushioning the chamber pressures are the port pressures.

    Ports
    -----
    a : HydraulicPort
        Cap-side chamber (pressure pushes the rod out, +x).
    b : HydraulicPort
        Rod-side (annulus) chamber (pressure pulls the rod in, -x).
    flange : Flange
        The rod end; position ``x`` [m] from the cap end.

    Parameters
    ----------
    bore : float
        Piston (bore) diameter [m], > 0, default 0.05.
    rod : float
        Rod diameter [m], > 0 and < ``bore``, default 0.028.
    stroke : float
        Stroke [m], > 0, default 0.2.
    V_dead_a, V_dead_b : float
        Dead volumes of the cap and rod chambers at their ends of travel (ports, lines into the
        housing) [m^3], > 0, defaults 2e-5.
    p_amb : float
        Ambient pressure on the rod outside [Pa], default 1e5.
    G_int : float
        Internal leakage conductance across the piston, A -> B [m^3/(s Pa)], >= 0, default 0.
    F_c, F_s, v_s, sigma, v_eps : float
        Friction (:class:`~hydronet.components.friction.FrictionParameters`): Coulomb force [N]
        (default 0), static force [N] (>= F_c, default 0), Stribeck velocity [m/s] (0.01), viscous
        coefficient [N s/m] (0), regularization velocity [m/s] (1e-4, at most v_s).
    k_stop : float
        Contact stiffness of the end stops [N/m], > 0, default 1e9.
    d_stop : float
        Contact damping of the end stops [N s/m], >= 0, default 1e5.
    eps_stop : float
        Contact smoothing width [m], > 0, default 1e-5 (at most a tenth of the stroke).
    A_port : float
        Port orifice area [m^2], > 0, default 7.85e-5 (10 mm port); used with ``cushion=True`` only.
    A_cush : float
        Bleed area of a closed cushion [m^2], > 0 and < ``A_port``, default 1e-6; ``cushion=True`` only.
    L_cush : float
        Cushion length [m], > 0, default 0.02 (at most half the stroke); ``cushion=True`` only.

    Other Parameters
    ----------------
    cushion : bool
        Constructor option: model the end cushions and port orifices (default False).
    x0 : float, optional
        Constructor option: initial piston position [m] (start of ``flange.s``, which is the connected
        Mass' position state: give the start here or on the Mass, not on both).
    p_A0, p_B0 : float, optional
        Constructor options: initial chamber pressures [Pa] (default 1e5).
    p_A, p_B : float
        Variables (states): chamber pressures [Pa].
    F : float
        Variable: force on the rod flange [N], +x extending.
    F_fric : float
        Variable: friction force [N] (opposes v).

    Notes
    -----
    Closed forms the tests check: the static force above; unloaded speed ``q/A_cap`` extending and
    ``q/A_rod`` retracting; the hydraulic stiffness with closed ports
    ``k_h = K(p_A)*A_cap^2/V_A + K(p_B)*A_rod^2/V_B`` and the eigenfrequency ``sqrt(k_h/m)`` of the
    cylinder on a mass ``m``; volume balance of a fed chamber.
    """

    uses_fluid = True
    prefer_states = ("p_A", "p_B")
    a = HydraulicPort("cap-side chamber (pushes the rod out)", start=1e5)
    b = HydraulicPort("rod-side chamber (pulls the rod in)", start=1e5)
    flange = Flange("rod end, x from the cap end")

    bore = Parameter(0.05, "m", positive=True, description="piston (bore) diameter")
    rod = Parameter(0.028, "m", positive=True, description="rod diameter")
    stroke = Parameter(0.2, "m", positive=True, description="stroke")
    V_dead_a = Parameter(2e-5, "m^3", positive=True, description="cap chamber dead volume")
    V_dead_b = Parameter(2e-5, "m^3", positive=True, description="rod chamber dead volume")
    p_amb = Parameter(1e5, "Pa", description="ambient pressure on the rod outside")
    G_int = Parameter(0.0, "m^3/(s*Pa)", bounds=(0.0, None), description="internal leakage conductance A -> B")
    k_stop = Parameter(1e9, "N/m", positive=True, description="end stop contact stiffness")
    d_stop = Parameter(1e5, "N*s/m", bounds=(0.0, None), description="end stop contact damping")
    eps_stop = Parameter(1e-5, "m", positive=True, description="end stop smoothing width")
    A_port = Parameter(math.pi * 0.01 ** 2 / 4, "m^2", positive=True, description="port orifice area (cushion=True)")
    A_cush = Parameter(1e-6, "m^2", positive=True, description="cushion bleed area (cushion=True)")
    L_cush = Parameter(0.02, "m", positive=True, description="cushion length (cushion=True)")

    p_A = Variable(1e5, nominal=1e6, unit="Pa", description="cap chamber pressure")
    p_B = Variable(1e5, nominal=1e6, unit="Pa", description="rod chamber pressure")
    F = Variable(0.0, nominal=1e3, unit="N", description="force on the rod, +x extending")
    F_fric = Variable(0.0, nominal=1e2, unit="N", description="friction force, opposes v")

    def __init__(self, *, cushion: bool = False, x0: float | None = None, p_A0: float | None = None,
                 p_B0: float | None = None, **kwargs: Any) -> None:
        if not isinstance(cushion, bool):
            raise ParameterError(f"Cylinder: cushion must be True or False, got {cushion!r}")
        self.cushion = cushion
        super().__init__(**kwargs)
        if x0 is not None:
            self.set_start("flange.s", x0)
        for name, value in (("p_A", p_A0), ("p_B", p_B0)):
            if value is not None:
                self.set_start(name, value)

    # -- geometry (symbolic while compiling, numbers otherwise) ------------------------------
    def area_cap(self) -> Any:
        """Piston area ``A_cap = pi*bore^2/4`` [m^2]."""
        return math.pi * self.bore ** 2 / 4

    def area_rod(self) -> Any:
        """Annulus area ``A_rod = pi*(bore^2 - rod^2)/4`` [m^2]."""
        return math.pi * (self.bore ** 2 - self.rod ** 2) / 4

    def volumes(self, x: Any) -> tuple[Any, Any]:
        """Chamber volumes ``(V_A, V_B)`` [m^3] at piston position ``x`` [m]."""
        return (self.V_dead_a + self.area_cap() * x,
                self.V_dead_b + self.area_rod() * (self.stroke - x))

    def hydraulic_stiffness(self, x: Any, K_A: Any, K_B: Any | None = None) -> Any:
        """Oil-spring stiffness [N/m] with both ports closed: ``K_A*A_cap^2/V_A + K_B*A_rod^2/V_B``.

        ``K_A``, ``K_B``: bulk moduli [Pa] of the two chambers (``K_B = K_A`` when omitted).
        """
        K_B = K_A if K_B is None else K_B
        V_A, V_B = self.volumes(x)
        return K_A * self.area_cap() ** 2 / V_A + K_B * self.area_rod() ** 2 / V_B

    # -- model ------------------------------------------------------------------------------
    def constraints(self) -> list[Require]:
        req = [Require(self.rod < self.bore, "rod", "rod diameter {rod!r} m must be below the bore {bore!r} m"),
               Require(self.eps_stop <= 0.1 * self.stroke, "eps_stop",
                       "smoothing width {eps_stop!r} m is more than a tenth of the stroke {stroke!r} m"),
               *self.friction_constraints()]
        if self.cushion:
            req += [Require(self.A_cush < self.A_port, "A_cush",
                            "cushion bleed area {A_cush!r} m^2 must be below the port area A_port = {A_port!r} m^2"),
                    Require(self.L_cush <= 0.5 * self.stroke, "L_cush",
                            "cushion length {L_cush!r} m is more than half the stroke {stroke!r} m")]
        return req

    def _port_flow(self, port_p: Any, chamber_p: Any, distance: Any) -> Any:
        """Flow [m^3/s] from the port into a chamber through the cushioned port orifice."""
        fl = self.fluid
        area = self.A_cush + (self.A_port - self.A_cush) * smooth_unit_step(distance - 0.5 * self.L_cush,
                                                                             0.5 * self.L_cush)
        return fl.gamma() * area * reg_root(port_p - chamber_p, fl.transition_pressure(area))

    def equations(self) -> Iterable[Eq]:
        x = self.flange.s
        v = der(x)
        pA, pB = self.p_A, self.p_B
        A_cap, A_rod = self.area_cap(), self.area_rod()
        V_A, V_B = self.volumes(x)
        q_int = self.G_int * (pA - pB)
        fl = self.fluid
        stop = (contact_force(-x, -v, self.k_stop, self.d_stop, self.eps_stop)
                - contact_force(x - self.stroke, v, self.k_stop, self.d_stop, self.eps_stop))
        eqs = [Eq(V_A / fl.bulk_modulus(pA) * der(pA), self.a.q - A_cap * v - q_int),
               Eq(V_B / fl.bulk_modulus(pB) * der(pB), self.b.q + A_rod * v + q_int),
               Eq(self.F_fric, self.friction(v)),
               Eq(self.F, (pA - self.p_amb) * A_cap - (pB - self.p_amb) * A_rod - self.F_fric + stop),
               # -flange.f is the force on the connected body (node sum)
               Eq(-self.flange.f, self.F)]
        if self.cushion:
            eqs += [Eq(self.a.q, self._port_flow(self.a.p, pA, x)),
                    Eq(self.b.q, self._port_flow(self.b.p, pB, self.stroke - x))]
        else:
            eqs += [Eq(pA, self.a.p), Eq(pB, self.b.p)]
        return eqs
