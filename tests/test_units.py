"""Datasheet multipliers: exact SI values and a round trip through a simulation."""
from __future__ import annotations

import pytest

import hydronet as hn
from hydronet import units as u


def test_multipliers_are_the_si_values():
    assert u.bar == 1e5 and u.MPa == 10 * u.bar and u.atm == 101325.0
    assert u.lpm * 60 == pytest.approx(1e-3, rel=1e-15) and u.cm3 == 1e-6 and u.mm ** 2 == pytest.approx(u.mm2)
    assert u.psi == pytest.approx(0.0689475729 * u.bar, rel=1e-9)
    assert u.gpm == pytest.approx(3.785411784 * u.lpm, rel=1e-12)
    assert 1500 * u.rpm == 25.0               # rev/s, the unit of a pump's n


def test_a_pump_sized_from_its_datasheet_delivers_its_flow():
    """10 cm^3/rev at 1500 rpm is 15 l/min into a tank (no leakage)."""
    c = hn.Circuit("pump")
    tank = c.add("tank", hn.components.Tank(p=u.atm))
    pump = c.add("pump", hn.components.FixedDisplacementPump(V_g=10 * u.cm3, n=1500 * u.rpm, C_leak=0.0))
    c.connect(tank.port, pump.inlet, pump.outlet)
    res = hn.simulate(hn.compile(c), 0.01, n_points=3)
    assert -res["pump.outlet.q"][-1] / u.lpm == pytest.approx(15.0, rel=1e-12)


def test_display_units_round_trip_with_the_multipliers():
    from hydronet.units import bar, display, lpm, mm
    for unit, value, shown, reading in (("Pa", 210 * bar, "bar", 210.0), ("m^3/s", 40 * lpm, "l/min", 40.0),
                                        ("m", 25 * mm, "mm", 25.0)):
        name, factor = display(unit)
        assert name == shown and value * factor == pytest.approx(reading, rel=1e-12)
    assert display("N") == ("N", 1.0)


def test_cli_prints_results_in_datasheet_units(capsys):
    from hydronet.cli import main
    assert main(["simulate", "pressure_control_valve", "--t-end", "0.01", "--n-points", "3"]) == 0
    out = capsys.readouterr().out
    assert "[Pa] =" in out and "[bar]" in out


def test_plots_show_datasheet_units_with_the_data_scaled():
    import numpy as np
    from hydronet.components import Orifice, Tank, Volume
    c = hn.Circuit("drain")
    v, o, t = c.add("v", Volume(V=1e-4, p0=50 * u.bar)), c.add("o", Orifice()), c.add("t", Tank())
    c.connect(v.port, o.a)
    c.connect(o.b, t.port)
    res = hn.simulate(hn.compile(c), 0.01, n_points=11)
    fig = res.plot("v.port.p", "o.a.q")
    labels = [a.get_ylabel() for a in fig.axes]
    assert labels == ["[bar]", "[l/min]"]
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), res["v.port.p"] / u.bar)
    np.testing.assert_allclose(fig.axes[1].lines[0].get_ydata(), res["o.a.q"] / u.lpm)
