"""Measurement noise in the flow-control loop of the servo-valve vane pump (thesis chapter 8:
feedforward against feedback linearization under measurement noise).

Why the (-300)^3 laws fail under pressure noise: the placed poles pull the plant's 2.2 kHz oil
column down to 300 1/s, which the law does by cancelling the column's dynamics; the measured chamber
pressure enters the commanded jerk through the cancelled damper, ``((d_PS + d_act)/m - k_2)*A_S1/m``
~ 29 (m/s^3)/Pa, and 1 kPa RMS at 20..200 Hz is predicted to move the ring by ~0.4 mm RMS.
Keeping the column where the plant has it (:func:`column_poles`) makes the law a near pure position
feedback. The linear predictions come from the exact linearization of the loop (the noise injected
where the measurement enters) and are compared with simulations through the MultiSine noise.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import hydronet as hn
from hydronet.analysis import linearize
from hydronet.circuits.vane_pump import displacement
from hydronet.circuits.vane_pump_servo import (CHAMBER_PRESSURE, LINE_PRESSURE, RING_POSITION,
                                               VANE_PUMP_SERVO_DEFAULTS, delivered_flow, design_equilibrium,
                                               ring_position_for_flow)
from hydronet.circuits.vane_pump_servo_loop import (MultiSine, column_poles, design_model, flow_reference,
                                                    vane_pump_servo_loop)

D = {k: v[0] for k, v in VANE_PUMP_SERVO_DEFAULTS.items()}
OBSERVER_POLES = (-2475.68 + 13529.8j, -2475.68 - 13529.8j, -5000.0, -5001.0)
BAND = (20.0, 200.0)
Q0, Q1, T_STEP, T_END = 4e-4, 6e-4, 0.04, 0.07
HOLD = (0.01, T_STEP)               # window of the RMS: the hold, after the start has settled


def tone_rms(transfer, sigma: float = 1.0) -> float:
    """RMS response to the loop's MultiSine (24 log-spaced tones over BAND, RMS ``sigma``): each tone
    has amplitude ``sigma*sqrt(2/24)``, so the RMS is ``sigma*sqrt(mean |G(j w_k)|^2)``."""
    freqs = MultiSine(f_lo=BAND[0], f_hi=BAND[1]).freqs
    return sigma * float(np.sqrt(np.mean([abs(transfer(2j * np.pi * f)) ** 2 for f in freqs])))


def design_loop(poles):
    """The drop edge's design model at the 24 l/min hold closed by feedback linearization, in
    numbers: ``(A, B, K, b)`` with the plant input ``u = u* + K (x_hat - x*)``, and the input gain
    ``b = L_g L_f^2 h`` (commanded jerk per spool metre)."""
    m = design_model("drop")
    eq = design_equilibrium(ring_position_for_flow(Q0))
    x0, p = np.array([eq[s] for s in m.states]), m.p_default
    xs, us = ca.SX.sym("x", m.nx), ca.SX.sym("u")
    c = np.real(np.poly(list(poles)))[::-1]           # coefficient of s^j, j = 0..3
    lie = [m.lie(j)(xs, p) for j in range(4)]
    xi0 = [float(m.lie(j)(x0, p)) for j in range(3)]
    law = (-sum(c[j] * (lie[j] - xi0[j]) for j in range(3)) - lie[3]) / m.lie_g(2)(xs, p)
    u_star = float(ca.Function("u", [xs], [law])(x0))
    field = m.f(xs, p) + m.g(xs, p) * us
    A = np.asarray(ca.Function("A", [xs, us], [ca.jacobian(field, xs)])(x0, u_star), dtype=float)
    B = np.asarray(ca.Function("B", [xs, us], [ca.jacobian(field, us)])(x0, u_star), dtype=float)
    K = np.asarray(ca.Function("K", [xs], [ca.jacobian(law, xs)])(x0), dtype=float).reshape(1, -1)
    return m.states, A, B, K, float(m.lie_g(2)(x0, p)), c


def ring_rms_per_unit_noise(poles, path: str) -> float:
    states, A, B, K, _, _ = design_loop(poles)
    i, k = states.index(RING_POSITION), states.index(path)
    acl, bn = A + B @ K, (B @ K)[:, k]
    return tone_rms(lambda s: np.linalg.solve(s * np.eye(len(states)) - acl, bn)[i])


def test_chamber_pressure_enters_the_jerk_through_the_cancelled_damper():
    _, _, _, K, b, c = design_loop([-300.0] * 3)
    states = design_model("drop").states
    k2 = c[2]
    jerk_per_pa = b * K[0, states.index(CHAMBER_PRESSURE)]
    closed_form = ((D["d_PS"] + D["d_act"]) / D["m_PS"] - k2) * D["A_S1"] / D["m_PS"]
    assert closed_form == pytest.approx(29.2, rel=0.01)
    assert jerk_per_pa == pytest.approx(closed_form, rel=2e-3)
    # through the triple pole, 1 kPa RMS at 20..200 Hz moves the ring by ~0.4 mm RMS: the loop fails
    assert ring_rms_per_unit_noise([-300.0] * 3, CHAMBER_PRESSURE) * 1e3 > 3e-4


def test_column_poles_keep_the_oil_column_and_reject_pressure_noise():
    poles = column_poles()
    assert poles[0] == -300.0 and abs(poles[1]) / (2 * np.pi) == pytest.approx(2.2e3, rel=0.05)
    _, A, B, K, _, _ = design_loop(poles)
    ev = np.linalg.eigvals(A + B @ K)
    # the placed poles plus the zero dynamics (the line pressure, ~ -337 1/s at this hold)
    for pole in poles:
        assert np.min(np.abs(ev - pole)) < 1e-6 * abs(pole)
    assert np.sum(np.abs(ev - np.array(poles)[:, None]).min(axis=0) > 1.0) == 1
    # the law is a position feedback (spool metres per ring metre); pressure noise reaches the ring
    # 1e4 times weaker than through the triple pole
    states = design_model("drop").states
    assert K[0, states.index(RING_POSITION)] == pytest.approx(-1.95, rel=0.02)
    for path in (CHAMBER_PRESSURE, LINE_PRESSURE):
        assert ring_rms_per_unit_noise(poles, path) < 1e-4 * ring_rms_per_unit_noise([-300.0] * 3, path)
    # and position noise is not amplified (a first-order position loop at 300 1/s)
    assert ring_rms_per_unit_noise(poles, RING_POSITION) < 1.0


@pytest.fixture(scope="module")
def observer_loop_prediction():
    """Ring-position RMS per unit measurement noise of the closed loop on the two-output estimate,
    from the exact linearization of the loop at the 24 l/min hold (the noise enters the observer
    through its gain column)."""
    loop = vane_pump_servo_loop("flc", "two_output", observer_poles=OBSERVER_POLES, observer_error=0.0,
                                poles=column_poles(), filter_pole=-300.0)
    system = hn.compile(loop)
    lm = linearize(system, hn.steady_state(system))
    obs = loop.components["observer"]
    states = list(lm.states)
    i = states.index(RING_POSITION)
    out = {}
    for k, path in enumerate(obs.measured):
        bn = np.zeros(len(states))
        for j, s in enumerate(obs.model.states):
            bn[states.index("observer.xh_" + s.replace(".", "_"))] = obs.gain[j, k]
        out[path] = tone_rms(lambda s: np.linalg.solve(s * np.eye(len(states)) - lm.A, bn)[i])
    return out


@pytest.mark.parametrize("path, sigma", [(RING_POSITION, 5e-6), (LINE_PRESSURE, 1e4)])
def test_loop_on_the_estimate_under_noise_tracks_within_the_linear_prediction(observer_loop_prediction, path,
                                                                                sigma):
    ref = flow_reference([0.0, T_STEP, T_STEP + 1e-3, T_END], [Q0, Q0, Q1, Q1])
    loop = vane_pump_servo_loop("flc", "two_output", observer_poles=OBSERVER_POLES, observer_error=0.0,
                                poles=column_poles(), filter_pole=-300.0, reference=ref, noise={path: sigma},
                                noise_band=BAND)
    res = hn.simulate(hn.compile(loop), T_END, n_points=int(T_END * 2e4) + 1)
    t = np.asarray(res.t)
    assert t[-1] == pytest.approx(T_END)                               # it finishes
    x, x_ref, p1 = (np.asarray(res[k]) for k in (RING_POSITION, "law_drop.y_ref", LINE_PRESSURE))
    hold = (t >= HOLD[0]) & (t <= HOLD[1])
    rms_x = float(np.sqrt(np.mean((x - x_ref)[hold] ** 2)))
    predicted = observer_loop_prediction[path] * sigma
    assert 0.8 * predicted < rms_x < 1.5 * predicted, (rms_x, predicted)      # measured 1.20, 1.21
    # the delivered flow error follows through the displacement's slope n*dV_g/dx
    slope = D["n"] * displacement(D["b"], D["R"], 1.0, D["z"])       # V_g is linear in e = e_max - x
    q = np.array([delivered_flow(a, b) for a, b in zip(x, p1)])
    q_ref = np.array([delivered_flow(a, b) for a, b in zip(x_ref, p1)])
    assert float(np.sqrt(np.mean((q - q_ref)[hold] ** 2))) < 1.5 * slope * predicted
    # after the step the flow settles on the new setting within 1 %
    assert q[-1] == pytest.approx(Q1, rel=1e-2)


def test_column_pole_law_follows_the_third_order_reference_filter_exactly():
    """Without noise the law is exact on the plant (the selector inverts the real valve): the ring
    follows the reference filter ``(300/(s + 300))^3`` driven by the setpoint's 1 ms ramp, whose
    step response is ``1 - exp(-a t) (1 + a t + (a t)^2/2)`` (rise time 10..90 % = 4.22/a = 14.1 ms)."""
    t0, ramp, a = 0.01, 1e-3, 300.0
    x0, x1 = ring_position_for_flow(Q0), ring_position_for_flow(Q1)
    ref = flow_reference([0.0, t0, t0 + ramp, 0.06], [Q0, Q0, Q1, Q1])
    loop = vane_pump_servo_loop("flc", poles=column_poles(), filter_pole=-a, reference=ref)
    res = hn.simulate(hn.compile(loop), 0.06, n_points=1201)
    t = np.asarray(res.t)

    def step(tau):
        tau = np.maximum(tau, 0.0)
        return 1.0 - np.exp(-a * tau) * (1.0 + a * tau + 0.5 * (a * tau) ** 2)

    # the ramp's response: the step response averaged over the ramp (midpoint rule, 200 nodes)
    nodes = (np.arange(200) + 0.5) / 200 * ramp
    closed = x0 + (x1 - x0) * np.mean([step(t - t0 - s) for s in nodes], axis=0)
    assert np.max(np.abs(np.asarray(res[RING_POSITION]) - closed)) < 1e-4 * abs(x1 - x0)     # measured 1.9e-6
    assert res[RING_POSITION][-1] == pytest.approx(x1, rel=1e-3)


def test_bad_measurement_and_pole_options_are_refused():
    from hydronet.errors import ParameterError
    with pytest.raises(ParameterError, match="measured must be one of the states"):
        vane_pump_servo_loop("flc", "high_gain", measured="load.a.q")
    with pytest.raises(ParameterError, match="slow must be a finite negative pole"):
        column_poles(slow=100.0)
