"""Circuit diagrams (issue 11 item 7): every component and port drawn, domains told apart."""
from __future__ import annotations

import math

import pytest

import hydronet as hn
from hydronet import diagram
from hydronet.cli import main
from hydronet.components import Fixed, Mass, Orifice, Spring, Step, Tank, Volume
from hydronet.components import ControlledPressureSource
from hydronet.errors import ModelError


def _mixed() -> hn.Circuit:
    """Hydraulic, translational and signal connections, one node joining three ports."""
    c = hn.Circuit("mixed")
    sig = c.add("sig", Step(height=1e5, offset=2e5, t0=0.1))
    src = c.add("src", ControlledPressureSource())
    vol = c.add("vol", Volume())
    orf = c.add("orf", Orifice())
    tank = c.add("tank", Tank())
    wall = c.add("wall", Fixed())
    spring = c.add("spring", Spring())
    mass = c.add("mass", Mass())
    c.connect(sig.y, src.u)
    c.connect(src.port, vol.port, orf.a)
    c.connect(orf.b, tank.port)
    c.connect(wall.flange, spring.a)
    c.connect(spring.b, mass.a)
    return c


def test_layout_places_every_component_and_port_on_its_box():
    c = _mixed()
    d = diagram.layout(c)
    assert set(d.boxes) == set(c.components)
    assert d.port_kinds() == {"hydraulic", "translational", "signal"}
    for name, comp in c.components.items():
        for port in comp._ports:
            px, py = d.ports[(name, port)]
            cx, cy = d.boxes[name]
            # on the box boundary: one coordinate at the half-size, the other within it
            on_x = math.isclose(abs(px - cx), diagram._BOX_W / 2, rel_tol=1e-9) and abs(py - cy) <= diagram._BOX_H / 2 + 1e-9
            on_y = math.isclose(abs(py - cy), diagram._BOX_H / 2, rel_tol=1e-9) and abs(px - cx) <= diagram._BOX_W / 2 + 1e-9
            assert on_x or on_y, (name, port)
    three = [n for n in d.nodes if len(n["members"]) == 3]
    assert len(three) == 1 and three[0]["kind"] == "hydraulic"


def test_boxes_do_not_overlap_and_layout_is_deterministic():
    c = hn.circuits.get("clutch_actuation")
    a, b = diagram.layout(c), diagram.layout(hn.circuits.get("clutch_actuation"))
    assert a.boxes == b.boxes and a.ports == b.ports
    names = sorted(a.boxes)
    for i, m in enumerate(names):
        for n in names[i + 1:]:
            (x1, y1), (x2, y2) = a.boxes[m], a.boxes[n]
            assert abs(x1 - x2) >= diagram._BOX_W or abs(y1 - y2) >= diagram._BOX_H, (m, n)


def test_svg_names_every_component_port_and_domain(tmp_path):
    c = _mixed()
    out = c.draw(tmp_path / "mixed.svg")
    text = (tmp_path / "mixed.svg").read_text()
    for name, comp in c.components.items():
        assert f">{name}<" in text or name in text
        assert type(comp).__name__ in text
    for label in ("hydraulic", "translational", "signal", "flange", "port"):
        assert label in text
    assert out is not None


def test_sub_circuit_is_one_box_with_its_exposed_ports(tmp_path):
    inner = hn.Circuit("restriction")
    o1, o2 = inner.add("o1", Orifice()), inner.add("o2", Orifice())
    inner.connect(o1.b, o2.a)
    inner.expose("inlet", o1.a)
    inner.expose("outlet", o2.b)
    c = hn.Circuit("outer")
    vol, tank, sub = c.add("vol", Volume()), c.add("tank", Tank()), c.add("restr", inner)
    c.connect(vol.port, sub.inlet)
    c.connect(sub.outlet, tank.port)
    d = diagram.layout(c)
    assert set(d.boxes) == {"vol", "tank", "restr"}
    assert ("restr", "inlet") in d.ports and ("restr", "outlet") in d.ports


def test_empty_circuit_is_refused():
    with pytest.raises(ModelError, match="nothing to draw"):
        diagram.layout(hn.Circuit("empty"))


def test_cli_draw_writes_the_file(tmp_path, capsys):
    out = tmp_path / "pcv.png"
    assert main(["draw", "pressure_control_valve", "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "wrote" in capsys.readouterr().out
