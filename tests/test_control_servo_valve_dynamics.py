"""The relative-degree-5 flow control of the servo-valve vane pump *with* valve dynamics (thesis
chapter 8, hydronet/circuits/vane_pump_servo_valve.py): the design model (smooth two-edge ideal
valve, solenoid force input) against its closed forms, the placed poles of its linearized closed
loop, the law on the full plant against the relative-degree-3 law, and the placed-gain observer
(ring position, line pressure, spool position measured) from a 20 % wrong start."""
from __future__ import annotations

import math

import numpy as np
import pytest

import hydronet as hn
from hydronet import control as ctl
from hydronet.analysis import linearize
from hydronet.circuits.vane_pump_servo import (CHAMBER_PRESSURE, LINE_PRESSURE, RING_POSITION,
                                               VANE_PUMP_SERVO_DEFAULTS, delivered_flow, ring_position_for_flow)
from hydronet.circuits.vane_pump_servo_loop import flow_reference
from hydronet.circuits.vane_pump_servo_valve import (SPOOL_POSITION, STATES, EquivalentOpening,
                                                     valve_design_circuit, valve_design_model,
                                                     vane_pump_servo_valve_loop)
from hydronet.components import Step
from hydronet.errors import ParameterError

D = {k: v[0] for k, v in VANE_PUMP_SERVO_DEFAULTS.items()}
GAMMA = 0.6 * math.sqrt(2.0 / 850.0)
E0, KP = 1.65e9, 9.558
K_F = 2.0 * D["b"] * D["R"] * math.cos(D["delta"]) * math.sin(D["alpha"])
Q0, Q1 = 4e-4, 5e-4                     # 24 and 30 l/min
T_UP, T_DOWN, T_END = 0.005, 0.04, 0.08


def root(dp: float) -> float:
    return dp / (dp * dp + D["dp_t"] ** 2 + 1e-6) ** 0.25


def flow(res) -> np.ndarray:
    return np.array([delivered_flow(a, b) for a, b in zip(res[RING_POSITION], res[LINE_PRESSURE])])


@pytest.fixture(scope="module")
def model():
    return valve_design_model()


@pytest.fixture(scope="module")
def design_steps(model):
    """The r = 5 law on its own design model (smooth ideal valve): 24 -> 30 l/min at 5 ms, back to
    24 at 40 ms (ring-position reference through ``flow_reference``)."""
    times, flows = [0.0, T_UP, T_UP + 1e-3, T_DOWN, T_DOWN + 1e-3, T_END], [Q0, Q0, Q1, Q1, Q0, Q0]
    law = ctl.FeedbackLinearization(model, poles=[-300.0, -300.0, -300.0, -2000.0, -2000.0])
    system = hn.compile(ctl.closed_loop(valve_design_circuit(), law, reference=flow_reference(times, flows)))
    op = hn.steady_state(system)          # the hold of the model (spool where the ideal valve is closed)
    return hn.simulate(system, T_END, n_points=801, start={s: op[s] for s in system.states})


def test_design_model_has_relative_degree_five_and_the_closed_form_gain(model):
    """F_M -> spool -> ideal valve -> chamber (and line) -> ring: r = 5 with
    L_g L_f^4 h = (A_S1 dq_A/ds / C_S + (A_S2 - K_F) dq_PA/ds / C_1) / (m_PS m_V)."""
    assert model.relative_degree() == (5,) and model.relative_degree_method == ("symbolic",)
    assert set(model.states) == set(STATES)
    x, p = model.x0, model.p_default
    st = dict(zip(model.states, x))
    p1, ps, xs = st[LINE_PRESSURE], st[CHAMBER_PRESSURE], st[RING_POSITION]
    assert st[SPOOL_POSITION] == 0.0          # centred: pos'(0) = 1/2 for both edges
    k = GAMMA * math.pi * D["D_V"]
    dq_pa = 0.5 * k * root(p1 - ps)
    dq_a = dq_pa + 0.5 * k * root(ps - D["p_T"])
    c_s = (D["V_S0"] + D["A_S1"] * xs) / (E0 + KP * ps)
    c_1 = D["V_10"] / (E0 + KP * p1)
    gain = (D["A_S1"] * dq_a / c_s + (D["A_S2"] - K_F) * dq_pa / c_1) / (D["m_PS"] * D["m_V"])
    assert float(model.lie_g(4)(x, p)) == pytest.approx(gain, rel=1e-9)
    for j in range(4):
        assert float(model.lie_g(j)(x, p)) == 0.0


def test_linearized_design_loop_has_the_placed_poles_and_the_zero_dynamics(model):
    """Exact linearization: the closed loop of the design model has the five placed poles, the
    reference filter's and the one zero-dynamics eigenvalue (the line pressure)."""
    poles = [-250.0, -300.0, -350.0, -1800.0, -2200.0]
    law = ctl.FeedbackLinearization(model, poles=poles, filter_poles=[-400.0])
    plant = valve_design_circuit()
    x0 = ring_position_for_flow(D["q_start"])
    system = hn.compile(ctl.closed_loop(plant, law, reference=Step(offset=x0, height=0.0)))
    op = hn.steady_state(system)
    assert op[RING_POSITION] == pytest.approx(x0, rel=1e-9)
    eig = np.linalg.eigvals(linearize(system, op).A)
    for lam in poles:
        assert np.min(np.abs(eig - lam)) < 1e-6 * abs(lam), lam
    at = np.array([op[s] for s in model.states])
    zd = model.zero_dynamics(at)
    assert zd.states == [LINE_PRESSURE] and zd.minimum_phase
    assert np.min(np.abs(eig - zd.eigenvalues[0])) < 1e-6 * abs(zd.eigenvalues[0])
    # what is left: the five-fold filter pole (a defective eigenvalue, accurate to ~eps^(1/5))
    rest = [e for e in eig if np.min(np.abs(np.array(poles + [zd.eigenvalues[0]]) - e)) > 1e-3 * abs(e)]
    assert len(rest) == 5 and np.allclose(np.mean(rest), -400.0, rtol=1e-6)


def test_r5_law_tracks_flow_steps_both_ways_on_its_design_model(design_steps):
    """Exact linearization: the ring follows the law's fifth-order filtered reference (the error
    starts at zero and the error dynamics are linear, so it stays within the integration
    tolerance), and the flow settles on both settings; the spool opens the edge of each step."""
    res = design_steps
    t = np.asarray(res.t)
    x, y_ref = np.asarray(res[RING_POSITION]), np.asarray(res["law.y_ref"])
    step = abs(ring_position_for_flow(Q1) - ring_position_for_flow(Q0))
    assert np.max(np.abs(x - y_ref)) < 1e-3 * step
    q = flow(res)
    k_up = np.argmin(np.abs(t - (T_DOWN - 1e-4)))
    # the flow of the held ring differs from the setting only by the line's leakage transient
    assert q[k_up] == pytest.approx(Q1, rel=2e-3)
    assert q[-1] == pytest.approx(Q0, rel=2e-3)
    spool = np.asarray(res[SPOOL_POSITION])
    assert spool[(t > T_UP) & (t < T_UP + 0.01)].min() < 0.0 < spool[(t > T_DOWN) & (t < T_DOWN + 0.01)].max()


def test_equivalent_opening_refuses_an_unknown_rate():
    with pytest.raises(ParameterError, match="rate must be one of"):
        EquivalentOpening(rate="lvdt")
    with pytest.raises(ParameterError, match="observer must be True or False"):
        vane_pump_servo_valve_loop(observer="placed")


@pytest.fixture(scope="module")
def observed():
    """Placed-gain observer on the full plant model (ring position, line pressure and spool position
    measured) beside the r = 5 loop at the hold, started 20 % off."""
    loop = vane_pump_servo_valve_loop(observer=True, observer_in_loop=False, observer_error=0.2)
    return loop.components["observer"], hn.simulate(hn.compile(loop), 0.01, n_points=201)


def test_observer_gain_places_the_poles_and_the_error_decays(observed):
    from hydronet.circuits.vane_pump_servo_valve import DEFAULT_OBSERVER_POLES
    obs, res = observed
    np.testing.assert_allclose(np.sort_complex(obs.placed_poles), np.sort_complex(np.array(DEFAULT_OBSERVER_POLES)),
                               rtol=1e-6)
    assert obs.measured == [RING_POSITION, LINE_PRESSURE, SPOOL_POSITION]
    t = np.asarray(res.t)
    for path in STATES:
        x = np.asarray(res[path])
        scale = max(np.abs(x).max(), 1e-2) if path.endswith(".v") else np.abs(x).max()
        err = np.abs(np.asarray(res["observer.x_hat_" + path.replace(".", "_")]) - x) / scale
        if path in (LINE_PRESSURE, CHAMBER_PRESSURE):
            assert err[0] > 0.15                              # started 20 % off
        # measured: the ring velocity (slowest) 4.5e-2 after 2 ms, 3e-3 after 3 ms, 1e-5 after 5 ms
        assert err[t >= 3e-3].max() < 1e-2, path
        assert err[t >= 5e-3].max() < 1e-4, path
        # the decay between 2 and 5 ms follows the slowest placed pole (Re -2476 1/s: a factor
        # exp(-7.4) = 6e-4; measured 2e-4 .. 3e-4 for the four slowest states)
        assert err[t >= 5e-3].max() < 2e-3 * max(err[t >= 2e-3].max(), 1e-12), path


# --------------------------------------------------------------------------------------------
# poles that leave the plant's own modes: the r = 5 law on the real valve


def test_valve_column_poles_are_the_oil_column_and_the_spool():
    """The two oscillatory pairs of the design model at the hold: the 2.2 kHz oil column and the
    spool on its centring spring, omega = sqrt(k_V/m_V) (151 Hz), real part -d_V/(2 m_V) (the
    spool body carries no flow forces)."""
    from hydronet.circuits.vane_pump_servo_valve import valve_column_poles
    poles = valve_column_poles(slow=-250.0)
    assert poles[0] == -250.0 and len(poles) == 5
    column, spool = poles[1], poles[3]
    assert poles[2] == column.conjugate() and poles[4] == spool.conjugate()
    assert column.imag / (2 * np.pi) == pytest.approx(2.2e3, rel=0.05)
    assert abs(spool) == pytest.approx(math.sqrt(D["k_V"] / D["m_V"]), rel=0.02)
    assert abs(spool) / (2 * np.pi) == pytest.approx(151.0, rel=0.02)
    assert spool.real == pytest.approx(-D["d_V"] / (2 * D["m_V"]), rel=1e-6)
    with pytest.raises(ParameterError, match="slow must be a finite negative pole"):
        valve_column_poles(slow=0.0)


@pytest.fixture(scope="module", params=[False, True], ids=["taps", "estimate"])
def real_valve_steps(request):
    """The r = 5 law with ``valve_column_poles()`` on the full leaky, overlapped valve: 24 -> 36 l/min
    at 5 ms, down to 18 at 100 ms; ideal taps or the observer's estimate started 20 % off."""
    from hydronet.circuits.vane_pump_servo_valve import valve_column_poles
    times, flows = [0.0, 0.005, 0.006, 0.1, 0.101, 0.2], [4e-4, 4e-4, 6e-4, 6e-4, 3e-4, 3e-4]
    loop = vane_pump_servo_valve_loop(reference=flow_reference(times, flows), poles=valve_column_poles(),
                                      filter_pole=-300.0, observer=request.param)
    res = hn.simulate(hn.compile(loop), 0.2, n_points=801)
    return np.asarray(res.t), flow(res)


def test_column_pole_r5_law_tracks_the_real_valve_both_ways(real_valve_steps):
    """Where DEFAULT_POLES leave +2.7..4.8 % (module docstring), these end within 0.2 % of each
    setting (measured +0.045 % and -0.015 %, the same on the estimate)."""
    t, q = real_valve_steps
    assert t[-1] == pytest.approx(0.2)
    at = lambda when: q[np.argmin(np.abs(t - when))]         # noqa: E731
    assert at(0.099) == pytest.approx(6e-4, rel=2e-3)
    assert at(0.199) == pytest.approx(3e-4, rel=2e-3)
    assert q[(t > 0.005) & (t < 0.1)].max() < 6e-4 * 1.005          # no overshoot worth the name
    assert q[t > 0.11].min() > 3e-4 * 0.995
