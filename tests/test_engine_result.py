"""Result access by path, aliases, export to pandas/CSV and plotting."""
from __future__ import annotations

import numpy as np
import pytest

import hydronet as hn


def test_result_paths_aliases_and_exports(laminar_discharge, tmp_path):
    system = hn.compile(laminar_discharge)
    res = hn.simulate(system, 0.1, n_points=51)
    assert res.t.shape == (51,)
    # aliases: the volume's port and the resistance inlet are one node; flows are opposite
    assert np.array_equal(res["vol.port.p"], res["res.a.p"])
    assert np.allclose(res["res.a.q"], -res["vol.port.q"])
    assert np.allclose(res["tank.port.q"], res["res.a.q"])       # what leaves the volume enters the tank
    assert res.units["vol.port.p"] == "Pa" and res.units["res.a.q"] == "m^3/s"
    with pytest.raises(KeyError, match="did you mean: vol.port.p"):
        res["vol.port.pp"]
    df = res.to_pandas()
    assert list(df.index[:2]) == [0.0, 0.002] and "res.a.q" in df.columns
    csv = res.to_csv(tmp_path / "out.csv", paths=["vol.port.p", "res.a.q"])
    lines = csv.read_text().splitlines()
    assert lines[0] == "time [s],vol.port.p [Pa],res.a.q [m^3/s]" and len(lines) == 52
    fig = res.plot("vol.port.p", "res.a.q", file=tmp_path / "plot.png")
    assert (tmp_path / "plot.png").stat().st_size > 5000 and len(fig.axes) == 2


def test_parameters_change_without_recompiling(laminar_discharge):
    system = hn.compile(laminar_discharge)
    f = system.f_ode
    r1 = hn.simulate(system, 0.05, params={"res.G": 1e-12})
    r2 = hn.simulate(system, 0.05, params={"res.G": 4e-12})
    assert system.f_ode is f
    for res, G in ((r1, 1e-12), (r2, 4e-12)):
        exact = 2e5 + 98e5 * np.exp(-G * 1.5e9 * res.t / 2e-4)
        assert np.allclose(res["vol.port.p"], exact, rtol=1e-5)
    assert r2.params["res.G"] == 4e-12


def test_instance_units_of_port_variables():
    from hydronet.components import Step
    c = hn.Circuit("units")
    c.add("force", Step(units={"y": "N"}))
    c.add("plain", Step())
    res = hn.simulate(hn.compile(c), 0.1, n_points=3)
    assert res.units["force.y"] == "N" and res.units["plain.y"] == "1"
    with pytest.raises(hn.errors.ParameterError, match="no port variable 'z'"):
        Step(units={"z": "N"})
