"""Circuit diagrams: every component a labelled box, every connection a line styled by its domain.

``draw(circuit, path)`` (also ``Circuit.draw`` and ``hydronet draw NAME -o circuit.svg``) lays the
circuit out as a graph and writes it with matplotlib, so any format matplotlib writes works (SVG,
PNG, PDF by the suffix). The point is to let a user *see what was wired*: each box carries the
component's name and class, each port its name on the box edge facing what it connects to, and the
lines are drawn differently per domain -- hydraulic solid blue, translational dashed grey,
rotational dash-dotted brown, signals thin green with an arrow from output to input. A node joining
three or more ports gets a dot. Sub-circuits are one box with their exposed ports.

The layout is deterministic (Kamada-Kawai on the component graph, which needs no seed), so the same
circuit always gives the same picture.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

import networkx as nx

from .errors import ModelError

__all__ = ["draw", "Diagram", "layout"]

#: line style per port kind: (colour, line style, width)
STYLES: dict[str, tuple[str, Any, float]] = {
    "hydraulic": ("#1f5fbf", "-", 2.0),
    "translational": ("#555555", (0, (6, 3)), 1.8),
    "rotational": ("#8c564b", (0, (7, 2, 1.5, 2)), 1.8),
    "signal": ("#2ca02c", "-", 1.0),
}
_BOX_W, _BOX_H = 1.5, 0.62          # box size in layout units


@dataclass
class Diagram:
    """The laid-out picture: box centres, port anchor points and the lines between them."""

    name: str
    boxes: dict[str, tuple[float, float]]                  # component name -> centre
    labels: dict[str, str]                                 # component name -> class name
    ports: dict[tuple[str, str], tuple[float, float]]      # (component, port label) -> anchor on the box
    nodes: list[dict[str, Any]] = field(default_factory=list)   # one per connection: kind, members, centre

    def port_kinds(self) -> set[str]:
        """The domains that appear in the connections."""
        return {n["kind"] for n in self.nodes}


def _top_owner(circuit: Any, port: Any) -> tuple[str, str]:
    """(top-level component name, port label on it) of ``port``, looking into sub-circuits."""
    from .circuit import Circuit
    for name, comp in circuit.components.items():
        if port.owner is comp:
            return name, port.name
        if isinstance(comp, Circuit):
            for pname, exposed in comp.exposed.items():
                if exposed is port:
                    return name, pname
            if _contains(comp, port):
                return name, port.name
    raise ModelError(f"circuit {circuit.name}: a connection names a port ({getattr(port, 'path', port)!r}) of a "
                     "component that was not added to it; add the component first")


def _contains(circuit: Any, port: Any) -> bool:
    from .circuit import Circuit
    for comp in circuit.components.values():
        if port.owner is comp or (isinstance(comp, Circuit) and _contains(comp, port)):
            return True
    return False


def _is_output(port: Any) -> bool:
    v = port.declaration.variables()
    return bool(v) and v[0].role == "output"


def layout(circuit: Any) -> Diagram:
    """Lay ``circuit`` out: component boxes by Kamada-Kawai on the connection graph, ports on the
    box edge towards the centre of the node they join."""
    if not circuit.components:
        raise ModelError(f"circuit {circuit.name}: nothing to draw (no components); add components first")
    names = list(circuit.components)
    g = nx.Graph()
    g.add_nodes_from(names)
    raw_nodes = []
    for k, conn in enumerate(circuit.connections):
        members = [(*_top_owner(circuit, p), p) for p in conn]
        raw_nodes.append((conn[0].kind.name, members))
        hub = f"#node{k}"
        g.add_node(hub)
        for comp, _, _ in members:
            g.add_edge(hub, comp)
    if len(g) == 1:
        pos = {names[0]: (0.0, 0.0)}
    else:
        # each connected part on its own, then side by side (Kamada-Kawai needs a connected graph)
        pos = {}
        x_off = 0.0
        for part in sorted(nx.connected_components(g), key=lambda s: sorted(s)[0]):
            sub = g.subgraph(sorted(part))
            if len(sub) == 1:
                local = {next(iter(sub)): (0.0, 0.0)}
            else:
                local = nx.kamada_kawai_layout(sub, scale=1.4 * math.sqrt(len(sub)))
            xs = [float(p[0]) for p in local.values()]
            for n, (x, y) in local.items():
                pos[n] = (float(x) - min(xs) + x_off, float(y))
            x_off += max(xs) - min(xs) + 2.5
    boxes = _separate({n: pos[n] for n in names})
    for k in range(len(raw_nodes)):
        if len(raw_nodes[k][1]) > 2:
            pos[f"#node{k}"] = _mean([boxes[m[0]] for m in raw_nodes[k][1]] + [pos[f"#node{k}"]])
    labels = {n: type(c).__name__ if not hasattr(c, "exposed") else f"Circuit {c.name}"
              for n, c in circuit.components.items()}
    ports: dict[tuple[str, str], tuple[float, float]] = {}
    nodes = []
    for k, (kind, members) in enumerate(raw_nodes):
        centre = pos[f"#node{k}"] if len(members) > 2 else _mean([boxes[m[0]] for m in members])
        anchors = []
        for comp, label, port in members:
            anchor = ports.get((comp, label)) or _edge_point(boxes[comp], centre)
            ports[(comp, label)] = anchor
            anchors.append((comp, label, anchor, _is_output(port)))
        nodes.append({"kind": kind, "members": anchors, "centre": centre})
    # unconnected ports along the bottom edge, so every port is labelled
    for name, comp in circuit.components.items():
        free = [p for p in _port_labels(comp) if (name, p) not in ports]
        for i, label in enumerate(free):
            cx, cy = boxes[name]
            ports[(name, label)] = (cx - _BOX_W / 2 + _BOX_W * (i + 1) / (len(free) + 1), cy - _BOX_H / 2)
    return Diagram(circuit.name, boxes, labels, ports, nodes)


def _separate(boxes: dict[str, tuple[float, float]], gap: float = 0.35,
              sweeps: int = 300) -> dict[str, tuple[float, float]]:
    """Push overlapping boxes apart along the axis of least overlap (deterministic, in name order)."""
    pts = {n: list(p) for n, p in boxes.items()}
    order = sorted(pts)
    for _ in range(sweeps):
        moved = False
        for i, a in enumerate(order):
            for b in order[i + 1:]:
                dx = pts[b][0] - pts[a][0]
                dy = pts[b][1] - pts[a][1]
                ox = _BOX_W + gap - abs(dx)
                oy = _BOX_H + gap - abs(dy)
                if ox > 0 and oy > 0:
                    moved = True
                    if ox / _BOX_W < oy / _BOX_H:
                        sx = 0.5 * ox * (1 if dx >= 0 else -1)
                        pts[a][0] -= sx
                        pts[b][0] += sx
                    else:
                        sy = 0.5 * oy * (1 if dy >= 0 else -1)
                        pts[a][1] -= sy
                        pts[b][1] += sy
        if not moved:
            break
    return {n: (p[0], p[1]) for n, p in pts.items()}


def _port_labels(comp: Any) -> list[str]:
    if hasattr(comp, "exposed"):
        return list(comp.exposed)
    return list(comp._ports)


def _mean(points: list[tuple[float, float]]) -> tuple[float, float]:
    return (sum(p[0] for p in points) / len(points), sum(p[1] for p in points) / len(points))


def _edge_point(centre: tuple[float, float], toward: tuple[float, float]) -> tuple[float, float]:
    """Where the ray from a box centre towards ``toward`` leaves the box."""
    dx, dy = toward[0] - centre[0], toward[1] - centre[1]
    if abs(dx) < 1e-12 and abs(dy) < 1e-12:
        return centre[0], centre[1] - _BOX_H / 2
    s = min(_BOX_W / 2 / abs(dx) if dx else math.inf, _BOX_H / 2 / abs(dy) if dy else math.inf)
    return centre[0] + s * dx, centre[1] + s * dy


def draw(circuit: Any, path: str | PathLike | None = None, *, title: str | None = None, dpi: int = 120) -> Any:
    """Draw ``circuit`` and write it to ``path`` (format from the suffix: .svg, .png, .pdf).

    Parameters
    ----------
    circuit : Circuit
        The circuit to draw (not compiled: the picture is of what was wired).
    path : str or path-like, optional
        File to write (atomically). None: only return the figure.
    title : str, optional
        Figure title; default the circuit's name.
    dpi : int
        Resolution of raster formats [dots per inch], default 120.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (made without pyplot, so nothing piles up in pyplot's registry).
    """
    from matplotlib.figure import Figure          # a bare Figure: no pyplot state, no GUI backend
    from matplotlib.patches import FancyBboxPatch

    d = layout(circuit)
    xs = [p[0] for p in d.boxes.values()]
    ys = [p[1] for p in d.boxes.values()]
    width = max(xs) - min(xs) + 2.5
    height = max(ys) - min(ys) + 2.0
    fig = Figure(figsize=(min(1.5 + 1.15 * width, 40), min(1.0 + 1.15 * height, 40)))
    ax = fig.add_subplot(1, 1, 1)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_xlim(min(xs) - 1.25, max(xs) + 1.25)
    ax.set_ylim(min(ys) - 1.0, max(ys) + 1.0)
    for node in d.nodes:
        colour, style, lw = STYLES.get(node["kind"], ("black", "-", 1.0))
        cx, cy = node["centre"]
        members = node["members"]
        signal = node["kind"] == "signal"
        for comp, label, (px, py), is_out in members:
            if signal and not is_out:
                ax.annotate("", xy=(px, py), xytext=(cx, cy), zorder=1,
                            arrowprops=dict(arrowstyle="-|>", color=colour, lw=lw, shrinkA=0, shrinkB=0))
            else:
                ax.plot([px, cx], [py, cy], color=colour, linestyle=style, linewidth=lw, zorder=1)
        if len(members) > 2:
            ax.plot([cx], [cy], "o", color=colour, markersize=5, zorder=2)
    for name, (cx, cy) in d.boxes.items():
        ax.add_patch(FancyBboxPatch((cx - _BOX_W / 2, cy - _BOX_H / 2), _BOX_W, _BOX_H,
                                    boxstyle="round,pad=0.02", facecolor="#f7f7f2", edgecolor="#333333",
                                    linewidth=1.0, zorder=3))
        ax.text(cx, cy + 0.09, name, ha="center", va="center", fontsize=8, fontweight="bold", zorder=4)
        ax.text(cx, cy - 0.13, d.labels[name], ha="center", va="center", fontsize=6.5, color="#444444", zorder=4)
    for (name, label), (px, py) in d.ports.items():
        cx, cy = d.boxes[name]
        ax.plot([px], [py], "s", color="#333333", markersize=3, zorder=5)
        ox, oy = px - cx, py - cy
        norm = math.hypot(ox, oy) or 1.0
        ax.text(px + 0.12 * ox / norm, py + 0.1 * oy / norm, label, fontsize=6, zorder=5,
                ha="left" if ox > 0.05 else ("right" if ox < -0.05 else "center"),
                va="bottom" if oy > 0.05 else ("top" if oy < -0.05 else "center"))
    handles = []
    for kind in sorted(d.port_kinds()):
        colour, style, lw = STYLES.get(kind, ("black", "-", 1.0))
        handles.append(ax.plot([], [], color=colour, linestyle=style, linewidth=lw, label=kind)[0])
    if handles:
        ax.legend(handles=handles, loc="upper right", fontsize=7, frameon=False)
    ax.set_title(title if title is not None else d.name, fontsize=10)
    fig.tight_layout()
    if path is not None:
        from .util import save_figure
        save_figure(fig, Path(path), "circuit diagram", dpi=dpi)
    return fig
