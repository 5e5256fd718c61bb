"""Declarations a component makes as class attributes: ``Parameter`` and ``Variable``.

A declaration is a descriptor. On a bound component (inside ``equations()``) it returns the
CasADi symbol of that instance; outside, it returns the numeric value (parameters) or the start
value (variables) of the instance, so ``vol.V`` reads naturally in user code either way.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..errors import ModelError

__all__ = ["Parameter", "Variable"]


def _number(value: Any, what: str, field: str) -> float:
    """``float(value)``, or a ModelError naming the declaration and the field."""
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ModelError(f"{what}: {field} must be a number, got {value!r}") from None


class _Declaration:
    """Shared descriptor machinery: name assignment and symbol/value lookup."""

    name: str = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def _symbol(self, instance: Any):
        from .context import binding
        b = binding(instance)
        if b is None:
            return None
        return b.symbols[self.name]


class Parameter(_Declaration):
    """A model parameter: a constant of the simulation, symbolic in the compiled functions.

    Changing a parameter (``simulate(..., params={path: value})``) never recompiles.

    Parameters
    ----------
    value : float
        Default value, in SI units.
    unit : str
        Unit text, e.g. ``"m^3"``; written to results and FMU model descriptions.
    bounds : tuple of (float or None, float or None)
        Closed physical range ``(low, high)``; None means unbounded on that side.
    positive : bool
        Require ``value > 0`` (strictly); for volumes, areas, masses.
    description : str
        One line saying what the parameter is.
    """

    def __init__(self, value: float, unit: str = "1", *, bounds: tuple[float | None, float | None] = (None, None),
                 positive: bool = False, description: str = "") -> None:
        self.value = _number(value, "Parameter", "default value")
        self.unit = unit
        self.bounds = bounds
        self.positive = positive
        self.description = description

    def violation(self, value: float) -> str | None:
        """Return why ``value`` is outside the range, or None when it is acceptable."""
        if not math.isfinite(value):
            return f"must be finite, got {value!r}"
        lo, hi = self.bounds
        if self.positive and not value > 0:
            return f"must be > 0, got {value!r}"
        if lo is not None and value < lo:
            return f"must be >= {lo!r}, got {value!r}"
        if hi is not None and value > hi:
            return f"must be <= {hi!r}, got {value!r}"
        return None

    def __get__(self, instance: Any, owner: type | None = None):
        if instance is None:
            return self
        sym = self._symbol(instance)
        if sym is not None:
            return sym
        return instance._param_values[self.name]

    def __set__(self, instance: Any, value: float) -> None:
        instance.set_parameter(self.name, value)

    def __repr__(self) -> str:
        return f"Parameter({self.value!r}, unit={self.unit!r})"


class Variable(_Declaration):
    """A time-varying unknown of a component.

    Parameters
    ----------
    start : float
        Start value: the initial condition of a state, the first guess of an algebraic variable.
    fixed : bool or None
        Whether the start is imposed at initialization. A plain start (``init="start"``) uses
        every state's start value. In a steady-state start (``init="steady"``,
        :func:`hydronet.steady_state`) states with ``fixed=True`` keep their start and their
        derivative equation is dropped; the others (None, the default, or False) are solved for.
    nominal : float
        Typical magnitude; the solvers integrate ``value / nominal`` so one tolerance fits all.
    unit : str
        Unit text.
    description : str
        One line saying what the variable is.
    """

    def __init__(self, start: float = 0.0, *, fixed: bool | None = None, nominal: float = 1.0,
                 unit: str = "1", description: str = "") -> None:
        nominal = _number(nominal, "Variable", "nominal")
        if not (nominal > 0 and math.isfinite(nominal)):
            raise ModelError(f"Variable: nominal must be a finite number > 0 (a typical magnitude), got {nominal!r}")
        self.start = _number(start, "Variable", "start")
        self.fixed = fixed
        self.nominal = nominal
        self.unit = unit
        self.description = description

    def __get__(self, instance: Any, owner: type | None = None):
        if instance is None:
            return self
        sym = self._symbol(instance)
        if sym is not None:
            return sym
        return instance._start_values[self.name]

    def __set__(self, instance: Any, value: float) -> None:
        instance.set_start(self.name, value)

    def __repr__(self) -> str:
        return f"Variable(start={self.start!r}, unit={self.unit!r})"


@dataclass(frozen=True)
class VariableInfo:
    """A flattened variable: its dotted path and declaration data."""

    path: str
    start: float
    fixed: bool | None
    nominal: float
    unit: str
    description: str
    kind: str  # "internal", "across", "through", "input", "output"
    owner: str  # component path
