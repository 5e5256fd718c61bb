"""The vane pump with a servo valve on its actuator chamber (thesis chapter 8, reference sections
6-8): closed forms, the input-affine form (relative degree 3 with the spool position, 5 with the
solenoid force), the zero dynamics against their closed form, and operating points at several
flow settings."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import hydronet as hn
from hydronet import control as ctl
from hydronet.analysis import linearize
from hydronet.circuits.vane_pump import displacement
from hydronet.circuits.vane_pump_servo import (CHAMBER_PRESSURE, LINE_PRESSURE, RING_POSITION, SOLENOID_INPUT,
                                               SPOOL_INPUT, VANE_PUMP_SERVO_DEFAULTS, column_damping_ratio,
                                               delivered_flow, design_equilibrium, hold_point,
                                               hydraulic_frequency, ring_position_for_flow, vane_pump_servo)
from hydronet.errors import HydronetWarning, ModelError, ParameterError

D = {k: v[0] for k, v in VANE_PUMP_SERVO_DEFAULTS.items()}
GAMMA = 0.6 * math.sqrt(2.0 / 850.0)
E0, KP = 1.65e9, 9.558
K_F = 2.0 * D["b"] * D["R"] * math.cos(D["delta"]) * math.sin(D["alpha"])   # ring force per line pressure
FLOWS = (2e-4, 4e-4, 6e-4)          # 12, 24, 36 l/min of the 48 l/min full flow


@pytest.fixture(scope="module")
def plant():
    return hn.compile(vane_pump_servo())


@pytest.fixture(scope="module")
def design():
    """The affine design models of the two edges, with the spool position as the input."""
    return {edge: ctl.affine(hn.compile(vane_pump_servo(edge=edge)), [SPOOL_INPUT], [RING_POSITION])
            for edge in ("drop", "rise")}


@pytest.fixture(scope="module")
def with_valve():
    return hn.compile(vane_pump_servo(valve_dynamics=True))


def state_vector(model, values: dict) -> np.ndarray:
    return np.array([values[s] for s in model.states])


# --------------------------------------------------------------------------------------------
# closed forms


def test_delivered_flow_and_the_ring_position_of_a_flow_setting():
    q_full = D["n"] * displacement(D["b"], D["R"], D["e_max"], D["z"])
    assert q_full == pytest.approx(8.0756e-4, rel=1e-4)                     # 48.5 l/min at full eccentricity
    assert delivered_flow(0.0, D["p_T"]) == pytest.approx(q_full, rel=1e-14)
    dp = 20e5
    assert q_full - delivered_flow(0.0, D["p_T"] + dp) == pytest.approx(D["C_leak"] * dp / D["eta"], rel=1e-12)
    for q in FLOWS:
        x = ring_position_for_flow(q)
        eq = design_equilibrium(x)
        dp1 = eq[LINE_PRESSURE] - D["p_T"]
        # the pump's delivery leaves through the load orifice at the line pressure of the equilibrium
        assert delivered_flow(x, eq[LINE_PRESSURE]) == pytest.approx(q, rel=1e-9)
        assert GAMMA * D["A_load"] * math.sqrt(dp1) == pytest.approx(q, rel=1e-9)
        # the chamber pressure balances the ring (8.1) at rest
        force = (D["A_S1"] * (eq[CHAMBER_PRESSURE] - D["p_T"]) - D["A_S2"] * dp1 + K_F * dp1
                 - D["k_S"] * x - D["F_S0"])
        assert force == pytest.approx(0.0, abs=1e-9)
    assert ring_position_for_flow(2e-4) > ring_position_for_flow(6e-4)      # less flow: more stroke
    with pytest.raises(ParameterError, match="outside what the pump delivers"):
        ring_position_for_flow(1e-3)


def test_oil_column_mode_is_damped_by_the_actuator_damper(plant):
    """The ring on the oil column of the chamber: frequency sqrt(E A^2/(V m)) and damping ratio
    (d_PS + d_act)/(2 m w) against the eigenvalues of the linearized plant at a hold."""
    op = hold_point(plant, 4e-4)
    x, ps = op[RING_POSITION], op[CHAMBER_PRESSURE]
    f = hydraulic_frequency(x, ps)
    zeta = column_damping_ratio(x, ps)
    assert 2.1e3 < f < 2.3e3 and zeta == pytest.approx(0.2, abs=0.01)
    ev = np.linalg.eigvals(linearize(plant, op).A)
    mode = ev[np.argmax(np.abs(ev.imag))]
    # the hold couples the line and the leakage: within a few per cent of the two-state closed form
    assert abs(mode) / (2 * math.pi) == pytest.approx(f, rel=0.03)
    assert -mode.real / abs(mode) == pytest.approx(zeta, rel=0.1)
    # without the actuator damper only d_PS (Table 6.2) and the valve leakage damp it: ~1 %
    assert column_damping_ratio(x, ps, d_act=0.0) < 2e-3


# --------------------------------------------------------------------------------------------
# the input-affine form


def test_drop_and_rise_edges_give_relative_degree_three_with_the_closed_form_gain(design):
    for edge, m in design.items():
        assert m.relative_degree() == (3,) and m.relative_degree_method == ("symbolic",)
        assert m.inputs == [SPOOL_INPUT] and m.outputs == [RING_POSITION]
        for q in FLOWS:
            eq = design_equilibrium(ring_position_for_flow(q))
            x, p = state_vector(m, eq), m.p_default
            p1, ps, xs = eq[LINE_PRESSURE], eq[CHAMBER_PRESSURE], eq[RING_POSITION]
            # the exact split of the compiled equations: xdot = f + g u
            xdot = np.asarray(m.system.f_ode(0.0, x, [], p, [3e-5])).ravel()
            split = np.asarray(m.f(x, p)).ravel() + np.asarray(m.g(x, p)).ravel() * 3e-5
            np.testing.assert_allclose(split, xdot, rtol=1e-10, atol=1e-12 * np.abs(xdot).max())
            # x''' = ... + L_g L_f^2 h u: the edge gain through the chamber (and, drop, the line)
            dp = p1 - ps if edge == "drop" else ps - D["p_T"]
            k_edge = GAMMA * math.pi * D["D_V"] * dp / (dp * dp + D["dp_t"] ** 2 + 1e-6) ** 0.25
            c_s = (D["V_S0"] + D["A_S1"] * xs) / (E0 + KP * ps)
            c_1 = D["V_10"] / (E0 + KP * p1)
            gain = D["A_S1"] / c_s + ((D["A_S2"] - K_F) / c_1 if edge == "drop" else 0.0)
            assert float(m.lie_g(2)(x, p)) == pytest.approx(k_edge * gain / D["m_PS"], rel=1e-9)
            assert float(m.lie_g(1)(x, p)) == 0.0 and float(m.lie_g(0)(x, p)) == 0.0


def test_full_valve_spool_input_is_not_affine_and_extends_to_four(plant):
    with pytest.raises(ModelError, match="servo.x.*nonlinearly.*extend=True"):
        ctl.affine(plant, [SPOOL_INPUT], [RING_POSITION])
    m = ctl.affine(plant, [SPOOL_INPUT], [RING_POSITION], extend=True)
    op = hold_point(plant, 4e-4)
    assert m.relative_degree(op) == (4,)


def test_solenoid_force_gives_relative_degree_five(with_valve):
    m = ctl.affine(with_valve, [SOLENOID_INPUT], [RING_POSITION])
    assert m.nx == 6
    for q in (3e-4, 6e-4):
        op = hold_point(with_valve, q)
        assert m.relative_degree(op) == (5,)
        # F_M -> spool velocity -> spool position -> valve flow -> chamber -> ring velocity -> ring
        assert float(m.lie_g(4)(*m.point(op))) > 0.0
    assert m.relative_degree_method == ("symbolic",)


def test_zero_dynamics_are_the_line_pressure_and_stable_at_several_flows(design):
    """With the ring held (x, v, v' fixed) the chamber pressure follows the line pressure through the
    force balance; what is left is the line volume discharging through the load and the leakage:
    lambda = -G/C with G = C_leak/eta + gamma*A_load/(2 sqrt(dp_1)) and C = V_10/E(p_1), plus (drop:
    the valve flow comes out of the line) the chamber's capacity times (A_S2 - K_F)/A_S1."""
    for edge, m in design.items():
        for q in FLOWS:
            eq = design_equilibrium(ring_position_for_flow(q))
            with warnings.catch_warnings():
                warnings.simplefilter("error", HydronetWarning)       # an equilibrium of the loop
                zd = m.zero_dynamics(state_vector(m, eq))
            assert zd.states == [LINE_PRESSURE] and zd.eigenvalues.shape == (1,) and zd.minimum_phase
            p1, ps, xs = eq[LINE_PRESSURE], eq[CHAMBER_PRESSURE], eq[RING_POSITION]
            G = D["C_leak"] / D["eta"] + GAMMA * D["A_load"] / (2.0 * math.sqrt(p1 - D["p_T"]))
            C = D["V_10"] / (E0 + KP * p1)
            if edge == "drop":
                C += (D["V_S0"] + D["A_S1"] * xs) / (E0 + KP * ps) * (D["A_S2"] - K_F) / D["A_S1"]
            assert zd.eigenvalues[0].real == pytest.approx(-G / C, rel=1e-6)
            assert zd.eigenvalues[0].imag == 0.0
            # the held ring needs no valve flow: the spool at the edge's overlap
            assert zd.u_star[0] == pytest.approx(D["u_V"] if edge == "drop" else -D["u_V"], rel=1e-9)


# --------------------------------------------------------------------------------------------
# operating points


@pytest.mark.parametrize("valve_dynamics", [False, True])
def test_hold_point_exists_at_several_flows(plant, with_valve, valve_dynamics):
    system = with_valve if valve_dynamics else plant
    for q in FLOWS:
        op = hold_point(system, q)
        assert op.residual <= 1e-9 and op.rank_deficiency == 0
        assert op[RING_POSITION] == pytest.approx(ring_position_for_flow(q), rel=1e-6)
        # mass balance of the line: the pump's delivery leaves through the load and the valve's leakage
        q_pump = delivered_flow(op[RING_POSITION], op[LINE_PRESSURE])
        assert op["load.a.q"] + op["servo.q_PA"] == pytest.approx(q_pump, rel=1e-9)
        assert op["load.a.q"] == pytest.approx(q, rel=1e-2)
        eq = design_equilibrium(op[RING_POSITION])
        # the valve's leakage (~1 % of the flow at 12 l/min) lowers the line pressure a little
        assert op[LINE_PRESSURE] == pytest.approx(eq[LINE_PRESSURE], rel=2e-2)
        assert op[CHAMBER_PRESSURE] == pytest.approx(eq[CHAMBER_PRESSURE], rel=2e-2)
        # the spool sits inside its overlap: only the leakage of the covered edges flows, balanced
        x_v = op["spool.flange.s"] if valve_dynamics else float(op.u[0])
        assert 0.0 < x_v < D["u_V"]
        if valve_dynamics:
            assert float(op.u[0]) == pytest.approx(D["k_V"] * x_v, rel=1e-6)   # the spring's force
        assert op["servo.q_PA"] == pytest.approx(op["servo.q_AT"], rel=1e-6)
        assert 0.0 < op["servo.q_PA"] < 1e-5


def test_default_operating_point_has_the_ring_on_its_stop(plant):
    """Spool centred: the leakage divides the line pressure about evenly, less than the A_S2/A_S1 =
    0.7 that would lift the ring: full eccentricity, full flow into the load."""
    op = hn.steady_state(plant)
    assert abs(op[RING_POSITION]) < 5e-5
    ratio = (op[CHAMBER_PRESSURE] - D["p_T"]) / (op[LINE_PRESSURE] - D["p_T"])
    assert 0.4 < ratio < 0.6
    q_pump = delivered_flow(op[RING_POSITION], op[LINE_PRESSURE])
    assert op["load.a.q"] + op["servo.q_PA"] == pytest.approx(q_pump, rel=1e-9)
    assert op["servo.q_PA"] == pytest.approx(op["servo.q_AT"], rel=1e-6)


def test_bad_options_are_refused(plant):
    with pytest.raises(ParameterError, match="edge must be one of"):
        vane_pump_servo(edge="both_edges")
    with pytest.raises(ParameterError, match="needs valve_dynamics=False"):
        vane_pump_servo(valve_dynamics=True, edge="drop")
    with pytest.raises(ParameterError, match="valve_dynamics must be True or False"):
        vane_pump_servo(valve_dynamics="yes")
    with pytest.raises(ParameterError, match="unknown setting 'A_lod'.*A_load"):
        vane_pump_servo(A_lod=1e-5)
    design_model = hn.compile(vane_pump_servo(edge="rise"))
    with pytest.raises(ParameterError, match="full-valve plant"):
        hold_point(design_model, 4e-4)
    with pytest.raises(ParameterError, match="outside what the pump delivers"):
        hold_point(plant, 0.0)


# --------------------------------------------------------------------------------------------
# the closed loop: separate drop and rise laws (feedback linearization, full state)


@pytest.fixture(scope="module")
def flow_steps():
    """Hold at 24 l/min, step up to 36 l/min at 10 ms (rise edge), down to 18 l/min at 60 ms (drop edge)."""
    from hydronet.circuits.vane_pump_servo_loop import flow_reference, vane_pump_servo_loop
    ref = flow_reference([0.0, 0.01, 0.011, 0.06, 0.061], [4e-4, 4e-4, 6e-4, 6e-4, 3e-4])
    system = hn.compile(vane_pump_servo_loop("flc", reference=ref))
    return hn.simulate(system, 0.11, n_points=1101)


def test_feedback_linearization_tracks_flow_steps_in_both_directions(flow_steps):
    res = flow_steps
    t = res.t
    x, y_ref = res[RING_POSITION], res["law_drop.y_ref"]
    # the law's filtered reference (third order, -300 1/s) is followed within a few micrometres
    # (the design models leave out the leakage of the covered edge)
    assert np.max(np.abs(x - y_ref)) < 20e-6
    flow = np.array([delivered_flow(a, b) for a, b in zip(x, res[LINE_PRESSURE])])
    for t_end, q in ((0.0099, 4e-4), (0.0599, 6e-4), (0.11, 3e-4)):
        k = np.argmin(np.abs(t - t_end))
        assert flow[k] == pytest.approx(q, rel=5e-3)
    # no overshoot of the flow beyond 1 % of either step
    up = (t > 0.01) & (t < 0.06)
    assert flow[up].max() < 6e-4 + 0.01 * 2e-4
    down = t > 0.061
    assert flow[down].min() > 3e-4 - 0.01 * 3e-4
    # the active edge: the rise law vents the chamber (spool past -u_V), the drop law fills it
    spool = res["selector.y"]
    assert spool[(t > 0.012) & (t < 0.02)].min() < -D["u_V"]
    assert spool[(t > 0.062) & (t < 0.07)].max() > D["u_V"]
    assert res[CHAMBER_PRESSURE][(t > 0.012) & (t < 0.02)].min() < res[CHAMBER_PRESSURE][0]
    # the drop edge needs p_1 > p_S, the rise edge p_S > p_T: both hold along the run
    assert np.all(res[LINE_PRESSURE] > res[CHAMBER_PRESSURE]) and np.all(res[CHAMBER_PRESSURE] > D["p_T"])


def test_loop_options_are_refused():
    from hydronet.circuits.vane_pump_servo_loop import vane_pump_servo_loop
    with pytest.raises(ParameterError, match="controller must be one of"):
        vane_pump_servo_loop("pid")
    with pytest.raises(ParameterError, match="observer must be one of"):
        vane_pump_servo_loop("flc", "kalman")
    with pytest.raises(ParameterError, match="not measured"):
        vane_pump_servo_loop("flc", noise={"load.a.q": 1e-6})


def test_adaptive_law_learns_the_ring_damping_after_a_change():
    """The true ring damping is 300 N s/m, the laws start from the Table 6.2 value 10 (a step of
    the true d_PS at t = 0): the certainty-equivalence estimate converges and the ring is held."""
    from hydronet.circuits.vane_pump_servo_loop import vane_pump_servo_loop
    system = hn.compile(vane_pump_servo_loop("adaptive", gamma=1e5))
    res = hn.simulate(system, 0.06, n_points=601, params={"ring.d": 300.0})
    for law in ("law_drop", "law_rise"):
        assert res[f"{law}.theta"][0] == pytest.approx(D["d_PS"])
        assert res[f"{law}.theta"][-1] == pytest.approx(300.0, rel=0.05)
    x0 = res[RING_POSITION][0]
    assert abs(res[RING_POSITION][-1] - x0) < 20e-6         # held, as without the mismatch


# --------------------------------------------------------------------------------------------
# the registered closed loop: get("vane_pump_servo", controller=..., observer=...)


@pytest.mark.parametrize("controller, observer, valve_dynamics", [
    ("flc", "none", False), ("feedforward", "none", False), ("adaptive", "none", False),
    ("flc", "high_gain", False), ("flc", "two_output", True)])
def test_registered_closed_loop_tracks_its_flow_steps(controller, observer, valve_dynamics):
    """The registry's closed loop (column poles, filter at -300 1/s) follows its scenario's
    24 -> 36 -> 18 l/min steps: 0.2 s after each step the delivered flow is within 0.05 % of the
    setting (measured <= 2e-4 %), with every law, on the observers' estimates and with valve
    dynamics."""
    from hydronet.circuits.vane_pump_servo_loop import SCENARIO_FLOWS, SCENARIO_TIMES
    from hydronet.circuits.vane_pump_servo import delivered_flow
    c = hn.circuits.get("vane_pump_servo", controller=controller, observer=observer, valve_dynamics=valve_dynamics)
    res = hn.simulate(hn.compile(c), c.metadata["t_end"], n_points=c.metadata["n_points"])
    t = np.asarray(res.t)
    assert t[-1] == pytest.approx(SCENARIO_TIMES[-1])
    q = np.array([delivered_flow(a, b) for a, b in zip(res[RING_POSITION], res[LINE_PRESSURE])])
    for when, setting in ((SCENARIO_TIMES[1] - 1e-3, SCENARIO_FLOWS[0]), (SCENARIO_TIMES[3] - 1e-3, SCENARIO_FLOWS[2]),
                          (SCENARIO_TIMES[-1] - 1e-3, SCENARIO_FLOWS[-1])):
        assert q[np.argmin(np.abs(t - when))] == pytest.approx(setting, rel=5e-4), (when, setting)


def test_registered_closed_loop_options_are_checked():
    with pytest.raises(ParameterError, match="needs a controller"):
        hn.circuits.get("vane_pump_servo", observer="two_output")
    with pytest.raises(ParameterError, match="needs edge='both'"):
        hn.circuits.get("vane_pump_servo", controller="flc", edge="drop")
    with pytest.raises(ParameterError, match="controller must be one of"):
        hn.circuits.get("vane_pump_servo", controller="pid")
