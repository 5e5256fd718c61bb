"""Pressure and flow valves (hydronet.components.pressure_valves): reducing valve within its droop,
pilot-operated check and counterbalance valves at their pilot ratio, the compensated flow valve
independent of the pressure drop, the shuttle valve, conservation of flow."""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from component_helpers import GAMMA, evaluate, two_port_bench

import hydronet as hn
from hydronet.components import FlowSource, LaminarResistance, PressureSource, Tank, Volume
from hydronet.components.pressure_valves import (CounterbalanceValve, FlowControlValve, PilotOperatedCheckValve,
                                                  PressureReducingValve, ShuttleValve, band_step, rated_area)
from hydronet.errors import ParameterError

NU = 0.01 / 850.0              # default fluid: kinematic viscosity [m^2/s]


def dp_t(area: float) -> float:
    """The default fluid's transition pressure of an orifice of ``area`` (Re_crit = 12)."""
    return (12.0 * NU / (GAMMA * math.sqrt(4.0 * area / math.pi))) ** 2


def orifice(area: float, dp: float) -> float:
    return GAMMA * area * dp / (dp * dp + dp_t(area) ** 2 + 1e-6) ** 0.25


def step(x: float, start: float, width: float) -> float:
    t = min(max((x - start) / width, 0.0), 1.0)
    return t * t * (3 - 2 * t)


def test_band_step_is_a_c1_cubic_between_its_ends():
    import casadi as ca
    xs = ca.SX.sym("x")
    f = ca.Function("f", [xs], [band_step(xs, 2.0, 4.0), ca.jacobian(band_step(xs, 2.0, 4.0), xs)])
    for x in (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0):
        y, dy = (float(v) for v in f(x))
        assert y == pytest.approx(step(x, 2.0, 4.0), abs=1e-15)
        assert dy == pytest.approx(6 * (x - 2) / 16 * (1 - (x - 2) / 4) if 2 <= x <= 6 else 0.0, abs=1e-15)


# ---- pressure reducing valve -------------------------------------------------------------------


@functools.lru_cache(maxsize=None)
def reducing_system() -> hn.System:
    """Supply 101 bar -> reducing valve -> 1 l outlet volume -> flow sink ``sink.q`` (drawn)."""
    c = hn.Circuit("prv")
    sup = c.add("sup", PressureSource(p=101e5))
    prv = c.add("prv", PressureReducingValve())
    vol = c.add("out", Volume(V=1e-3, p0=30e5))
    sink = c.add("sink", FlowSource(q=-1e-5))
    c.connect(sup.port, prv.a)
    c.connect(prv.b, vol.port, sink.port)
    return hn.compile(c)


@pytest.mark.parametrize("flow", [1e-6, 1e-5, 1e-4, 4e-4, 7e-4])
def test_reducing_valve_holds_its_set_pressure_within_its_droop(flow):
    p_set, droop, A_max, p_ref = 30e5, 2e5, 1e-5, 1e5
    op = hn.steady_state(reducing_system(), params={"sink.q": -flow})
    p_b = op["out.port.p"]
    assert p_set - droop <= p_b - p_ref <= p_set
    # closed form at the operating point: the orifice law at the opening of the pressure balance
    y = 1 - step(p_b - p_ref, p_set - droop, droop)
    assert op["prv.a.q"] == pytest.approx(flow, rel=1e-9)
    assert orifice(1e-12 + A_max * y, 101e5 - p_b) == pytest.approx(flow, rel=1e-6)


def test_reducing_valve_is_an_open_orifice_below_its_band_and_closed_above():
    s = hn.compile(two_port_bench(PressureReducingValve(), p_a=51e5, p_b=11e5))
    assert evaluate(s, "dut.a.q") == pytest.approx(orifice(1e-5 + 1e-12, 40e5), rel=1e-9)
    # open below the band, so the flow reverses with the drop
    assert evaluate(s, "dut.a.q", {"pa.p": 11e5, "pb.p": 21e5}) == pytest.approx(orifice(1e-5 + 1e-12, -10e5), rel=1e-9)
    closed = evaluate(s, "dut.a.q", {"pb.p": 32e5})
    assert closed == pytest.approx(orifice(1e-12, 19e5), rel=1e-9) and closed < 1e-9
    with pytest.raises(ParameterError, match="dp_droop"):
        s.param_vector({"dut.dp_droop": 40e5})


# ---- pilot-operated check valve ----------------------------------------------------------------


def piloted_bench(valve, p_b: float) -> hn.System:
    """``two_port_bench`` of a piloted valve (a at 1 bar, b at ``p_b``) with a pilot pressure source
    ``px`` (1 bar) on its ``pilot`` port, compiled."""
    c = two_port_bench(valve, p_a=1e5, p_b=p_b)
    px = c.add("px", PressureSource(p=1e5))
    c.connect(px.port, c.components["dut"].pilot)
    return hn.compile(c)


@functools.lru_cache(maxsize=None)
def pilot_check() -> hn.System:
    return piloted_bench(PilotOperatedCheckValve(), p_b=101e5)


def test_pilot_check_passes_free_flow_above_cracking():
    s = pilot_check()
    full = 1e-5 + 1e-12
    for dp in (0.9e5, 5e5, 40e5):
        q = evaluate(s, "dut.a.q", {"pa.p": 1e5 + dp, "pb.p": 1e5})
        assert q == pytest.approx(orifice(full, dp), rel=1e-9)
    assert evaluate(s, "dut.a.q", {"pa.p": 1.2e5, "pb.p": 1e5}) == pytest.approx(orifice(1e-12, 0.2e5), rel=1e-9)


@pytest.mark.parametrize("p_load", [21e5, 101e5, 201e5])
def test_pilot_check_blocks_reverse_flow_unless_piloted_at_the_pilot_ratio(p_load):
    s = pilot_check()
    ratio, p_crack, dp_open, p_a = 3.0, 0.3e5, 0.5e5, 1e5
    threshold = p_a + (p_load - p_a + p_crack) / ratio     # pilot pressure at which it cracks
    base = {"pa.p": p_a, "pb.p": p_load}
    leak = orifice(1e-12, p_a - p_load)
    for p_x in (1e5, 0.5 * threshold, threshold - 1e3):
        assert evaluate(s, "dut.a.q", {**base, "px.p": p_x}) == pytest.approx(leak, rel=1e-9)
    open_ = evaluate(s, "dut.a.q", {**base, "px.p": threshold + dp_open / ratio + 1e3})
    assert open_ == pytest.approx(orifice(1e-5 + 1e-12, p_a - p_load), rel=1e-9)
    half = evaluate(s, "dut.a.q", {**base, "px.p": threshold + 0.5 * dp_open / ratio})
    assert half == pytest.approx(orifice(1e-12 + 0.5e-5, p_a - p_load), rel=1e-9)


# ---- counterbalance valve ----------------------------------------------------------------------


@functools.lru_cache(maxsize=None)
def counterbalance() -> hn.System:
    return piloted_bench(CounterbalanceValve(), p_b=61e5)


def test_counterbalance_holds_the_load_until_load_plus_ratio_times_pilot_reaches_the_setting():
    s = counterbalance()
    leak = orifice(1e-12, 60e5)
    assert evaluate(s, "dut.a.q") == pytest.approx(-2 * leak, rel=1e-9)        # both leak paths
    # load 60 bar over a: it opens at ratio*(p_x - p_a) = 100 - 60 bar, fully 10 bar (control) later
    crack = 1e5 + 40e5 / 3.0
    assert evaluate(s, "dut.a.q", {"px.p": crack - 1e3}) == pytest.approx(-2 * leak, rel=1e-9)
    q_open = evaluate(s, "dut.a.q", {"px.p": crack + 10e5 / 3.0 + 1e3})
    assert q_open == pytest.approx(-orifice(1e-12, 60e5) - orifice(1e-5 + 1e-12, 60e5), rel=1e-9)
    # without pilot it relieves a load above the setting
    assert evaluate(s, "dut.a.q", {"pb.p": 112e5}) == pytest.approx(-orifice(1e-12, 111e5) - orifice(1e-5 + 1e-12, 111e5), rel=1e-9)
    # free flow into the load through the check
    q_free = evaluate(s, "dut.a.q", {"pa.p": 71e5})
    assert q_free == pytest.approx(orifice(1e-5 + 1e-12, 10e5) - orifice(1e-12, -10e5), rel=1e-9)


# ---- pressure-compensated flow control valve ---------------------------------------------------


@functools.lru_cache(maxsize=None)
def flow_valve() -> hn.System:
    return hn.compile(two_port_bench(FlowControlValve(), p_a=101e5, p_b=1e5))


def test_compensated_flow_is_independent_of_the_pressure_drop_above_the_minimum():
    s = flow_valve()
    Q, dp_c, band, A_c = 10.0 / 60000.0, 6e5, 0.5e5, 2e-5
    lo, hi = Q * math.sqrt(1 - band / (2 * dp_c)), Q * math.sqrt(1 + band / (2 * dp_c))   # +-1.05 %
    dp_min = dp_c - band / 2 + (lo / (GAMMA * (A_c + 1e-12))) ** 2
    A_o = Q / (GAMMA * math.sqrt(dp_c))
    qs = []
    for dp in (1.02 * dp_min, 10e5, 30e5, 100e5, 250e5):
        op = hn.steady_state(s, params={"pa.p": 1e5 + dp})
        q = op["dut.a.q"]
        assert lo * (1 - 1e-9) <= q <= hi * (1 + 1e-9), (dp, q / Q)
        assert op["dut.b.q"] == pytest.approx(-q, rel=1e-12)                   # conserved
        assert orifice(A_o, op["dut.p_m"] - 1e5) == pytest.approx(q, rel=1e-6)  # metering orifice law
        qs.append(q)
    # the compensator droops: a higher drop closes it further at a slightly higher metering drop
    assert np.all(np.diff(qs) > 0)
    # below the minimum drop the compensator is wide open: two orifices in series, less flow
    op = hn.steady_state(s, params={"pa.p": 1e5 + 3e5})
    q = op["dut.a.q"]
    assert q < lo
    assert orifice(A_c + 1e-12, 3e5 + 1e5 - op["dut.p_m"]) == pytest.approx(q, rel=1e-6)


# ---- shuttle valve -----------------------------------------------------------------------------


@functools.lru_cache(maxsize=None)
def shuttle() -> hn.System:
    """Sources at a and b; c feeds a closed 0.1 l volume that leaks to tank through 1e-13 m^3/(s Pa)."""
    c = hn.Circuit("shuttle")
    v = c.add("v", ShuttleValve())
    pa, pb = c.add("pa", PressureSource(p=81e5)), c.add("pb", PressureSource(p=41e5))
    vol = c.add("out", Volume(V=1e-4, p0=50e5))
    leak = c.add("leak", LaminarResistance(G=1e-13))
    tank = c.add("tank", Tank())
    c.connect(pa.port, v.a)
    c.connect(pb.port, v.b)
    c.connect(v.c, vol.port, leak.a)
    c.connect(leak.b, tank.port)
    return hn.compile(c)


@pytest.mark.parametrize("p_a, p_b", [(81e5, 41e5), (41e5, 81e5), (201e5, 200e5), (11e5, 151e5)])
def test_shuttle_picks_the_higher_pressure(p_a, p_b):
    op = hn.steady_state(shuttle(), params={"pa.p": p_a, "pb.p": p_b})
    high = max(p_a, p_b)
    p_c = op["out.port.p"]
    q_leak = 1e-13 * (p_c - 1e5)
    # the higher inlet feeds the leak through the open path (an orifice drop of ~50 Pa), the lower
    # one is seated (its leakage area passes less than 1e-4 of it)
    assert high - 1e3 < p_c < high
    fed, seated = ("v.a.q", "v.b.q") if p_a > p_b else ("v.b.q", "v.a.q")
    assert abs(op[seated]) < 1e-4 * q_leak
    assert op[fed] == pytest.approx(orifice(1e-5 + 1e-12, high - p_c), rel=1e-6)
    assert op[fed] + op[seated] == pytest.approx(q_leak, rel=1e-9)
    assert op["v.a.q"] + op["v.b.q"] + op["v.c.q"] == pytest.approx(0.0, abs=1e-20)


# ---- conservation at every valve ---------------------------------------------------------------


@pytest.mark.parametrize("valve, pilot", [(PressureReducingValve, False), (PilotOperatedCheckValve, True),
                                          (CounterbalanceValve, True)])
def test_flow_is_conserved_and_pilots_take_none(valve, pilot):
    c = two_port_bench(valve(), p_a=51e5, p_b=21e5)
    if pilot:
        c.connect(c.add("px", PressureSource(p=31e5)).port, c.components["dut"].pilot)
    s = hn.compile(c)
    for p_a, p_b in ((51e5, 21e5), (21e5, 51e5), (101e5, 99e5), (5e5, 150e5)):
        pr = {"pa.p": p_a, "pb.p": p_b}
        assert evaluate(s, "dut.a.q", pr) + evaluate(s, "dut.b.q", pr) == 0.0
        if pilot:
            assert evaluate(s, "dut.pilot.q", pr) == 0.0


# ---- datasheet rating --------------------------------------------------------------------------


def test_rated_area_passes_the_rated_flow_at_the_rated_drop():
    Q, dp = 30.0 / 60000.0, 5e5
    A = rated_area(Q, dp)
    c = two_port_bench(PilotOperatedCheckValve(A_max=A, A_leak=1e-12), p_a=1e5 + dp, p_b=1e5)
    c.connect(c.add("px", Tank()).port, c.components["dut"].pilot)       # not piloted
    s = hn.compile(c)
    # fully open (dp far above cracking): the orifice law at A_max + A_leak gives Q (regularization ~1e-9)
    assert evaluate(s, "dut.a.q") == pytest.approx(Q, rel=1e-6)
    assert rated_area(Q, dp, alpha_d=0.7, rho=870.0) == pytest.approx(Q / (0.7 * math.sqrt(2 * dp / 870.0)), rel=1e-15)
    with pytest.raises(ParameterError, match="dp_nom"):
        rated_area(Q, 0.0)
    with pytest.raises(ParameterError, match="alpha_d"):
        rated_area(Q, dp, alpha_d=1.5)
