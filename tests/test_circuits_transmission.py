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


# -- the chapter-8 overlap (50 um): dead band of the decoupling matrix and overlap compensation ----------
U_50 = 5e-5
CH4 = {**CHANNELS, T.SECONDARY_AREA: T.SECONDARY_FLOW}


@pytest.fixture(scope="module")
def lapped():
    """Plants with the 50 um servo overlap (uncompensated and compensated), the operating point of the
    compensated one and the design model (ideal edge, overlap as offset, area state)."""
    comp = hn.compile(T.transmission(servo="compensated", u_V=U_50))
    op = T.operating_point(comp, P_K, Q_SEC, u_V=U_50)
    x = dict(zip(comp.states, op.x))
    ds = hn.compile(T.with_start(T.transmission(servo="ideal", tau_w=1e6, consumer="estimated", u_V=U_50), x))
    model = ctl.affine(ds, [T.SERVO_INPUT, T.SOLENOID_INPUT], [T.CLUTCH_PRESSURE, T.SECONDARY_FLOW],
                       extend=[T.SERVO_INPUT], params={T.SERVO_INPUT: U_50})
    return comp, op, x, model


def _lapped_loop(servo, x, model, refs, observer):
    pc = T.with_start(T.transmission(servo=servo, u_V=U_50), x)
    return hn.compile(ctl.closed_loop(pc, ctl.FeedbackLinearization(model, poles=POLES), refs, observer=observer))


def test_compensated_hold_asks_zero_flow_of_the_ideal_edge(lapped):
    """At the hold the law's ideal edge sits at x = u_V (zero demanded flow); the inverse puts the real
    spool where the two covered edges' leakage balances, the same spool position as the plain valve's hold."""
    comp, op, x, _ = lapped
    assert op.u[comp.inputs.index(T.SERVO_INPUT)] == pytest.approx(U_50, rel=1e-6)
    plain = hn.compile(T.transmission(u_V=U_50))
    op_plain = T.operating_point(plain, P_K, Q_SEC, u_V=U_50)
    assert float(op["servo.y"]) == pytest.approx(op_plain.u[plain.inputs.index(T.SERVO_INPUT)], rel=1e-4)
    assert float(op["servo_valve.q_PA"]) == pytest.approx(float(op["servo_valve.q_AT"]), rel=1e-6)
    assert abs(float(op["servo.y"])) < U_50
    with pytest.raises(ParameterError, match="leakage"):
        T.transmission(servo="compensated", leakage=False)


def test_overlap_compensation_gives_decoupled_offset_free_steps_with_50um(lapped):
    """50 um overlap, compensated: steps reach 100 +- 0.5 % with < 12 % cross-coupling (measured 6.3 % and
    8.9 %), a demand step leaves < 1e-4 error, and the servo mismatch estimate stays ~0 (the inverse is
    exact). The uncompensated valve with the same law hunts in its dead band: > 0.1 % steady error."""
    _, _, x, model = lapped
    y0, steps = [P_K, Q_SEC], [1e5, 2e-5]
    for i in range(2):
        refs = [Step(offset=y0[k], height=steps[k] if k == i else 0.0, t0=0.01) for k in range(2)]
        res = hn.simulate(_lapped_loop("compensated", x, model, refs,
                                       DisturbanceObserver(model, channels=CH4, bandwidth=1000.0)), 0.15)
        y = [res[T.CLUTCH_PRESSURE], res[T.SECONDARY_FLOW]]
        assert y[i][-1] - y0[i] == pytest.approx(steps[i], rel=5e-3)
        assert np.max(np.abs(y[1 - i] - y0[1 - i])) / steps[1 - i] < 0.12
    err = {}
    for servo in ("compensated", "valve"):
        obs = DisturbanceObserver(model, channels=CH4, bandwidth=1000.0)
        res = hn.simulate(_lapped_loop(servo, x, model, [Constant(k=P_K), Constant(k=Q_SEC)], obs), 0.3,
                          params={"demand.w_set": W0 + 3e-5})
        err[servo] = max(abs(res[T.CLUTCH_PRESSURE][-1] - P_K) / P_K, abs(res[T.SECONDARY_FLOW][-1] - Q_SEC) / Q_SEC)
        if servo == "compensated":
            assert abs(res["observer.x_hat_servo_bias_w"][-1]) < 1e-9
    assert err["compensated"] < 1e-4
    assert err["valve"] > 1e-3


def test_compensated_steps_stay_decoupled_with_a_20_percent_larger_consumer(lapped):
    """Consumer orifice +20 % (line only 3.3 bar above the clutch), DOB with the flow sensor, steps from the
    settled state: both reach their step within 0.5 %, the cross-coupling stays below 25 % of the other
    output's step (measured 6.6 % into q_sec, 18.6 % into p_K)."""
    _, _, x, model = lapped
    y0, steps, t0 = [P_K, Q_SEC], [1e5, 2e-5], 0.3
    for i in range(2):
        refs = [Step(offset=y0[k], height=steps[k] if k == i else 0.0, t0=t0) for k in range(2)]
        res = hn.simulate(_lapped_loop("compensated", x, model, refs,
                                       DisturbanceObserver(model, channels=CH4, bandwidth=1000.0)), 0.45,
                          n_points=901, params={"secondary.A": 1.2 * T.TRANSMISSION_DEFAULTS["A_sec"][0]})
        y = [res[T.CLUTCH_PRESSURE], res[T.SECONDARY_FLOW]]
        before = [float(np.interp(t0 - 1e-3, res.t, yk)) for yk in y]
        assert before[0] == pytest.approx(P_K, rel=1e-4) and before[1] == pytest.approx(Q_SEC, rel=1e-4)
        assert y[i][-1] - before[i] == pytest.approx(steps[i], rel=5e-3)
        after = res.t >= t0
        assert np.max(np.abs(y[1 - i][after] - before[1 - i])) / steps[1 - i] < 0.25


def test_decoupling_matrix_turns_singular_in_the_servo_dead_band(lapped):
    """Full valve, 50 um overlap, spool extended: a_qV = -(dq_sec/dp_1)*(E/V_10)*gamma*pi*D*sqrt(p_1 - p_S)
    past the supply edge (closed form); inside the overlap 0 (ideal edges) or the leakage slope
    (< 1e-2 of it), and on the vent side (x_V < -u_V) no line flow at all: refused, naming the dead band."""
    from hydronet.circuits.transmission_deadband import check_decoupling, servo_gain_sweep
    _, _, x, _ = lapped
    p_1, p_S = x[T.LINE_PRESSURE], x["chamber.port.p"]
    dq = GAMMA * T.TRANSMISSION_DEFAULTS["A_sec"][0] / (2 * math.sqrt(p_1 - 1e5))
    E = 1.65e9 + 9.558 * p_1
    a_open = -dq * E / T.TRANSMISSION_DEFAULTS["V_10"][0] * GAMMA * math.pi * T.TRANSMISSION_DEFAULTS["D_V"][0] \
        * math.sqrt(p_1 - p_S)
    for leakage in (True, False):
        ps = hn.compile(T.with_start(T.transmission(u_V=U_50, leakage=leakage), x))
        m = ctl.affine(ps, [T.SERVO_INPUT, T.SOLENOID_INPUT], [T.CLUTCH_PRESSURE, T.SECONDARY_FLOW],
                       extend=[T.SERVO_INPUT], params={T.SERVO_INPUT: 2 * U_50})
        A = servo_gain_sweep(m, [2 * U_50, 0.0, -2 * U_50])
        assert A[0, 1, 0] == pytest.approx(a_open, rel=1e-2)
        assert np.all(A[:, 0, 1] > 0)                               # the PCV column never vanishes
        assert np.all(np.abs(A[1:, 1, 0]) < 1e-2 * abs(a_open))
        if not leakage:
            assert np.all(A[1:, 1, 0] == 0.0)
        assert check_decoupling(m)[1, 0] == pytest.approx(a_open, rel=1e-2)
        k = m.states.index("servo.x.ext")
        for xv, what in [(0.0, "dead band"), (-2 * U_50, "tank edge")]:
            xx = m.x0.copy()
            xx[k] = xv
            with pytest.raises(ModelError, match=f"singular.*{what}"):
                check_decoupling(m, xx)


def test_overlap_inverse_makes_the_real_valve_pass_the_ideal_edge_flow():
    """OverlapInverse in front of the full valve (50 um overlap, leakage): q_PA - q_AT of the real valve equals
    the ideal edge's gamma_F*pi*D*(x - u)*root(p_P - p_A) for demands of either sign, zero demand (x = u)
    holds the spool inside the overlap, and a small negative demand sends it past the tank edge."""
    from hydronet.circuits.transmission_overlap import OverlapInverse
    from hydronet.components import Orifice, PressureSource, SpoolValve3Way, Tank, Volume
    c = hn.Circuit("inverse")
    sup = c.add("sup", PressureSource(p=20e5))
    tank = c.add("tank", Tank(p=1e5))
    vol = c.add("vol", Volume(V=1e-5, p0=12e5))
    drain = c.add("drain", Orifice(A=1e-6))
    sv = c.add("sv", SpoolValve3Way(position="signal", geometry="rectangular", leakage=True, D=6e-3, u_PA=U_50,
                                    u_AT=U_50, dr=2e-6, dp_t=1e3))
    inv = c.add("inv", OverlapInverse(u=U_50, D=6e-3, dr=2e-6, dp_t=1e3))
    c.connect(sup.port, sv.P, inv.P)
    c.connect(vol.port, sv.A, inv.A, drain.a)
    c.connect(tank.port, sv.T, inv.T, drain.b)
    c.connect(inv.y, sv.x)
    system = hn.compile(c)
    assert system.algebraics == ["inv.y"]
    spool = {}
    for xv in (-5e-5, 0.0, 4e-5, U_50, 6e-5, 1e-4):
        res = hn.simulate(system, 2e-5, n_points=3, inputs={"inv.x": xv})
        dp = 20e5 - res["vol.port.p"][-1]
        q_ideal = GAMMA * math.pi * 6e-3 * (xv - U_50) * dp / (dp ** 2 + 1e6) ** 0.25
        q_valve = res["sv.q_PA"][-1] - res["sv.q_AT"][-1]
        assert q_valve == pytest.approx(q_ideal, rel=1e-6, abs=1e-13)
        spool[xv] = res["inv.y"][-1]
    assert abs(spool[U_50]) < U_50                   # zero demand: inside the overlap (leakage balance)
    assert spool[4e-5] < -U_50 < spool[U_50]         # a small vent demand crosses the dead band
    assert spool[1e-4] == pytest.approx(1e-4, rel=1e-2)   # open supply edge: y ~ x (same law, cone aside)
    with pytest.raises(ParameterError, match="leakage"):
        OverlapInverse(leakage=False)
