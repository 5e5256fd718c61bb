"""Feedback, feedforward and adaptive linearization as blocks, and closed_loop (hydronet.control,
issue 10): placed poles of the closed loop's linearization, tracking, MIMO, torn loops, dynamic
extension, parameter adaptation, FMU export, refusals."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import hydronet as hn
from hydronet import analysis as an
from hydronet import control as ctl
from hydronet.components import (Constant, ControlledFlowSource, Damper, Fixed, Force, LaminarResistance, Mass,
                                 PistonVolume, Sine, Spring, Step, Tank, Volume)
from hydronet.control.trajectories import smoothstep_polynomial
from hydronet.errors import ConnectionError_, HydronetError, ModelError, ParameterError, UnknownPathError

from conftest import constant_e_fluid, fed_series_orifices
from test_control_affine import SquareFlowSource

E, A, V0, M, K, D = 1.5e9, 1e-4, 1e-5, 2.0, 1e4, 50.0
P0 = 1e6
S0 = A * P0 / K                     # spring balances the chamber pressure: an equilibrium
POLES = [-50.0, -60.0, -70.0]
FILTER = -40.0


def cylinder(driven: bool = False) -> hn.Circuit:
    """Flow-driven cylinder: p' = E/(V0 + A s) (u - A v), s' = v, m v' = A p - k s - d v (the
    volume makes it nonlinear). ``driven``: the flow input comes from a Constant block."""
    c = hn.Circuit("cylinder", fluid=constant_e_fluid(E))
    src = c.add("src", ControlledFlowSource())
    ch = c.add("ch", PistonVolume(V0=V0, A=A, p0=P0))
    m = c.add("m", Mass(m=M, s0=S0))
    sp, d, w = c.add("sp", Spring(c=K)), c.add("d", Damper(d=D)), c.add("w", Fixed())
    c.connect(src.port, ch.port)
    c.connect(ch.flange, m.a)
    c.connect(m.b, sp.b, d.b)
    c.connect(sp.a, d.a, w.flange)
    if driven:
        q = c.add("q", Constant(k=1e-5))
        c.connect(q.y, src.u)
    return c


@pytest.fixture(scope="module")
def cyl_model():
    return ctl.affine(hn.compile(cylinder()), ["src.u"], ["m.a.s"])


@pytest.fixture(scope="module")
def fl_loop(cyl_model):
    law = ctl.FeedbackLinearization(cyl_model, poles=POLES, filter_poles=FILTER)
    loop = ctl.closed_loop(cylinder(), law, reference=Step(offset=S0, height=1e-3, t0=0.01))
    return law, hn.compile(loop)


def char_poly_close(A_mat: np.ndarray, roots: list[float], rtol: float = 1e-7) -> None:
    """The characteristic polynomial of ``A_mat`` has exactly ``roots`` (coefficients compared:
    repeated roots are ill-conditioned as eigenvalues, not as coefficients)."""
    got, want = np.poly(A_mat), np.poly(roots)
    np.testing.assert_allclose(got, want, rtol=rtol, atol=rtol * np.abs(want).max() * 1e-6)


def test_closed_loop_has_exactly_the_placed_poles(fl_loop):
    law, system = fl_loop
    assert law.degrees == (3,) and law.state_inputs == {"ch.port.p": "x_ch_port_p", "m.a.s": "x_m_a_s",
                                                        "m.v": "x_m_v"}
    # the plant keeps its paths; law states are the reference filter (r = 3 states)
    assert set(system.states) == {"ch.port.p", "m.a.s", "m.v", "law.w_0", "law.w_1", "law.w_2"}
    op = hn.steady_state(system)
    assert op["m.a.s"] == pytest.approx(S0, rel=1e-9)
    lin = an.linearize(system, op)
    char_poly_close(lin.A, POLES + [FILTER] * 3)
    eig = np.linalg.eigvals(lin.A)
    for lam in POLES:                         # simple poles: exact as eigenvalues too
        assert np.min(np.abs(eig - lam)) < 1e-6 * abs(lam)
    # exact linearization: the same poles at another equilibrium of the nonlinear plant (other volume)
    op2 = hn.steady_state(system, params={"ref.offset": 3 * S0}, start={"m.a.s": 3 * S0, "ch.port.p": 3 * P0})
    assert op2["m.a.s"] == pytest.approx(3 * S0, rel=1e-8)
    char_poly_close(an.linearize(system, op2).A, POLES + [FILTER] * 3)


def test_step_tracking_follows_the_reference_filter(fl_loop):
    _, system = fl_loop
    res = hn.simulate(system, t_end=0.6, rtol=1e-9, atol=1e-12, t_eval=np.linspace(0, 0.6, 301))
    H = 1e-3
    # (s - a)^3 filter step response: 1 - e^{a tau} (1 - a tau + a^2 tau^2 / 2), tau = t - t0
    tau = np.clip(res.t - 0.01, 0.0, None)
    closed = S0 + H * (1 - np.exp(FILTER * tau) * (1 - FILTER * tau + FILTER ** 2 * tau ** 2 / 2))
    np.testing.assert_allclose(res["law.y_ref"], closed, rtol=0, atol=1e-6 * H)
    # consistent start (filter at h(x0), plant at rest): the error starts at zero and stays there
    assert np.max(np.abs(res["m.a.s"] - res["law.y_ref"])) < 1e-6 * H
    assert abs(res["m.a.s"][-1] - (S0 + H)) < 1e-5 * H
    # the flow the law commands: A * ds/dt at the end of the transient is ~0, p balances the spring
    assert res["ch.port.p"][-1] == pytest.approx(K * (S0 + H) / A, rel=1e-5)


def test_wrong_start_converges_at_the_placed_rate(fl_loop):
    _, system = fl_loop
    # start the piston 0.2 mm off: the error obeys e''' + k2 e'' + k1 e' + k0 e = 0
    res = hn.simulate(system, t_end=0.3, start={"m.a.s": S0 + 2e-4}, rtol=1e-10, atol=1e-13,
                      t_eval=np.linspace(0, 0.3, 61), params={"ref.t0": 10.0})
    e = res["m.a.s"] - res["law.y_ref"]
    # closed form: e(t) = C exp(Ac t) [e0, e0', e0''] with the companion matrix of the poles
    k = np.poly(POLES)[::-1][:-1]
    Ac = np.zeros((3, 3))
    Ac[0, 1] = Ac[1, 2] = 1.0
    Ac[2] = -k
    # initial derivatives: e' = v = 0, e'' = (A p - k s - d v)/m with the offset spring force
    e0 = np.array([2e-4, 0.0, -K * 2e-4 / M])
    want = np.array([(scipy.linalg.expm(Ac * t) @ e0)[0] for t in res.t])
    np.testing.assert_allclose(e, want, atol=1e-9)


def test_exact_reference_derivatives_from_a_smooth_trajectory(cyl_model):
    law = ctl.FeedbackLinearization(cyl_model, poles=POLES, reference="derivatives")
    traj = ctl.SmoothStep(order=3, offset=S0, height=1e-3, t0=0.01, T=0.05)
    system = hn.compile(ctl.closed_loop(cylinder(), law, reference=traj))
    assert sorted(system.states) == ["ch.port.p", "m.a.s", "m.v"]        # no filter states
    res = hn.simulate(system, t_end=0.1, rtol=1e-9, atol=1e-12, t_eval=np.linspace(0, 0.1, 201))
    tau = np.clip((res.t - 0.01) / 0.05, 0, 1)
    np.testing.assert_allclose(res["ref.y"], S0 + 1e-3 * smoothstep_polynomial(tau, 3), atol=1e-15)
    # derivative outputs are the exact time derivatives (central differences of y)
    dt = res.t[1] - res.t[0]
    fd = np.gradient(res["ref.y"], dt)
    assert np.max(np.abs(fd[2:-2] - res["ref.d1"][2:-2])) < 2e-3 * np.max(np.abs(res["ref.d1"]))
    assert np.max(np.abs(res["m.a.s"] - res["ref.y"])) < 1e-6 * 1e-3
    assert smoothstep_polynomial(0.5, 3) == pytest.approx(0.5) and smoothstep_polynomial(1.0, 3) == pytest.approx(1)


def test_a_driven_input_is_taken_over_and_gains_are_tunable(cyl_model):
    k = np.poly(POLES)[::-1][:-1]
    law = ctl.FeedbackLinearization(cyl_model, gains=list(k), filter_poles=FILTER)
    np.testing.assert_allclose(np.sort(np.real(law.poles[0])), np.sort(POLES), rtol=1e-10)
    loop = ctl.closed_loop(cylinder(driven=True), law, reference=Constant(k=S0))
    system = hn.compile(loop)
    assert system.inputs == []                  # the Constant no longer drives src.u
    new = [-20.0, -30.0, -40.0]
    k_new = np.poly(new)[::-1][:-1]
    params = {f"law.k_{j}": float(k_new[j]) for j in range(3)}
    params["law.filter_pole"] = -10.0
    lin = an.linearize(system, hn.steady_state(system, params=params))
    char_poly_close(lin.A, new + [-10.0] * 3)


def test_parameter_mismatch_gives_the_predicted_static_error(cyl_model):
    law = ctl.FeedbackLinearization(cyl_model, poles=POLES, filter_poles=FILTER)
    system = hn.compile(ctl.closed_loop(cylinder(), law, reference=Step(offset=S0, height=1e-3, t0=0.01)))
    # the law believes the spring is 10 % stiffer: the loop still settles, but off the reference
    res = hn.simulate(system, t_end=1.0, params={"law.p_sp_c": 1.1 * K})
    bad = res["m.a.s"][-1] - (S0 + 1e-3)
    assert abs(bad) > 1e-6
    # at rest (v = 0, u = 0, A p = k s) the law's belief gives L_f^2 h = (k - k_law) s / m and
    # L_f^3 h = -d L_f^2 h / m; u = 0 needs v = L_f^3 h with v = -k2 L_f^2 h - k0 (s - s_ref):
    # s (k0 - 0.1 k k2 / m + 0.1 d k / m^2) = k0 s_ref
    k2, _, k0 = np.poly(POLES)[1:]
    s_final = k0 * (S0 + 1e-3) / (k0 - 0.1 * K * k2 / M + 0.1 * D * K / M ** 2)
    assert res["m.a.s"][-1] == pytest.approx(s_final, rel=1e-5)
    assert hn.simulate(system, t_end=1.0)["m.a.s"][-1] == pytest.approx(S0 + 1e-3, rel=1e-6)


def two_masses(coupled: bool) -> hn.Circuit:
    """Two masses with a force each; ``coupled``: joined by a spring, else each on its own spring."""
    c = hn.Circuit("two_masses")
    m1, m2 = c.add("m1", Mass(m=1.0)), c.add("m2", Mass(m=4.0))
    f1, f2 = c.add("F1", Force()), c.add("F2", Force())
    w = c.add("w", Fixed())
    c.connect(f1.flange, m1.a)
    c.connect(f2.flange, m2.b)
    if coupled:
        s = c.add("s", Spring(c=1e3))
        c.connect(m1.b, s.a)
        c.connect(s.b, m2.a)
        t = c.add("t", Spring(c=2e3))
        c.connect(w.flange, t.a)
        c.connect(t.b, m1.a)
    else:
        s1, s2 = c.add("s1", Spring(c=1e3)), c.add("s2", Spring(c=3e3))
        c.connect(w.flange, s1.a, s2.a)
        c.connect(s1.b, m1.b)
        c.connect(s2.b, m2.a)
    return c


@pytest.mark.parametrize("coupled", [False, True])
def test_mimo_decoupled_and_coupled_plants(coupled):
    c = two_masses(coupled)
    m = ctl.affine(hn.compile(c), ["F1.u", "F2.u"], ["m1.a.s", "m2.a.s"])
    poles = [[-10.0, -20.0], [-30.0 + 5j, -30.0 - 5j]]
    law = ctl.FeedbackLinearization(m, poles=poles, filter_poles=[-8.0, -9.0])
    assert [p.name for p in (law.input_port(0), law.input_port(1))] == ["u_0", "u_1"]
    loop = ctl.closed_loop(c, law, reference=[Step(height=0.1), Step(height=-0.2, t0=0.1)])
    system = hn.compile(loop)
    lin = an.linearize(system, hn.steady_state(system))
    char_poly_close(lin.A, [-10.0, -20.0, -30.0 + 5j, -30.0 - 5j, -8.0, -8.0, -9.0, -9.0])
    res = hn.simulate(system, t_end=3.0)
    assert res["m1.a.s"][-1] == pytest.approx(0.1, rel=1e-5)
    assert res["m2.a.s"][-1] == pytest.approx(-0.2, rel=1e-5)
    # each output follows its own filter: the second does not move before its step (decoupled)
    early = res.t < 0.1
    assert np.max(np.abs(res["m2.a.s"][early])) < 1e-9


def series_orifices() -> hn.Circuit:
    return fed_series_orifices(E)


def test_torn_loops_of_the_plant_become_equations_of_the_law():
    c = series_orifices()
    m = ctl.affine(hn.compile(c), ["src.u"], ["vol.port.p"])
    law = ctl.FeedbackLinearization(m, poles=[-100.0], filter_poles=-30.0)
    system = hn.compile(ctl.closed_loop(c, law, reference=Step(offset=50e5, height=-10e5, t0=0.01)))
    assert "law.z_o1_b_p" in system.algebraics               # the law solves the plant's loop itself
    lin = an.linearize(system, hn.steady_state(system))
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(lin.A).real), [-100.0, -30.0], rtol=1e-9)
    res = hn.simulate(system, t_end=0.5)
    assert res["vol.port.p"][-1] == pytest.approx(40e5, rel=1e-5)
    np.testing.assert_allclose(res["law.z_o1_b_p"], res["o1.b.p"], rtol=1e-7)


def test_dynamically_extended_input_gets_an_integrator():
    c = hn.Circuit("square", fluid=constant_e_fluid(E))
    src, vol = c.add("src", SquareFlowSource()), c.add("vol", Volume(V=1e-4, p0=1e6))
    leak, tank = c.add("leak", LaminarResistance(G=1e-11)), c.add("tank", Tank())
    c.connect(src.port, vol.port, leak.a)
    c.connect(leak.b, tank.port)
    m = ctl.affine(hn.compile(c), ["src.u"], ["vol.port.p"], extend=True, params={"src.u": 0.003})
    law = ctl.FeedbackLinearization(m, poles=[-50.0, -60.0], filter_poles=-20.0)
    assert "x_src_u_ext" in law.state_inputs.values()
    system = hn.compile(ctl.closed_loop(c, law, reference=Step(offset=1e6, height=2e5, t0=0.01)))
    assert "ext_0.x" in system.states
    res = hn.simulate(system, t_end=1.0)
    assert res["vol.port.p"][-1] == pytest.approx(1.2e6, rel=1e-6)
    # at rest the square-law source delivers what the leak drains: K u^2 = G (p - p_tank)
    assert res["src.u"][-1] ** 2 == pytest.approx(1e-11 * (1.2e6 - 1e5), rel=1e-5)
    op = hn.steady_state(system, start={"ext_0.x": 0.003})
    char_poly_close(an.linearize(system, op).A, [-50.0, -60.0, -20.0, -20.0])


def test_feedforward_linearization_places_the_poles_twice(cyl_model):
    law = ctl.FeedforwardLinearization(cyl_model, poles=POLES, filter_poles=FILTER)
    system = hn.compile(ctl.closed_loop(cylinder(), law, reference=Step(offset=S0, height=1e-3, t0=0.01)))
    lin = an.linearize(system, hn.steady_state(system))
    # internal model copy and deviation x - x_d: each with the placed poles, plus the filter
    char_poly_close(lin.A, POLES + POLES + [FILTER] * 3, rtol=1e-6)
    res = hn.simulate(system, t_end=0.6, start={"ch.port.p": 1.1 * P0})       # a wrong plant start
    assert abs(res["m.a.s"][-1] - (S0 + 1e-3)) < 1e-5 * 1e-3
    np.testing.assert_allclose(res["law.x_d_m_a_s"], res["law.y_ref"], atol=1e-9)   # x_d is the trajectory


def msd() -> hn.Circuit:
    """Force-driven mass on a spring and damper (linear): m s'' = F - k s - d s'."""
    c = hn.Circuit("msd")
    m, f = c.add("m", Mass(m=2.0)), c.add("F", Force())
    sp, d, w = c.add("sp", Spring(c=1e3)), c.add("d", Damper(d=20.0)), c.add("w", Fixed())
    c.connect(f.flange, m.a)
    c.connect(m.b, sp.b, d.b)
    c.connect(sp.a, d.a, w.flange)
    return c


def test_adaptive_law_learns_the_damping_and_its_lyapunov_function_decreases():
    m = ctl.affine(hn.compile(msd()), ["F.u"], ["m.a.s"])
    law = ctl.AdaptiveFeedbackLinearization(m, parameter="d.d", gamma=1e8, poles=[-20.0, -30.0],
                                            filter_poles=-15.0, theta0=5.0)
    system = hn.compile(ctl.closed_loop(msd(), law, reference=Sine(amplitude=0.01, f=2.0)))
    assert "law.theta_hat" in system.states
    res = hn.simulate(system, t_end=2.0, rtol=1e-9, atol=1e-12, t_eval=np.linspace(0, 2, 801))
    assert res["law.theta"][-1] == pytest.approx(20.0, rel=1e-4)        # the plant's true damping
    late = res.t > 1.5
    err = np.abs(res["m.a.s"] - res["law.y_ref"])
    assert np.max(err[late]) < 1e-5 * 0.01 and np.max(err[res.t < 0.5]) > 100 * np.max(err[late])
    # V = eps^T P eps + (theta - theta_hat)^2 / gamma never increases (matched, affine uncertainty)
    eps = np.vstack([res["m.a.s"] - res["law.w_0"], res["m.v"] - res["law.w_1"]])
    V = np.einsum("it,ij,jt->t", eps, law.P, eps) + (20.0 - res["law.theta"]) ** 2 / 1e8
    assert np.all(np.diff(V) <= 1e-9 * V[0])
    assert V[-1] < 1e-6 * V[0]
    # the estimate is the law's only belief about d: the untouched copy of d.d is not used
    with pytest.raises(UnknownPathError):
        ctl.AdaptiveFeedbackLinearization(m, parameter="d.dd", gamma=1.0, poles=[-1.0, -2.0])


def test_closed_loop_exports_as_one_fmu(fl_loop, tmp_path):
    import hydronet.fmu
    law = ctl.FeedbackLinearization(ctl.affine(hn.compile(cylinder()), ["src.u"], ["m.a.s"]), poles=POLES,
                                    filter_poles=FILTER)
    loop = ctl.closed_loop(cylinder(), law, reference=Step(offset=S0, height=1e-3, t0=0.01))
    path = hydronet.fmu.export(loop, tmp_path / "loop.fmu")
    cmp = hydronet.fmu.compare(loop, path, t_end=0.1, variables=["m.a.s", "ch.port.p", "law.u"])
    assert cmp.max_rel < 1e-4


def test_refusals_name_the_problem(cyl_model):
    with pytest.raises(ParameterError, match="3 values are needed"):
        ctl.FeedbackLinearization(cyl_model, poles=[-1.0, -2.0])
    with pytest.raises(ParameterError, match="negative real part"):
        ctl.FeedbackLinearization(cyl_model, poles=[-1.0, -2.0, 3.0])
    with pytest.raises(ParameterError, match="conjugate pairs"):
        ctl.FeedbackLinearization(cyl_model, poles=[-1.0, -2.0 + 1j, -2.0 + 2j])
    with pytest.raises(ParameterError, match="exactly one of poles= or gains="):
        ctl.FeedbackLinearization(cyl_model, poles=POLES, gains=[1.0, 2.0, 3.0])
    with pytest.raises(ParameterError, match="real negative pole"):
        ctl.FeedbackLinearization(cyl_model, poles=POLES, filter_poles=2.0)
    with pytest.raises(ModelError, match="AffineModel"):
        ctl.FeedbackLinearization(hn.compile(cylinder()), poles=POLES)
    # singular decoupling matrix: two forces on the same mass
    c = two_masses(True)
    c.connections = [t for t in c.connections if c.F2.flange not in t]
    c.connect(c.F2.flange, c.m1.b)
    m = ctl.affine(hn.compile(c), ["F1.u", "F2.u"], ["m1.a.s", "m2.a.s"])
    with pytest.raises(ModelError, match="singular"):
        ctl.FeedbackLinearization(m, poles=[-1.0] * 4)
    m_sq = ctl.affine(hn.compile(two_masses(False)), ["F1.u", "F2.u"], ["m1.a.s"])
    with pytest.raises(ModelError, match="as many outputs as inputs"):
        ctl.FeedbackLinearization(m_sq, poles=[-1.0, -2.0])
    law = ctl.FeedbackLinearization(cyl_model, poles=POLES)
    with pytest.raises(UnknownPathError, match="m.a.s"):
        law.state_port("m.a.ss")
    with pytest.raises(ModelError, match="1 reference blocks are needed"):
        ctl.closed_loop(cylinder(), law, reference=[Step(), Step()])
    with pytest.raises(ConnectionError_, match="SmoothStep"):
        ctl.closed_loop(cylinder(), ctl.FeedbackLinearization(cyl_model, poles=POLES, reference="derivatives"),
                        reference=Step())
    plant = cylinder()
    plant.add("law", Constant())
    with pytest.raises(ModelError, match="names="):
        ctl.closed_loop(plant, law, reference=Step())
    with pytest.raises(ModelError, match="every state measured"):
        ctl.closed_loop(cylinder(), law, reference=Step(), measure=["m.a.s"])
    with pytest.raises(ParameterError, match="order"):
        ctl.SmoothStep(order=0)
    assert all(issubclass(e, HydronetError) for e in (ParameterError, ModelError, UnknownPathError))
