"""Valves: spool body, three-way spool valve, pressure control valve (reference section 4), check and
relief valves."""
from __future__ import annotations

import math

import numpy as np
import pytest
from component_helpers import GAMMA, evaluate, integral, sensitivity, storage, two_port_bench

import hydronet as hn
from hydronet.components import (CheckValve, Fixed, Force, FlowSource, Orifice, PressureControlValve,
                                 PressureSource, RectangularEdge, RegulatorValve, ReliefValve, SpoolBody,
                                 SpoolValve3Way, Step, Tank, TriangularEdge, Volume)
from hydronet.errors import ParameterError

# ---- three-way spool valve ---------------------------------------------------------------------


def three_way(geometry: str = "rectangular", x: float = 0.0, **opts) -> hn.System:
    c = hn.Circuit("3way")
    P, A, T = c.add("P", PressureSource(p=41e5)), c.add("A", PressureSource(p=21e5)), c.add("T", Tank())
    valve = c.add("valve", SpoolValve3Way(geometry=geometry, **opts))
    pos = c.add("pos", Fixed(s0=x))
    c.connect(P.port, valve.P)
    c.connect(A.port, valve.A)
    c.connect(T.port, valve.T)
    c.connect(pos.flange, valve.flange)
    return hn.compile(c)


def single_edge(edge, p_a: float, p_b: float) -> hn.System:
    return hn.compile(two_port_bench(edge, p_a=p_a, p_b=p_b))


@pytest.mark.parametrize("geometry, edge", [("rectangular", RectangularEdge), ("triangular", TriangularEdge)])
def test_three_way_valve_is_two_edges_opening_to_either_side(geometry, edge):
    system = three_way(geometry)
    pa = single_edge(edge(), 41e5, 21e5)
    at = single_edge(edge(direction=-1), 21e5, 1e5)
    for x in (-1.5e-3, -5e-4, 0.0, 3e-4, 1.2e-3):
        vals = {k: evaluate(system, f"valve.{k}", {"pos.s0": x}) for k in ("q_PA", "q_AT", "P.q", "A.q", "T.q")}
        assert vals["q_PA"] == pytest.approx(evaluate(pa, "dut.a.q", {"pos.s0": x}), rel=1e-14)
        assert vals["q_AT"] == pytest.approx(evaluate(at, "dut.a.q", {"pos.s0": x}), rel=1e-14)
        # port flows into the valve: P feeds, A takes the difference, T drains; nothing is stored
        assert vals["P.q"] == vals["q_PA"] and vals["T.q"] == -vals["q_AT"]
        assert vals["P.q"] + vals["A.q"] + vals["T.q"] == pytest.approx(0.0, abs=1e-18)
    open_pa = evaluate(system, "valve.q_PA", {"pos.s0": 1.2e-3})
    open_at = evaluate(system, "valve.q_AT", {"pos.s0": -1.2e-3})
    assert open_pa > 50 * evaluate(system, "valve.q_AT", {"pos.s0": 1.2e-3})
    assert open_at > 50 * evaluate(system, "valve.q_PA", {"pos.s0": -1.2e-3})


def test_ideal_three_way_valve_is_closed_inside_the_overlaps():
    system = three_way(leakage=False, u_PA=3e-4, u_AT=6e-4)
    for x in (-5.9e-4, 0.0, 2.9e-4):
        assert evaluate(system, "valve.q_PA", {"pos.s0": x}) == 0.0
        assert evaluate(system, "valve.q_AT", {"pos.s0": x}) == 0.0
    assert evaluate(system, "valve.q_PA", {"pos.s0": 3.1e-4}) > 0
    assert evaluate(system, "valve.q_AT", {"pos.s0": -6.1e-4}) > 0


def test_signal_driven_three_way_valve():
    c = hn.Circuit("3way_signal")
    P, A, T = c.add("P", PressureSource(p=41e5)), c.add("A", PressureSource(p=21e5)), c.add("T", Tank())
    valve = c.add("valve", SpoolValve3Way(geometry="circular", position="signal"))
    c.connect(P.port, valve.P)
    c.connect(A.port, valve.A)
    c.connect(T.port, valve.T)
    system = hn.compile(c)
    assert system.inputs == ["valve.x"]
    by_flange = three_way("circular")
    for x in (-1e-3, 0.0, 1e-3):
        assert evaluate(system, "valve.A.q", inputs={"valve.x": x}) == pytest.approx(
            evaluate(by_flange, "valve.A.q", {"pos.s0": x}), rel=1e-14)
    # finite Jacobian where the supply edge opens and at zero pressure drop across it
    for p_a in (21e5, 41e5):
        d = sensitivity(system, "valve.q_PA", "valve.x", {"A.p": p_a}, {"valve.x": 5e-4})
        assert math.isfinite(d)


# ---- spool body ----------------------------------------------------------------------------------


def spool_bench(F: float, p_fb: float = 5e5, **spool) -> hn.Circuit:
    c = hn.Circuit("spool")
    spool_ = c.add("spool", SpoolBody(**spool))
    fb = c.add("fb", PressureSource(p=p_fb))
    force = c.add("force", Force())
    c.connect(fb.port, spool_.feedback)
    c.connect(force.flange, spool_.flange)
    return c


def test_spool_body_settles_at_its_force_balance_and_rings_at_sqrt_c_over_m():
    m, d, c_, F0, A_F = 0.02, 2.0, 8000.0, 10.0, 4e-5
    system = hn.compile(spool_bench(0.0, m=m, d=d, c=c_, F0=F0, A_F=A_F, x_min=-5e-3, x_max=5e-3))
    F = 30.0
    res = hn.simulate(system, 0.5, inputs={"force.u": F}, rtol=1e-10, atol=1e-12, n_points=20001)
    x_eq = (F - A_F * (5e5 - 1e5) - F0) / c_
    assert res.final("spool.flange.s") == pytest.approx(x_eq, rel=1e-8)
    y = res["spool.flange.s"] - x_eq
    up = np.where((y[:-1] < 0) & (y[1:] >= 0))[0]
    wd = math.sqrt(c_ / m) * math.sqrt(1 - (d / (2 * math.sqrt(c_ * m))) ** 2)
    assert 2 * math.pi / np.mean(np.diff(res.t[up])) == pytest.approx(wd, rel=1e-3)
    # the feedback chamber exchanges exactly the displaced volume
    assert np.allclose(res["spool.feedback.q"], -A_F * res["spool.v"], rtol=1e-14, atol=0)


def test_spool_body_rests_on_its_stops():
    system = hn.compile(spool_bench(0.0, m=0.01, f_stop=2000.0, x_min=-1e-3, x_max=1e-3))
    k = 0.01 * (2 * math.pi * 2000.0) ** 2
    for F, side in ((200.0, 1), (-200.0, -1)):
        res = hn.simulate(system, 0.1, inputs={"force.u": F}, rtol=1e-10, atol=1e-12)
        # net force beyond the stop, pushing into it
        net = F - 5e-5 * 4e5 - 20.0 - 5000.0 * side * 1e-3
        x = res.final("spool.flange.s")
        assert side * (x - side * 1e-3) == pytest.approx(side * net / (k + 5000.0), rel=1e-4)


# ---- pressure control valve ----------------------------------------------------------------------


def pcv_bench(geometry: str = "triangular", F_M: float = 60.0, solenoid: str = "parameter",
              **valve) -> hn.Circuit:
    """Supply 20 bar -> PCV -> consumer volume with a load orifice to tank (reference section 4)."""
    c = hn.Circuit("pcv")
    src, tank, drain = c.add("src", PressureSource(p=20e5)), c.add("tank", Tank()), c.add("drain", Tank())
    opts = {"F_M": F_M} if solenoid == "parameter" else {}
    pcv = c.add("pcv", PressureControlValve(geometry=geometry, solenoid=solenoid, **opts, **valve))
    vol = c.add("vol", Volume(V=1e-5))
    load = c.add("load", Orifice(A=1e-7))
    c.connect(src.port, pcv.P)
    c.connect(pcv.T, tank.port)
    c.connect(pcv.A, vol.port, load.a)
    c.connect(load.b, drain.port)
    return c


def test_pressure_control_valve_settles_at_its_force_balance():
    system = hn.compile(pcv_bench())
    pressures = []
    for F_M in (40.0, 60.0, 80.0):
        res = hn.simulate(system, 0.3, params={"pcv.F_M": F_M})
        op = hn.steady_state(system, params={"pcv.F_M": F_M},
                             start={"vol.port.p": res.final("vol.port.p"), "pcv.x": res.final("pcv.x")})
        p, x = op["vol.port.p"], op["pcv.x"]
        # spool: F_M = A_F*(p_A - p_T) + F0 + c*x (inside the stops); consumer: supply = tank + load flow
        assert F_M == pytest.approx(5e-5 * (p - 1e5) + 20.0 + 5000.0 * x, rel=1e-9)
        assert op["pcv.q_PA"] - op["pcv.q_AT"] == pytest.approx(op["load.a.q"], rel=1e-9)
        assert 5e-4 < x < 1e-3                      # load flow: equilibrium outside the overlap
        assert res.final("vol.port.p") == pytest.approx(p, rel=1e-4)   # the transient got there
        pressures.append(p)
    assert pressures[0] < pressures[1] < pressures[2]
    # no solenoid force: the spring holds the spool on x_min, A is drained to T
    res = hn.simulate(system, 0.1, params={"pcv.F_M": 0.0})
    assert res.final("pcv.x") < -1e-3 and res.final("vol.port.p") < 1.05e5


def test_pressure_control_valve_conserves_mass_in_a_solenoid_step():
    c = pcv_bench(solenoid="signal")
    step = c.add("step", Step(offset=40.0, height=30.0, t0=0.02))
    c.connect(step.y, c.pcv.F_M)
    res = hn.simulate(hn.compile(c), 0.1, rtol=1e-10, atol=1e-12, n_points=20001)
    # the spool chambers exchange A_F*v between A and T: the valve as a whole stores nothing
    total = res["pcv.P.q"] + res["pcv.A.q"] + res["pcv.T.q"]
    assert np.max(np.abs(total)) < 1e-12 * np.max(np.abs(res["pcv.P.q"]))
    assert np.max(np.abs(res["pcv.A.q"] - (res["pcv.q_AT"] - res["pcv.q_PA"] - 5e-5 * res["pcv.v"]))) < 1e-15
    # consumer volume: what the valve delivered minus the load went into compression
    into_volume = integral(res.t, -res["pcv.A.q"]) - integral(res.t, res["load.a.q"])
    assert into_volume == pytest.approx(storage(1e-5, 1e5, res.final("vol.port.p")), rel=1e-3)
    assert res.at("vol.port.p", 0.019) < res.final("vol.port.p")


@pytest.mark.parametrize("geometry", ["rectangular", "circular"])
def test_other_notch_geometries_regulate_near_the_same_pressure(geometry):
    res = hn.simulate(hn.compile(pcv_bench(geometry)), 0.3, n_points=3001)
    p = res["vol.port.p"][res.t > 0.2]
    # the reference finds these notches less stable: allow a limit cycle, but around the set point
    assert np.mean(p) == pytest.approx((60.0 - 20.0 - 5000.0 * np.mean(res["pcv.x"][res.t > 0.2])) / 5e-5 + 1e5,
                                       rel=2e-2)


def test_pressure_control_valve_refuses_overlaps_beyond_the_stroke():
    with pytest.raises(ParameterError, match=r"pcv\.u_PA.*stroke"):
        hn.compile(pcv_bench(u_PA=1e-3, x_max=1e-3))
    with pytest.raises(ParameterError, match=r"pcv\.u_AT.*stroke"):
        hn.compile(pcv_bench(u_AT=2e-3))
    system = hn.compile(pcv_bench())
    with pytest.raises(ParameterError, match=r"pcv\.u_PA"):
        system.param_vector({"pcv.u_PA": 1.5e-3})       # also when changed without recompiling
    with pytest.raises(ParameterError, match=r"pcv\.a4"):
        hn.compile(pcv_bench(n_N=8, a4=4e-3))
    with pytest.raises(ParameterError, match="solenoid"):
        PressureControlValve(solenoid="hydraulic")


# ---- check and relief valves ---------------------------------------------------------------------


def test_check_valve_blocks_reverse_flow_and_opens_smoothly_above_cracking():
    system = hn.compile(two_port_bench(CheckValve(p_crack=0.3e5, dp_open=0.5e5, A_max=1e-5, A_leak=1e-12)))

    def q(dp):
        return evaluate(system, "dut.a.q", {"pa.p": 1e5 + dp, "pb.p": 1e5})
    assert q(5e5) == pytest.approx(GAMMA * (1e-5 + 1e-12) * math.sqrt(5e5), rel=1e-6)      # fully open
    assert abs(q(-5e5)) < GAMMA * 1.1e-12 * math.sqrt(5e5) and q(-5e5) < 0               # leak only
    assert 0 < q(0.2e5) < GAMMA * 1.1e-12 * math.sqrt(0.2e5)
    dps = np.linspace(-1e5, 2e5, 301)
    flows = np.array([q(d) for d in dps])
    assert np.all(np.diff(flows) > 0)
    # C1: derivative continuous across the cracking and full-open pressures, and finite at dp = 0
    for edge in (0.0, 0.3e5, 0.8e5):
        lo, hi = (sensitivity(system, "dut.a.q", "pa.p", {"pa.p": 1e5 + edge + s, "pb.p": 1e5}) for s in (-1e-3, 1e-3))
        assert math.isfinite(lo) and hi == pytest.approx(lo, rel=1e-3, abs=1e-16)


def test_relief_valve_limits_the_pressure_of_a_pump_flow():
    c = hn.Circuit("relief")
    pump = c.add("pump", FlowSource(q=5e-5))
    vol = c.add("vol", Volume(V=1e-4))
    rv = c.add("rv", ReliefValve(p_crack=100e5, dp_open=10e5, A_max=1e-5))
    tank = c.add("tank", Tank())
    c.connect(pump.port, vol.port, rv.a)
    c.connect(rv.b, tank.port)
    res = hn.simulate(hn.compile(c), 0.2, rtol=1e-10, atol=1e-12, n_points=4001)
    p = res.final("vol.port.p")
    assert 101e5 < p < 111e5
    assert res.final("rv.a.q") == pytest.approx(5e-5, rel=1e-6)
    # below cracking the valve only leaks: the volume fills at the pump flow
    early = res["vol.port.p"] < 99e5
    assert np.all(res["rv.a.q"][early] < 1e-8)
    assert integral(res.t, res["rv.a.q"]) + storage(1e-4, 1e5, p) == pytest.approx(5e-5 * 0.2, rel=1e-4)


def test_pressure_valves_refuse_bad_parameters():
    with pytest.raises(ParameterError, match=r"dut\.dp_open"):
        hn.compile(two_port_bench(ReliefValve(dp_open=0.0)))
    with pytest.raises(ParameterError, match=r"dut\.A_max"):
        hn.compile(two_port_bench(CheckValve(A_max=-1e-6)))


# ---- pressure regulator valve (feedback pressure against the spring) ------------------------------


def regulator_bench(p_P: float = 33e5, p_A: float = 15e5, **valve) -> hn.Circuit:
    """Measured supply pressure ``P`` and actuator chamber ``A`` as sources, ``T`` to tank."""
    c = hn.Circuit("regulator")
    P, A, T = c.add("P", PressureSource(p=p_P)), c.add("A", PressureSource(p=p_A)), c.add("T", Tank())
    reg = c.add("reg", RegulatorValve(**valve))
    c.connect(P.port, reg.P)
    c.connect(A.port, reg.A)
    c.connect(T.port, reg.T)
    return c


def test_regulator_valve_balances_the_measured_pressure_against_the_spring():
    system = hn.compile(regulator_bench())
    m, c, F0, A_F, l_R, u = 0.015, 16000.0, 29.0, 5e-5, 0.0082, 2.4e-4
    dps = np.linspace(28e5, 36e5, 17)
    ops = []
    for dp in dps:
        x_guess = (A_F * dp - F0) / c
        ops.append(hn.steady_state(system, params={"P.p": 1e5 + dp}, start={"reg.x": x_guess}))
    x = np.array([op["reg.x"] for op in ops])
    # force balance off the stops: A_F*(p_P - p_T) = F0 + c*x, the pressure opens against the spring
    assert np.allclose(A_F * dps, F0 + c * x, rtol=1e-9)
    assert np.all(np.abs([op["reg.v"] for op in ops]) < 1e-12)
    # the land centred at l_R: supply edge open above, tank edge open below
    q_PA, q_AT = np.array([op["reg.q_PA"] for op in ops]), np.array([op["reg.q_AT"] for op in ops])
    assert np.all(np.diff(q_PA) >= 0) and np.all(np.diff(q_AT) <= 0)      # opening monotonic in pressure
    assert np.all(np.diff(q_PA - q_AT) > 0)                               # net chamber feed strictly rising
    assert q_PA[x > l_R + u + 1e-4].min() > 5 * np.abs(q_PA[x < l_R - u]).max()     # beyond the leakage
    assert q_AT[x < l_R - u - 1e-4].min() > 5 * np.abs(q_AT[x > l_R + u]).max()
    centred = (F0 + c * l_R) / A_F
    op = hn.steady_state(system, params={"P.p": 1e5 + centred}, start={"reg.x": l_R})
    assert op["reg.x"] == pytest.approx(l_R, rel=1e-9)
    # below the cracking pressure F0/A_F the spring holds it on its rest stop x = 0
    rest = hn.steady_state(system, params={"P.p": 1e5 + 0.8 * F0 / A_F}, start={"reg.x": 0.0})
    k_contact = m * (2 * math.pi * 2000.0) ** 2
    assert -rest["reg.x"] == pytest.approx(0.2 * F0 / k_contact, rel=0.02)
    assert rest["reg.q_AT"] > 100 * abs(rest["reg.q_PA"])     # the chamber drains to tank


def test_regulator_valve_measuring_chamber_conserves_mass():
    res = hn.simulate(hn.compile(regulator_bench(p_P=34e5)), 0.05, rtol=1e-10, atol=1e-12, n_points=5001)
    assert res.final("reg.x") == pytest.approx((5e-5 * 33e5 - 29.0) / 16000.0, rel=1e-6)
    total = res["reg.P.q"] + res["reg.A.q"] + res["reg.T.q"]
    assert np.max(np.abs(total)) < 1e-12 * np.max(np.abs(res["reg.P.q"]))
    # the measuring chamber fills from P as the spool moves +x, the spring chamber empties to T
    assert np.max(np.abs(res["reg.P.q"] - res["reg.q_PA"] - 5e-5 * res["reg.v"])) < 1e-15
    assert np.max(res["reg.v"]) > 0.01


def test_regulator_valve_refuses_edges_that_can_never_open():
    with pytest.raises(ParameterError, match=r"reg\.h_max.*never open"):
        hn.compile(regulator_bench(h_max=1e-4))
    with pytest.raises(ParameterError, match=r"reg\.u_AT.*never open"):
        hn.compile(regulator_bench(l_R=2e-4))
    with pytest.raises(ParameterError, match=r"reg\.eps_stop"):
        hn.compile(regulator_bench(l_R=1e-3, u_AT=1e-4, eps_stop=2e-4))
    with pytest.raises(ParameterError, match=r"reg\.m"):
        hn.compile(regulator_bench(m=0.0))
    with pytest.raises(ParameterError, match="geometry"):
        RegulatorValve(geometry="square")
    system = hn.compile(regulator_bench())
    with pytest.raises(ParameterError, match=r"reg\.h_max"):
        system.param_vector({"reg.u_PA": 5e-3})
