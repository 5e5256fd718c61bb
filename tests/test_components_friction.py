"""Smooth Stribeck friction (reference fluid-power.md): closed-form values, odd symmetry, bounds,
breakaway force, smoothness at v = 0, and the Friction component on a sliding mass."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hydronet as hn
from hydronet.components import ConstantForce, Fixed, Mass
from hydronet.components.friction import Friction, breakaway_peak, stribeck_friction
from hydronet.errors import ParameterError

forces = st.floats(0.0, 1e4)
speeds = st.floats(-10.0, 10.0)
widths = st.floats(1e-6, 1e-1)


@st.composite
def laws(draw):
    F_c = draw(forces)
    F_s = F_c + draw(forces)
    v_s = draw(widths)
    return F_c, F_s, v_s, draw(st.floats(0.0, 1e4)), v_s * draw(st.floats(1e-4, 1.0))


def test_closed_form_values_at_sample_points():
    F_c, F_s, v_s, sigma, v_eps = 100.0, 150.0, 0.01, 2e3, 1e-4
    for v in (1e-4, 3e-3, 0.01, 0.05, -0.02, 1.0):
        expect = (F_c + (F_s - F_c) * math.exp(-(v / v_s) ** 2)) * math.tanh(v / v_eps) + sigma * v
        assert stribeck_friction(v, F_c, F_s, v_s, sigma, v_eps) == pytest.approx(expect, rel=1e-14)
    # symbolic and numeric evaluations agree
    x = ca.SX.sym("v")
    f = ca.Function("f", [x], [stribeck_friction(x, F_c, F_s, v_s, sigma, v_eps)])
    vs = np.linspace(-0.05, 0.05, 41)
    assert np.allclose([float(f(v)) for v in vs], stribeck_friction(vs, F_c, F_s, v_s, sigma, v_eps), rtol=1e-14)


@settings(max_examples=200, deadline=None)
@given(laws(), speeds)
def test_odd_and_bounded(law, v):
    F_c, F_s, v_s, sigma, v_eps = law
    F = stribeck_friction(v, *law)
    assert stribeck_friction(-v, *law) == -F
    # friction opposes motion, and without the viscous part never exceeds the static force
    assert F * v >= 0.0
    dry = stribeck_friction(v, F_c, F_s, v_s, 0.0, v_eps)
    assert abs(dry) <= F_s * (1 + 1e-12)
    assert F == pytest.approx(dry + sigma * v, rel=1e-12, abs=1e-12 * (F_s + sigma * abs(v)))


@settings(max_examples=100, deadline=None)
@given(laws())
def test_breakaway_force_is_the_static_force_and_the_far_field_coulomb_plus_viscous(law):
    F_c, F_s, v_s, sigma, v_eps = law
    # v_eps << v << v_s: the unsmoothed law's limit v -> 0+, F_s
    v_e = v_s * 1e-6
    v = 40 * v_e
    assert stribeck_friction(v, F_c, F_s, v_s, 0.0, v_e) == pytest.approx(F_s, rel=1e-8, abs=1e-9)
    # v >> v_s: Coulomb plus viscous (exp(-100) and 1 - tanh(v/v_eps) <= 1 - tanh(10) = 4e-9 left)
    v = 10 * v_s
    assert stribeck_friction(v, F_c, F_s, v_s, sigma, v_eps) == pytest.approx(F_c + sigma * v, rel=1e-8, abs=1e-9)


def test_smooth_through_zero_with_the_documented_slope():
    F_c, F_s, v_s, sigma, v_eps = 100.0, 150.0, 0.01, 2e3, 1e-4
    x = ca.SX.sym("v")
    F = stribeck_friction(x, F_c, F_s, v_s, sigma, v_eps)
    d1 = ca.Function("d1", [x], [ca.jacobian(F, x)])
    d2 = ca.Function("d2", [x], [ca.jacobian(ca.jacobian(F, x), x)])
    assert float(ca.Function("F", [x], [F])(0.0)) == 0.0
    assert float(d1(0.0)) == pytest.approx(F_s / v_eps + sigma, rel=1e-12)   # steep damper below v_eps
    for h in (1e-9, 1e-7):
        assert float(d1(h)) == pytest.approx(float(d1(-h)), rel=1e-12)
        assert abs(float(d2(h)) + float(d2(-h))) < 1e-6 * abs(float(d2(1e-5)))   # odd: even slope, odd curvature
    # continuous: Lipschitz with the slopes of tanh (F_s/v_eps), the Stribeck fall
    # ((F_s - F_c)*sqrt(2/e)/v_s at most) and the viscous part -- no jump at v = 0
    vs = np.linspace(-0.05, 0.05, 200001)
    lip = F_s / v_eps + (F_s - F_c) * math.sqrt(2 / math.e) / v_s + sigma
    assert np.max(np.abs(np.diff(stribeck_friction(vs, F_c, F_s, v_s, sigma, v_eps)))) <= lip * (vs[1] - vs[0])


def test_documented_peak_of_the_smoothed_law():
    for ratio, within in ((10, 0.08), (30, 0.015), (100, 0.003)):
        for F_c in (0.0, 0.5):
            v, F = breakaway_peak(F_c, 1.0, 1.0, 1.0 / ratio)
            assert 1.0 - within < F <= 1.0
            assert 0 < v < 1.0


def sliding(F: float, v0: float = 0.0, **fric) -> hn.Circuit:
    c = hn.Circuit("slide")
    wall, m = c.add("wall", Fixed()), c.add("m", Mass(m=2.0, v0=v0))
    fr, push = c.add("fr", Friction(**fric)), c.add("push", ConstantForce(F=F))
    c.connect(wall.flange, fr.a)
    c.connect(fr.b, m.a, push.flange)
    return c


def test_friction_component_creeps_below_breakaway_and_slides_above():
    # Coulomb only: a force below F_c creeps at v_eps*artanh(F/F_c), the documented smoothing cost
    res = hn.simulate(hn.compile(sliding(60.0, F_c=100.0, F_s=100.0, v_eps=1e-4)), 0.05, rtol=1e-10, atol=1e-14)
    assert res.final("m.v") == pytest.approx(1e-4 * math.atanh(0.6), rel=1e-7)
    assert res.final("fr.b.f") == pytest.approx(60.0, rel=1e-9)
    # above breakaway with viscous friction: terminal speed (F - F_c)/sigma (far beyond v_s)
    res = hn.simulate(hn.compile(sliding(400.0, F_c=100.0, F_s=150.0, sigma=300.0)), 0.2, rtol=1e-10, atol=1e-12)
    assert res.final("m.v") == pytest.approx(1.0, rel=1e-7)


def test_coulomb_friction_decelerates_a_sliding_mass_at_F_c_over_m():
    res = hn.simulate(hn.compile(sliding(0.0, v0=1.0, F_c=100.0, F_s=150.0)), 0.015, rtol=1e-10, atol=1e-12,
                      n_points=151)
    fast = res["m.v"] > 0.2                    # far above v_s: the Stribeck term has died out
    assert np.allclose(res["m.v"][fast], 1.0 - 100.0 / 2.0 * res.t[fast], rtol=1e-7)
    # and it stops after m*v0/F_c = 0.02 s (stopped within a tiny creep speed)
    res = hn.simulate(hn.compile(sliding(0.0, v0=1.0, F_c=100.0, F_s=150.0)), 0.03, rtol=1e-10, atol=1e-12)
    assert abs(res.final("m.v")) < 1e-4
    assert res.final("m.a.s") == pytest.approx(1.0 ** 2 / (2 * 50.0), rel=1e-2)


def test_bad_friction_parameters_are_refused():
    with pytest.raises(ParameterError, match=r"fr\.F_s"):
        hn.compile(sliding(0.0, F_c=200.0, F_s=100.0))
    with pytest.raises(ParameterError, match=r"fr\.v_eps"):
        hn.compile(sliding(0.0, v_s=1e-3, v_eps=1e-2))
    with pytest.raises(ParameterError, match=r"fr\.F_c"):
        hn.compile(sliding(0.0, F_c=-1.0))
