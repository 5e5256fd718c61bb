"""Tracking observer (time-varying Ackermann, hydronet.control.TrackingObserver) on the thesis plant:
the servo vane pump's four-state ideal two-edge model, the ring position measured (thesis chapter 8).

Two checks: at the hold the tracking gain is the frozen Ackermann gain, so the error matrix
``A - l C`` of the observer's model has exactly the designed poles, and the gain agrees with an
independent pole placement (scipy, in scaled states); and the observer, run beside the flow law
(column poles) or with the law on its estimate, from 20 % off, converges. The poles keep the plant's oil-column pair and move the
two slow modes to -5000 1/s (as for the two-output observer). Measured (TrackingObserver notes):
relative errors below 1e-2 from 1.35 ms, a floor of ~4e-4 on the pressures from 5 ms on (the ideal
model's missing valve leakage). At the hold only: along a flow increase the ring position stops
observing the state (``det Q`` changes sign, TrackingObserver notes), and the estimate diverges in
a fast step.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import scipy.signal

import hydronet as hn
from hydronet.circuits.vane_pump_servo import (CHAMBER_PRESSURE, LINE_PRESSURE, RING_POSITION,
                                               VANE_PUMP_SERVO_DEFAULTS, design_equilibrium, ring_position_for_flow)
from hydronet.circuits.vane_pump_servo_loop import column_poles, observer_model, vane_pump_servo_loop
from hydronet.control.design import gains_from_poles
from hydronet.control.observers import observability_scales, tracking_gain

from conftest import observer_relative_errors

STATES = (CHAMBER_PRESSURE, LINE_PRESSURE, RING_POSITION, "ring.v")
POLES = (-2475.68 + 13529.8j, -2475.68 - 13529.8j, -5000.0, -5001.0)
Q0 = 4e-4
T_END = 0.01


def relative_errors(res) -> dict[str, np.ndarray]:
    """Relative estimate errors of the four states (:func:`conftest.observer_relative_errors`)."""
    return observer_relative_errors(res, STATES)


def _run(in_loop: bool):
    loop = vane_pump_servo_loop("flc", "tracking", poles=column_poles(), filter_pole=-300.0, observer_poles=POLES,
                                observer_in_loop=in_loop, observer_error=0.2)
    return hn.simulate(hn.compile(loop), t_end=T_END, n_points=201)


@pytest.fixture(scope="module")
def beside():
    return _run(False)


@pytest.fixture(scope="module")
def in_loop():
    return _run(True)


def test_gain_at_the_hold_places_the_designed_poles():
    om = observer_model()
    assert om.outputs == [RING_POSITION] and om.nx == 4
    f, g, h = om.expressions
    u = ca.SX.sym("u", om.nu)
    field = f + ca.mtimes(g, u)
    l = tracking_gain(om, field, gains_from_poles(POLES, "poles"), observability_scales(om))
    iv = om.implicit
    fun = ca.Function("at_hold", [iv.x, iv.p, u], [iv.jacobian(field), iv.jacobian(h[0]), l, field])
    eq = design_equilibrium(ring_position_for_flow(Q0))
    x = np.array([eq[s] for s in om.states])
    u_v = VANE_PUMP_SERVO_DEFAULTS["u_V"][0]
    A, C, L, F = (np.asarray(a, dtype=float) for a in fun(x, om.p_default, [u_v, -u_v]))   # both edges closed
    # (nearly) at rest there: the time-varying design reduces to the frozen one
    assert np.all(np.abs(F.ravel()) / om.x_nominal < 1e-6)
    placed = np.linalg.eigvals(A - L @ C)
    np.testing.assert_allclose(np.sort_complex(placed), np.sort_complex(np.array(POLES)), rtol=1e-6)
    # an independent placement (scipy on the dual pair, in states scaled by their nominals)
    d = np.diag(om.x_nominal)
    As, Cs = np.linalg.solve(d, A @ d), C @ d
    want = d @ scipy.signal.place_poles(As.T, Cs.T, np.array(POLES)).gain_matrix.T
    np.testing.assert_allclose(L, want, rtol=1e-6)


@pytest.mark.parametrize("which", ["beside", "in_loop"])
def test_from_20_percent_off_converges(which, request):
    res = request.getfixturevalue(which)
    t = np.asarray(res.t)
    errors = relative_errors(res)
    for path in (CHAMBER_PRESSURE, LINE_PRESSURE):
        assert errors[path][0] > 0.15                          # started 20 % off
    # measured (beside / in the loop): every error below 1e-2 from 1.35 ms; largest after 2 ms
    # 2.4e-3 / 2.3e-3 (velocity); after 5 ms 4.2e-4 / 3.8e-4 (line pressure: the model floor)
    for path, err in errors.items():
        assert err[t >= 2e-3].max() < 1e-2, path
        assert err[t >= 5e-3].max() < 1e-3, path
    # the measured ring position is estimated far better than the rest
    assert errors[RING_POSITION][t >= 2e-3].max() < 1e-5
