"""Hydraulic motor and shaft-driven pump (reference fluid-power.md, Actuators): q = V_d*n/eta_vol and
T = V_d*dp*eta_hm/(2*pi) at the rated point, overall efficiency, leakage law, spin-up of a load,
own rotor inertia, a hydrostatic transmission against its closed-form operating point."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from component_helpers import evaluate

import hydronet as hn
from hydronet.components import PressureSource, Tank, Volume
from hydronet.components.motors import HydraulicMotor, ShaftPump, abs_c1
from hydronet.components.rotational import ConstantSpeed, FixedRotation, Inertia, RotationalDamper
from hydronet.errors import ParameterError

V_D, ETA_V, ETA_HM, DP_NOM, N_NOM = 1e-5, 0.95, 0.9, 200e5, 25.0
D = V_D / (2 * math.pi)
C_MOTOR = V_D * N_NOM * (1 / ETA_V - 1) / DP_NOM


@pytest.fixture(scope="module")
def bench():
    """Motor between two pressure sources, shaft turned by a speed source (no states)."""
    c = hn.Circuit("motor_bench")
    pa, pb = c.add("pa", PressureSource(p=201e5)), c.add("pb", PressureSource(p=1e5))
    mo = c.add("mo", HydraulicMotor(V_d=V_D, eta_vol=ETA_V, eta_hm=ETA_HM, dp_nom=DP_NOM, n_nom=N_NOM))
    sp = c.add("sp", ConstantSpeed(w=2 * math.pi * N_NOM))
    c.connect(pa.port, mo.a)
    c.connect(pb.port, mo.b)
    c.connect(mo.shaft, sp.flange)
    return hn.compile(c)


def test_rated_point_flow_torque_and_overall_efficiency(bench):
    q, T = evaluate(bench, "mo.a.q"), evaluate(bench, "mo.T")
    assert q == pytest.approx(V_D * N_NOM / ETA_V, rel=1e-12)
    assert T == pytest.approx(V_D * DP_NOM * ETA_HM / (2 * math.pi), rel=1e-12)
    # the load takes T: -shaft.tau; power out over power in is eta_vol*eta_hm
    assert -evaluate(bench, "mo.shaft.tau") == pytest.approx(T, rel=1e-14)
    assert T * 2 * math.pi * N_NOM / (DP_NOM * q) == pytest.approx(ETA_V * ETA_HM, rel=1e-12)
    assert evaluate(bench, "mo.b.q") == pytest.approx(-q, rel=1e-14)


@pytest.mark.parametrize("n, dp", [(5.0, 50e5), (40.0, 300e5), (25.0, 1e5)])
def test_torque_efficiency_holds_everywhere_and_leakage_is_laminar(bench, n, dp):
    params = {"sp.w": 2 * math.pi * n, "pa.p": 1e5 + dp}
    assert evaluate(bench, "mo.T", params) == pytest.approx(V_D * dp * ETA_HM / (2 * math.pi), rel=1e-12)
    # speed-independent leakage: q = V_d*n + C_leak*dp, so eta_vol rises with speed
    assert evaluate(bench, "mo.a.q", params) == pytest.approx(V_D * n + C_MOTOR * dp, rel=1e-12)
    # turned backwards against the pressure the friction torque still dissipates: |T| > D*dp
    back = {"sp.w": -2 * math.pi * n, "pa.p": 1e5 + dp}
    assert evaluate(bench, "mo.T", back) == pytest.approx(D * dp * (2 - ETA_HM), rel=1e-12)


def test_abs_c1_is_exact_outside_its_band_even_and_c1():
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [abs_c1(x, 1.0), ca.jacobian(abs_c1(x, 1.0), x)])
    for xi in (-5.0, -1.0, 1.0, 3.0):
        assert float(f(xi)[0]) == abs(xi)
    ys = np.linspace(-1, 1, 201)
    vals = np.array([float(f(y)[0]) for y in ys])
    assert np.allclose(vals, vals[::-1], rtol=0, atol=1e-15) and np.all(vals >= 0)
    for edge in (-1.0, 1.0):
        assert float(f(edge - 1e-9)[1]) == pytest.approx(float(f(edge + 1e-9)[1]), abs=1e-7)


def loaded(d: float = 0.2, inertia: bool = False) -> hn.Circuit:
    """Motor from 200 bar gauge on a damper to ground; an Inertia load or the motor's own rotor."""
    c = hn.Circuit("motor_load")
    pa, pb = c.add("pa", PressureSource(p=201e5)), c.add("pb", PressureSource(p=1e5))
    mo = c.add("mo", HydraulicMotor(inertia=inertia, J=0.01))
    damper, g = c.add("d", RotationalDamper(d=d)), c.add("g", FixedRotation())
    c.connect(pa.port, mo.a)
    c.connect(pb.port, mo.b)
    c.connect(g.flange, damper.a)
    if inertia:
        c.connect(mo.shaft, damper.b)
    else:
        load = c.add("J", Inertia(J=0.01))
        c.connect(mo.shaft, load.a)
        c.connect(load.b, damper.b)
    return c


@pytest.mark.parametrize("inertia", [False, True])
def test_motor_spins_a_damped_load_up_to_its_torque_balance(inertia):
    d, dp = 0.2, 200e5
    res = hn.simulate(hn.compile(loaded(d, inertia)), 1.5, rtol=1e-10, atol=1e-10, n_points=151)
    w_end = ETA_HM * D * dp / d
    assert res.final("mo.w") == pytest.approx(w_end, rel=1e-8)
    # first-order spin-up with time constant J/d once the speed is well above w_eps
    late = res.t > 0.05
    assert np.allclose(res["mo.w"][late], w_end * (1 - np.exp(-d * res.t[late] / 0.01)), rtol=1e-4)
    assert res.final("mo.a.q") == pytest.approx(D * w_end + C_MOTOR * dp, rel=1e-8)


def transmission(w_p: float = 157.0, d: float = 0.05) -> hn.Circuit:
    """Speed-driven pump -> 0.1 l volume -> motor -> tank; the motor drives an inertia on a damper."""
    c = hn.Circuit("hst")
    drive, tank = c.add("drive", ConstantSpeed(w=w_p)), c.add("tank", Tank(p=1e5))
    pump = c.add("pump", ShaftPump(V_d=2e-5, eta_vol=0.9, eta_hm=0.85))
    line = c.add("line", Volume(V=1e-4, p0=1e5))
    mo = c.add("mo", HydraulicMotor(V_d=V_D, eta_vol=ETA_V, eta_hm=ETA_HM))
    load, damper, g = c.add("J", Inertia(J=0.01)), c.add("d", RotationalDamper(d=d)), c.add("g", FixedRotation())
    c.connect(drive.flange, pump.shaft)
    c.connect(tank.port, pump.inlet, mo.b)
    c.connect(pump.outlet, line.port, mo.a)
    c.connect(mo.shaft, load.a)
    c.connect(load.b, damper.b)
    c.connect(damper.a, g.flange)
    return c


def test_hydrostatic_transmission_settles_at_its_closed_form_operating_point():
    w_p, d = 157.0, 0.05
    D_p = 2e-5 / (2 * math.pi)
    C_p = 2e-5 * N_NOM * (1 - 0.9) / DP_NOM
    # pump flow D_p*w_p - C_p*dp = motor flow D*w_m + C_m*dp, motor torque eta_hm*D*dp = d*w_m
    dp = D_p * w_p / (C_p + C_MOTOR + ETA_HM * D ** 2 / d)
    w_m = ETA_HM * D * dp / d
    system = hn.compile(transmission(w_p, d))
    op = hn.steady_state(system, hold=["J.a.phi"])          # the angle turns on: no equilibrium in it
    assert op["line.port.p"] - 1e5 == pytest.approx(dp, rel=1e-9)
    assert op["J.w"] == pytest.approx(w_m, rel=1e-9)
    # the drive supplies the pump torque V_d*dp/(2*pi*eta_hm), more than it delivers: power balance
    res = hn.simulate(system, 0.5, start={"line.port.p": 1e5 + dp, "J.w": w_m}, rtol=1e-10, atol=1e-10)
    T_p = res.final("pump.T")
    assert T_p == pytest.approx(D_p * dp / 0.85, rel=1e-8)
    assert res.final("drive.flange.tau") == pytest.approx(-T_p, rel=1e-12)
    assert d * w_m ** 2 < T_p * w_p


def test_bad_settings_are_refused():
    with pytest.raises(ParameterError, match=r"mo\.eta_vol"):
        hn.compile(loaded()).param_vector({"mo.eta_vol": 0.0})
    with pytest.raises(ParameterError, match=r"mo\.eta_hm"):
        hn.compile(loaded()).param_vector({"mo.eta_hm": 1.2})
    with pytest.raises(ParameterError, match="inertia must be"):
        HydraulicMotor(inertia=1)
