"""The registered water_hammer circuit: its default run against Joukowsky and 4L/c, its summary, and
its settings (reference section Lines)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import hydronet as hn
from hydronet.circuits.water_hammer import WATER_HAMMER_DEFAULTS, dissipative_period, hammer_metrics, water_hammer
from hydronet.components.lines import steady_drop
from hydronet.errors import ParameterError


@pytest.fixture(scope="module")
def run():
    circuit = hn.circuits.get("water_hammer")
    system = hn.compile(circuit)
    res = hn.simulate(system, circuit.metadata["t_end"], n_points=circuit.metadata["n_points"])
    return circuit, system, res


def test_registered_with_a_default_scenario(run):
    circuit, _, _ = run
    assert "water_hammer" in hn.circuits.names()
    assert circuit.metadata["t_end"] == pytest.approx(0.2)
    assert set(circuit.metadata["plot"]) <= set(circuit.metadata["csv"]) | {"line.a.p"}


def test_starts_in_the_steady_flow_of_the_open_valve(run):
    _, system, res = run
    op = hn.steady_state(system)
    q = res["valve.a.q"]
    assert q[0] == pytest.approx(op.values["valve.a.q"], rel=1e-6)
    before = res.t < WATER_HAMMER_DEFAULTS["t_close"][0]
    assert np.ptp(q[before]) < 1e-6 * q[0]                       # nothing moves before the closure
    L, D = WATER_HAMMER_DEFAULTS["L"][0], WATER_HAMMER_DEFAULTS["D"][0]
    drop = res["line.a.p"][0] - res["line.b.p"][0]
    assert drop == pytest.approx(steady_drop(q[0], L=L, D=D, rho=850.0, eta=0.01), rel=1e-6)


def test_peak_and_period_beside_joukowsky_and_4L_over_c(run):
    """Oil, 20 mm, laminar at 1 m/s: the peak rise is Joukowsky plus the line packing of friction
    (within +0 .. +6 %), the period 4L/c lengthened by the viscous drop of the wave speed (+0 .. +4 %)."""
    _, _, res = run
    m = hammer_metrics(res)
    assert m.v0 == pytest.approx(1.02, rel=0.02)
    assert m.joukowsky == pytest.approx(850.0 * math.sqrt(1.65e9 / 850.0) * m.v0, rel=1e-12)
    assert 1.0 <= m.peak_rise / m.joukowsky <= 1.06
    assert m.period_theory == pytest.approx(4 * 20.0 / math.sqrt(1.65e9 / 850.0), rel=1e-12)
    assert 1.0 <= m.period / m.period_theory <= 1.04
    assert m.period == pytest.approx(dissipative_period(20.0, 0.02), rel=0.01)    # the viscous lengthening
    assert abs(res["valve.a.q"][-1]) < 1e-3 * res["valve.a.q"][0]      # the valve is closed


def test_summary_prints_theory_beside_simulation(run):
    circuit, _, res = run
    lines = circuit.metadata["summary"](res)
    text = "\n".join(lines)
    for what in ("Joukowsky", "simulated peak", "4L/c", "exact dissipative", "simulated period"):
        assert what in text
    m = hammer_metrics(res)
    assert f"{m.joukowsky / 1e5:8.2f} bar" in text and f"{1e3 * m.period_theory:8.2f} ms" in text


def test_summary_of_a_run_too_short_says_so():
    circuit = water_hammer()
    res = hn.simulate(hn.compile(circuit), 0.03, n_points=301)
    assert circuit.metadata["summary"](res)[0].startswith("water hammer: the run ends before")


def test_unknown_setting_is_refused():
    with pytest.raises(ParameterError, match="T_clos"):
        water_hammer(T_clos=1e-3)
