"""The working fluid: density, viscosity, discharge coefficient, bulk modulus, air release and cavitation.

Reference section 1 (bulk modulus law) and fluid-power.md "Fluid: air and cavitation".

A circuit carries one ``Fluid`` that every hydraulic component uses unless given its own
(``Orifice(A=..., fluid=Fluid(rho=900))``). Its parameters are ordinary tunable parameters with
paths ``fluid.rho``, ``fluid.eta``, ... (or ``<component>.fluid.rho`` for a component's own fluid).
"""
from __future__ import annotations

from typing import Any

import casadi as ca

from ..core import Component, Parameter, Require

__all__ = ["Fluid"]


class Fluid(Component):
    """Hydraulic fluid; the default is a mineral oil with the thesis' bulk modulus law and cavitation.

    Above the air-release pressure ``p_release`` the effective bulk modulus is the thesis' law
    ``E0 + Kp*p`` (softened by entrained air when ``air_fraction > 0``), so every circuit that stays
    above atmospheric pressure is unchanged. Below it, dissolved air comes out of solution and the
    oil vaporises near ``p_vap``: the mixture becomes very compliant and the absolute pressure of a
    volume approaches ``p_vap`` from above but never crosses it (a pump drawing from a closed volume
    empties it into gas and vapour instead of pulling it below vacuum). Equilibrium release, no
    release time constant [R] (Simscape Fluids and Hopsan also floor the pressure this way).
    ``Fluid(air_release=0)`` turns the law off: the pressure may then fall below vacuum, which the
    solvers report with a :class:`~hydronet.solvers.operating_range.CavitationWarning`.

    Parameters
    ----------
    rho : float
        Density [kg/m^3], default 850 (reference section 2.6 [I]).
    eta : float
        Dynamic viscosity [Pa s] at the reference temperature, default 0.01 (Table 2.1).
    alpha_d : float
        Discharge coefficient of sharp-edged orifices [-], default 0.6 (reference section 2.6 [I]).
    E0 : float
        Bulk modulus at zero pressure [Pa], default 1.65e9 (thesis, section 1).
    Kp : float
        Pressure slope of the bulk modulus [-], default 9.558 (thesis, section 1).
    air_fraction : float
        Volume fraction of entrained air at ``p_atm`` [-], default 0 (off). With air, the effective
        bulk modulus follows the usual isothermal mixture law (reconstructed [R], as Simscape/Hopsan do).
    p_atm : float
        Reference pressure of the air fraction [Pa], default 1e5.
    T : float
        Fluid temperature [degC], default 40.
    T_ref : float
        Temperature at which ``eta`` holds [degC], default 40.
    visc_slope : float
        Exponential viscosity-temperature coefficient [1/K], ``eta(T) = eta*exp(-visc_slope*(T - T_ref))``,
        default 0.03 (typical of mineral oil, [R]).
    Re_crit : float
        Critical Reynolds number of the laminar/turbulent orifice transition [-], default 12 [R].
    p_vap : float
        Vapour pressure [Pa] absolute, > 0, default 1e3 (mineral oil: 1e2..1e3 Pa). Absolute pressures
        stay above it; the solvers refuse a state below it.
    p_release : float
        Air-release (saturation) pressure [Pa] absolute, default 1e5 (oil in equilibrium with air at
        atmospheric pressure); must exceed ``p_vap``. Above it the law has no effect (exactly).
    air_release : float
        Volume of gas released per volume of oil near ``p_vap``, scaled to ``p_release`` [-], >= 0,
        default 0.01 [R]; 0 turns air release and cavitation off.
    """

    rho = Parameter(850.0, "kg/m^3", positive=True, description="density")
    eta = Parameter(0.01, "Pa*s", bounds=(0.0, None), description="dynamic viscosity at T_ref")
    alpha_d = Parameter(0.6, "1", bounds=(0.0, 1.0), positive=True, description="discharge coefficient")
    E0 = Parameter(1.65e9, "Pa", positive=True, description="bulk modulus at p = 0")
    Kp = Parameter(9.558, "1", bounds=(0.0, None), description="bulk modulus pressure slope")
    air_fraction = Parameter(0.0, "1", bounds=(0.0, 0.5), description="entrained air volume fraction at p_atm")
    p_atm = Parameter(1e5, "Pa", positive=True, description="reference pressure of the air fraction")
    T = Parameter(40.0, "degC", bounds=(-273.15, None), description="fluid temperature")
    T_ref = Parameter(40.0, "degC", bounds=(-273.15, None), description="reference temperature of eta")
    visc_slope = Parameter(0.03, "1/K", bounds=(0.0, None), description="viscosity-temperature coefficient")
    Re_crit = Parameter(12.0, "1", positive=True, description="critical Reynolds number of orifices")
    p_vap = Parameter(1e3, "Pa", positive=True, description="vapour pressure (absolute)")
    p_release = Parameter(1e5, "Pa", positive=True, description="air-release pressure (absolute)")
    air_release = Parameter(0.01, "1", bounds=(0.0, 1.0), description="released gas volume fraction scale")

    def constraints(self) -> list[Require]:
        return [Require(self.p_release > self.p_vap, "p_release",
                        "air-release pressure {p_release!r} Pa must be above the vapour pressure p_vap = {p_vap!r} Pa")]

    # -- derived properties (symbolic while compiling, numeric otherwise) -------------------
    def gamma(self) -> Any:
        """Orifice flow factor gamma_F = alpha_d*sqrt(2/rho) [m^1.5/kg^0.5] (reference section 1)."""
        return self.alpha_d * _sqrt(2.0 / self.rho)

    def viscosity(self) -> Any:
        """Dynamic viscosity at the fluid temperature [Pa s]."""
        return self.eta * _exp(-self.visc_slope * (self.T - self.T_ref))

    def bulk_modulus(self, p: Any) -> Any:
        """Effective bulk modulus [Pa] at absolute pressure ``p``: E0 + Kp*p, softened by entrained air.

        Without air (``air_fraction = 0``) this is the thesis' law E(p) = E0 + Kp*p exactly. With air
        fraction ``a`` at ``p_atm`` (isothermal gas, p clipped smoothly to stay positive):
        ``1/E = (1/E_oil*(1-a) + a*p_atm/p^2) / ((1-a) + a*p_atm/p)`` [R].
        """
        e_mix = self._entrained_air_modulus(p)
        c_rel = self.release_compliance(p)
        if isinstance(c_rel, (int, float)) and c_rel == 0.0:
            return e_mix
        return 1.0 / (1.0 / e_mix + c_rel)

    def _entrained_air_modulus(self, p: Any) -> Any:
        e_oil = self.E0 + self.Kp * p
        a = self.air_fraction
        if isinstance(a, (int, float)) and a == 0.0:
            return e_oil
        pp = 0.5 * (p + _sqrt(p * p + (1e3) ** 2))  # positive part, keeps 1/p finite near vacuum
        gas = a * self.p_atm / pp
        return ((1 - a) + gas) / ((1 - a) / e_oil + gas / pp)

    def released_gas(self, p: Any) -> Any:
        """Released gas and vapour per volume of oil, ``phi(p)`` [-], at absolute pressure ``p`` [Pa].

        ``phi = a_r*(p_release - p_vap)*r^3/(p - p_vap)`` with ``r = max(0, p_release - p)/(p_release -
        p_vap)``: no gas at or above ``p_release`` (the release starts with zero value and slope of the
        compliance, so the modulus is continuous with its first derivative there), then gas at the partial pressure ``p - p_vap``
        (isothermal) whose volume grows without bound as ``p`` approaches ``p_vap`` [R]. ``p - p_vap`` is
        taken through a smooth positive part of width ``p_vap/10`` so a trial point below ``p_vap``
        (a Newton iterate) stays finite.
        """
        a_r = self.air_release
        if isinstance(a_r, (int, float)) and a_r == 0.0:
            return 0.0
        span = self.p_release - self.p_vap
        r = _fmax(self.p_release - p, 0.0) / span
        return a_r * span * r ** 3 / self._above_vapour(p)

    def release_compliance(self, p: Any) -> Any:
        """Compliance added by released gas, ``-phi'(p)/(1 + phi(p))`` [1/Pa] (0 above ``p_release``)."""
        a_r = self.air_release
        if isinstance(a_r, (int, float)) and a_r == 0.0:
            return 0.0
        span = self.p_release - self.p_vap
        r = _fmax(self.p_release - p, 0.0) / span
        g = self._above_vapour(p)
        d = p - self.p_vap
        dg = 0.5 * (1.0 + d / _sqrt(d * d + (0.1 * self.p_vap) ** 2))   # d(g)/dp of the smooth positive part
        phi = a_r * span * r ** 3 / g
        dphi = -a_r * (3.0 * r * r / g + span * r ** 3 * dg / (g * g))   # d(phi)/dp, dr/dp = -1/span
        return -dphi / (1.0 + phi)

    def _above_vapour(self, p: Any) -> Any:
        d = p - self.p_vap
        return 0.5 * (d + _sqrt(d * d + (0.1 * self.p_vap) ** 2))

    def transition_pressure(self, area: Any) -> Any:
        """Pressure drop [Pa] at which an orifice of ``area`` [m^2] reaches Re_crit.

        With hydraulic diameter D_h = sqrt(4A/pi), Re = q*D_h/(A*nu) and q = gamma*A*sqrt(dp):
        dp_t = (Re_crit*nu/(gamma*D_h))^2, nu = eta/rho.
        """
        nu = self.viscosity() / self.rho
        d_h = _sqrt(4.0 * area / ca.pi)
        return (self.Re_crit * nu / (self.gamma() * d_h)) ** 2


def _is_symbolic(x: Any) -> bool:
    return isinstance(x, (ca.SX, ca.MX, ca.DM))


def _sqrt(x: Any) -> Any:
    return ca.sqrt(x) if _is_symbolic(x) else x ** 0.5


def _fmax(x: Any, y: float) -> Any:
    return ca.fmax(x, y) if _is_symbolic(x) else max(x, y)


def _exp(x: Any) -> Any:
    import math
    return ca.exp(x) if _is_symbolic(x) else math.exp(x)
