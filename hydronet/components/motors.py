"""Hydraulic motor and shaft-driven pump: fixed-displacement machines with a rotational shaft port
(reference ``fluid-power.md``, "Actuators and accumulators": ``q = V_d*n/eta_vol``,
``T = V_d*dp*eta_hm/(2*pi)`` for a motor).

Both machines take datasheet values -- displacement ``V_d`` per revolution, volumetric and
hydro-mechanical efficiency at a rated point -- and turn them into two loss laws [R]:

* volumetric loss: laminar leakage across the machine, ``q_leak = C_leak*dp``, with ``C_leak`` set so
  that the volumetric efficiency is ``eta_vol`` at the rated pressure difference ``dp_nom`` and speed
  ``n_nom`` (leakage does not depend on speed, so the volumetric efficiency rises with speed and
  falls with pressure, as in a real machine);
* hydro-mechanical loss: a friction torque proportional to the pressure difference, opposing the
  rotation, ``T_loss = k*D*|dp|*tanh(w/w_eps)``, with ``k`` set so that the torque efficiency is
  ``eta_hm`` at every pressure (the closed form holds at every speed well above ``w_eps``:
  ``tanh(w/w_eps)`` is 1 within 1e-8 beyond ``10*w_eps``). Below ``w_eps`` the friction torque fades
  with the smoothed sign, so at stall the machine has its ideal torque ``D*dp`` (the smoothing's
  cost, as for :mod:`~hydronet.components.friction`; keep ``w_eps`` small against working speeds).

``D = V_d/(2*pi)`` [m^3/rad] is the displacement per radian, ``w`` [rad/s] the shaft speed and
``n = w/(2*pi)`` [rev/s]. ``|dp|`` is rounded (C1) within ``dp_eps`` = 1 kPa of zero and exact
outside (:func:`abs_c1`), the sign of ``w`` is ``tanh(w/w_eps)``, so the laws stay smooth through
stall and reversal; in the other quadrants (a motor driven backwards by
its load, a pump turned by its flow) the same loss laws dissipate, though the efficiencies there
are not the datasheet ones.
"""
from __future__ import annotations

import math
from typing import Any, Iterable

import casadi as ca

from ..core import Component, Eq, HydraulicPort, Parameter, RotationalFlange, Variable, der
from ..errors import ParameterError
from .mechanics_extra import smooth_unit_step

__all__ = ["HydraulicMotor", "ShaftPump", "abs_c1"]

_DP_EPS = 1e3   # [Pa] rounding of |dp| in the friction torque


def abs_c1(x: Any, eps: Any) -> Any:
    """C1 ``|x|``, exact for ``|x| >= eps``: ``x*(2*S(x) - 1)`` with the cubic step ``S`` of
    :func:`~hydronet.components.mechanics_extra.smooth_unit_step` (``eps**2``-small near zero)."""
    return x * (2.0 * smooth_unit_step(x, eps) - 1.0)


class _ShaftMachine(Component):
    """Shared declarations of the fixed-displacement machines (displacement, ratings, shaft)."""

    partial = True
    prefer_states = ("w",)
    shaft = RotationalFlange("shaft")
    V_d = Parameter(1e-5, "m^3", positive=True, description="displacement per revolution")
    eta_vol = Parameter(0.95, "1", bounds=(0.0, 1.0), positive=True, description="volumetric efficiency at the rated point")
    eta_hm = Parameter(0.9, "1", bounds=(0.0, 1.0), positive=True, description="hydro-mechanical efficiency")
    dp_nom = Parameter(200e5, "Pa", positive=True, description="rated pressure difference of eta_vol")
    n_nom = Parameter(25.0, "1/s", positive=True, description="rated speed of eta_vol [rev/s]")
    w_eps = Parameter(0.1, "rad/s", positive=True, description="regularization speed of the friction sign")
    J = Parameter(1e-4, "kg*m^2", positive=True, description="shaft inertia (inertia=True only)")

    w = Variable(0.0, nominal=100.0, unit="rad/s", description="shaft speed")
    T = Variable(0.0, nominal=10.0, unit="N*m", description="shaft torque")

    def __init__(self, *, inertia: bool = False, w0: float | None = None, **kwargs: Any) -> None:
        if not isinstance(inertia, bool):
            raise ParameterError(f"{type(self).__name__}: inertia must be True or False, got {inertia!r}")
        self.inertia = inertia
        super().__init__(**kwargs)
        if w0 is not None:
            self.set_start("w", w0)

    def displacement(self) -> Any:
        """Displacement per radian ``D = V_d/(2*pi)`` [m^3/rad]."""
        return self.V_d / (2.0 * math.pi)

    def friction_sign(self) -> Any:
        """``tanh(w/w_eps)``: the smoothed sign of the shaft speed."""
        return ca.tanh(self.w / self.w_eps)

    def shaft_equations(self, torque_into_shaft: Any) -> list[Eq]:
        """Speed and torque balance of the shaft given the torque the machine takes from it [N m]."""
        w = self.w
        if self.inertia:
            # the machine's own rotor: J*dw/dt = shaft.tau - torque_into_shaft
            return [Eq(der(self.shaft.phi), w), Eq(self.J * der(w), self.shaft.tau - torque_into_shaft)]
        return [Eq(w, der(self.shaft.phi)), Eq(self.shaft.tau, torque_into_shaft)]


class HydraulicMotor(_ShaftMachine):
    """Fixed-displacement hydraulic motor: flow from ``a`` to ``b`` turns the shaft (+w).

    Reference ``fluid-power.md`` (motoring, at the rated point for the flow)::

        q = V_d*n/eta_vol,     T = V_d*dp*eta_hm/(2*pi)

    implemented with the loss laws of the module notes ([R]): ``dp = p_a - p_b``, ``D = V_d/(2*pi)``,

        a.q = -b.q = D*w + C_leak*dp,            C_leak = V_d*n_nom*(1/eta_vol - 1)/dp_nom
        T = D*dp - (1 - eta_hm)*D*|dp|*tanh(w/w_eps)

    ``T`` [N m] is the torque the motor delivers to its load, ``-shaft.tau`` (with ``inertia=True``
    the motor's rotor ``J`` takes ``J*dw/dt`` of it first).

    Ports
    -----
    a : HydraulicPort
        Inlet (high pressure when motoring forwards).
    b : HydraulicPort
        Outlet.
    shaft : RotationalFlange
        Output shaft; connect the load (an :class:`~hydronet.components.rotational.Inertia`, a
        torque, ...), or set ``inertia=True``.

    Parameters
    ----------
    V_d : float
        Displacement [m^3/rev], > 0, default 1e-5 (10 cm^3/rev).
    eta_vol : float
        Volumetric efficiency at ``dp_nom`` and ``n_nom`` [-], in (0, 1], default 0.95.
    eta_hm : float
        Hydro-mechanical (torque) efficiency [-], in (0, 1], default 0.9.
    dp_nom : float
        Rated pressure difference [Pa], > 0, default 200e5.
    n_nom : float
        Rated speed [rev/s], > 0, default 25 (1500 rpm).
    w_eps : float
        Regularization speed of the friction torque's sign [rad/s], > 0, default 0.1.
    J : float
        Rotor inertia [kg m^2], > 0, default 1e-4; used with ``inertia=True`` only.

    Other Parameters
    ----------------
    inertia : bool
        Constructor option: give the motor its own rotor inertia ``J`` (default False: the shaft is
        massless and the load's inertia carries the dynamics). With ``inertia=True`` do not drive the
        shaft by a :class:`~hydronet.components.rotational.ConstantSpeed` directly (index > 1).
    w0 : float, optional
        Constructor option: initial speed [rad/s] (``inertia=True``).
    w, T : float
        Variables: shaft speed [rad/s] (a state with ``inertia=True``) and delivered torque [N m].
    """

    uses_fluid = False
    a = HydraulicPort("inlet")
    b = HydraulicPort("outlet")

    def leakage_coefficient(self) -> Any:
        """``C_leak = V_d*n_nom*(1/eta_vol - 1)/dp_nom`` [m^3/(s Pa)]."""
        return self.V_d * self.n_nom * (1.0 / self.eta_vol - 1.0) / self.dp_nom

    def equations(self) -> Iterable[Eq]:
        D, dp = self.displacement(), self.a.p - self.b.p
        loss = (1.0 - self.eta_hm) * D * abs_c1(dp, _DP_EPS) * self.friction_sign()
        return [Eq(self.a.q, D * self.w + self.leakage_coefficient() * dp),
                Eq(self.a.q + self.b.q, 0),
                Eq(self.T, D * dp - loss),
                *self.shaft_equations(-self.T)]


class ShaftPump(_ShaftMachine):
    """Fixed-displacement pump turned by a shaft: +w delivers from ``inlet`` to ``outlet``.

    The pump counterpart of :class:`HydraulicMotor` (loss laws of the module notes, [R]);
    ``dp = p_out - p_in``, ``D = V_d/(2*pi)``::

        outlet.q = -(D*w - C_leak*dp),  inlet.q = D*w - C_leak*dp,  C_leak = V_d*n_nom*(1 - eta_vol)/dp_nom
        T = D*dp + (1/eta_hm - 1)*D*|dp|*tanh(w/w_eps)

    so at the rated point ``q = V_d*n*eta_vol`` and at any pressure ``T = V_d*dp/(2*pi*eta_hm)``.
    ``T`` [N m] is the torque the drive must apply, ``shaft.tau``. Unlike
    :class:`~hydronet.components.FixedDisplacementPump` (a speed parameter) the speed comes from the
    shaft, so a drive motor's torque-speed behaviour and the pump's load torque couple.

    Ports
    -----
    inlet, outlet : HydraulicPort
        Suction and delivery.
    shaft : RotationalFlange
        Drive shaft (a :class:`~hydronet.components.rotational.ConstantSpeed`, or an inertia driven by
        a torque).

    Parameters
    ----------
    V_d, eta_vol, eta_hm, dp_nom, n_nom, w_eps, J : float
        As for :class:`HydraulicMotor` (``eta_vol``: delivered over displaced flow at the rated point).

    Other Parameters
    ----------------
    inertia : bool
        Constructor option: give the pump its own rotor inertia ``J`` (default False).
    w0 : float, optional
        Constructor option: initial speed [rad/s] (``inertia=True``).
    w, T : float
        Variables: shaft speed [rad/s] and drive torque [N m].
    """

    uses_fluid = False
    inlet = HydraulicPort("suction")
    outlet = HydraulicPort("delivery")

    def leakage_coefficient(self) -> Any:
        """``C_leak = V_d*n_nom*(1 - eta_vol)/dp_nom`` [m^3/(s Pa)]."""
        return self.V_d * self.n_nom * (1.0 - self.eta_vol) / self.dp_nom

    def equations(self) -> Iterable[Eq]:
        D, dp = self.displacement(), self.outlet.p - self.inlet.p
        loss = (1.0 / self.eta_hm - 1.0) * D * abs_c1(dp, _DP_EPS) * self.friction_sign()
        return [Eq(self.inlet.q, D * self.w - self.leakage_coefficient() * dp),
                Eq(self.inlet.q + self.outlet.q, 0),
                Eq(self.T, D * dp + loss),
                *self.shaft_equations(self.T)]
