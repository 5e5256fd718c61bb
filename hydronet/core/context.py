"""The binding context: which symbols a component instance stands for while a circuit compiles.

Compiling never writes into a component or a circuit. Instead the flattener opens a
:class:`BindingContext` and activates it for the calling thread (a :mod:`contextvars` variable, so
two threads — or two nested compiles — each see their own). Inside it, ``self.V`` of a component
returns that instance's CasADi symbol, ``port.p`` the port's symbol, ``self.fluid`` the fluid the
component uses and :func:`hydronet.core.symbols.der` the paired derivative symbol. Outside every
context the same attribute reads give the instance's numbers again.
"""
from __future__ import annotations

import contextvars
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Iterator

import casadi as ca

from ..errors import ModelError

__all__ = ["Binding", "BindingContext", "current_context", "activated", "path_of"]


@dataclass
class Binding:
    """Symbols of one component instance in one compile.

    Attributes
    ----------
    path : str
        Dotted path of the instance in the circuit.
    symbols : dict of str to casadi.SX
        Parameter and internal-variable symbols by local name.
    ports : dict of str to dict of str to casadi.SX
        Port name -> port variable name (``""`` for a signal) -> symbol.
    fluid : object or None
        The fluid component whose parameters this instance's equations read.
    """

    path: str
    symbols: dict[str, ca.SX] = field(default_factory=dict)
    ports: dict[str, dict[str, ca.SX]] = field(default_factory=dict)
    fluid: Any = None


class BindingContext:
    """Bindings of every instance of one circuit being compiled, and its derivative registry.

    Instances are keyed by identity: the context holds references, never writes into them.
    """

    def __init__(self) -> None:
        self._bindings: dict[int, Binding] = {}
        self._owners: dict[int, Any] = {}     # keeps the keyed objects alive while bound
        self._der: dict[str, ca.SX] = {}
        self._var: dict[str, ca.SX] = {}
        self._owner: dict[str, str] = {}     # symbol name (variable, der(variable), parameter) -> owner path

    # -- bindings -------------------------------------------------------------------------
    def bind(self, component: Any, path: str, fluid: Any = None) -> Binding:
        """Create the symbols of ``component`` at ``path`` (each variable gets a derivative symbol)."""
        key = id(component)
        if key in self._bindings:
            raise ModelError(f"component {type(component).__name__} is used twice ({self._bindings[key].path} "
                             f"and {path}); create one instance per place")
        b = Binding(path, fluid=fluid)
        owner = self._owner
        for name in component._parameters:
            b.symbols[name] = ca.SX.sym(f"{path}.{name}")
            owner[f"{path}.{name}"] = path
        for name in component._variables:
            b.symbols[name] = self._new_variable(f"{path}.{name}", path)
        for pname, port in component._ports.items():
            syms = {}
            for pv in port.declaration.variables():
                syms[pv.name] = self._new_variable(f"{path}.{pname}.{pv.name}" if pv.name else f"{path}.{pname}",
                                                   path)
            b.ports[pname] = syms
        self._bindings[key] = b
        self._owners[key] = component
        return b

    def binding_of(self, component: Any) -> Binding | None:
        """The binding of ``component``, or None when it is not part of this compile."""
        return self._bindings.get(id(component))

    def _new_variable(self, name: str, owner: str) -> ca.SX:
        sym = ca.SX.sym(name)
        self._der[name] = ca.SX.sym(f"der({name})")
        self._var[name] = sym
        self._owner[name] = self._owner[f"der({name})"] = owner
        return sym

    def owner_of(self, symbol_name: str) -> str | None:
        """Path of the component a symbol (variable, ``der(variable)``, parameter) belongs to, or
        None for a symbol this compile did not create (``time``, a stray ``SX.sym``)."""
        return self._owner.get(symbol_name)

    # -- derivatives ----------------------------------------------------------------------
    def derivative_of(self, name: str) -> ca.SX | None:
        """Derivative symbol of the variable named ``name``, or None (a parameter or time)."""
        return self._der.get(name)

    def derivatives(self) -> dict[str, ca.SX]:
        """Variable path -> derivative symbol, in creation order."""
        return dict(self._der)


_CURRENT: contextvars.ContextVar[BindingContext | None] = contextvars.ContextVar("hydronet_binding", default=None)


def current_context() -> BindingContext | None:
    """The context active in this thread, or None outside a compile."""
    return _CURRENT.get()


@contextmanager
def activated(ctx: BindingContext) -> Iterator[BindingContext]:
    """Make ``ctx`` the active context of this thread for the ``with`` block."""
    token = _CURRENT.set(ctx)
    try:
        yield ctx
    finally:
        _CURRENT.reset(token)


def binding(component: Any) -> Binding | None:
    """The active binding of ``component`` (None outside a compile or for a foreign instance)."""
    ctx = _CURRENT.get()
    return None if ctx is None else ctx.binding_of(component)


def path_of(component: Any) -> str | None:
    """Path of ``component`` in the active compile, else the name it was added under, else None."""
    b = binding(component)
    if b is not None:
        return b.path
    return component.__dict__.get("_name")
