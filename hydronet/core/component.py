"""``Component``: a Modelica-style model declared by class attributes, and ``Eq``.

A component class declares ``Parameter``, ``Variable`` and port attributes and implements
``equations()``. Subclasses inherit every declaration and may extend ``equations()`` through
``super()`` (the Modelica ``extends``); a base class with ``partial = True`` is not balanced on
its own.
"""
from __future__ import annotations

import functools
import inspect
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

import casadi as ca

from ..errors import ModelError, ParameterError
from .declarations import Parameter, Variable
from .ports import Port, PortDeclaration
from .context import Binding, binding, path_of

__all__ = ["Component", "Eq", "Binding", "Require"]


class Eq:
    """An equation ``lhs == rhs``, stored as the residual ``lhs - rhs``.

    Parameters
    ----------
    lhs, rhs : expression
        CasADi expressions (or numbers, or signal ports).
    """

    __slots__ = ("residual", "origin")

    def __init__(self, lhs: Any, rhs: Any = 0.0) -> None:
        sides = []
        for name, side in (("left", lhs), ("right", rhs)):
            side = side.__SX__() if hasattr(side, "__SX__") else side
            try:
                sides.append(ca.SX(side))
            except (TypeError, NotImplementedError, RuntimeError):   # SWIG's "no matching overload" is a NotImplementedError
                raise ModelError(f"Eq: the {name} side must be a number or a CasADi expression of the "
                                 f"component's symbols, got {type(side).__name__} {side!r}") from None
        shapes = [sd.shape for sd in sides]
        if any(sd.numel() != 1 for sd in sides):
            raise ModelError(f"Eq needs scalar sides, got shapes {shapes[0]} (left) and {shapes[1]} (right); "
                             "write one Eq per element")
        r = sides[0] - sides[1]
        self.residual: ca.SX = r
        self.origin: str = ""

    def __repr__(self) -> str:
        return f"Eq({self.residual} == 0)" + (f" [{self.origin}]" if self.origin else "")


class Component:
    """Base class of every model component.

    Parameters and variable start values are set by keyword: ``Volume(V=1e-4, p0=2e5)``.
    A keyword ``fluid=`` gives a hydraulic component its own fluid instead of the circuit's;
    ``units={"y": "N"}`` sets the unit of port variables of this instance (a signal used as a force).
    """

    #: True for a base class that is not balanced alone (a two-port partial, say)
    partial: bool = True
    #: True when equations() use ``self.fluid``
    uses_fluid: bool = False
    #: local variables (``"v"``, ``"port.p"``) to keep as states when aliases merge (Modelica's
    #: stateSelect=prefer): a Volume's pressure rather than a connected port's
    prefer_states: tuple[str, ...] = ()

    _parameters: dict[str, Parameter]
    _variables: dict[str, Variable]
    _port_decls: dict[str, PortDeclaration]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "partial" not in cls.__dict__:
            cls.partial = False
        params: dict[str, Parameter] = {}
        variables: dict[str, Variable] = {}
        ports: dict[str, PortDeclaration] = {}
        for klass in reversed(cls.__mro__):
            for name, attr in klass.__dict__.items():
                if isinstance(attr, Parameter):
                    params[name] = attr
                elif isinstance(attr, Variable):
                    variables[name] = attr
                elif isinstance(attr, PortDeclaration):
                    ports[name] = attr
        cls._parameters, cls._variables, cls._port_decls = params, variables, ports
        if "__init__" in cls.__dict__:
            cls.__init__ = _naming_bad_starts(cls.__dict__["__init__"], cls.__name__)

    def __init__(self, **kwargs: Any) -> None:
        self._param_values = {n: p.value for n, p in self._parameters.items()}
        self._start_values = {n: v.start for n, v in self._variables.items()}
        self._ports = {n: Port(self, d) for n, d in self._port_decls.items()}
        self._explicit_starts: set[str] = set()
        self._name: str | None = None       # the name it was added under (set by Circuit.add)
        self._own_fluid = kwargs.pop("fluid", None)
        #: per-instance units of port variables ('y', 'port.p'), e.g. a Step used as a force in N
        self._units: dict[str, str] = {}
        for local, unit in (kwargs.pop("units", None) or {}).items():
            self.set_unit(local, unit)
        for key, value in kwargs.items():
            if key in self._parameters:
                self.set_parameter(key, value)
            elif key in self._variables:
                self.set_start(key, value)
            else:
                from ..util import suggest
                known = list(self._parameters) + list(self._variables)
                raise ParameterError(f"{type(self).__name__}: unknown parameter or variable '{key}'"
                                     f"{suggest(key, known)}")

    # -- values ----------------------------------------------------------------------------
    def set_parameter(self, name: str, value: float) -> None:
        """Set a parameter's value on this instance (checked for range at compile time)."""
        if name not in self._parameters:
            from ..util import suggest
            raise ParameterError(f"{type(self).__name__}: no parameter '{name}'{suggest(name, list(self._parameters))}")
        try:
            self._param_values[name] = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{type(self).__name__}.{name}: expected a number, got {value!r}") from None

    def set_start(self, name: str, value: float) -> None:
        """Set a variable's start value on this instance."""
        known = list(self._variables) + [f"{pn}.{v.name}" if v.name else pn
                                         for pn, d in self._port_decls.items() for v in d.variables()]
        if name not in known:
            from ..util import suggest
            raise ParameterError(f"{type(self).__name__}: no variable '{name}'{suggest(name, known)}")
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise _BadStart(f"{type(self).__name__}.{name}: start value must be a number, got {value!r}",
                            value, name) from None
        if not math.isfinite(number):
            raise _BadStart(f"{type(self).__name__}.{name}: start value must be finite, got {value!r}", value, name)
        self._start_values[name] = number
        self._explicit_starts.add(name)

    def set_unit(self, name: str, unit: str) -> None:
        """Unit text of a port variable of this instance (``"y"``, ``"port.p"``) in results and FMUs."""
        known = [f"{pn}.{v.name}" if v.name else pn for pn, d in self._port_decls.items() for v in d.variables()]
        if name not in known:
            from ..util import suggest
            raise ParameterError(f"{type(self).__name__}: no port variable '{name}'{suggest(name, known)}")
        self._units[name] = str(unit)

    @property
    def fluid(self):
        """The fluid this component uses: its own (``fluid=``) or, while compiling, the circuit's."""
        b = binding(self)
        if b is not None and b.fluid is not None:
            return b.fluid
        return self._own_fluid

    @property
    def parameters(self) -> dict[str, float]:
        """Current parameter values of this instance, by local name."""
        return dict(self._param_values)

    # -- hooks for subclasses --------------------------------------------------------------
    def start_of(self, name: str, default: float) -> float:
        """Start value of local variable or port variable ``name`` ('x' or 'port.p')."""
        return self._start_values.get(name, default)

    def equations(self) -> Iterable[Eq]:
        """Return the component's equations; port flows count as given by the connections."""
        return []

    def constraints(self) -> Iterable["Require"]:
        """Relations between parameter values that must hold, as :class:`Require` objects.

        Called while the circuit compiles, so parameters (``self.eps``, ``self.fluid.eta``) are
        CasADi symbols: the conditions become one compiled function of the parameter vector,
        checked by ``System.param_vector`` for every override (and inside an exported FMU).
        """
        return []

    def breakpoints(self) -> list[Any]:
        """Times [s] at which this component's equations are non-smooth (input steps).

        Called while the circuit compiles: return expressions of parameters (``[self.t0]``) or
        numbers; they stay tunable (``System.breakpoints(p)`` evaluates them).
        """
        return []

    @property
    def path(self) -> str | None:
        """Path of this instance while its circuit compiles, else the name it was added under."""
        return path_of(self)

    def __repr__(self) -> str:
        where = f" at {self.path}" if self.path else ""
        return f"<{type(self).__name__}{where}>"


class _BadStart(ParameterError):
    """A start value that is not a finite number; carries the value so that a subclass'
    ``__init__`` keyword (``Volume(p0=...)``) can be named instead of the local variable."""

    def __init__(self, message: str, value: Any, local: str) -> None:
        super().__init__(message)
        self.value, self.local = value, local


def _naming_bad_starts(init: Callable, cls_name: str) -> Callable:
    """Wrap a component class' own ``__init__`` so that a bad start value given through one of its
    keywords (``Volume(p0="abc")``) is reported as ``Volume.p0`` rather than ``Volume.port.p``."""
    if getattr(init, "_names_bad_starts", False):
        return init

    @functools.wraps(init)
    def wrapper(self, *args: Any, **kwargs: Any) -> None:
        try:
            init(self, *args, **kwargs)
        except _BadStart as exc:
            try:
                bound = inspect.signature(init).bind_partial(self, *args, **kwargs).arguments
            except TypeError:
                raise exc from None
            for key, value in bound.items():
                if value is exc.value and key != exc.local and key not in ("self", "kwargs"):
                    what = str(exc).split(": ", 1)[1]
                    raise ParameterError(f"{cls_name}.{key}: {what} (the start of {exc.local})") from None
            raise
    wrapper._names_bad_starts = True  # type: ignore[attr-defined]
    return wrapper


@dataclass(frozen=True)
class Require:
    """A parameter relation a component needs (returned by ``Component.constraints``).

    Parameters
    ----------
    condition : casadi.SX
        Expression of parameters that is nonzero (true) when the values are acceptable, e.g.
        ``self.eps <= 0.1 * self.x_fill``.
    parameter : str
        Local name of the parameter the message blames.
    message : str
        Why the values are refused, as a ``str.format`` template over the component's local
        parameter names and its fluid's as ``fluid_<name>`` (``"{eps!r} m exceeds ..."``).
    show : dict of str to casadi.SX, optional
        Further named expressions of parameters the message quotes (``{"n_N*a4": n_N*a4}``).
    """

    condition: Any
    parameter: str
    message: str
    show: dict[str, Any] = field(default_factory=dict)
