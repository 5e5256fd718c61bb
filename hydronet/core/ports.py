"""Connectors. A port declaration on a component class becomes a ``Port`` on each instance.

Sign conventions (see README): hydraulic flow ``q`` [m^3/s] and flange force ``f`` [N] are
positive INTO the component; ``p`` [Pa] and ``s`` [m] are the across variables.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

__all__ = ["PortKind", "HydraulicPort", "Flange", "RotationalFlange", "RealInput", "RealOutput", "Port"]


@dataclass(frozen=True)
class PortVariable:
    """One variable of a port kind."""

    name: str
    role: str  # "across", "through", "input", "output"
    unit: str
    nominal: float
    start: float = 0.0


@dataclass(frozen=True)
class PortKind:
    """What a connector carries; ports connect only to ports of the same kind."""

    name: str
    variables: tuple[PortVariable, ...]
    #: signal ports carry one causal value whose path is the port path itself
    signal: bool = False


HYDRAULIC = PortKind("hydraulic", (PortVariable("p", "across", "Pa", 1e5, 1e5),
                                   PortVariable("q", "through", "m^3/s", 1e-4)))
TRANSLATIONAL = PortKind("translational", (PortVariable("s", "across", "m", 1e-3),
                                           PortVariable("f", "through", "N", 1.0)))
ROTATIONAL = PortKind("rotational", (PortVariable("phi", "across", "rad", 1.0),
                                     PortVariable("tau", "through", "N*m", 1.0)))
SIGNAL_IN = PortKind("signal", (PortVariable("", "input", "1", 1.0),), signal=True)
SIGNAL_OUT = PortKind("signal", (PortVariable("", "output", "1", 1.0),), signal=True)


class PortDeclaration:
    """Class-attribute declaration of a port; see the concrete kinds below."""

    kind: PortKind

    def __init__(self, description: str = "", *, unit: str | None = None, start: float | None = None,
                 nominal: float | None = None) -> None:
        self.description = description
        self.unit = unit
        self.start = start
        self.nominal = nominal
        self.name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, instance: Any, owner: type | None = None):
        if instance is None:
            return self
        return instance._ports[self.name]

    def variables(self) -> tuple[PortVariable, ...]:
        """The port kind's variables with this declaration's unit, start and nominal applied."""
        out = []
        for v in self.kind.variables:
            out.append(PortVariable(v.name, v.role, self.unit or v.unit,
                                    self.nominal if self.nominal is not None else v.nominal,
                                    self.start if self.start is not None else v.start))
        return tuple(out)


class HydraulicPort(PortDeclaration):
    """Hydraulic port: pressure ``p`` [Pa] and volume flow ``q`` [m^3/s], positive into the component."""

    kind = HYDRAULIC


class Flange(PortDeclaration):
    """1-D translational flange: position ``s`` [m] and force ``f`` [N], positive into the component."""

    kind = TRANSLATIONAL


class RotationalFlange(PortDeclaration):
    """1-D rotational flange (shaft): angle ``phi`` [rad] and torque ``tau`` [N m], positive into the component."""

    kind = ROTATIONAL


class RealInput(PortDeclaration):
    """Causal real input; its value is the port itself (``self.u`` in expressions)."""

    kind = SIGNAL_IN


class RealOutput(PortDeclaration):
    """Causal real output; its value is the port itself (``self.y`` in expressions)."""

    kind = SIGNAL_OUT


class Port:
    """A port on a component instance.

    Attribute access gives the port's variables (``port.p``, ``port.q``); while the owning
    component is bound they are CasADi symbols. A signal port behaves as its own value in
    expressions (it implements ``__SX__`` and arithmetic).
    """

    def __init__(self, owner: Any, declaration: PortDeclaration) -> None:
        self.owner = owner
        self.declaration = declaration
        self.name = declaration.name
        self.kind = declaration.kind

    # -- identity --------------------------------------------------------------------------
    @property
    def path(self) -> str:
        """Dotted path of the port (component path + port name)."""
        from .context import path_of
        base = path_of(self.owner) or type(self.owner).__name__
        return f"{base}.{self.name}"

    def __repr__(self) -> str:
        return f"<{self.kind.name} port {self.path}>"

    def variable_path(self, var: str) -> str:
        """Path of port variable ``var`` (the port path itself for signals)."""
        return self.path if self.kind.signal else f"{self.path}.{var}"

    # -- symbols ---------------------------------------------------------------------------
    def __getattr__(self, item: str):
        kind = self.__dict__.get("kind")
        syms = self._symbols if kind is not None else None
        if kind is not None and not kind.signal and item in {v.name for v in kind.variables}:
            if syms is None:
                raise AttributeError(f"port {self.path}: '{item}' is symbolic only while the circuit compiles")
            return syms[item]
        raise AttributeError(item)

    @property
    def _symbols(self) -> dict[str, ca.SX] | None:
        """This port's symbols in the active compile (None outside one)."""
        from .context import binding
        b = binding(self.__dict__["owner"])
        return None if b is None else b.ports[self.__dict__["name"]]

    @property
    def value(self) -> ca.SX:
        """The signal value (signal ports only)."""
        if not self.kind.signal:
            raise AttributeError(f"port {self.path} is not a signal port; use .p/.q or .s/.f")
        if self._symbols is None:
            raise AttributeError(f"port {self.path} is symbolic only while the circuit compiles")
        return self._symbols[""]

    def __SX__(self) -> ca.SX:
        return self.value

    # arithmetic so that a signal port reads as a number in equations
    def __add__(self, o): return self.value + _sx(o)
    def __radd__(self, o): return _sx(o) + self.value
    def __sub__(self, o): return self.value - _sx(o)
    def __rsub__(self, o): return _sx(o) - self.value
    def __mul__(self, o): return self.value * _sx(o)
    def __rmul__(self, o): return _sx(o) * self.value
    def __truediv__(self, o): return self.value / _sx(o)
    def __rtruediv__(self, o): return _sx(o) / self.value
    def __pow__(self, o): return self.value ** _sx(o)
    def __neg__(self): return -self.value
    def __pos__(self): return self.value


def _sx(o: Any):
    return o.__SX__() if hasattr(o, "__SX__") else o
