"""Load observers of hydronet.control.disturbance on the transmission of chapter 9 (reference
section 9 [R]): output channels (the secondary orifice's area estimated from a flow sensor, offset-free
tracking under +-20 % area error), the PI observer on the servo-mismatch channel, the design-point
gains against closed forms, and bad channels refused."""
from __future__ import annotations

import math

import numpy as np
import pytest

import hydronet as hn
from hydronet import control as ctl
from hydronet.circuits import transmission as T
from hydronet.components import Constant, Step
from hydronet.control.disturbance import DisturbanceObserver, NominalDisturbance, PIObserver
from hydronet.errors import ModelError, ParameterError, UnknownPathError

P_K, Q_SEC = 11e5, 3.5e-4
GAMMA = 0.6 * math.sqrt(2.0 / 850.0)
A_SEC = T.TRANSMISSION_DEFAULTS["A_sec"][0]
W0 = T.TRANSMISSION_DEFAULTS["w_line"][0]
POLES = [[-150.0, -160.0], [-100.0, -110.0]]
CH3 = {T.DEMAND: T.LINE_PRESSURE, T.CLUTCH_LEAK: T.CLUTCH_PRESSURE, T.SERVO_BIAS: "chamber.port.p"}
CH4 = {**CH3, T.SECONDARY_AREA: T.SECONDARY_FLOW}


@pytest.fixture(scope="module")
def plant_op():
    plant = hn.compile(T.transmission())
    op = T.operating_point(plant, P_K, Q_SEC)
    return plant, op, dict(zip(plant.states, op.x))


def _model(x, consumer):
    ds = hn.compile(T.with_start(T.transmission(servo="ideal", tau_w=1e6, consumer=consumer), x))
    return ctl.affine(ds, [T.SERVO_INPUT, T.SOLENOID_INPUT], [T.CLUTCH_PRESSURE, T.SECONDARY_FLOW],
                      extend=[T.SERVO_INPUT], params={T.SERVO_INPUT: T.TRANSMISSION_DEFAULTS["u_V"][0]})


@pytest.fixture(scope="module")
def model(plant_op):
    """Design model with the consumer's area as a state (secondary.area)."""
    return _model(plant_op[2], "estimated")


@pytest.fixture(scope="module")
def model_fixed(plant_op):
    """Design model with the nominal orifice law (the area a parameter)."""
    return _model(plant_op[2], "orifice")


def _loop(x, model, observer, refs=None):
    pc = T.with_start(T.transmission(), x)
    law = ctl.FeedbackLinearization(model, poles=POLES)
    refs = refs or [Constant(k=P_K), Constant(k=Q_SEC)]
    return hn.compile(ctl.closed_loop(pc, law, refs, observer=observer))


def _errors(res):
    return ((res[T.CLUTCH_PRESSURE][-1] - P_K) / P_K, (res[T.SECONDARY_FLOW][-1] - Q_SEC) / Q_SEC)


def test_area_state_makes_the_output_affine_in_the_area(model, plant_op):
    """h_q = gamma_F*area*root(p_1 - p_T): the output channel's gain is the orifice root."""
    obs = DisturbanceObserver(model, channels=CH4, bandwidth=1000.0)
    p_1 = plant_op[2][T.LINE_PRESSURE]
    assert obs._beta[T.SECONDARY_AREA] == pytest.approx(GAMMA * math.sqrt(p_1 - 1e5), rel=1e-4)
    assert obs._beta[T.SECONDARY_AREA] == pytest.approx(Q_SEC / A_SEC, rel=1e-4)
    assert obs.output_channels == {T.SECONDARY_AREA: T.SECONDARY_FLOW}
    assert obs.measured[-1] == T.SECONDARY_FLOW           # the flow sensor is the last measurement
    assert model.relative_degree() == (2, 2)


@pytest.mark.parametrize("factor", [0.8, 1.2])
def test_nominal_orifice_law_leaves_the_area_error_in_the_secondary_flow(plant_op, model_fixed, factor):
    """Without a flow sensor the law tracks gamma*A_nom*sqrt(p_1 - p_T): the real flow is off by the
    area ratio (the limitation the output channel removes)."""
    obs = DisturbanceObserver(model_fixed, channels=CH3, bandwidth=1000.0)
    res = hn.simulate(_loop(plant_op[2], model_fixed, obs), 0.3, params={"secondary.A": factor * A_SEC})
    e_K, e_q = _errors(res)
    assert e_q == pytest.approx(factor - 1.0, abs=0.01)
    assert abs(e_K) < 2e-3


@pytest.mark.parametrize("factor", [0.8, 1.2])
@pytest.mark.parametrize("kind", ["DOB", "PI"])
def test_measured_secondary_flow_makes_tracking_offset_free_under_area_error(plant_op, model, factor, kind):
    """A flow sensor on the consumer and the area as an estimated state: offset-free q_sec and p_K for
    +-20 % in the real area (measured: |e| < 2e-4 DOB, < 8e-4 PI), the estimate equal to the real area."""
    obs = (DisturbanceObserver(model, channels=CH4, bandwidth=1000.0) if kind == "DOB"
           else PIObserver(model, channels=CH4, omega=1000.0))
    res = hn.simulate(_loop(plant_op[2], model, obs), 0.3, params={"secondary.A": factor * A_SEC})
    e_K, e_q = _errors(res)
    assert abs(e_q) < 1e-3 and abs(e_K) < 2e-3
    assert res["observer.x_hat_secondary_area"][-1] == pytest.approx(factor * A_SEC, rel=2e-3)
    # the sensor agrees with the orifice law of the plant's line pressure
    p_1 = res[T.LINE_PRESSURE][-1]
    assert res[T.SECONDARY_FLOW][-1] == pytest.approx(GAMMA * factor * A_SEC * math.sqrt(p_1 - 1e5), rel=1e-3)


def test_pi_observer_takes_the_servo_mismatch_channel(plant_op, model):
    """The servo mismatch enters the chamber balance with beta = -E(p_S)/V_S (closed form) and a = dF/dp_S
    = 0 at the design point (the design edge closed at x_V = u_V); its PI channel is then stable as long
    as the destabilizing a(x) < 2*omega along the run. Demand step: offset-free with all four channels."""
    obs = PIObserver(model, channels=CH4, omega=1000.0)
    x = plant_op[2]
    V_S = T.TRANSMISSION_DEFAULTS["V_S0"][0] + T.TRANSMISSION_DEFAULTS["A_S1"][0] * x["ring.flange.s"]
    E = 1.65e9 + 9.558 * x["chamber.port.p"]
    assert obs._beta[T.SERVO_BIAS] == pytest.approx(-E / V_S, rel=1e-3)
    assert abs(obs._a[T.SERVO_BIAS]) < 1e-12
    res = hn.simulate(_loop(x, model, obs), 0.3, params={"demand.w_set": W0 + 3e-5})
    e_K, e_q = _errors(res)
    assert abs(e_K) < 1e-3 and abs(e_q) < 1e-3
    assert res["observer.x_hat_demand_w"][-1] == pytest.approx(W0 + 3e-5, rel=0.2)
    # a(x) = (E/V_S)*gamma*pi*D*(u_V - x_V)/(2*sqrt(p_1 - p_S)) along the run stays below L_P = 2*omega
    D, u = T.TRANSMISSION_DEFAULTS["D_V"][0], T.TRANSMISSION_DEFAULTS["u_V"][0]
    E_t = 1.65e9 + 9.558 * res["chamber.port.p"]
    V_t = T.TRANSMISSION_DEFAULTS["V_S0"][0] + T.TRANSMISSION_DEFAULTS["A_S1"][0] * res["ring.flange.s"]
    root = np.sqrt(res[T.LINE_PRESSURE] - res["chamber.port.p"])
    a = E_t / V_t * GAMMA * math.pi * D * (u - res["servo.x"]) / (2 * root)
    assert np.max(a) < 2 * 1000.0


def test_decoupled_steps_with_the_flow_sensor_keep_cross_coupling_small(plant_op, model):
    """Step of 1 bar in p_K and of 2e-5 m^3/s in q_sec (DOB with the area channel): each reaches its step
    within 1 %, the other output moves by less than 15 % of its own step (measured 6-9 %)."""
    y0, steps = [P_K, Q_SEC], [1e5, 2e-5]
    for i in range(2):
        refs = [Step(offset=y0[k], height=steps[k] if k == i else 0.0, t0=0.01) for k in range(2)]
        obs = DisturbanceObserver(model, channels=CH4, bandwidth=1000.0)
        res = hn.simulate(_loop(plant_op[2], model, obs, refs), 0.15)
        y = [res[T.CLUTCH_PRESSURE], res[T.SECONDARY_FLOW]]
        assert y[i][-1] - y0[i] == pytest.approx(steps[i], rel=0.01)
        o = 1 - i
        assert np.max(np.abs(y[o] - y0[o])) / steps[o] < 0.15


def test_output_channels_refuse_bad_pairs(model):
    with pytest.raises(ModelError, match="does not enter the output"):
        DisturbanceObserver(model, channels={T.DEMAND: T.SECONDARY_FLOW})
    with pytest.raises(UnknownPathError, match="neither a state"):
        PIObserver(model, channels={T.SECONDARY_AREA: "secondary.b.p"})
    with pytest.raises(ParameterError, match="more than one load"):
        NominalDisturbance(model, channels={T.DEMAND: T.LINE_PRESSURE, T.SECONDARY_AREA: T.LINE_PRESSURE})
    with pytest.raises(ParameterError, match="consumer"):
        T.transmission(consumer="pipe")
