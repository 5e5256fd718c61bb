"""Reading an arbitrary plant variable as a signal, and copying a circuit with replaced components.

A component's equations may use only its own symbols (``assembly.flatten`` refuses anything else,
so that every coupling goes through ports), and most states have no sensor (the velocity of a
``Mass`` is an internal variable; so is a pump's displacement). A *tap* is therefore added to the
component itself: :func:`tapped` returns a copy of a component instance with one extra
``RealOutput`` per tapped local variable (``tap_<local>``, e.g. ``m.tap_v``, ``ch.tap_port_p``)
and one extra equation ``tap = variable`` — an ideal, loss-free measurement that adds no dynamics
(alias elimination merges the tap with the variable). Any variable of a component can be read:
internal variables (``v``), port variables (``a.s``, ``port.p``, ``port.q``) and signal ports.

The copy has the same class, parameters and start values; the original instance (and the user's
circuit) is not changed. :func:`copy_circuit` rebuilds a circuit (recursively, sub-circuits
included) with some instances replaced, remapping their ports in every connection.
"""
from __future__ import annotations

import types
from typing import Any, Iterable

from ..circuit import Circuit
from ..core import Component, Eq, RealOutput
from ..core.context import binding
from ..core.ports import Port
from ..errors import ModelError, UnknownPathError
from ..util import suggest
from .blocks import mangle

__all__ = ["tapped", "tap_name", "copy_circuit", "find_component", "local_symbol"]


def tap_name(local: str) -> str:
    """Name of the tap port of local variable ``local`` (``"v"`` -> ``"tap_v"``, ``"a.s"`` -> ``"tap_a_s"``)."""
    return "tap_" + mangle(local)


def local_symbol(b: Any, local: str, where: str):
    """Symbol of local variable ``local`` ('v', 'a.s', or a signal port 'u') in binding ``b``."""
    if local in b.symbols:
        return b.symbols[local]
    if local in b.ports and "" in b.ports[local]:
        return b.ports[local][""]
    if "." in local:
        port, var = local.split(".", 1)
        if port in b.ports and var in b.ports[port]:
            return b.ports[port][var]
    raise UnknownPathError(f"tap: {where} has no variable '{local}'")


def _known_locals(comp: Component) -> list[str]:
    names = list(comp._variables)
    for pname, port in comp._ports.items():
        for pv in port.declaration.variables():
            names.append(f"{pname}.{pv.name}" if pv.name else pname)
    return names


def tapped(comp: Component, locals_: Iterable[str], where: str) -> tuple[Component, dict[str, Port], dict[int, Port]]:
    """A copy of ``comp`` with a tap (RealOutput) on each local variable in ``locals_``.

    Returns the copy, ``{local: tap port}`` and ``{id(old port): new port}``.
    """
    locals_ = list(dict.fromkeys(locals_))
    known = _known_locals(comp)
    for local in locals_:
        if local not in known:
            raise UnknownPathError(f"tap: component {where} ({type(comp).__name__}) has no variable '{local}'"
                                   f"{suggest(local, known)}")
    new = object.__new__(type(comp))
    new.__dict__.update(comp.__dict__)
    new.__dict__["_param_values"] = dict(comp._param_values)
    new.__dict__["_start_values"] = dict(comp._start_values)
    new.__dict__["_explicit_starts"] = set(comp._explicit_starts)
    decls = dict(comp._port_decls)
    names = {}
    for local in locals_:
        name = tap_name(local)
        if name in decls or name in comp._variables or name in comp._parameters:
            raise ModelError(f"tap: component {where} already has '{name}'")
        decl = RealOutput(f"measurement of {where}.{local}")
        decl.name = name
        decls[name] = decl
        names[local] = name
    new.__dict__["_port_decls"] = decls
    new.__dict__["_ports"] = {n: Port(new, d) for n, d in decls.items()}
    base_equations = comp.equations.__func__ if isinstance(comp.equations, types.MethodType) else None

    def equations(self: Component) -> list[Eq]:
        eqs = list(base_equations(self) if base_equations is not None else type(self).equations(self))
        b = binding(self)
        for local, name in names.items():
            eqs.append(Eq(b.ports[name][""], local_symbol(b, local, where)))
        return eqs

    new.__dict__["equations"] = types.MethodType(equations, new)
    remap = {id(comp._ports[n]): new._ports[n] for n in comp._ports}
    return new, {local: new._ports[name] for local, name in names.items()}, remap


def find_component(circuit: Circuit, path: str) -> tuple[Circuit, str, Component]:
    """``(sub-circuit, name, component)`` of component path ``path`` ("m", "sub.m")."""
    parts = path.split(".")
    c = circuit
    for k, part in enumerate(parts):
        comps = c.components
        if part not in comps:
            raise UnknownPathError(f"closed_loop: no component '{'.'.join(parts[:k + 1])}' in circuit "
                                   f"{circuit.name}{suggest(part, list(comps))}")
        item = comps[part]
        if k == len(parts) - 1:
            if isinstance(item, Circuit):
                raise UnknownPathError(f"closed_loop: '{path}' is a sub-circuit, not a component")
            return c, part, item
        if not isinstance(item, Circuit):
            raise UnknownPathError(f"closed_loop: '{'.'.join(parts[:k + 1])}' is a component, not a sub-circuit")
        c = item
    raise UnknownPathError(path)  # pragma: no cover


def tap_components(circuit: Circuit, requests: dict[str, list[str]]
                   ) -> tuple[dict[int, Component], dict[int, Port], dict[str, Port]]:
    """Tapped copies of the components named in ``requests`` (component path -> local variables).

    Returns ``(replace, remap, taps)`` for :func:`copy_circuit`: ``id(old) -> tapped copy``,
    ``id(old port) -> new port`` and ``"owner.local" -> the RealOutput`` that carries the value.
    """
    replace: dict[int, Component] = {}
    remap: dict[int, Port] = {}
    taps: dict[str, Port] = {}
    for owner, locals_ in requests.items():
        _, _, comp = find_component(circuit, owner)
        new, ports, rm = tapped(comp, locals_, owner)
        replace[id(comp)] = new
        remap.update(rm)
        for local, port in ports.items():
            taps[f"{owner}.{local}"] = port
    return replace, remap, taps


def tapped_copy(circuit: Circuit, paths: Iterable[str], name: str) -> tuple[Circuit, dict[str, Port]]:
    """A copy of ``circuit`` named ``name`` with the top-level state ``paths`` (``"owner.local"``)
    tapped: returns the copy and ``path -> RealOutput`` of each tap."""
    requests: dict[str, list[str]] = {}
    for path in paths:
        owner, local = path.split(".", 1)
        requests.setdefault(owner, []).append(local)
    replace, remap, taps = tap_components(circuit, requests)
    return copy_circuit(circuit, replace, remap, name=name), taps


def copy_circuit(circuit: Circuit, replace: dict[int, Component], remap: dict[int, Port],
                 drop_ports: set[int] | None = None, name: str | None = None) -> Circuit:
    """Copy ``circuit`` (sub-circuits copied too) with the instances ``replace`` (``id(old) -> new``)
    substituted, ports remapped by ``remap`` (``id(old port) -> new port``) in every connection and
    exposed port, and the ports ``drop_ports`` taken out of every connection."""
    drop_ports = drop_ports or set()
    out = Circuit(name or circuit.name, fluid=circuit.fluid, description=circuit.description)
    out.metadata = dict(circuit.metadata)
    for cname, comp in circuit.components.items():
        if isinstance(comp, Circuit):
            out.components[cname] = copy_circuit(comp, replace, remap, drop_ports)
        else:
            out.components[cname] = replace.get(id(comp), comp)
    for ports in circuit.connections:
        kept = tuple(remap.get(id(p), p) for p in ports if id(p) not in drop_ports)
        if len(kept) >= 2:
            out.connections.append(kept)
    for ename, port in circuit.exposed.items():
        out.exposed[ename] = remap.get(id(port), port)
    return out


def all_connections(circuit: Circuit) -> list[tuple[Port, ...]]:
    """Every connection tuple of ``circuit`` and its sub-circuits."""
    out = list(circuit.connections)
    for comp in circuit.components.values():
        if isinstance(comp, Circuit):
            out += all_connections(comp)
    return out
