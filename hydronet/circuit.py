"""``Circuit``: components plus connections; a circuit with exposed ports is a component too."""
from __future__ import annotations

import keyword
import re
from typing import Any, TypeVar

from .core.component import Component
from .core.ports import Port
from .errors import ConnectionError_, ModelError

__all__ = ["Circuit"]

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
T = TypeVar("T")


class Circuit:
    """A network of components.

    Parameters
    ----------
    name : str
        Circuit name (reports, FMU model name).
    fluid : Fluid, optional
        The fluid every hydraulic component in this circuit (and its sub-circuits, unless they
        have their own) uses when it was not given one. Default: ``hydronet.components.Fluid()``.

    Examples
    --------
    >>> from hydronet.components import FlowSource, Orifice, Tank, Volume
    >>> c = Circuit("demo")
    >>> src, vol = c.add("src", FlowSource(q=1e-4)), c.add("vol", Volume(V=1e-4))
    >>> orifice, tank = c.add("orifice", Orifice(A=2e-6)), c.add("tank", Tank())
    >>> c.connect(src.port, vol.port, orifice.a)
    >>> c.connect(orifice.b, tank.port)
    >>> c
    <Circuit demo: 4 components, 2 connections>
    """

    def __init__(self, name: str = "circuit", *, fluid: Any = None, description: str = "") -> None:
        self.name = name
        self.fluid = fluid
        self.description = description
        self.components: dict[str, Component | Circuit] = {}
        self.connections: list[tuple[Port, ...]] = []
        self.exposed: dict[str, Port] = {}
        #: free-form defaults a circuit builder records (scenario, sources of values)
        self.metadata: dict[str, Any] = {}

    # -- building --------------------------------------------------------------------------
    def add(self, name: str, component: T) -> T:
        """Add ``component`` under ``name`` (a Python identifier) and return it."""
        if not isinstance(name, str) or not _NAME.match(name) or keyword.iskeyword(name):
            raise ModelError(f"circuit {self.name}: component name {name!r} must be a Python identifier")
        if name in self.components:
            raise ModelError(f"circuit {self.name}: a component named '{name}' already exists")
        if name == "fluid":
            raise ModelError(f"circuit {self.name}: 'fluid' is reserved for the circuit's fluid")
        if not isinstance(component, (Component, Circuit)):
            raise ModelError(f"circuit {self.name}: '{name}' must be a Component or a Circuit, "
                             f"got {type(component).__name__}")
        if isinstance(component, Component) and component.partial:
            raise ModelError(f"circuit {self.name}: '{name}' is a {type(component).__name__}, a partial base "
                             "class; add a concrete subclass")
        for other_name, other in self.components.items():
            if other is component:
                raise ModelError(f"circuit {self.name}: the same instance is added as '{other_name}' and "
                                 f"'{name}'; create a new instance for each")
        self.components[name] = component
        if isinstance(component, Component) and component.__dict__.get("_name") is None:
            component._name = name          # for messages before compiling (ports say "vol.port")
        return component

    def connect(self, *ports: Port) -> None:
        """Connect two or more ports of the same kind into one node."""
        if len(ports) < 2:
            raise ConnectionError_(f"circuit {self.name}: connect() needs at least two ports")
        for p in ports:
            if not isinstance(p, Port):
                raise ConnectionError_(f"circuit {self.name}: connect() takes ports, got {p!r}")
        first = ports[0]
        for p in ports[1:]:
            if p.kind.name != first.kind.name:
                raise ConnectionError_(f"circuit {self.name}: cannot connect {first.kind.name} port "
                                       f"{self._port_label(first)} to {p.kind.name} port {self._port_label(p)}")
        seen: set[int] = set()
        for p in ports:
            if id(p) in seen:
                raise ConnectionError_(f"circuit {self.name}: port {self._port_label(p)} appears twice in one "
                                       "connect(); a port connects to other ports, not to itself")
            seen.add(id(p))
        self.connections.append(tuple(ports))

    def expose(self, name: str, port: Port) -> Port:
        """Make an inner ``port`` a port of this circuit, so the circuit can be used as a component."""
        if not _NAME.match(name):
            raise ModelError(f"circuit {self.name}: port name {name!r} must be a Python identifier")
        if name in self.exposed or name in self.components:
            raise ModelError(f"circuit {self.name}: '{name}' is already used")
        self.exposed[name] = port
        return port

    def __getattr__(self, item: str) -> Any:
        exposed = self.__dict__.get("exposed", {})
        if item in exposed:
            return exposed[item]
        comps = self.__dict__.get("components", {})
        if item in comps:
            return comps[item]
        raise AttributeError(f"circuit {self.__dict__.get('name', '?')} has no port or component '{item}'")

    def _port_label(self, port: Port) -> str:
        for name, comp in self.components.items():
            if port.owner is comp:
                return f"{name}.{port.name}"
        return port.path

    def _repr_html_(self) -> str:
        from .notebook import circuit_html
        return circuit_html(self)

    def draw(self, path: Any = None, **kwargs: Any) -> Any:
        """Draw the circuit (components, ports, connections by domain) and write it to ``path``;
        see :func:`hydronet.diagram.draw` for the options. Returns the matplotlib figure."""
        from .diagram import draw
        return draw(self, path, **kwargs)

    def __repr__(self) -> str:
        return f"<Circuit {self.name}: {len(self.components)} components, {len(self.connections)} connections>"
