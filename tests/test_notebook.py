"""HTML display of circuits, systems, results and analysis results (hydronet/notebook.py)."""
from __future__ import annotations

import base64
import re
from html.parser import HTMLParser

import numpy as np
import pytest

import hydronet as hn
from hydronet import analysis as an
from hydronet import notebook as nb

VOID = {"br", "img", "hr", "meta", "input"}


class _Tree(HTMLParser):
    """Checks that tags nest and close, and collects table cells and images."""

    def __init__(self) -> None:
        super().__init__()
        self.stack: list[str] = []
        self.cells: list[str] = []
        self.images: list[str] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.images.append(dict(attrs)["src"])
        if tag in VOID:
            return
        self.stack.append(tag)
        if tag in ("td", "th"):
            self._cell = []

    def handle_startendtag(self, tag, attrs):      # <img .../>, <circle/>: nothing to close
        if tag == "img":
            self.images.append(dict(attrs)["src"])

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        assert self.stack and self.stack[-1] == tag, f"</{tag}> closes <{self.stack[-1] if self.stack else None}>"
        self.stack.pop()
        if tag in ("td", "th") and self._cell is not None:
            self.cells.append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def parse(text: str) -> _Tree:
    tree = _Tree()
    tree.feed(text)
    tree.close()
    assert not tree.stack, f"unclosed tags {tree.stack}"
    return tree


def png_size(src: str) -> tuple[int, int]:
    """(width, height) of a data-URI PNG, from its IHDR chunk."""
    assert src.startswith("data:image/png;base64,")
    data = base64.b64decode(src.split(",", 1)[1])
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


@pytest.fixture(scope="module")
def demo():
    circuit = hn.circuits.get("demo_pump_volume", A=3e-6)
    system = hn.compile(circuit)
    result = hn.simulate(system, t_end=0.05, n_points=101)
    return circuit, system, result


@pytest.fixture(scope="module")
def pcv():
    return hn.compile(hn.circuits.get("pressure_control_valve", solenoid="input"))


def test_circuit_lists_components_connections_and_changed_parameters(demo):
    circuit, _, _ = demo
    tree = parse(nb.circuit_html(circuit))
    for name, comp in circuit.components.items():
        assert name in tree.cells and type(comp).__name__ in tree.cells
    # one row per node, naming every port on it
    nodes = [c for c in tree.cells if "—" in c]
    assert len(nodes) == len(circuit.connections)
    assert nodes[0] == "pump.port — vol.port — orifice.a — leak.a"
    # only parameters away from their declared default are listed, with their value
    assert "A=3e-06" in tree.cells
    assert not any(c.startswith("V=") for c in tree.cells)      # vol.V is at its default
    if hasattr(hn.Circuit, "draw"):                               # the diagram, inline
        (img,) = tree.images
        assert png_size(img)[0] > 100


def test_circuit_diagram_hook(demo):
    circuit, _, _ = demo

    class Drawn(hn.Circuit):
        def draw(self):
            return "<svg xmlns='http://www.w3.org/2000/svg'><circle r='3'/></svg>"

    class Broken(hn.Circuit):
        def draw(self):
            raise RuntimeError("graphviz missing")

    for cls in (Drawn, Broken):
        c = cls("hooked")
        c.components, c.connections = circuit.components, circuit.connections
        text = nb.circuit_html(c)
        parse(text)
        assert "vol.port" in text                      # the tables are there either way
    assert "<svg" in nb.circuit_html(Drawn("x"))
    assert "diagram not drawn: RuntimeError: graphviz missing" in nb.circuit_html(Broken("x"))


def test_system_report_table_matches_the_system(demo, pcv):
    for system in (demo[1], pcv):
        tree = parse(nb.system_html(system))
        rows = dict(nb.report_rows(system.report))
        assert rows[f"states ({system.nx})"] == ", ".join(system.states)
        assert f"tear variables ({system.nz})" in rows
        for path in system.states:
            assert path in tree.cells
        for path in system.inputs:
            assert path in tree.cells
    # the report's indented lines (a torn block, merged states) join the row above
    loop = hn.Circuit("loop")
    s = loop.add("supply", hn.components.PressureSource(p=10e5))
    o1, o2 = loop.add("o1", hn.components.Orifice()), loop.add("o2", hn.components.Orifice(A=2e-6))
    t = loop.add("tank", hn.components.Tank())
    loop.connect(s.port, o1.a)
    loop.connect(o1.b, o2.a)
    loop.connect(o2.b, t.port)
    rows = dict(nb.report_rows(hn.compile(loop).report))
    assert rows["tear variables (1)"] == "o1.b.p"
    assert "torn block of 2 equations: o1, o2" in next(v for k, v in rows.items() if k.startswith("blocks"))


def test_result_summary_values_and_inline_plot(demo):
    _, system, res = demo
    text = res._repr_html_()
    tree = parse(text)
    row = tree.cells.index("vol.port.p")
    unit, start, end, lo, hi = tree.cells[row + 1:row + 6]
    y = res["vol.port.p"]
    assert unit == "Pa"
    assert float(start) == pytest.approx(y[0], rel=1e-5) and float(end) == pytest.approx(y[-1], rel=1e-5)
    assert float(lo) == pytest.approx(y.min(), rel=1e-5) and float(hi) == pytest.approx(y.max(), rel=1e-5)
    # the filled volume ends where the orifice and the leak take the pump flow
    assert res.final("orifice.a.q") + res.final("leak.a.q") == pytest.approx(1e-4, rel=1e-4)
    assert "101 points" in text and "solver cvodes" in text
    (img,) = tree.images
    w, h = png_size(img)
    assert w > 200 and h > 100


def test_result_paths_and_plot_limit(demo):
    _, system, res = demo
    text = nb.result_html(res, ["orifice.a.q", "leak.a.q"], plot=False)
    tree = parse(text)
    assert not tree.images
    assert "orifice.a.q" in tree.cells and "vol.port.p" not in tree.cells
    many = nb.result_html(res, list(res.paths))
    assert f"the first {nb.MAX_PLOTTED} of {len(res.paths)}" in many
    with pytest.raises(KeyError):
        nb.result_html(res, ["vol.port.P"])


def test_modes_and_linear_model(pcv):
    op = hn.steady_state(pcv, inputs={"valve.F_M": 70.0})
    model = an.linearize(pcv, op, inputs=["valve.F_M"], outputs=["consumer.port.p"])
    modes = model.eig()
    tree = parse(nb.analysis_html(modes))
    eig_cells = [c for c in tree.cells if c.endswith("j") and " " in c]
    assert len(eig_cells) == len(modes.modes)
    shown = np.array([complex(c.replace(" ", "")) for c in eig_cells])
    assert np.allclose(shown, [m.eigenvalue for m in modes.modes], rtol=1e-5)
    # each conjugate pair once: the real parts of all eigenvalues are covered
    for lam in modes.eigenvalues:
        assert np.min(np.abs(shown - complex(lam.real, abs(lam.imag))) / abs(lam)) < 1e-5
    text = nb.analysis_html(model)
    assert "valve.F_M" in text and "consumer.port.p" in text and "stable" in text


def test_stability_map_and_fallbacks(pcv):
    smap = an.stability_map(pcv, {"supply.p": np.linspace(20e5, 40e5, 4)}, params={"valve.d": 10.0},
                            inputs={"valve.F_M": 70.0})
    text = nb.analysis_html(smap)
    tree = parse(text)
    assert smap.summary().splitlines()[0] in text
    (img,) = tree.images
    assert png_size(img)[0] > 100

    class Texty:
        def table(self):
            return "a < b & c"

    assert "a &lt; b &amp; c" in nb.analysis_html(Texty())
    assert re.search(r"&lt;object object", nb.analysis_html(object()))


def test_figure_html_closes_the_figure():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    n = len(plt.get_fignums())
    src = parse(nb.figure_html(fig)).images[0]
    assert png_size(src)[0] > 0
    assert len(plt.get_fignums()) == n - 1
