"""End stops and mechanical sensors: the smooth contact law, contact frequency, force balance, sensors,
pressure force on a flange."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from component_helpers import evaluate

import hydronet as hn
from hydronet.components import (ConstantForce, EndStop, Fixed, ForceSensor, Mass, PositionSensor, PressureForce,
                                 PressureSource, Spring, VelocitySensor)
from hydronet.components.mechanics_extra import clip_negative, contact_force, smooth_ramp, smooth_unit_step
from hydronet.errors import ParameterError

_x = ca.SX.sym("x")
RAMP = ca.Function("ramp", [_x], [smooth_ramp(_x, 1.0), ca.jacobian(smooth_ramp(_x, 1.0), _x)])
STEP = ca.Function("step", [_x], [smooth_unit_step(_x, 1.0), ca.jacobian(smooth_unit_step(_x, 1.0), _x)])


def test_smooth_ramp_and_step_are_exact_outside_their_band_and_c1_at_its_ends():
    for x in (-5.0, -1.0, 1.0, 3.0):
        r, dr = (float(v) for v in RAMP(x))
        s, ds = (float(v) for v in STEP(x))
        assert r == max(x, 0.0) and dr == (1.0 if x >= 1 else 0.0)
        assert s == (1.0 if x >= 1 else 0.0) and ds == 0.0
    for edge in (-1.0, 1.0):                       # values and slopes meet from both sides
        for f in (RAMP, STEP):
            lo, hi = f(edge - 1e-9), f(edge + 1e-9)
            assert abs(float(lo[0]) - float(hi[0])) < 1e-8
            assert abs(float(lo[1]) - float(hi[1])) < 1e-8
    xs = np.linspace(-1.5, 1.5, 301)
    r = np.array([float(RAMP(x)[0]) for x in xs])
    s = np.array([float(STEP(x)[0]) for x in xs])
    assert np.all(np.diff(r) >= 0) and np.all(np.diff(s) >= 0)
    assert np.all(r >= np.maximum(xs, 0) - 1e-15)           # a rounded max lies above the corner
    # the ramp's slope is the step
    assert np.allclose([float(RAMP(x)[1]) for x in xs], s, atol=1e-12)


def test_clip_is_exactly_zero_below_and_exact_above_its_band():
    clip = ca.Function("clip", [_x], [clip_negative(_x, 2.0), ca.jacobian(clip_negative(_x, 2.0), _x)])
    assert [float(clip(x)[0]) for x in (-3.0, 0.0, 2.0, 5.0)] == [0.0, 0.0, 2.0, 5.0]
    for edge in (0.0, 2.0):        # C1 at both ends of the band
        lo, hi = clip(edge - 1e-9), clip(edge + 1e-9)
        assert abs(float(lo[1]) - float(hi[1])) < 1e-8
    xs = np.linspace(0, 2, 101)
    vals = np.array([float(clip(x)[0]) for x in xs])
    assert np.all(np.diff(vals) >= 0) and np.all(vals <= xs + 1e-15)


def test_contact_force_is_zero_outside_contact_and_never_pulls():
    pen, rate = ca.SX.sym("pen"), ca.SX.sym("rate")
    k, d, eps = 1e6, 50.0, 1e-6
    F = ca.Function("F", [pen, rate], [contact_force(pen, rate, k, d, eps)])
    assert float(F(-2e-6, 10.0)) == 0.0 and float(F(-1e-3, -10.0)) == 0.0
    for p in np.linspace(-2e-6, 1e-4, 50):
        for v in (-100.0, -1.0, 0.0, 1.0):
            assert float(F(p, v)) >= 0.0
    # in contact and compressing: spring plus damper, exactly
    assert float(F(2e-5, 0.3)) == pytest.approx(k * 2e-5 + d * 0.3, rel=1e-14)
    # separating fast: the damper would pull, the contact lets go instead
    assert float(F(2e-5, -10.0)) == pytest.approx(0.0, abs=1e-3 * k * eps)


def stop_bench(F: float = 5.0, m: float = 0.01, **stop) -> hn.Circuit:
    c = hn.Circuit("stop")
    mass = c.add("mass", Mass(m=m))
    force = c.add("force", ConstantForce(F=F))
    c.add("stop", EndStop(m=m, **stop))
    c.connect(force.flange, mass.a, c.stop.flange)
    return c


def test_end_stop_holds_a_pushed_mass_with_the_contact_stiffness():
    m, f, F = 0.01, 2000.0, 5.0
    k = m * (2 * math.pi * f) ** 2
    res = hn.simulate(hn.compile(stop_bench(F, m, f_stop=f, x_max=1e-3)), 0.03, rtol=1e-10, atol=1e-12)
    assert res.final("mass.a.s") == pytest.approx(1e-3 + F / k, rel=1e-9)
    assert res.final("stop.flange.f") == pytest.approx(F, rel=1e-9)     # -f on the mass balances F
    # before the mass reaches the stop it accelerates freely: no force at a distance
    t_hit = math.sqrt(2 * (1e-3 - 1e-6) * m / F)
    early = res.t < 0.9 * t_hit
    assert np.allclose(res["mass.a.s"][early], 0.5 * F / m * res.t[early] ** 2, rtol=1e-7, atol=1e-12)


def test_contact_rings_at_the_contact_frequency_and_damping_only_acts_in_contact():
    m, f, F = 0.02, 1500.0, 20.0
    k = m * (2 * math.pi * f) ** 2
    x_eq = 1e-3 + F / k
    c = stop_bench(F, m, f_stop=f, zeta_stop=0.0, x_max=1e-3)
    c.mass.set_start("a.s", x_eq)
    c.mass.set_start("v", 0.02)          # small kick: stays in contact (amplitude 2e-6 m < F/k)
    res = hn.simulate(hn.compile(c), 0.01, rtol=1e-10, atol=1e-12, n_points=20001)
    y = res["mass.a.s"] - x_eq
    up = np.where((y[:-1] < 0) & (y[1:] >= 0))[0]
    assert len(up) > 10
    assert 1.0 / np.mean(np.diff(res.t[up])) == pytest.approx(f, rel=1e-3)
    assert np.max(np.abs(y)) == pytest.approx(0.02 / (2 * math.pi * f), rel=1e-3)   # undamped
    # bouncing: elastic without damping, the rebound keeps the impact speed; damping takes energy
    speeds = {}
    for zeta in (0.0, 0.3):
        cb = stop_bench(0.0, m, f_stop=f, zeta_stop=zeta, x_max=1e-3)
        cb.mass.set_start("v", 0.5)
        r = hn.simulate(hn.compile(cb), 0.006, rtol=1e-10, atol=1e-12)
        speeds[zeta] = r.final("mass.v")
    assert speeds[0.0] == pytest.approx(-0.5, rel=1e-4)
    assert -0.5 * 0.6 < speeds[0.3] < -0.5 * 0.2     # restitution of a damped contact


def test_position_velocity_and_force_sensors_read_the_oscillator():
    c = hn.Circuit("osc")
    wall = c.add("wall", Fixed())
    fs = c.add("fs", ForceSensor())
    spring = c.add("spring", Spring(c=4000.0))
    mass = c.add("mass", Mass(m=0.1, s0=2e-3))
    ps, vs = c.add("ps", PositionSensor()), c.add("vs", VelocitySensor())
    c.connect(wall.flange, fs.a)
    c.connect(fs.b, spring.a)
    c.connect(spring.b, mass.a, ps.flange, vs.flange)
    res = hn.simulate(hn.compile(c), 0.1, rtol=1e-10, atol=1e-12)
    w = math.sqrt(4000.0 / 0.1)
    assert np.allclose(res["ps.s"], 2e-3 * np.cos(w * res.t), atol=1e-9)
    assert np.allclose(res["vs.v"], -2e-3 * w * np.sin(w * res.t), atol=1e-7)
    # the sensor carries the spring tension c*x (positive when stretched)
    assert np.allclose(res["fs.f"], 4000.0 * res["ps.s"], atol=1e-8)


def test_bad_stop_parameters_are_refused_naming_the_parameter():
    with pytest.raises(ParameterError, match=r"stop\.x_max"):
        hn.compile(stop_bench(x_min=1e-3, x_max=1e-3))
    with pytest.raises(ParameterError, match=r"stop\.eps_stop"):
        hn.compile(stop_bench(x_min=-1e-5, x_max=1e-5, eps_stop=1e-5))
    with pytest.raises(ParameterError, match=r"stop\.f_stop"):
        hn.compile(stop_bench(f_stop=0.0))


def pressure_force_bench(p: float = 20e5, **opts) -> hn.Circuit:
    c = hn.Circuit("push")
    src, wall = c.add("src", PressureSource(p=p)), c.add("wall", Fixed())
    push = c.add("push", PressureForce(**opts))
    c.connect(src.port, push.port)
    c.connect(wall.flange, push.flange)
    return c


@pytest.mark.parametrize("direction", [1, -1])
def test_pressure_force_is_direction_times_area_times_pressure_without_flow(direction):
    system = hn.compile(pressure_force_bench(A=3e-4, direction=direction))
    for p in (1e5, 20e5, 57e5):
        # -flange.f is the force on the connected body
        assert -evaluate(system, "push.flange.f", {"src.p": p}) == pytest.approx(direction * 3e-4 * p, rel=1e-14)
        assert evaluate(system, "push.port.q", {"src.p": p}) == 0.0
    # on a mass with a spring it settles where the spring takes the force: x = direction*A*p/c
    c = hn.Circuit("push_spring")
    src, wall = c.add("src", PressureSource(p=20e5)), c.add("wall", Fixed())
    push, mass = c.add("push", PressureForce(A=3e-4, direction=direction)), c.add("mass", Mass(m=0.1))
    spring = c.add("spring", Spring(c=1e6))
    c.connect(src.port, push.port)
    c.connect(wall.flange, spring.a)
    c.connect(spring.b, mass.a, push.flange)
    op = hn.steady_state(hn.compile(c))
    assert op["mass.a.s"] == pytest.approx(direction * 3e-4 * 20e5 / 1e6, rel=1e-9)


def test_pressure_force_refuses_bad_settings():
    for bad in (0, 2, True, "1"):
        with pytest.raises(ParameterError, match="direction must be"):
            PressureForce(direction=bad)
    with pytest.raises(ParameterError, match=r"push\.A"):
        hn.compile(pressure_force_bench(A=0.0))


def stopped_mass_bench(F: float = 5.0, m: float = 0.01, **stop) -> hn.Circuit:
    from hydronet.components.mechanics_extra import StoppedMass
    c = hn.Circuit("stopped")
    body = c.add("mass", StoppedMass(m=m, **stop))
    force = c.add("force", ConstantForce(F=F))
    c.connect(force.flange, body.a)
    return c


def test_stopped_mass_stiffness_follows_a_sweep_of_its_mass():
    # the rest penetration F/(m*(2*pi*f)^2) uses the swept mass, not a copy of the default
    # (penetrations beyond eps_stop = 1e-6 m, where the contact spring is linear)
    system = hn.compile(stopped_mass_bench(F=20.0, m=0.01, f_stop=2000.0, x_max=1e-3))
    for m in (0.01, 0.04):
        res = hn.simulate(system, 0.03, params={"mass.m": m}, rtol=1e-10, atol=1e-12)
        assert res.final("mass.a.s") == pytest.approx(1e-3 + 20.0 / (m * (2 * math.pi * 2000.0) ** 2), rel=1e-9)
    # and the contact rings at f_stop whatever the mass (it would drift as 1/sqrt(m) with a fixed k)
    for m in (0.02, 0.08):
        k = m * (2 * math.pi * 1500.0) ** 2
        x_eq = 1e-3 + 20.0 / k
        c = stopped_mass_bench(F=20.0, m=0.02, f_stop=1500.0, zeta_stop=0.0, x_max=1e-3)
        res = hn.simulate(hn.compile(c), 0.01, params={"mass.m": m}, start={"mass.a.s": x_eq, "mass.v": 0.01},
                          rtol=1e-10, atol=1e-12, n_points=20001)
        y = res["mass.a.s"] - x_eq
        up = np.where((y[:-1] < 0) & (y[1:] >= 0))[0]
        assert 1.0 / np.mean(np.diff(res.t[up])) == pytest.approx(1500.0, rel=1e-3)


def test_stopped_mass_equals_a_mass_with_an_end_stop_at_the_same_mass():
    a = hn.simulate(hn.compile(stopped_mass_bench(F=5.0, m=0.01, x_max=1e-3)), 0.02, rtol=1e-10, atol=1e-12,
                    n_points=201)
    b = hn.simulate(hn.compile(stop_bench(F=5.0, m=0.01, x_max=1e-3)), 0.02, rtol=1e-10, atol=1e-12, n_points=201)
    assert np.allclose(a["mass.a.s"], b["mass.a.s"], rtol=1e-7, atol=1e-12)


def test_end_stop_with_a_given_stiffness_needs_no_mass():
    c = stop_bench(F=5.0, m=0.01, x_max=1e-3, law="stiffness", k_contact=2e6, d_contact=400.0)
    system = hn.compile(c)
    for m in (0.01, 0.1):          # the body's mass changes, the stiffness is the stop's own
        res = hn.simulate(system, 0.1, params={"mass.m": m}, rtol=1e-10, atol=1e-12)
        assert res.final("mass.a.s") == pytest.approx(1e-3 + 5.0 / 2e6, rel=1e-9)
    with pytest.raises(ParameterError, match="law must be"):
        EndStop(law="mass")
