"""Registry of named circuits, for the CLI and for tests that run every circuit (FMU checks)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from ..circuit import Circuit
from ..errors import ParameterError
from ..util import suggest

__all__ = ["register", "get", "names", "describe", "Entry"]


@dataclass(frozen=True)
class Entry:
    """A registered circuit factory and its one-line description."""

    name: str
    factory: Callable[..., Circuit]
    description: str


_REGISTRY: dict[str, Entry] = {}


def register(name: str, description: str = "") -> Callable[[Callable[..., Circuit]], Callable[..., Circuit]]:
    """Decorator registering a circuit factory under ``name``.

    The factory returns a :class:`Circuit` whose ``metadata`` may hold the default scenario:
    ``t_end`` [s], ``plot`` (paths), ``solver``, ``n_points``.
    """
    def deco(factory: Callable[..., Circuit]) -> Callable[..., Circuit]:
        doc = (factory.__doc__ or "").strip().splitlines()
        _REGISTRY[name] = Entry(name, factory, description or (doc[0] if doc else ""))
        return factory
    return deco


def get(name: str, **kwargs: Any) -> Circuit:
    """Build the registered circuit ``name`` (keyword arguments go to its factory)."""
    _load_builtin()
    if name not in _REGISTRY:
        raise ParameterError(f"no circuit named '{name}'{suggest(name, _REGISTRY)}; "
                             f"registered: {', '.join(sorted(_REGISTRY))}")
    return _REGISTRY[name].factory(**kwargs)


def names() -> list[str]:
    """Sorted names of the registered circuits."""
    _load_builtin()
    return sorted(_REGISTRY)


def describe(name: str) -> str:
    """One-line description of the registered circuit ``name``."""
    _load_builtin()
    return _REGISTRY[name].description


def _load_builtin() -> None:
    # importing the package registers the built-in circuits
    import importlib
    importlib.import_module("hydronet.circuits")
