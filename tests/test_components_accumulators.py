"""Accumulator (fluid-power.md, "Actuators and accumulators"): gas law, volume balance, empty below
precharge, discharge end states, hydraulic capacitance V_gas/(n p)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import hydronet as hn
from hydronet.analysis import linearize
from hydronet.components import Accumulator, FlowSource, Orifice, PressureSource, Tank
from hydronet.errors import ParameterError

E0, KP = 1.65e9, 9.558
V0, P0, V_DEAD = 1e-3, 50e5, 1e-6


def E(p):
    return E0 + KP * p


def dead_volume_compression(p, p_start):
    """Oil pushed into the dead volume V_dead/E(p) dp, integrated: V_dead/Kp*ln(E(p)/E(p_start))."""
    return V_DEAD / KP * np.log(E(p) / E(p_start))


def charged_by_flow(q: float, n: float, p_start: float) -> hn.Circuit:
    c = hn.Circuit("charge")
    acc = c.add("acc", Accumulator(V0=V0, p0=P0, n=n, V_dead=V_DEAD, p_oil=p_start))
    src = c.add("src", FlowSource(q=q))
    c.connect(src.port, acc.port)
    return c


@pytest.mark.parametrize("p_start", [60e5, 25e5], ids=["charged", "from_empty"])
@pytest.mark.parametrize("n", [1.0, 1.4])
def test_charging_keeps_the_polytropic_invariant_and_stores_the_inflow(n, p_start):
    q = 1e-4
    res = hn.simulate(hn.compile(charged_by_flow(q, n, p_start)), 5.0, rtol=1e-10, atol=1e-12, n_points=201)
    p_gas, v_gas, v_oil, p_oil = res["acc.p_gas"], res["acc.V_gas"], res["acc.V_oil"], res["acc.p_oil"]
    # p_gas*V_gas^n = p0*V0^n along the whole run
    assert np.allclose(p_gas * v_gas ** n, P0 * V0 ** n, rtol=1e-12, atol=0)
    assert np.allclose(v_oil, V0 - v_gas, rtol=0, atol=1e-18)
    # stored oil (gas side + compressed dead volume) = integral of the inflow q*t
    stored = (v_oil - v_oil[0]) + dead_volume_compression(p_oil, p_start)
    assert np.allclose(stored, q * res.t, rtol=1e-7, atol=1e-12)
    # charged: gas pressure = oil pressure; closed form p = p0*(V0/(V0 - V_oil))^n with V_oil from the flow
    assert np.allclose(p_gas[p_oil > 1.05 * P0], p_oil[p_oil > 1.05 * P0], rtol=1e-12)
    v_oil_end = V0 * (1 - (P0 / max(p_start, P0)) ** (1 / n)) + q * 5.0 - dead_volume_compression(p_oil[-1], p_start)
    assert p_oil[-1] == pytest.approx(P0 * (V0 / (V0 - v_oil_end)) ** n, rel=1e-7)
    assert p_oil[-1] > 1.9 * P0                       # well charged (isothermal from empty: 2 p0)


def test_below_precharge_no_oil_is_stored_and_only_the_dead_volume_compresses():
    q, p_start, t_end = 1e-7, 2e5, 0.01
    res = hn.simulate(hn.compile(charged_by_flow(q, 1.4, p_start)), t_end, rtol=1e-10, atol=1e-12, n_points=101)
    p = res["acc.p_oil"]
    # V_dead/E(p) dp/dt = q  ->  E(p) = E(p_start)*exp(Kp*q*t/V_dead)
    exact = (E(p_start) * np.exp(KP * q * res.t / V_DEAD) - E0) / KP
    assert np.allclose(p, exact, rtol=1e-7)
    assert p[-1] < 0.5 * P0                           # stayed well below precharge
    assert np.max(np.abs(res["acc.V_oil"])) < 1e-15   # empty: no oil on the gas side
    assert np.allclose(res["acc.V_gas"], V0, rtol=1e-12)
    assert np.allclose(res["acc.p_gas"], P0, rtol=1e-12)


def discharging(n: float, p_start: float, p_tank: float) -> hn.Circuit:
    c = hn.Circuit("discharge")
    acc = c.add("acc", Accumulator(V0=V0, p0=P0, n=n, V_dead=V_DEAD, p_oil=p_start))
    valve = c.add("valve", Orifice(A=1e-5))
    tank = c.add("tank", Tank(p=p_tank))
    c.connect(acc.port, valve.a)
    c.connect(valve.b, tank.port)
    return c


def test_discharge_to_a_tank_below_precharge_empties_the_accumulator():
    res = hn.simulate(hn.compile(discharging(1.4, 100e5, 1e5)), 5.0, rtol=1e-10, atol=1e-12)
    assert res.final("acc.p_oil") == pytest.approx(1e5, rel=1e-6)
    assert res.final("acc.p_gas") == pytest.approx(P0, rel=1e-12)     # gas back at precharge
    assert abs(res.final("acc.V_oil")) < 1e-15                         # nothing left
    assert res["acc.V_oil"][0] == pytest.approx(V0 * (1 - 0.5 ** (1 / 1.4)), rel=1e-12)


@pytest.mark.parametrize("n", [1.0, 1.4])
def test_discharge_to_a_tank_above_precharge_ends_on_the_gas_law(n):
    p_tank = 80e5
    res = hn.simulate(hn.compile(discharging(n, 150e5, p_tank)), 5.0, rtol=1e-10, atol=1e-12)
    assert res.final("acc.p_gas") == pytest.approx(p_tank, rel=1e-9)
    assert res.final("acc.V_oil") == pytest.approx(V0 * (1 - (P0 / p_tank) ** (1 / n)), rel=1e-8)
    assert res.final("acc.port.q") == pytest.approx(0.0, abs=1e-9)


def held_at(p: float, n: float) -> hn.Circuit:
    c = hn.Circuit("held")
    acc = c.add("acc", Accumulator(V0=V0, p0=P0, n=n, V_dead=V_DEAD, G_in=1e-8))
    src = c.add("src", PressureSource(p=p))
    c.connect(src.port, acc.port)
    return c


@pytest.mark.parametrize("n", [1.0, 1.4])
def test_hydraulic_capacitance_is_v_gas_over_n_p(n):
    p = 100e5
    system = hn.compile(held_at(p, n))
    op = hn.steady_state(system)
    v_gas = V0 * (P0 / p) ** (1 / n)
    assert op["acc.p_oil"] == pytest.approx(p, rel=1e-12)
    assert op["acc.V_gas"] == pytest.approx(v_gas, rel=1e-10)
    # linearization: C dp/dt = G_in (p_src - p)  ->  A = -G_in/C, C = V_gas/(n p) + V_dead/E(p)
    lin = linearize(system, op, inputs=["src.p"])
    assert lin.states == ["acc.p_oil"]
    cap = -1e-8 / lin.A[0, 0]
    assert cap == pytest.approx(v_gas / (n * p) + V_DEAD / E(p), rel=1e-9)
    assert lin.B[0, 0] == pytest.approx(-lin.A[0, 0], rel=1e-12)
    # finite difference of the steady state's stored oil: dV_oil/dp = V_gas/(n p)
    h = 1e3
    v_hi = hn.steady_state(system, params={"src.p": p + h})["acc.V_oil"]
    v_lo = hn.steady_state(system, params={"src.p": p - h})["acc.V_oil"]
    assert (v_hi - v_lo) / (2 * h) == pytest.approx(v_gas / (n * p), rel=1e-6)


def test_smooth_empty_charged_transition_is_monotone_and_bounded():
    # sweep the held pressure across precharge: V_gas <= V0, V_oil rises monotonically from 0
    system = hn.compile(held_at(P0, 1.4))
    ps = P0 * np.array([0.5, 0.98, 0.995, 1.0, 1.005, 1.02, 1.5])
    v_oil = np.array([hn.steady_state(system, params={"src.p": p})["acc.V_oil"] for p in ps])
    assert np.all(np.diff(v_oil) > 0)
    assert np.all(v_oil >= 0) and np.all(v_oil < V0)
    assert v_oil[0] == 0.0
    # at p0 the soft floor stores V0*w*ln2/(n p0), w = 1e-3 p0
    assert v_oil[3] == pytest.approx(V0 * (1 - (1 / (1 + 1e-3 * math.log(2))) ** (1 / 1.4)), rel=1e-9)
    # 20 widths above p0 it is the gas law to machine precision
    assert v_oil[5] == pytest.approx(V0 * (1 - (1 / 1.02) ** (1 / 1.4)), rel=1e-12)


def test_bad_parameters_are_refused():
    system = hn.compile(held_at(100e5, 1.4))
    with pytest.raises(ParameterError, match=r"acc\.n"):
        system.param_vector({"acc.n": 1.8})
    with pytest.raises(ParameterError, match=r"acc\.n"):
        system.param_vector({"acc.n": 0.9})
    with pytest.raises(ParameterError, match=r"acc\.p0"):
        system.param_vector({"acc.p0": 0.0})
    with pytest.raises(ParameterError, match=r"acc\.V0"):
        system.param_vector({"acc.V0": -1e-3})
    with pytest.raises(ParameterError, match="p_gs"):
        Accumulator(p_gs=1e5)
