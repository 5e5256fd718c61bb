"""The transmission of thesis chapter 9 (reference section 9 [R]): plant, operating points, vector
relative degree and decoupling matrix (singular in the valves' dead bands), the decoupled MIMO loop
and the load observers (hydronet.control.disturbance)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import hydronet as hn
from hydronet import control as ctl
from hydronet.circuits import transmission as T
from hydronet.components import Constant, Step
from hydronet.control.disturbance import DisturbanceObserver, NominalDisturbance, PIObserver
from hydronet.errors import ModelError, ParameterError

P_K, Q_SEC = 11e5, 3.5e-4
GAMMA = 0.6 * math.sqrt(2.0 / 850.0)
CHANNELS = {T.DEMAND: T.LINE_PRESSURE, T.CLUTCH_LEAK: T.CLUTCH_PRESSURE, T.SERVO_BIAS: "chamber.port.p"}
CH2 = {T.DEMAND: T.LINE_PRESSURE, T.CLUTCH_LEAK: T.CLUTCH_PRESSURE}
W0 = T.TRANSMISSION_DEFAULTS["w_line"][0]
POLES = [[-150.0, -160.0], [-100.0, -110.0]]


@pytest.fixture(scope="module")
def plant():
    return hn.compile(T.transmission())


@pytest.fixture(scope="module")
def op(plant):
    return T.operating_point(plant, P_K, Q_SEC)


@pytest.fixture(scope="module")
def design(op, plant):
    """The law's model: affine edge, constant loads, started at the plant's operating point."""
    x = dict(zip(plant.states, op.x))
    ds = hn.compile(T.with_start(T.transmission(servo="ideal", tau_w=1e6), x))
    u_V = T.TRANSMISSION_DEFAULTS["u_V"][0]
    return ctl.affine(ds, [T.SERVO_INPUT, T.SOLENOID_INPUT], [T.CLUTCH_PRESSURE, T.SECONDARY_FLOW],
                      extend=[T.SERVO_INPUT], params={T.SERVO_INPUT: u_V})


def _loop(op, plant, model, refs, observer):
    pc = T.with_start(T.transmission(), dict(zip(plant.states, op.x)))
    law = ctl.FeedbackLinearization(model, poles=POLES)
    return hn.compile(ctl.closed_loop(pc, law, refs, observer=observer))


def test_plant_compiles_with_the_two_inputs_and_refuses_bad_settings(plant):
    assert set(plant.inputs) == {T.SERVO_INPUT, T.SOLENOID_INPUT}
    for path in (T.CLUTCH_PRESSURE, T.SECONDARY_FLOW, T.DEMAND, T.CLUTCH_LEAK):
        assert path in plant.outputs
    with pytest.raises(ParameterError, match="servo"):
        T.transmission(servo="magic")
    with pytest.raises(ParameterError, match="A_sek"):
        T.transmission(A_sek=1e-6)


@pytest.mark.parametrize("p_K, q_sec", [(P_K, Q_SEC), (8e5, 3.0e-4), (14e5, 4.0e-4)])
def test_operating_points_balance_flows_and_forces(plant, p_K, q_sec):
    op = T.operating_point(plant, p_K, q_sec)
    assert float(op[T.CLUTCH_PRESSURE]) == pytest.approx(p_K, rel=1e-6)
    assert float(op[T.SECONDARY_FLOW]) == pytest.approx(q_sec, rel=1e-6)
    # orifice law of the secondary consumer
    p_1 = float(op[T.LINE_PRESSURE])
    assert q_sec == pytest.approx(GAMMA * T.TRANSMISSION_DEFAULTS["A_sec"][0] * math.sqrt(p_1 - 1e5), rel=1e-3)
    # the PCV delivers what the clutch seal leaks (G_leak * (p_K - p_amb)); the spool is past its overlap
    G = T.TRANSMISSION_DEFAULTS["G_leak"][0]
    q_valve = float(op["valve.q_PA"]) - float(op["valve.q_AT"])
    assert q_valve == pytest.approx(G * (p_K - 1e5) + T.TRANSMISSION_DEFAULTS["w_clutch"][0], rel=2e-2)
    assert float(op["valve.x"]) > T.TRANSMISSION_DEFAULTS["u_PCV"][0]
    # the servo holds the ring inside its overlap (leakage balance)
    assert abs(float(op.u[plant.inputs.index(T.SERVO_INPUT)])) < T.TRANSMISSION_DEFAULTS["u_V"][0]


def test_relative_degree_and_decoupling_matrix_at_the_operating_point(design):
    assert design.relative_degree() == (2, 2)
    A = design.decoupling_matrix(design.x0)
    # structure [[0, a_KF], [a_qV, 0]]: the clutch valve reaches p_K'' only, the servo q_sec'' only
    assert A[0, 0] == 0.0 and A[1, 1] == 0.0
    assert A[0, 1] > 0 and A[1, 0] < 0
    assert abs(np.linalg.det(A)) > 0


def test_without_extension_the_servo_has_relative_degree_one_with_the_same_determinant(design):
    m = ctl.affine(design.system, [T.SERVO_INPUT, T.SOLENOID_INPUT], [T.CLUTCH_PRESSURE, T.SECONDARY_FLOW],
                   params={T.SERVO_INPUT: T.TRANSMISSION_DEFAULTS["u_V"][0]})
    assert m.relative_degree() == (2, 1)
    A1, A2 = m.decoupling_matrix(m.x0), design.decoupling_matrix(design.x0)
    assert A1[1, 1] == 0.0 and A1[0, 0] != 0.0
    assert np.linalg.det(A1) == pytest.approx(np.linalg.det(A2), rel=1e-9)


def test_decoupling_refused_inside_the_servo_dead_band(op, plant):
    """The full servo valve with ideal edges, spool centred inside its overlap: no flow gain, the
    servo column of A vanishes (refused); with the leakage model the leakage gain is left, smaller
    than the open (design) gain."""
    x = dict(zip(plant.states, op.x))
    for leakage in (False, True):
        ps = hn.compile(T.with_start(T.transmission(leakage=leakage), x))
        m = ctl.affine(ps, [T.SERVO_INPUT, T.SOLENOID_INPUT], [T.CLUTCH_PRESSURE, T.SECONDARY_FLOW],
                       extend=[T.SERVO_INPUT], params={T.SERVO_INPUT: 0.0})
        if not leakage:
            with pytest.raises(ModelError, match="singular|not defined"):
                m.relative_degree()
        else:
            A = m.decoupling_matrix(m.x0)
            A_design = 63.2                          # |a_qV| of the open design edge at this point
            assert 0 < abs(A[1, 0]) < A_design
    # the PCV keeps its column: F_M reaches p_K'' through the feedback piston (A_F*x'), open or covered
    x["valve.x"] = 0.0
    ds = hn.compile(T.with_start(T.transmission(servo="ideal", leakage=False, tau_w=1e6), x))
    m = ctl.affine(ds, [T.SERVO_INPUT, T.SOLENOID_INPUT], [T.CLUTCH_PRESSURE, T.SECONDARY_FLOW],
                   extend=[T.SERVO_INPUT], params={T.SERVO_INPUT: T.TRANSMISSION_DEFAULTS["u_V"][0]})
    A = m.decoupling_matrix(m.x0)
    V_K = 5e-5 + T.TRANSMISSION_DEFAULTS["A_K"][0] * x["clutch.x_K"]
    E = 1.65e9 + 9.558 * x["clutch.p_K"]                   # bulk modulus E0 + K_p*p of the default fluid
    a_KF = T.TRANSMISSION_DEFAULTS["A_F"][0] / T.TRANSMISSION_DEFAULTS["m_V"][0] * E / V_K
    assert A[0, 1] == pytest.approx(a_KF, rel=1e-2)


def test_decoupled_steps_track_with_small_cross_coupling(op, plant, design):
    """A step in one reference moves the other output by less than 20 % of the step used for it
    (measured: p_K +1 bar -> q_sec peak 11 % of 2e-5 m^3/s; q_sec +2e-5 m^3/s -> p_K 11 % of 1 bar)."""
    y0 = [P_K, Q_SEC]
    steps = [1e5, 2e-5]
    cross = []
    for i in range(2):
        refs = [Step(offset=y0[k], height=steps[k] if k == i else 0.0, t0=0.01) for k in range(2)]
        obs = DisturbanceObserver(design, channels=CHANNELS, bandwidth=1000.0)
        res = hn.simulate(_loop(op, plant, design, refs, obs), 0.15)
        y = [res[T.CLUTCH_PRESSURE], res[T.SECONDARY_FLOW]]
        assert y[i][-1] - y0[i] == pytest.approx(steps[i], rel=0.03)
        other = 1 - i
        cross.append(np.max(np.abs(y[other] - y0[other])) / steps[other])
    assert max(cross) < 0.2


def test_observers_remove_the_steady_error_of_a_demand_step(op, plant, design):
    refs = [Constant(k=P_K), Constant(k=Q_SEC)]
    err = {}
    for name, obs in [("none", NominalDisturbance(design, channels=CHANNELS)),
                      ("dob", DisturbanceObserver(design, channels=CHANNELS, bandwidth=1000.0)),
                      ("pi", PIObserver(design, channels=CH2, omega=300.0, hold={T.SERVO_BIAS: 0.0}))]:
        res = hn.simulate(_loop(op, plant, design, refs, obs), 0.2, params={"demand.w_set": W0 + 3e-5})
        err[name] = (abs(res[T.CLUTCH_PRESSURE][-1] - P_K) / P_K, abs(res[T.SECONDARY_FLOW][-1] - Q_SEC) / Q_SEC)
        if name != "none":   # the estimate of the line demand carries the 3e-5 step (plus the servo mismatch)
            assert res["observer.x_hat_demand_w"][-1] == pytest.approx(W0 + 3e-5, rel=0.5)
    assert err["none"][0] > 0.1                     # no observer: p_K sags by ~30 %
    assert max(err["dob"]) < 2e-3
    assert max(err["pi"]) < 5e-3


def test_observers_refuse_a_load_that_enters_no_channel(design):
    with pytest.raises(ModelError, match="does not enter"):
        PIObserver(design, channels={T.DEMAND: T.CLUTCH_PRESSURE})
    with pytest.raises(ParameterError, match="> 0"):
        DisturbanceObserver(design, channels=CH2, bandwidth=-1.0)


def test_load_demand_follows_its_set_value_with_its_time_constant():
    """tau*w' = w_set - w from w(0) = 0: w(t) = w_set*(1 - exp(-t/tau)); the flow leaves the node."""
    c = hn.Circuit("load")
    src = c.add("src", hn.components.FlowSource(q=1e-4))
    vol = c.add("vol", hn.components.Volume(V=1e-4, p0=10e5))
    orif = c.add("orif", hn.components.Orifice(A=2e-6))
    tank = c.add("tank", hn.components.Tank(p=1e5))
    load = c.add("load", T.LoadDemand(w_set=2e-5, tau=4e-3))
    c.connect(src.port, vol.port, orif.a, load.port)
    c.connect(orif.b, tank.port)
    res = hn.simulate(hn.compile(c), 0.02, rtol=1e-9, atol=1e-12)
    expect = 2e-5 * (1.0 - np.exp(-res.t / 4e-3))
    assert np.max(np.abs(res["load.w"] - expect)) < 1e-9
    assert res["load.port.q"][-1] == pytest.approx(res["load.w"][-1])
