"""Hydraulic actuators: the single-acting clutch piston of an automatic transmission (reference section 5)."""
from __future__ import annotations

from typing import Iterable

from ..core import Component, Eq, HydraulicPort, Parameter, Require, Variable, der
from .mechanics_extra import contact_damping, contact_force, contact_stiffness

__all__ = ["Clutch"]


class Clutch(Component):
    """Single-acting clutch piston: return spring with preload, fill stroke, stiff plate pack [R].

    Reference section 5 (reconstructed model [R]):

        m_K*x_K'' + d_K*x_K' + F_K0 + c_K*x_K + F_c(x_K) = A_K*(p_K - p_amb) + F_rest(x_K)
        (V_K0 + A_K*x_K)/E(p_K) * p_K' = port.q - A_K*x_K' - G_leak*(p_K - p_amb)

    ``F_c`` is the plate-pack contact: a penalty spring ``k_c`` on ``x_K - x_fill`` with damping
    ``2*zeta_c*sqrt(k_c*m_K)`` only in contact (smoothed over ``eps``; the reference's
    ``k_c*(x_K - x_fill)`` for ``x_K > x_fill``). ``F_rest`` holds the piston at its rest stop
    ``x_K = 0`` against the preload (contact frequency ``f_rest``). The back of the piston is at
    ``p_amb``; the kiss point is reached at ``p_K - p_amb = (F_K0 + c_K*x_fill)/A_K``.

    Ports
    -----
    port : HydraulicPort
        Clutch chamber supply.

    Parameters
    ----------
    A_K : float
        Piston area [m^2], > 0, default 5e-3.
    m_K : float
        Piston mass [kg], > 0, default 0.5.
    d_K : float
        Viscous damping [N s/m], >= 0, default 100.
    F_K0 : float
        Return spring preload at ``x_K = 0`` [N], >= 0, default 200.
    c_K : float
        Return spring stiffness [N/m], >= 0, default 2e4.
    x_fill : float
        Fill stroke to the kiss point [m], > 0, default 2e-3.
    k_c : float
        Plate pack stiffness [N/m], > 0, default 5e7.
    zeta_c : float
        Damping ratio of the piston on the plate pack [-], >= 0, default 0.5.
    V_K0 : float
        Chamber volume at ``x_K = 0`` [m^3], > 0, default 5e-5.
    G_leak : float
        Laminar leakage conductance to ambient (seals) [m^3/(s Pa)], >= 0, default 0.
    p_amb : float
        Pressure behind the piston and of the leakage sink [Pa], default 1e5.
    f_rest, zeta_rest : float
        Contact frequency [Hz] (default 500) and damping ratio (default 0.7) of the rest stop.
    eps : float
        Contact smoothing width [m], > 0, default 1e-6.

    Other Parameters
    ----------------
    x_K, v_K, p_K : float
        Variables (states): piston travel [m], velocity [m/s], chamber pressure [Pa]; starts 0, 0, 1e5.
    F_c : float
        Variable: plate clamping force [N].
    """

    uses_fluid = True
    prefer_states = ("x_K", "v_K", "p_K")
    port = HydraulicPort("clutch chamber", start=1e5)
    A_K = Parameter(5e-3, "m^2", positive=True, description="piston area")
    m_K = Parameter(0.5, "kg", positive=True, description="piston mass")
    d_K = Parameter(100.0, "N*s/m", bounds=(0.0, None), description="viscous damping")
    F_K0 = Parameter(200.0, "N", bounds=(0.0, None), description="return spring preload")
    c_K = Parameter(2e4, "N/m", bounds=(0.0, None), description="return spring stiffness")
    x_fill = Parameter(2e-3, "m", positive=True, description="fill stroke to the kiss point")
    k_c = Parameter(5e7, "N/m", positive=True, description="plate pack stiffness")
    zeta_c = Parameter(0.5, "1", bounds=(0.0, None), description="damping ratio on the plate pack")
    V_K0 = Parameter(5e-5, "m^3", positive=True, description="chamber volume at rest")
    G_leak = Parameter(0.0, "m^3/(s*Pa)", bounds=(0.0, None), description="leakage conductance to ambient")
    p_amb = Parameter(1e5, "Pa", description="pressure behind the piston")
    f_rest = Parameter(500.0, "Hz", positive=True, description="contact frequency of the rest stop")
    zeta_rest = Parameter(0.7, "1", bounds=(0.0, None), description="damping ratio of the rest stop")
    eps = Parameter(1e-6, "m", positive=True, description="contact smoothing width")

    x_K = Variable(0.0, nominal=1e-3, unit="m", description="piston travel")
    v_K = Variable(0.0, nominal=0.1, unit="m/s", description="piston velocity")
    p_K = Variable(1e5, nominal=1e5, unit="Pa", description="chamber pressure")
    F_c = Variable(0.0, nominal=1e3, unit="N", description="plate clamping force")

    def constraints(self) -> list[Require]:
        return [Require(self.eps <= 0.1 * self.x_fill, "eps",
                        "smoothing width {eps!r} m is more than a tenth of the fill stroke x_fill = {x_fill!r} m")]

    def equations(self) -> Iterable[Eq]:
        x, v, p = self.x_K, self.v_K, self.p_K
        d_plate = 2.0 * self.zeta_c * (self.k_c * self.m_K) ** 0.5
        k_rest = contact_stiffness(self.m_K, self.f_rest)
        d_rest = contact_damping(self.m_K, self.f_rest, self.zeta_rest)
        f_rest = contact_force(-x, -v, k_rest, d_rest, self.eps)
        force = (self.A_K * (p - self.p_amb) - self.d_K * v - self.F_K0 - self.c_K * x - self.F_c + f_rest)
        volume = self.V_K0 + self.A_K * x
        inflow = self.port.q - self.A_K * v - self.G_leak * (p - self.p_amb)
        return [Eq(der(x), v),
                Eq(self.m_K * der(v), force),
                Eq(self.F_c, contact_force(x - self.x_fill, v, self.k_c, d_plate, self.eps)),
                Eq(volume / self.fluid.bulk_modulus(p) * der(p), inflow),
                Eq(p, self.port.p)]
