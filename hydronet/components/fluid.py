"""The working fluid: density, viscosity, discharge coefficient and bulk modulus (reference section 1).

A circuit carries one ``Fluid`` that every hydraulic component uses unless given its own
(``Orifice(A=..., fluid=Fluid(rho=900))``). Its parameters are ordinary tunable parameters with
paths ``fluid.rho``, ``fluid.eta``, ... (or ``<component>.fluid.rho`` for a component's own fluid).
"""
from __future__ import annotations

from typing import Any

import casadi as ca

from ..core import Component, Parameter

__all__ = ["Fluid"]


class Fluid(Component):
    """Hydraulic fluid; the default is a mineral oil with the thesis' bulk modulus law.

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
        e_oil = self.E0 + self.Kp * p
        a = self.air_fraction
        if isinstance(a, (int, float)) and a == 0.0:
            return e_oil
        pp = 0.5 * (p + _sqrt(p * p + (1e3) ** 2))  # positive part, keeps 1/p finite near vacuum
        gas = a * self.p_atm / pp
        return ((1 - a) + gas) / ((1 - a) / e_oil + gas / pp)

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


def _exp(x: Any) -> Any:
    import math
    return ca.exp(x) if _is_symbolic(x) else math.exp(x)
