"""A relative-degree-3 law designed *without* valve dynamics on the servo pump *with* them (issue 10,
thesis chapter 8 [R]): the spool's 151 Hz mass-spring (solenoid force = k_V * commanded position)
is unmodelled dynamics of the loop.

With the error poles at (-300)^3 the law cancels the 2.2 kHz oil column and the spool lag breaks
it (measured: the flow never reaches 90 % of a 24 -> 36 l/min step). With ``column_poles()`` the
law leaves the column where the plant has it and moves only the free integrator to -300 1/s, so
it is almost a pure ring-position feedback and the spool lag is harmless: these tests check that
it tracks steps both ways on the plant with valve dynamics, also on the two-output observer's
estimate started 20 % off (the observer's model has no spool dynamics either).
"""
from __future__ import annotations

import numpy as np
import pytest

import hydronet as hn
from hydronet.circuits.vane_pump_servo import LINE_PRESSURE, RING_POSITION, delivered_flow
from hydronet.circuits.vane_pump_servo_loop import STATES, column_poles, flow_reference, vane_pump_servo_loop

Q0, Q1, Q2 = 4e-4, 6e-4, 3e-4                 # 24 -> 36 -> 18 l/min
T_UP, T_DOWN, T_END = 0.005, 0.04, 0.08
#: observer poles: the plant's oil-column pair kept, the slow modes moved beyond it (module docstring
#: of vane_pump_servo_loop)
OBSERVER_POLES = (-2475.68 + 13529.8j, -2475.68 - 13529.8j, -5000.0, -5001.0)


def _run(observer: str):
    ref = flow_reference([0.0, T_UP, T_UP + 1e-3, T_DOWN, T_DOWN + 1e-3, T_END], [Q0, Q0, Q1, Q1, Q2, Q2])
    kw = dict(observer_poles=OBSERVER_POLES) if observer != "none" else {}
    loop = vane_pump_servo_loop("flc", observer, valve_dynamics=True, poles=column_poles(), filter_pole=-300.0,
                                reference=ref, **kw)
    res = hn.simulate(hn.compile(loop), T_END, n_points=801)
    t = np.asarray(res.t)
    q = np.array([delivered_flow(x, p) for x, p in zip(res[RING_POSITION], res[LINE_PRESSURE])])
    return res, t, q


@pytest.fixture(scope="module")
def taps():
    return _run("none")


@pytest.fixture(scope="module")
def estimated():
    return _run("two_output")


def _at(t: np.ndarray, v: np.ndarray, when: float) -> float:
    return float(v[np.argmin(np.abs(t - when))])


@pytest.mark.parametrize("which", ["taps", "estimated"])
def test_column_pole_law_tracks_steps_both_ways_on_the_plant_with_valve_dynamics(which, request):
    res, t, q = request.getfixturevalue(which)
    assert t[-1] == pytest.approx(T_END)                                     # it finishes
    assert _at(t, q, T_UP - 1e-3) == pytest.approx(Q0, rel=2e-3)
    # the third-order reference filter at -300 1/s settles to 0.1 % in ~37 ms: 34 ms after the step
    # the flow is within 0.2 % of the setting (measured 0.025 % up, 0.035 % down)
    assert _at(t, q, T_DOWN - 1e-3) == pytest.approx(Q1, rel=2e-3)
    assert _at(t, q, T_END - 1e-3) == pytest.approx(Q2, rel=2e-3)
    # no overshoot beyond the settings worth the name (the spool lag adds none)
    assert q[(t > T_UP) & (t < T_DOWN)].max() < Q1 * 1.005
    assert q[t > T_DOWN + 2e-3].min() > Q2 * 0.995


def test_observer_from_20_percent_off_converges_on_the_plant_with_valve_dynamics(estimated):
    """Relative estimate errors (of each state's largest magnitude): from 20 % off (velocity
    0.002 m/s off) below 1e-3 within 5 ms at the hold (measured <= 4e-5), and again at the final
    hold after the steps; during a step the missing spool lag shows as a velocity error of a few
    per cent of the step's speed."""
    res, t, _ = estimated
    errors = {}
    for s in STATES:
        est, true = np.asarray(res["observer.x_hat_" + s.replace(".", "_")]), np.asarray(res[s])
        scale = np.abs(true).max()
        errors[s] = np.abs(est - true) / scale
    assert errors["chamber.port.p"][0] > 0.05 and errors["line.port.p"][0] > 0.05     # the wrong start
    k5, k_end = np.argmin(np.abs(t - T_UP)), len(t) - 1
    for s, e in errors.items():
        assert e[k5] < 1e-3, (s, e[k5])
        assert e[k_end] < 1e-3, (s, e[k_end])
