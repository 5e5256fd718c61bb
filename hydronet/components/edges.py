"""Valve control edges of thesis chapter 2: rectangular, triangular-notch and circular-notch edges,
with or without the leakage model, overlap, opening direction and flow reversal (reference 2.2-2.5).

An edge is a two-port with flow ``q`` from ``a`` (the high-pressure side when it opens) to ``b``,
``q = law(x, p_a, p_b)`` with the laws of :mod:`hydronet.components.edge_laws` evaluated at the
opening coordinate ``s = direction*x - u``. The spool displacement ``x`` comes from a flange (the
default, ``position="flange"``: connect it to a spool mass; the edge exerts no force, flow forces
are neglected as in the thesis) or from a signal (``position="signal"``: input ``x`` [m]).

The geometry mixins (``RectangularGeometry`` ...) hold the geometry parameters and the call of the
flow law; the spool valves of :mod:`hydronet.components.valves` reuse them for their two edges.
"""
from __future__ import annotations

import math
import threading
from typing import Any, ClassVar, Iterable

import casadi as ca

from ..core import Eq, Flange, Parameter, RealInput, Require
from ..errors import ParameterError
from . import edge_laws
from .base import HydraulicTwoPort
from .resistances import require_eccentricity, require_viscosity

__all__ = ["RectangularEdge", "TriangularEdge", "CircularEdge", "RectangularGeometry", "TriangularGeometry",
           "CircularGeometry", "GEOMETRIES", "POSITIONS", "Configurable", "FlangePosition", "SignalPosition",
           "leakage_flag"]


# --------------------------------------------------------------------------------------------
# constructor options that change ports or parameters: one cached subclass per combination

_VARIANTS: dict[tuple[type, tuple[type, ...]], type] = {}
_ORIGIN: dict[type, tuple[type, tuple[type, ...]]] = {}
_VARIANT_LOCK = threading.Lock()


def _variant(cls: type, mixins: tuple[type, ...]) -> type:
    """The cached subclass of ``cls`` with ``mixins`` (created once, thread-safe)."""
    key = (cls, mixins)
    with _VARIANT_LOCK:
        if key not in _VARIANTS:
            var = type(cls.__name__, (*mixins, cls), {
                "_is_variant": True, "__module__": cls.__module__, "__qualname__": cls.__qualname__,
                "__doc__": cls.__doc__})
            _VARIANTS[key] = var
            _ORIGIN[var] = key
        return _VARIANTS[key]


def _rebuild(cls: type, mixins: tuple[type, ...]) -> Any:
    """Unpickling helper: an empty instance of the variant (its ``__dict__`` is restored after)."""
    return object.__new__(_variant(cls, mixins))


class Configurable:
    """Mixin for components whose ports or parameters depend on constructor options.

    ``options`` maps an option name to ``{value: mixin class}``; constructing the class returns an
    instance of a cached subclass that adds the chosen mixins (so ``isinstance`` with the base holds
    and every instance of one combination shares its declarations).
    """

    options: ClassVar[dict[str, dict[str, type]]] = {}
    defaults: ClassVar[dict[str, str]] = {}

    def __new__(cls, *args: Any, **kwargs: Any):
        if cls.__dict__.get("_is_variant", False):
            return object.__new__(cls)
        mixins = []
        for name, table in cls.options.items():
            value = kwargs.get(name, cls.defaults[name])
            if not isinstance(value, str) or value not in table:
                raise ParameterError(f"{cls.__name__}: {name} must be one of {', '.join(map(repr, table))}, "
                                     f"got {value!r}")
            mixins.append(table[value])
        return object.__new__(_variant(cls, tuple(mixins)))

    def __reduce_ex__(self, protocol: int):
        # a variant class is not importable by name: pickle its base class and mixins instead
        base, mixins = _ORIGIN[type(self)]
        return (_rebuild, (base, mixins), self.__dict__)

    def __init__(self, **kwargs: Any) -> None:
        for name in self.options:
            kwargs.pop(name, None)      # consumed by __new__: the class already carries the choice
        super().__init__(**kwargs)


class FlangePosition:
    """Spool displacement from a flange; the edge exerts no force on it (flow forces neglected)."""

    position = "flange"
    flange = Flange("spool: position s is the displacement x; no reaction force")

    def spool_position(self) -> Any:
        return self.flange.s

    def position_equations(self) -> list[Eq]:
        return [Eq(self.flange.f, 0)]


class SignalPosition:
    """Spool displacement from a signal input ``x`` [m]."""

    position = "signal"
    x = RealInput("spool displacement [m]", unit="m", nominal=1e-3)

    def spool_position(self) -> Any:
        return self.x.value

    def position_equations(self) -> list[Eq]:
        return []


POSITIONS = {"flange": FlangePosition, "signal": SignalPosition}


# --------------------------------------------------------------------------------------------
# geometries (reference 2.2-2.4); defaults from thesis Table 2.1


class _EdgeGap:
    """Gap and regularization parameters shared by every geometry; ``self.leakage`` is structural."""

    uses_fluid = True
    leakage: bool = True
    dr = Parameter(15e-6, "m", positive=True, description="radial clearance (gap height)")
    ecc = Parameter(0.0, "m", bounds=(0.0, None), description="spool eccentricity (leakage gap)")
    dp_t = Parameter(1e3, "Pa", positive=True, description="transition pressure of the regularized root")

    def law_options(self, u: Any, direction: int) -> dict[str, Any]:
        fl = self.fluid
        return dict(u=u, direction=direction, gamma_F=fl.gamma(), leakage=self.leakage, dr=self.dr,
                    eta=fl.viscosity(), ecc=self.ecc, dp_t=self.dp_t)

    def gap_constraints(self) -> list[Require]:
        if not self.leakage:
            return []
        return [require_eccentricity(self), require_viscosity(self, "dr", "the leakage model (leakage=True)")]

    def geometry_constraints(self) -> list[Require]:
        return self.gap_constraints()

    def edge_flow(self, x: Any, p_high: Any, p_low: Any, u: Any, direction: int) -> Any:
        """Flow law of the geometry (abstract: each geometry mixin defines it)."""
        raise NotImplementedError(f"{type(self).__name__} must define edge_flow()")


def require_integer(value: Any, parameter: str, what: str) -> Require:
    """``value`` (a parameter symbol) must be a whole number."""
    return Require(value == ca.floor(value + 0.5), parameter,
                   f"the number of {what} must be an integer, got {{{parameter}!r}}")


class RectangularGeometry(_EdgeGap):
    """Full circumferential edge (reference 2.2 [T]): ``b_Reg = pi*D``; ideal ``q = gamma_F*b_Reg*s*sqrt(dp)``;
    with leakage the generic leakage (reference 2.1) with ``l_LL = -s`` when covered, the truncated cone ``b_Reg*sqrt(s^2 + dr^2)``
    when open."""

    geometry = "rectangular"
    D = Parameter(0.01, "m", positive=True, description="bore diameter (b_Reg = pi*D)")

    def edge_flow(self, x: Any, p_high: Any, p_low: Any, u: Any, direction: int) -> Any:
        return edge_laws.rectangular_flow(x, p_high, p_low, d=self.D, **self.law_options(u, direction))


class TriangularGeometry(_EdgeGap):
    """``n_N`` triangular notches of base width ``a4`` and length ``b4`` (reference 2.3 [T]):
    ideal ``0.5*gamma_F*n_N*(a4/b4)*s^2*sqrt(dp)`` up to ``s = b4``, then the full edge; with leakage
    the circumference-averaged gap and the tilted-triangle areas of the reference."""

    geometry = "triangular"
    D = Parameter(0.01, "m", positive=True, description="bore diameter (b_Reg = pi*D)")
    a4 = Parameter(0.002, "m", positive=True, description="notch width at its base")
    b4 = Parameter(0.002, "m", positive=True, description="axial notch length")
    n_N = Parameter(4.0, "1", bounds=(1.0, None), description="number of notches")

    def geometry_constraints(self) -> list[Require]:
        return [*super().geometry_constraints(), require_integer(self.n_N, "n_N", "notches"),
                Require(self.n_N * self.a4 <= math.pi * self.D, "a4",
                        "the notches do not fit on the circumference: n_N*a4 = {n_N*a4:.6g} m > pi*D = {pi*D:.6g} m",
                        show={"n_N*a4": self.n_N * self.a4, "pi*D": math.pi * self.D})]

    def edge_flow(self, x: Any, p_high: Any, p_low: Any, u: Any, direction: int) -> Any:
        return edge_laws.triangular_flow(x, p_high, p_low, d=self.D, a4=self.a4, b4=self.b4, n_N=self.n_N,
                                         **self.law_options(u, direction))


class CircularGeometry(_EdgeGap):
    """``n_N`` circular notches (holes) of radius ``r`` (reference 2.4 [T], two factors corrected [I]):
    ideal ``n_N*gamma_F*A_seg(s)*sqrt(dp)``; with leakage the gap under the hole's projection up to
    ``s = r`` and the tilted segment area."""

    geometry = "circular"
    D = Parameter(0.01, "m", positive=True, description="bore diameter (checks that the holes fit)")
    r = Parameter(0.001, "m", positive=True, description="notch radius")
    n_N = Parameter(4.0, "1", bounds=(1.0, None), description="number of notches")

    def geometry_constraints(self) -> list[Require]:
        return [*super().geometry_constraints(), require_integer(self.n_N, "n_N", "notches"),
                Require(self.n_N * 2.0 * self.r <= math.pi * self.D, "r",
                        "the holes do not fit on the circumference: n_N*2*r = {n_N*2*r:.6g} m > pi*D = {pi*D:.6g} m",
                        show={"n_N*2*r": self.n_N * 2.0 * self.r, "pi*D": math.pi * self.D})]

    def edge_flow(self, x: Any, p_high: Any, p_low: Any, u: Any, direction: int) -> Any:
        return edge_laws.circular_flow(x, p_high, p_low, r=self.r, n_N=self.n_N, d=self.D,
                                       **self.law_options(u, direction))


GEOMETRIES = {"rectangular": RectangularGeometry, "triangular": TriangularGeometry, "circular": CircularGeometry}


def leakage_flag(owner: str, leakage: Any) -> bool:
    """The structural ``leakage`` option, refused unless a bool (the flow laws branch on it in Python)."""
    if not isinstance(leakage, bool):
        raise ParameterError(f"{owner}: leakage must be True or False, got {leakage!r}")
    return leakage


# --------------------------------------------------------------------------------------------
# the edge components


class _ControlEdge(Configurable, HydraulicTwoPort):
    """One control edge: ``q = law(x, p_a, p_b)`` at ``s = direction*x - u`` (reference 2.5)."""

    partial = True
    options = {"position": POSITIONS}
    defaults = {"position": "flange"}
    u = Parameter(5e-4, "m", bounds=(0.0, None), description="overlap (covered length at x = 0)")

    def __init__(self, *, leakage: bool = True, direction: int = 1, **kwargs: Any) -> None:
        self.leakage = leakage_flag(type(self).__name__, leakage)
        if direction not in (1, -1):
            raise ParameterError(f"{type(self).__name__}: direction must be +1 (opens with +x) or -1 "
                                 f"(opens with -x), got {direction!r}")
        self.direction = direction
        super().__init__(**kwargs)

    def opening(self) -> Any:
        """Opening coordinate s = direction*x - u [m]; the edge is covered for s < 0."""
        return self.direction * self.spool_position() - self.u

    def constraints(self) -> list[Require]:
        return self.geometry_constraints()

    def flow_equation(self) -> Eq:
        return Eq(self.flow(), self.edge_flow(self.spool_position(), self.a.p, self.b.p, self.u, self.direction))

    def equations(self) -> Iterable[Eq]:
        return [*super().equations(), *self.position_equations()]


_EDGE_DOC = """

    Ports
    -----
    a, b : HydraulicPort
        Flow positive from a to b; ``a`` is the high-pressure side of the opening edge. The flow
        reverses with ``p_a - p_b``, regularized at ``dp = 0`` over ``dp_t``.
    flange : Flange
        With ``position="flange"`` (default): the spool, position ``s`` = displacement x [m].
    x : RealInput
        With ``position="signal"``: spool displacement [m].

    Parameters
    ----------
    u : float
        Overlap [m], >= 0, default 5e-4 (Table 2.1).
{geometry}    dr : float
        Radial clearance [m], > 0, default 15e-6 (Table 2.1); used with ``leakage=True``.
    ecc : float
        Spool eccentricity [m] in [0, dr], default 0 (extension: scales the laminar gap).
    dp_t : float
        Transition pressure of the regularized root at ``dp = 0`` [Pa], > 0, default 1e3 [R].

    Other Parameters
    ----------------
    position : {{"flange", "signal"}}
        Constructor option: where the spool displacement comes from.
    leakage : bool
        Constructor option, default True: the thesis' leakage model (smooth at the closing point,
        needs a fluid viscosity > 0); False: the ideal edge (zero flow when covered).
    direction : {{1, -1}}
        Constructor option: +1 opens with increasing x, -1 with decreasing x (``x -> -x``).
"""

_D_DOC = """    D : float
        Bore diameter [m], > 0, default 0.01 (Table 2.1); ``b_Reg = pi*D``.
"""


class RectangularEdge(RectangularGeometry, _ControlEdge):
    __doc__ = ("Rectangular (full circumferential) control edge, reference 2.2 [T]."
               + _EDGE_DOC.format(geometry=_D_DOC))


class TriangularEdge(TriangularGeometry, _ControlEdge):
    __doc__ = ("Control edge with ``n_N`` triangular notches, reference 2.3 [T]."
               + _EDGE_DOC.format(geometry=_D_DOC + """    a4 : float
        Notch width at its base [m], > 0, default 0.002; ``n_N*a4 <= pi*D``.
    b4 : float
        Axial notch length [m], > 0, default 0.002.
    n_N : float
        Number of notches (integer >= 1), default 4 [I].
"""))


class CircularEdge(CircularGeometry, _ControlEdge):
    __doc__ = ("Control edge with ``n_N`` circular notches, reference 2.4 [T] with two factors corrected [I]."
               + _EDGE_DOC.format(geometry="""    D : float
        Bore diameter [m], > 0, default 0.01; only checks ``n_N*2*r <= pi*D``.
    r : float
        Notch radius [m], > 0, default 0.001 (Table 2.1).
    n_N : float
        Number of notches (integer >= 1), default 4 [I].
"""))
