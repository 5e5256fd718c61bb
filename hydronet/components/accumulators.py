"""Gas-charged hydraulic accumulator (reference fluid-power.md, "Actuators and accumulators")."""
from __future__ import annotations

from typing import Any, Iterable

import casadi as ca

from ..core import Component, Eq, HydraulicPort, Parameter, Variable, der

__all__ = ["Accumulator", "softplus_floor"]


def softplus_floor(p: Any, p_min: Any, w: Any) -> Any:
    """Smooth ``max(p, p_min)`` with an exponential tail: ``p_min + w*ln(1 + exp((p - p_min)/w))``.

    Written as ``p_min + pos(x) + w*log1p(exp(-|x|/w))``, ``x = p - p_min``, ``pos(x) = (x + |x|)/2``,
    so it never overflows; the value and its derivative are exact (the kinks of ``|x|`` cancel,
    and at ``x = 0`` CasADi's ``sign(0) = 0`` gives the true slope 1/2). Unlike a square-root
    rounding its error dies as ``w*exp(-|x|/w)``: within a few ``w`` of ``p_min`` it is ``p`` (above)
    or ``p_min`` (below) to machine precision. Always ``> p_min`` (by ``w*ln 2`` at ``p = p_min``).

    Parameters
    ----------
    p : casadi.SX
        Pressure [Pa].
    p_min : casadi.SX
        Floor [Pa].
    w : casadi.SX
        Rounding width [Pa], > 0.
    """
    x = p - p_min
    ax = ca.fabs(x)
    return p_min + 0.5 * (x + ax) + w * ca.log1p(ca.exp(-ax / w))


class Accumulator(Component):
    """Gas-charged (bladder or piston) accumulator with an inlet loss.

    Gas law (fluid-power.md, "Actuators and accumulators"): precharge ``p0`` at gas volume ``V0``
    (the whole shell, empty of oil), polytropic ``p_gas*V_gas^n = p0*V0^n``, stored oil
    ``V_oil = V0 - V_gas``, empty (no oil) while the oil pressure is below ``p0``.

    Formulation (index 1, one state): the state is the oil-side pressure ``p_oil`` (absolute). The
    separator is massless, so with oil stored ``p_gas = p_oil``; below precharge the gas sits at
    ``p0`` with ``V_gas = V0``. Both limits are joined by the smooth floor (:func:`softplus_floor`)

        p_gas = p0 + w*ln(1 + exp((p_oil - p0)/w)),   w = w_rel*p0
        V_gas = V0*(p0/p_gas)^(1/n)                   (so p_gas*V_gas^n = p0*V0^n exactly)
        V_oil = V0 - V_gas
        (V_dead/E(p_oil) + V_gas/(n*p_gas)*dp_gas/dp_oil) * dp_oil/dt = q_in
        q_in = port.q = G_in*(port.p - p_oil)

    ``V_dead`` is the oil-side dead volume (ports, poppet, bladder folds) with the fluid's bulk
    modulus ``E(p)``: the only capacitance below precharge, where the accumulator behaves as a
    small stiff volume. Above precharge the hydraulic capacitance is ``V_gas/(n*p) + V_dead/E(p)``.
    ``V_gas`` and ``p_gas`` are explicit functions of the state, never differentiated: no index
    reduction, and ``V_gas < V0`` holds for every ``p_oil`` (the gas cannot expand past the shell).
    The smoothing is exponential, so within ``~30*w`` of ``p0`` the closed forms hold to machine
    precision; at ``p_oil = p0`` the stored oil is ``V0*w*ln2/(n*p0)``.

    Ports
    -----
    port : HydraulicPort
        The oil connection; ``port.q`` > 0 charges the accumulator.

    Parameters
    ----------
    V0 : float
        Gas volume at precharge = shell volume [m^3], > 0, default 1e-3 (1 l).
    p0 : float
        Precharge pressure [Pa], absolute, > 0, default 50e5.
    n : float
        Polytropic exponent [-], 1 (isothermal, slow cycles) ... 1.4 (adiabatic nitrogen, fast
        cycles), bounds [1, 1.67], default 1.4.
    G_in : float
        Laminar conductance of the inlet [m^3/(s Pa)], > 0, default 1e-8 (1 bar at 60 l/min):
        ``port.q = G_in*(port.p - p_oil)``.
    V_dead : float
        Oil-side dead volume [m^3], > 0, default 1e-6 (1 cm^3), compressible with the fluid's E(p).
    w_rel : float
        Width of the empty/charged transition relative to ``p0`` [-], bounds (0, 0.1], default 1e-3.

    Other Parameters
    ----------------
    p_oil : float
        Variable (state): oil-side pressure [Pa], absolute; start = the ``p0`` given to the
        constructor (empty at precharge) unless ``p_oil=...`` is passed.
    p_gas : float
        Variable: gas pressure [Pa], absolute.
    V_gas : float
        Variable: gas volume [m^3].
    V_oil : float
        Variable: stored oil volume ``V0 - V_gas`` [m^3].
    """

    uses_fluid = True
    prefer_states = ("p_oil",)
    port = HydraulicPort("oil connection", start=50e5)
    V0 = Parameter(1e-3, "m^3", positive=True, description="gas volume at precharge (shell volume)")
    p0 = Parameter(50e5, "Pa", positive=True, description="precharge pressure, absolute")
    n = Parameter(1.4, "1", bounds=(1.0, 1.67), description="polytropic exponent")
    G_in = Parameter(1e-8, "m^3/(s*Pa)", positive=True, description="inlet laminar conductance")
    V_dead = Parameter(1e-6, "m^3", positive=True, description="oil-side dead volume")
    w_rel = Parameter(1e-3, "1", bounds=(0.0, 0.1), positive=True,
                      description="empty/charged transition width relative to p0")
    p_oil = Variable(50e5, nominal=1e6, unit="Pa", description="oil-side pressure (absolute)")
    p_gas = Variable(50e5, nominal=1e6, unit="Pa", description="gas pressure (absolute)")
    V_gas = Variable(1e-3, nominal=1e-3, unit="m^3", description="gas volume")
    V_oil = Variable(0.0, nominal=1e-3, unit="m^3", description="stored oil volume")

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        p0, v0, n = self._param_values["p0"], self._param_values["V0"], self._param_values["n"]
        start = self._start_values["p_oil"] if "p_oil" in kwargs else p0
        self.set_start("p_oil", start)
        # consistent first guesses of the algebraic variables (not explicit starts)
        guesses = {"p_gas": max(start, p0), "V_gas": v0 * (p0 / max(start, p0)) ** (1.0 / n)}
        guesses["V_oil"] = v0 - guesses["V_gas"]
        if "port.p" not in kwargs:
            guesses["port.p"] = start
        for name, value in guesses.items():
            if name not in kwargs:
                self._start_values[name] = value

    def capacitance(self) -> Any:
        """Hydraulic capacitance dV/dp_oil [m^3/Pa]: ``V_dead/E(p) + V_gas/(n*p_gas)*dp_gas/dp_oil``."""
        w = self.w_rel * self.p0
        x = self.p_oil - self.p0
        # d p_gas / d p_oil of the soft floor, the logistic 1/(1 + exp(-x/w)) written with tanh so
        # that neither it nor its derivative overflows far below precharge (exp(-x/w) = inf)
        slope = 0.5 * (1.0 + ca.tanh(0.5 * x / w))
        return self.V_dead / self.fluid.bulk_modulus(self.p_oil) + self.V_gas / (self.n * self.p_gas) * slope

    def equations(self) -> Iterable[Eq]:
        return [Eq(self.port.q, self.G_in * (self.port.p - self.p_oil)),
                Eq(self.capacitance() * der(self.p_oil), self.port.q),
                Eq(self.p_gas, softplus_floor(self.p_oil, self.p0, self.w_rel * self.p0)),
                Eq(self.V_gas, self.V0 * (self.p0 / self.p_gas) ** (1.0 / self.n)),
                Eq(self.V_oil, self.V0 - self.V_gas)]
