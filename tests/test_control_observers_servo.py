"""Observer on the thesis plant (vane pump servo with the flow-control loop, thesis chapter 8).

The ring position alone observes the two pressures only weakly (scaled observability condition ~49;
the high-gain injection with chi = 600 is ~1e14 Pa/(s m)); with chi = 600, below the 1.36e4 rad/s
oil column, the high-gain observer does not run through from a 20 % wrong start, with chi = 2e4 it
does (its pressure error then decays at the zero dynamics' rate; see the module docstring of
``vane_pump_servo_loop``). Measuring the line pressure as well and placing a constant gain in
scaled states (hydronet.control.observers_multi.PlacedGainObserver, ``observer="two_output"``)
converges: the plant's own oil-column pair is kept as observer poles and the two slow modes (-2 and
-337 1/s) are moved to -5000 1/s, faster than the column's decay, so that the estimate has settled
before the law, acting on it, drives the chamber to tank (with the slow modes at -500 or -2000 1/s
the chamber pressure falls to tank pressure within 1-4 ms and the integrator stops: measured).
"""
from __future__ import annotations

import numpy as np
import pytest

import hydronet as hn
from hydronet.circuits.vane_pump_servo import (CHAMBER_PRESSURE, LINE_PRESSURE, RING_POSITION, delivered_flow,
                                               design_equilibrium, ring_position_for_flow)
from hydronet.circuits.vane_pump_servo_loop import (flow_reference, two_output_observer_model,
                                                    vane_pump_servo_loop)
from hydronet.control.observers_multi import placed_observer_gain

from conftest import observer_relative_errors

STATES = (CHAMBER_PRESSURE, LINE_PRESSURE, RING_POSITION, "ring.v")
#: the plant's oil column (its eigenvalues at 24 l/min) kept, the two slow modes moved to -5000 1/s
POLES = (-2475.68 + 13529.8j, -2475.68 - 13529.8j, -5000.0, -5001.0)
Q0, Q1, T_STEP = 4e-4, 6e-4, 0.02


def _run(in_loop: bool):
    ref = flow_reference([0.0, T_STEP, T_STEP + 1e-3, 0.08], [Q0, Q0, Q1, Q1])
    loop = vane_pump_servo_loop("flc", observer="two_output", observer_poles=POLES, reference=ref,
                                observer_in_loop=in_loop, observer_error=0.2)
    return hn.simulate(hn.compile(loop), t_end=0.08, n_points=801)


@pytest.fixture(scope="module")
def in_loop():
    return _run(True)


@pytest.fixture(scope="module")
def beside():
    return _run(False)


def relative_errors(res) -> dict[str, np.ndarray]:
    """Relative estimate errors of the four states (:func:`conftest.observer_relative_errors`)."""
    return observer_relative_errors(res, STATES)


def test_gain_places_the_poles_of_the_scaled_linearization():
    om = two_output_observer_model()
    assert om.outputs == [RING_POSITION, LINE_PRESSURE]
    eq = design_equilibrium(ring_position_for_flow(Q0))
    x = np.array([eq[s] for s in om.states])
    L, placed = placed_observer_gain(om, POLES, at=x)
    np.testing.assert_allclose(np.sort_complex(placed), np.sort_complex(np.array(POLES)), rtol=1e-6)
    assert L.shape == (4, 2)


@pytest.mark.parametrize("which", ["in_loop", "beside"])
def test_estimate_from_20_percent_off_converges(which, request):
    res = request.getfixturevalue(which)
    t = np.asarray(res.t)
    errors = relative_errors(res)
    for path in (CHAMBER_PRESSURE, LINE_PRESSURE):
        assert errors[path][0] > 0.05                                   # started ~20 % off
    # measured (in the loop / beside it): max error after 2 ms 1e-5 / 3e-3, after 5 ms 1e-5 / 8e-5
    for path, err in errors.items():
        assert err[t >= 2e-3].max() < 1e-2, path          # below 1 % of the range within 2 ms
        assert err[t >= 5e-3].max() < 1e-3, path          # below 0.1 % within 5 ms, through the flow step

def test_law_on_the_estimate_tracks_a_flow_step(in_loop):
    res = in_loop
    t = np.asarray(res.t)
    flow = np.array([delivered_flow(a, b) for a, b in zip(res[RING_POSITION], res[LINE_PRESSURE])])
    # the wrong start kicks the flow (measured dip ~19 %) before the estimate settles
    assert flow[t < T_STEP].min() > 0.75 * Q0
    # after the step the flow settles on the new setting (measured +0.2 % at 80 ms)
    assert flow[-1] == pytest.approx(Q1, rel=5e-3)
    assert flow[(t > T_STEP + 0.03)].min() > 0.97 * Q1
    # the chamber stays pressurized (the failure of slower observers: it drops to tank)
    assert np.all(np.asarray(res[CHAMBER_PRESSURE]) > 2e5)


def test_estimate_error_decays_at_the_designed_rate_beside_the_loop(beside):
    """Beside the loop (the law on the true states) the observer's error is linear for small
    errors, ``e' = (A - L C) e``: its envelope decays with the slowest placed real part, -2476 1/s
    (the oil-column pair); the two slow modes were placed at -5000 1/s."""
    t = np.asarray(beside.t)
    errors = relative_errors(beside)
    total = np.sqrt(sum(err ** 2 for err in errors.values()))
    window = (t >= 3e-4) & (t <= 2.5e-3)          # past the start, above the model-error floor ~1e-5
    rate = np.polyfit(t[window], np.log(total[window]), 1)[0]
    assert rate == pytest.approx(min(p.real for p in POLES if p.imag != 0), rel=0.3)
    assert total[t >= 5e-3].max() < 1e-3 * total[0]


@pytest.fixture(scope="module")
def high_gain_in_loop():
    """The single-output high-gain observer (ring position measured) at its default chi = 600 1/s,
    the law running on its estimate, the ring held."""
    loop = vane_pump_servo_loop("flc", observer="high_gain", observer_error=0.2)
    return hn.simulate(hn.compile(loop), t_end=0.04, n_points=401)


def test_high_gain_observer_converges_in_the_loop(high_gain_in_loop):
    """With the injection ``Q^-1 (chi k_1, .., chi^4 k_4)`` solved in scaled coordinates (the
    unscaled symbolic solve, which does not pivot, got both pressure gains with the wrong sign on
    this plant: Q spans 18 decades in SI units) the default chi converges from 20 % off with the
    law on the estimate (measured: relative errors <= 5e-5 at 5 ms, ~1.5e-5 at 20 ms, the floor of
    the ideal model's missing valve leakage)."""
    res = high_gain_in_loop
    t = np.asarray(res.t)
    errors = relative_errors(res)
    for path in (CHAMBER_PRESSURE, LINE_PRESSURE):
        assert errors[path][0] > 0.15                                   # started ~20 % off
    for path, err in errors.items():
        assert err[t >= 0.005].max() < 1e-3, path
        assert err[t >= 0.02].max() < 1e-4, path
    # the law on the estimate holds the flow (the wrong start kicks the ring first)
    flow = np.array([delivered_flow(a, b) for a, b in zip(res[RING_POSITION], res[LINE_PRESSURE])])
    assert flow[-1] == pytest.approx(Q0, rel=1e-3)
    assert np.all(np.asarray(res[CHAMBER_PRESSURE]) > 2e5)
