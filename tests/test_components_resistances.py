"""Resistances (reference sections 1 and 2.1): variable orifice, throttle, annular gap, leakage."""
from __future__ import annotations

import math

import numpy as np
import pytest
from component_helpers import GAMMA, evaluate, integral, sensitivity, two_port_bench

import hydronet as hn
from hydronet.components import (AnnularGap, Constant, Fluid, Leakage, Tank, Throttle,
                                 VariableOrifice, Volume)
from hydronet.errors import ParameterError

ETA = 0.01


def flow(system, dp, **params):
    return evaluate(system, "dut.a.q", {"pa.p": 1e5 + dp, "pb.p": 1e5, **params})


def test_throttle_is_hagen_poiseuille_and_thins_with_temperature():
    system = hn.compile(two_port_bench(Throttle(D=1.2e-3, l=0.02)))
    for dp in (1e3, 7e5, 50e5):
        assert flow(system, dp) == pytest.approx(math.pi * 1.2e-3 ** 4 / (128 * ETA * 0.02) * dp, rel=1e-12)
        assert flow(system, -dp) == pytest.approx(-flow(system, dp), rel=1e-14)
    # eta(T) = eta*exp(-0.03*(T - T_ref)): 20 K hotter oil flows exp(0.6) times more
    hot = flow(system, 1e5, **{"fluid.T": 60.0}) / flow(system, 1e5)
    assert hot == pytest.approx(math.exp(0.6), rel=1e-12)


def test_annular_gap_with_eccentricity():
    system = hn.compile(two_port_bench(AnnularGap(D=0.02, dr=10e-6, l=0.015)))
    q0 = math.pi * 0.02 * 10e-6 ** 3 / (12 * ETA * 0.015) * 30e5
    assert flow(system, 30e5) == pytest.approx(q0, rel=1e-12)
    # fully eccentric: 2.5 times the centred leakage
    assert flow(system, 30e5, **{"dut.ecc": 10e-6}) == pytest.approx(2.5 * q0, rel=1e-12)
    assert flow(system, 30e5, **{"dut.ecc": 4e-6}) == pytest.approx((1 + 1.5 * 0.16) * q0, rel=1e-12)
    assert flow(system, -30e5) == pytest.approx(-q0, rel=1e-12)


def test_leakage_solves_the_series_quadratic_without_cancellation():
    b, dr, l = math.pi * 0.01, 15e-6, 1e-3
    system = hn.compile(two_port_bench(Leakage(b_LL=b, dr=dr, l_LL=l)))
    G = (GAMMA * b * dr) ** 2
    R_lam = 12 * ETA * l / (b * dr ** 3)
    for dp in (1e2, 1e5, 20e5, 300e5):
        q = flow(system, dp)
        # eq. (2.1): the orifice and the laminar gap take the whole pressure drop between them (the
        # regularization over dp_t ~ 40 Pa changes this by < 1e-7 where the gap dominates)
        assert q ** 2 / G + q * R_lam == pytest.approx(dp, rel=1e-7)
        assert flow(system, -dp) == pytest.approx(-q, rel=1e-14)
    # long gap: the textbook form -K*l + sqrt(...) has lost most digits, the component has not
    long = 0.05
    q = flow(system, 1e5, **{"dut.l_LL": long})
    R_long = 12 * ETA * long / (b * dr ** 3)
    assert q ** 2 / G + q * R_long == pytest.approx(1e5, rel=1e-7)
    assert q == pytest.approx(1e5 / R_long, rel=1e-3)            # laminar limit
    # no gap: a pure orifice of area b*dr
    assert flow(system, 20e5, **{"dut.l_LL": 0.0}) == pytest.approx(GAMMA * b * dr * math.sqrt(20e5), rel=1e-6)
    # smooth at dp = 0 with or without the gap: the slope is the laminar gap conductance
    g0 = sensitivity(system, "dut.a.q", "pa.p", {"pa.p": 1e5, "pb.p": 1e5})
    assert g0 == pytest.approx(1 / R_lam, rel=1e-6)
    g_orifice = sensitivity(system, "dut.a.q", "pa.p", {"pa.p": 1e5, "pb.p": 1e5, "dut.l_LL": 0.0})
    assert math.isfinite(g_orifice) and g_orifice > g0


def test_variable_orifice_follows_its_signal_and_stays_smooth_when_closed():
    c = two_port_bench(VariableOrifice(A_leak=1e-11))
    cmd = c.add("cmd", Constant(k=2e-6))
    c.connect(cmd.y, c.dut.A)
    system = hn.compile(c)
    A_eff = 1e-11 + 0.5 * (2e-6 + math.hypot(2e-6, 1e-11))
    assert flow(system, 20e5) == pytest.approx(GAMMA * A_eff * math.sqrt(20e5), rel=1e-6)
    assert flow(system, -20e5) == pytest.approx(-flow(system, 20e5), rel=1e-14)
    # opening is monotonic in the commanded area, closed (and negative) areas leave only the leak
    areas = [-1e-6, -1e-11, 0.0, 1e-11, 1e-9, 1e-7, 1e-5]
    q = [flow(system, 20e5, **{"cmd.k": a}) for a in areas]
    assert all(q2 > q1 for q1, q2 in zip(q, q[1:]))
    assert 0 < q[0] < GAMMA * 1.01e-11 * math.sqrt(20e5)
    # finite derivatives at zero area and zero pressure drop
    for a in (0.0, 1e-6):
        for dp in (0.0, 1e5):
            for wrt in ("pa.p", "cmd.k"):
                d = sensitivity(system, "dut.a.q", wrt, {"cmd.k": a, "pa.p": 1e5 + dp, "pb.p": 1e5})
                assert math.isfinite(d) and d >= 0


def test_volume_drains_through_a_throttle_exponentially():
    # constant bulk modulus: V/E*dp/dt = -G*(p - p_t), G from Hagen-Poiseuille
    c = hn.Circuit("drain", fluid=Fluid(Kp=0.0))
    vol = c.add("vol", Volume(V=1e-4, p0=50e5))
    thr = c.add("thr", Throttle(D=0.8e-3, l=0.01))
    tank = c.add("tank", Tank(p=1e5))
    c.connect(vol.port, thr.a)
    c.connect(thr.b, tank.port)
    G = math.pi * 0.8e-3 ** 4 / (128 * ETA * 0.01)
    tau = 1e-4 / (1.65e9 * G)
    res = hn.simulate(hn.compile(c), 3 * tau, rtol=1e-10, atol=1e-12, n_points=3001)
    exact = 1e5 + 49e5 * np.exp(-res.t / tau)
    assert np.max(np.abs(res["vol.port.p"] - exact)) < 1e-6 * 50e5
    # what left the volume went through the throttle
    assert integral(res.t, res["thr.a.q"]) == pytest.approx(1e-4 / 1.65e9 * (50e5 - res.final("vol.port.p")),
                                                           rel=1e-5)


def test_bad_input_is_refused_naming_component_and_parameter():
    for dut, needle in ((Throttle(D=-1e-3), "dut.D"), (AnnularGap(dr=5e-6, ecc=6e-6), "dut.ecc"),
                        (Leakage(b_LL=0.0), "dut.b_LL"), (Leakage(l_LL=-1e-3), "dut.l_LL")):
        with pytest.raises(ParameterError, match=needle.replace(".", r"\.")):
            hn.compile(two_port_bench(dut))
    for dut in (Throttle(), AnnularGap(), Leakage()):
        with pytest.raises(ParameterError, match=r"dut\.\w+: .*viscosity"):
            hn.compile(two_port_bench(dut, fluid=Fluid(eta=0.0)))
    c = two_port_bench(VariableOrifice())
    with pytest.raises(ParameterError, match=r"dut\.A_leak"):
        hn.compile(c).param_vector({"dut.A_leak": 0.0})
