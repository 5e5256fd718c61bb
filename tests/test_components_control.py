"""Control blocks against closed-form responses: integrator ramp, first-order and PI step responses,
the smooth limiter and the anti-windup of LimPI."""
from __future__ import annotations

import numpy as np
import pytest

import hydronet as hn
from hydronet.components import PI, Constant, Feedback, FirstOrder, Integrator, LimPI, Step
from hydronet.components.control import smooth_limit
from hydronet.errors import ParameterError

T0 = 0.1          # step time [s]
U0 = 2.0          # step height
GRID = np.linspace(0.0, 1.0, 41)


def _run(block, t_end=1.0, grid=GRID, **sim):
    c = hn.Circuit("ctl")
    src = c.add("src", Step(height=U0, t0=T0))
    blk = c.add("blk", block)
    c.connect(src.y, blk.u)
    res = hn.simulate(hn.compile(c), t_end, t_eval=grid, rtol=1e-10, atol=1e-12, **sim)
    return res.t, res["blk.y"]


def test_integrator_ramp():
    t, y = _run(Integrator(k=4.0, y0=-1.0))
    expected = -1.0 + 4.0 * U0 * np.maximum(t - T0, 0.0)
    assert np.max(np.abs(y - expected)) < 1e-7


def test_first_order_step_response():
    t, y = _run(FirstOrder(k=3.0, T=0.2, y0=0.5))
    lag = np.exp(-np.maximum(t - T0, 0.0) / 0.2)
    expected = np.where(t < T0, 0.5 * np.exp(-t / 0.2), 3.0 * U0 + (0.5 * np.exp(-T0 / 0.2) - 3.0 * U0) * lag)
    assert np.max(np.abs(y - expected)) < 1e-7


def test_pi_step_response():
    t, y = _run(PI(K=1.5, Ti=0.25, y0=0.3))
    expected = 0.3 + np.where(t >= T0, 1.5 * U0 * (1.0 + (t - T0) / 0.25), 0.0)
    assert np.max(np.abs(y - expected)) < 1e-7


def test_feedback_difference():
    c = hn.Circuit("fb")
    a, b = c.add("a", Constant(k=5.0)), c.add("b", Constant(k=7.5))
    fb = c.add("fb", Feedback())
    integ = c.add("integ", Integrator())
    c.connect(a.y, fb.u1)
    c.connect(b.y, fb.u2)
    c.connect(fb.y, integ.u)
    res = hn.simulate(hn.compile(c), 0.1, n_points=3)
    assert np.allclose(res["fb.y"], -2.5)
    assert np.allclose(res["integ.y"], -2.5 * res.t)


def test_limpi_inside_limits_is_pi():
    t, y = _run(LimPI(K=1.5, Ti=0.25, y_min=-100.0, y_max=100.0))
    expected = np.where(t >= T0, 1.5 * U0 * (1.0 + (t - T0) / 0.25), 0.0)
    # the rounding (eps = 1e-3 * 200 = 0.2) changes y by eps^2/(4 d) at a distance d from a limit
    assert np.max(np.abs(y - expected)) < 1e-3


def test_limpi_saturation_and_anti_windup_closed_form():
    """While saturated at y_max: I' = (K/Ti)*u + (y_max - K*u - I)/Tt, so I relaxes to
    y_max - K*u*(1 - Ni) with time constant Tt = Ni*Ti."""
    K, Ti, Ni, y_max = 3.0, 0.5, 0.9, 5.0
    c = hn.Circuit("aw")
    src = c.add("src", Step(height=U0, t0=T0))
    pi = c.add("pi", LimPI(K=K, Ti=Ti, Ni=Ni, y_min=-1.0, y_max=y_max))
    c.connect(src.y, pi.u)
    res = hn.simulate(hn.compile(c), 2.0, t_eval=np.linspace(0, 2, 81), rtol=1e-10, atol=1e-12)
    t, y, integral = res.t, res["pi.y"], res["pi.I"]
    after = t >= T0
    i_inf = y_max - K * U0 * (1.0 - Ni)
    expected = i_inf * (1.0 - np.exp(-(t[after] - T0) / (Ni * Ti)))
    assert np.max(np.abs(integral[after] - expected)) < 1e-3
    assert np.all(y < y_max) and np.all(y > -1.0)                 # strictly inside the limits
    assert abs(y[-1] - y_max) < 1e-3                              # saturated output
    # an unlimited PI would have wound up to K*U0*(1 + 1.9/Ti) = 28.8 here
    assert K * U0 + integral[-1] < y_max + K * U0 * Ni + 1e-3


def test_limpi_leaves_saturation_when_the_error_reverses():
    """After a long positive error the output follows a negative error at once (no wind-up delay)."""
    c = hn.Circuit("rev")
    pos = c.add("pos", Step(offset=1.0, height=-2.0, t0=1.0))     # +1 until t = 1 s, then -1
    lim = c.add("lim", LimPI(K=0.2, Ti=0.02, y_min=-1.0, y_max=1.0))
    plain = c.add("plain", PI(K=0.2, Ti=0.02))
    c.connect(pos.y, lim.u, plain.u)
    res = hn.simulate(hn.compile(c), 1.5, t_eval=np.linspace(0, 1.5, 151), rtol=1e-9, atol=1e-11)
    k = int(np.searchsorted(res.t, 1.2))
    assert res["plain.y"][k] > 7.0                  # the unlimited PI is still far up: -0.2 + 10 - 2
    assert res["lim.y"][k] < -0.99                  # the limited one is already at the other limit


def test_smooth_limit_bounds_and_rounding():
    v = np.linspace(-3.0, 3.0, 601)
    y = smooth_limit(v, -1.0, 2.0, 0.01)
    assert np.all(y > -1.0) and np.all(y < 2.0)
    assert np.max(np.abs(y - np.clip(v, -1.0, 2.0))) <= 0.005 + 1e-12
    assert abs(smooth_limit(0.5, -1.0, 2.0, 0.01) - 0.5) < 1e-4


def test_limpi_refuses_inverted_limits_and_bad_parameters():
    c = hn.Circuit("bad")
    src = c.add("src", Constant(k=1.0))
    pi = c.add("pi", LimPI(y_min=2.0, y_max=1.0))
    c.connect(src.y, pi.u)
    with pytest.raises(ParameterError, match="pi.y_max: must be > y_min"):
        hn.compile(c)
    with pytest.raises(ParameterError, match="Ti"):
        c2 = hn.Circuit("bad2")
        s2 = c2.add("src", Constant(k=1.0))
        p2 = c2.add("pi", PI(Ti=0.0))
        c2.connect(s2.y, p2.u)
        hn.compile(c2)
