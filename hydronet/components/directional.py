"""Directional control valves: 4/3 (closed, open, tandem and float centres), 4/2 and 3/2, rated from
a datasheet or sized from the geometry, with the spool position from a signal or from second-order
spool dynamics; a proportional and a servo (zero lap, critical centre) 4/3 variant.

Reference: ``fluid-power.md`` "Valves from datasheets" [R]. Every metering edge is the sharp-edged
orifice of :func:`hydronet.components.edge_laws.orifice_flow` (the law the ``Orifice``,
``VariableOrifice`` and the poppet valves use), with the regularized root at ``dp = 0``::

    q_e = gamma*A_max*a_e(x)*reg_root(p_from - p_to, dp_t) + G_leak*(p_from - p_to)

* **Datasheet sizing** (``sizing="datasheet"``, default): ``A_max = Q_nom/(gamma*sqrt(dp_nom))`` with
  the fluid's ``gamma = alpha_d*sqrt(2/rho)``, so an edge fully open passes exactly ``Q_nom`` at
  ``dp_nom`` whatever the fluid: ``q_e = Q_nom*a_e(x)*reg_root(dp, dp_t)/sqrt(dp_nom)``, i.e.
  ``Q_nom*(x/x_max)*sqrt(dp/dp_nom)`` for a zero-lap edge away from ``dp = 0``. ``dp_nom`` is per
  edge: a rating "at 70 bar valve drop" (P-A-B-T, two edges in series) is ``dp_nom = 35e5``.
* **Geometry sizing** (``sizing="geometry"``): ``A_max = w*x_max`` (area gradient ``w`` [m^2/m], spool
  stroke ``x_max`` [m]) and ``gamma = alpha_d*sqrt(2/rho)`` with the valve's ``alpha_d`` and the
  fluid's density.

Spool coordinate: ``x`` is normalized by the stroke, ``-1 <= x <= 1`` for the 4/3 valves (``+1``:
P -> A and B -> T, the "parallel" box that extends a cylinder on A; ``-1``: P -> B and A -> T, the
"crossed" box), ``0 <= x <= 1`` for the 4/2 and 3/2 valves (0: the spring position). An edge opening
with ``direction*x`` and lap ``l`` (normalized; ``l > 0`` overlap, ``l < 0`` underlap) is open by

    a_e(x) = clip((direction*x - l)/(1 - l), 0, 1)

so it starts to open at ``direction*x = l`` and is fully open (``Q_nom``) at full stroke, as a
datasheet's flow-versus-command curve with a dead band; beyond the stroke the opening saturates (the
spool sits on its stop). The opening has a kink where an edge starts to open, as the thesis edges
of :mod:`hydronet.components.edges` have.

Ports are upper case, ``P`` (supply), ``T`` (tank), ``A``, ``B`` (consumers), as in
:class:`~hydronet.components.valves.SpoolValve3Way`, Simscape Fluids and ISO 1219; flows positive
into the valve. Nothing is stored inside the valve: ``P.q + T.q + A.q + B.q = 0``.

The spool position comes from the signal input ``u`` (``spool="signal"``: ``x = u``, an ideal
spool) or from second-order dynamics (``spool="dynamics"``)::

    x'' = w_v^2*(u - x) - 2*zeta_v*w_v*x'

with ``w_v`` the frequency at -90 degrees phase of a datasheet's frequency response (for this model
exactly its natural frequency) and ``zeta_v`` its damping ratio.
"""
from __future__ import annotations

import math
from typing import Any, Iterable

import casadi as ca

from ..core import Component, Eq, HydraulicPort, Parameter, RealInput, Require, Variable, der
from . import edge_laws
from .edges import Configurable

__all__ = ["DirectionalValve43", "ProportionalValve43", "ServoValve43", "DirectionalValve42",
           "DirectionalValve32", "edge_opening", "CENTRES", "SPOOLS", "SIZINGS"]


def edge_opening(x: Any, lap: Any, direction: int = 1) -> Any:
    """Opening fraction of a metering edge, ``clip((direction*x - lap)/(1 - lap), 0, 1)`` [-].

    Parameters
    ----------
    x : float or casadi expression
        Normalized spool position [-] (4/3 coordinate, -1..1).
    lap : float or casadi expression
        Normalized lap [-], < 1: > 0 overlap (closed at ``x = 0``), < 0 underlap (open at ``x = 0``).
    direction : {1, -1}
        +1: the edge opens with +x; -1: with -x.

    Returns
    -------
    float or casadi expression
        0 (closed) to 1 (fully open, rated flow).
    """
    s = (direction * x - lap) / (1.0 - lap)
    return ca.fmin(ca.fmax(s, 0.0), 1.0)


# --------------------------------------------------------------------------------------------
# sizing: the full-open area and the flow factor of one edge


class DatasheetSizing:
    """Edges rated ``Q_nom`` at ``dp_nom`` each: ``A_max = Q_nom/(gamma*sqrt(dp_nom))``, fluid's gamma."""

    sizing = "datasheet"
    Q_nom = Parameter(40.0 / 60000.0, "m^3/s", positive=True,
                      description="rated flow of one fully open edge at dp_nom (default 40 l/min)")
    dp_nom = Parameter(35e5, "Pa", positive=True, description="pressure drop per edge of the rating")

    def edge_gamma(self) -> Any:
        """Flow factor ``alpha_d*sqrt(2/rho)`` of the edges [sqrt(m^3/kg)]: the fluid's."""
        return self.fluid.gamma()

    def full_area(self) -> Any:
        """Equivalent orifice area of one fully open edge [m^2]."""
        return self.Q_nom / (self.edge_gamma() * ca.sqrt(self.dp_nom))


class GeometrySizing:
    """Edges sized by the area gradient ``w`` and the stroke ``x_max``: ``A_max = w*x_max``."""

    sizing = "geometry"
    w = Parameter(0.02, "m", positive=True, description="area gradient dA/dx of one edge (pi*D for a full "
                  "circumferential edge)")
    x_max = Parameter(5e-4, "m", positive=True, description="spool stroke from centre to full opening")
    alpha_d = Parameter(0.6, "1", bounds=(0.0, 1.0), positive=True, description="discharge coefficient of the edges")

    def edge_gamma(self) -> Any:
        """Flow factor ``alpha_d*sqrt(2/rho)`` [sqrt(m^3/kg)] with the valve's alpha_d."""
        return self.alpha_d * ca.sqrt(2.0 / self.fluid.rho)

    def full_area(self) -> Any:
        """Area of one fully open edge [m^2]."""
        return self.w * self.x_max


SIZINGS = {"datasheet": DatasheetSizing, "geometry": GeometrySizing}


# --------------------------------------------------------------------------------------------
# spool position: signal or second-order dynamics


class SignalSpool:
    """Ideal spool: the position follows the command, ``x = u``."""

    spool = "signal"
    u = RealInput("spool command, normalized by the stroke [-]", unit="1", nominal=1.0)
    x = Variable(0.0, nominal=1.0, unit="1", description="normalized spool position")

    def spool_equations(self) -> list[Eq]:
        return [Eq(self.x, self.u.value)]

    def spool_constraints(self) -> list[Require]:
        return []


class SpoolDynamics2:
    """Second-order spool: ``x'' = w_v^2*(u - x) - 2*zeta_v*w_v*x'`` (proportional valve defaults [R]).

    The spool has no end stop of its own: an underdamped spool (``zeta_v < 1``) commanded to full
    stroke overshoots ``|x| = 1`` by ``exp(-pi*zeta_v/sqrt(1 - zeta_v^2))`` (1.5 % at 0.8), where the
    openings are already saturated, so the flows are those of the stop."""

    spool = "dynamics"
    prefer_states = ("x", "v")
    u = RealInput("spool command, normalized by the stroke [-]", unit="1", nominal=1.0)
    x = Variable(0.0, nominal=1.0, unit="1", description="normalized spool position")
    v = Variable(0.0, nominal=100.0, unit="1/s", description="normalized spool velocity")
    w_v = Parameter(2 * math.pi * 30.0, "rad/s", positive=True,
                    description="spool bandwidth (frequency at -90 degrees)")
    zeta_v = Parameter(0.8, "1", bounds=(0.0, None), description="spool damping ratio")

    def spool_equations(self) -> list[Eq]:
        w = self.w_v
        return [Eq(der(self.x), self.v),
                Eq(der(self.v), w * w * (self.u.value - self.x) - 2.0 * self.zeta_v * w * self.v)]

    def spool_constraints(self) -> list[Require]:
        return []


class ServoSpoolDynamics(SpoolDynamics2):
    """Second-order spool with the faster defaults of a servo valve (120 Hz at -90 degrees, zeta 0.7) [R]."""

    w_v = Parameter(2 * math.pi * 120.0, "rad/s", positive=True,
                    description="spool bandwidth (frequency at -90 degrees)")
    zeta_v = Parameter(0.7, "1", bounds=(0.0, None), description="spool damping ratio")


SPOOLS = {"signal": SignalSpool, "dynamics": SpoolDynamics2}
SERVO_SPOOLS = {"signal": SignalSpool, "dynamics": ServoSpoolDynamics}


# --------------------------------------------------------------------------------------------
# centre types of the 4/3 valve: laps of the four edges (and the P -> T path of the tandem centre)


def _lap(value: float, edge: str) -> Parameter:
    return Parameter(value, "1", description=f"normalized lap of the edge {edge} (> 0 overlap, < 0 underlap)")


def _centre(name: str, key: str, laps: tuple[float, float, float, float], doc: str) -> type:
    pa, pb, at, bt = laps
    return type(name, (), {"__doc__": doc, "centre": key, "lap_PA": _lap(pa, "P -> A"),
                           "lap_PB": _lap(pb, "P -> B"), "lap_AT": _lap(at, "A -> T"),
                           "lap_BT": _lap(bt, "B -> T"), "__module__": __name__})


#: default overlap and underlap of the centre types, a tenth of the stroke [R]
CENTRE_LAP = 0.1

ClosedCentre = _centre("ClosedCentre", "closed", (CENTRE_LAP,) * 4,
                       "Closed centre (O): every port blocked at x = 0 (all four edges overlapped).")
OpenCentre = _centre("OpenCentre", "open", (-CENTRE_LAP,) * 4,
                     "Open centre (H): P, A, B and T connected at x = 0 (all four edges underlapped).")
FloatCentre = _centre("FloatCentre", "float", (CENTRE_LAP, CENTRE_LAP, -CENTRE_LAP, -CENTRE_LAP),
                      "Float centre: A and B connected to T, P blocked at x = 0 (A -> T, B -> T underlapped).")
CriticalCentre = _centre("CriticalCentre", "critical", (0.0,) * 4,
                         "Critical centre: zero lap on all four edges (servo valve).")


class TandemCentre(_centre("_TandemLaps", "tandem", (CENTRE_LAP,) * 4, "")):
    """Tandem centre: P connected to T, A and B blocked at x = 0. The centre path P -> T is open by
    ``clip(1 - |x|/x_centre, 0, 1)`` with full area ``k_centre*A_max``."""

    x_centre = Parameter(0.15, "1", positive=True,
                         description="normalized spool travel at which the centre path P -> T is closed")
    k_centre = Parameter(1.0, "1", positive=True,
                         description="full area of the centre path P -> T relative to one main edge")
    q_PT = Variable(0.0, nominal=1e-4, unit="m^3/s", description="flow P -> T through the centre path")

    def centre_edges(self, x: Any) -> list[tuple[str, str, str, Any]]:
        a = ca.fmin(ca.fmax(1.0 - ca.fabs(x) / self.x_centre, 0.0), 1.0)
        return [("PT", "P", "T", self.k_centre * a)]


CENTRES = {"closed": ClosedCentre, "open": OpenCentre, "tandem": TandemCentre, "float": FloatCentre}


# --------------------------------------------------------------------------------------------
# the valves


class _DirectionalValve(Configurable, Component):
    """Metering edges between the ports, each an orifice opened by the spool (see the module docstring).

    Subclasses give ``EDGES`` (name, from port, to port, direction, lap parameter) in the 4/3 spool
    coordinate and ``spool_coordinate()``.
    """

    partial = True
    uses_fluid = True
    EDGES: tuple[tuple[str, str, str, int, str], ...] = ()
    dp_t = Parameter(1e3, "Pa", positive=True, description="transition pressure of the regularized root")
    G_leak = Parameter(0.0, "m^3/(s*Pa)", bounds=(0.0, None),
                       description="laminar leakage conductance of each edge (0: none)")

    def spool_coordinate(self) -> Any:
        """The spool position in the 4/3 coordinate (-1..1) the edge laps refer to."""
        return self.x

    def centre_edges(self, x: Any) -> list[tuple[str, str, str, Any]]:
        """Extra paths open at the centre, as (name, from port, to port, opening fraction)."""
        return []

    def openings(self, x: Any) -> list[tuple[str, str, str, Any]]:
        """Every path as (name, from port, to port, opening fraction 0..1)."""
        main = [(name, a, b, edge_opening(x, getattr(self, lap), d)) for name, a, b, d, lap in self.EDGES]
        return main + self.centre_edges(x)

    def edge_flow(self, opening: Any, p_from: Any, p_to: Any) -> Any:
        """Flow through one path [m^3/s]: orifice of area ``A_max*opening`` plus the laminar leakage."""
        q = edge_laws.orifice_flow(self.full_area() * opening, p_from, p_to, gamma_F=self.edge_gamma(),
                                   dp_t=self.dp_t)
        return q + self.G_leak * (p_from - p_to)

    def constraints(self) -> list[Require]:
        laps = sorted({lap for *_, lap in self.EDGES})
        return [Require(getattr(self, lap) < 1.0, lap, f"lap {{{lap}!r}} is not below 1 (the full stroke): "
                        "the edge can never open; give the lap as a fraction of the stroke, < 1")
                for lap in laps] + self.spool_constraints()

    def equations(self) -> Iterable[Eq]:
        x = self.spool_coordinate()
        inflow: dict[str, Any] = {name: 0.0 for name in self._port_decls if name in ("P", "T", "A", "B")}
        eqs = []
        for name, a, b, opening in self.openings(x):
            q = getattr(self, "q_" + name)
            eqs.append(Eq(q, self.edge_flow(opening, getattr(self, a).p, getattr(self, b).p)))
            inflow[a] = inflow[a] + q
            inflow[b] = inflow[b] - q
        eqs += [Eq(getattr(self, port).q, flow) for port, flow in inflow.items()]
        return eqs + self.spool_equations()


_FOUR_EDGES = (("PA", "P", "A", 1, "lap_PA"), ("BT", "B", "T", 1, "lap_BT"),
               ("PB", "P", "B", -1, "lap_PB"), ("AT", "A", "T", -1, "lap_AT"))


class _FourWay(_DirectionalValve):
    partial = True
    EDGES = _FOUR_EDGES
    P = HydraulicPort("supply")
    T = HydraulicPort("tank")
    A = HydraulicPort("consumer A (extends a cylinder on its cap side for x > 0)")
    B = HydraulicPort("consumer B")
    q_PA = Variable(0.0, nominal=1e-4, unit="m^3/s", description="flow P -> A")
    q_BT = Variable(0.0, nominal=1e-4, unit="m^3/s", description="flow B -> T")
    q_PB = Variable(0.0, nominal=1e-4, unit="m^3/s", description="flow P -> B")
    q_AT = Variable(0.0, nominal=1e-4, unit="m^3/s", description="flow A -> T")


_COMMON_DOC = """
    Ports
    -----
{ports}
    u : RealInput
        Spool command, normalized by the stroke{range}: the position itself with ``spool="signal"``,
        the set point of the spool dynamics with ``spool="dynamics"``.

    Parameters
    ----------
    Q_nom : float
        ``sizing="datasheet"``: rated flow of one fully open edge at ``dp_nom`` [m^3/s], > 0,
        default 6.667e-4 (40 l/min) [R].
    dp_nom : float
        ``sizing="datasheet"``: pressure drop per edge of the rating [Pa], > 0, default 35e5.
    w, x_max, alpha_d : float
        ``sizing="geometry"``: area gradient [m^2/m = m], > 0, default 0.02 (pi*D of a 6.4 mm
        spool); stroke [m], > 0, default 5e-4; discharge coefficient [-], default 0.6 [R].
{laps}    w_v, zeta_v : float
        ``spool="dynamics"``: bandwidth (frequency at -90 degrees) [rad/s], > 0, default
        {w_v}; damping ratio [-], >= 0, default {zeta_v} [R].
    dp_t : float
        Transition pressure of the regularized root ``dp/(dp^2 + dp_t^2)^(1/4)`` [Pa], > 0, default 1e3.
    G_leak : float
        Laminar leakage conductance of every edge [m^3/(s Pa)], >= 0, default 0 (no leakage). A
        datasheet's internal leakage ``Q_L`` at supply pressure ``p_s`` (A, B blocked, centred)
        is ``G_leak = Q_L/p_s`` for a closed-centre 4/3 valve (two paths of two edges in series).

    Other Parameters
    ----------------
{options}    spool : {{"signal", "dynamics"}}
        Constructor option, default "{spool}".
    sizing : {{"datasheet", "geometry"}}
        Constructor option, default "datasheet".
    x : float
        Variable: normalized spool position [-] (a state, with ``v`` [1/s], with ``spool="dynamics"``).
{flows}"""

_FOUR_PORTS = """    P, T, A, B : HydraulicPort
        Supply, tank, consumers; flows positive into the valve."""

_FOUR_LAPS = """    lap_PA, lap_PB, lap_AT, lap_BT : float
        Normalized laps of the edges [-], < 1 (> 0 overlap, < 0 underlap); defaults by centre type:
        closed 0.1 each; open -0.1 each; tandem 0.1 each; float 0.1 (P -> A, P -> B) and -0.1
        (A -> T, B -> T) [R].
    x_centre, k_centre : float
        ``centre="tandem"``: travel [-] at which the centre path P -> T closes, > 0, default 0.15;
        its full area relative to one edge [-], > 0, default 1.
"""

_FOUR_FLOWS = """    q_PA, q_BT, q_PB, q_AT : float
        Variables: edge flows [m^3/s] (and ``q_PT`` of the tandem centre path)."""

_CENTRE_OPTION = """    centre : {"closed", "open", "tandem", "float"}
        Constructor option, default "closed": which edges are open at ``x = 0`` (closed O: none;
        open H: all; tandem: the centre path P -> T; float: A -> T and B -> T).
"""


class DirectionalValve43(_FourWay):
    __doc__ = ("4/3 directional valve with a choice of centre, rated from a datasheet or sized from the "
               "geometry (reference fluid-power.md [R]; see :mod:`hydronet.components.directional`).\n\n"
               "    ``x = +1``: P -> A, B -> T; ``x = -1``: P -> B, A -> T; ``x = 0``: the centre. Each "
               "edge passes\n    ``q = Q_nom*a_e(x)*reg_root(dp, dp_t)/sqrt(dp_nom) + G_leak*dp`` "
               "(datasheet sizing),\n    ``a_e = clip((direction*x - lap)/(1 - lap), 0, 1)``.\n"
               + _COMMON_DOC.format(ports=_FOUR_PORTS, range=" (-1..1)", laps=_FOUR_LAPS, w_v="188.5 (30 Hz)",
                                    zeta_v="0.8", options=_CENTRE_OPTION, spool="signal", flows=_FOUR_FLOWS))

    options = {"centre": CENTRES, "spool": SPOOLS, "sizing": SIZINGS}
    defaults = {"centre": "closed", "spool": "signal", "sizing": "datasheet"}


class ProportionalValve43(DirectionalValve43):
    __doc__ = ("Proportional 4/3 valve: :class:`DirectionalValve43` whose spool follows the command with "
               "second-order dynamics by default\n    (``spool=\"dynamics\"``, 30 Hz at -90 degrees, "
               "damping 0.8, closed centre with 10 % overlap [R]).\n"
               + _COMMON_DOC.format(ports=_FOUR_PORTS, range=" (-1..1)", laps=_FOUR_LAPS, w_v="188.5 (30 Hz)",
                                    zeta_v="0.8", options=_CENTRE_OPTION, spool="dynamics", flows=_FOUR_FLOWS))

    defaults = {"centre": "closed", "spool": "dynamics", "sizing": "datasheet"}


class ServoValve43(CriticalCentre, _FourWay):
    __doc__ = ("Servo valve: 4/3 with zero lap on all four edges (critical centre), so the flow gain is "
               "constant through null:\n    ``q = Q_nom*x*sqrt(dp/dp_nom)`` on the open edges; spool "
               "dynamics by default (120 Hz at -90 degrees, damping 0.7 [R]).\n"
               "    A datasheet rating at 70 bar valve drop is ``dp_nom = 35e5`` per edge.\n"
               + _COMMON_DOC.format(ports=_FOUR_PORTS, range=" (-1..1)",
                                    laps="    lap_PA, lap_PB, lap_AT, lap_BT : float\n        Normalized laps "
                                         "[-], < 1, default 0 (critical centre).\n",
                                    w_v="754 (120 Hz)", zeta_v="0.7", options="", spool="dynamics",
                                    flows=_FOUR_FLOWS))

    options = {"spool": SERVO_SPOOLS, "sizing": SIZINGS}
    defaults = {"spool": "dynamics", "sizing": "datasheet"}


class _TwoPosition:
    """Spool coordinate of a two-position valve: ``0..1`` mapped onto the 4/3 coordinate ``2*x - 1``."""

    def spool_coordinate(self) -> Any:
        return 2.0 * self.x - 1.0


class DirectionalValve42(_TwoPosition, _FourWay):
    __doc__ = ("4/2 directional valve (two positions): ``x = 0`` (spring position) P -> B, A -> T; ``x = 1`` "
               "P -> A, B -> T.\n\n    The edges are those of the 4/3 valve at the coordinate ``2*x - 1``; "
               "with the default zero laps every edge\n    is closed for an instant at ``x = 0.5`` "
               "(negative laps: an open crossover).\n"
               + _COMMON_DOC.format(ports=_FOUR_PORTS, range=" (0..1)",
                                    laps="    lap_PA, lap_PB, lap_AT, lap_BT : float\n        Normalized laps "
                                         "[-] in the coordinate 2*x - 1, < 1, default 0.\n",
                                    w_v="188.5 (30 Hz)", zeta_v="0.8", options="", spool="signal",
                                    flows=_FOUR_FLOWS))

    options = {"spool": SPOOLS, "sizing": SIZINGS}
    defaults = {"spool": "signal", "sizing": "datasheet"}
    lap_PA = _lap(0.0, "P -> A")
    lap_PB = _lap(0.0, "P -> B")
    lap_AT = _lap(0.0, "A -> T")
    lap_BT = _lap(0.0, "B -> T")


class DirectionalValve32(_TwoPosition, _DirectionalValve):
    __doc__ = ("3/2 directional valve (two positions): ``x = 0`` (spring position) A -> T with P blocked; "
               "``x = 1`` P -> A with T blocked.\n\n    (Normally open: drive it with ``1 - u``.) The two "
               "edges are those of the 4/3 valve at the coordinate ``2*x - 1``.\n"
               + _COMMON_DOC.format(ports="    P, A, T : HydraulicPort\n        Supply, consumer, tank; "
                                          "flows positive into the valve.", range=" (0..1)",
                                    laps="    lap_PA, lap_AT : float\n        Normalized laps [-] in the "
                                         "coordinate 2*x - 1, < 1, default 0.\n",
                                    w_v="188.5 (30 Hz)", zeta_v="0.8", options="", spool="signal",
                                    flows="    q_PA, q_AT : float\n        Variables: edge flows [m^3/s]."))

    options = {"spool": SPOOLS, "sizing": SIZINGS}
    defaults = {"spool": "signal", "sizing": "datasheet"}
    EDGES = (("PA", "P", "A", 1, "lap_PA"), ("AT", "A", "T", -1, "lap_AT"))
    P = HydraulicPort("supply")
    A = HydraulicPort("consumer")
    T = HydraulicPort("tank")
    lap_PA = _lap(0.0, "P -> A")
    lap_AT = _lap(0.0, "A -> T")
    q_PA = Variable(0.0, nominal=1e-4, unit="m^3/s", description="flow P -> A")
    q_AT = Variable(0.0, nominal=1e-4, unit="m^3/s", description="flow A -> T")
