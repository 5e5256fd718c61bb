"""Linearization and modes: closed-form eigenvalues, finite differences, tear variables."""
from __future__ import annotations

import numpy as np
import pytest

import hydronet as hn
import hydronet.components as hc
from hydronet import analysis as an
from hydronet.analysis import examples as ex


def test_mass_spring_damper_eigenvalues_closed_form():
    m, c, d = 2.0, 5e3, 30.0
    sys_ = hn.compile(ex.mass_spring_damper_circuit(m=m, c=c, d=d))
    lm = an.linearize(sys_, input_values={"force.u": 10.0}, outputs=["mass.a.s", "spring.b.f"])
    assert lm.states == ["mass.a.s", "mass.v"] and lm.inputs == ["force.u"]
    np.testing.assert_allclose(lm.A, [[0, 1], [-c / m, -d / m]], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(lm.B, [[0], [1 / m]], rtol=1e-12)
    np.testing.assert_allclose(lm.C, [[1, 0], [c, 0]], rtol=1e-12)
    np.testing.assert_allclose(lm.x0[0], 10.0 / c, rtol=1e-9)
    modes = lm.eig()
    lam = (-d + np.sqrt(complex(d * d - 4 * m * c))) / (2 * m)
    np.testing.assert_allclose(sorted(modes.eigenvalues, key=lambda z: z.imag), [np.conj(lam), lam], rtol=1e-10)
    assert len(modes) == 1                       # one conjugate pair = one mode
    dom = modes.dominant
    wn = np.sqrt(c / m)
    assert dom.natural_frequency == pytest.approx(wn / (2 * np.pi), rel=1e-10)
    assert dom.damping == pytest.approx(d / (2 * np.sqrt(m * c)), rel=1e-10)
    assert dom.frequency == pytest.approx(abs(lam.imag) / (2 * np.pi), rel=1e-10)
    assert set(dom.states) == {"mass.a.s", "mass.v"}
    assert sum(dom.participation.values()) == pytest.approx(1.0)
    assert modes.stable and "mass.v" in modes.table()


def test_leaky_volume_eigenvalue_is_minus_G_E_over_V():
    V, G = 2e-4, 3e-11
    sys_ = hn.compile(ex.leaky_volume_circuit(V=V, G=G))
    op = hn.steady_state(sys_, inputs={"src.u": 2e-4})
    p = op["vol.port.p"]
    E = 1.65e9 + 9.558 * p                      # E(p) = E0 + Kp*p at the operating pressure
    lm = an.linearize(sys_, op)
    mode = lm.eig().dominant
    assert mode.eigenvalue.real == pytest.approx(-G * E / V, rel=1e-10)
    assert mode.frequency == 0.0 and mode.time_constant == pytest.approx(V / (G * E), rel=1e-10)
    assert mode.states == ["vol.port.p"]
    # B = E/V (flow input into the capacitance); DC gain = 1/G
    assert lm.B[0, 0] == pytest.approx(E / V, rel=1e-10)
    assert abs(lm.frequency_response([1e-9], "src.u", "vol.port.p")[0]) == pytest.approx(1 / G, rel=1e-6)


def test_participation_names_the_states_of_each_mode():
    """Two uncoupled subsystems in one circuit: each mode belongs to its own states."""
    ckt = ex.mass_spring_damper_circuit(m=1.0, c=1e4, d=1.0)
    src = ckt.add("src", hc.FlowSource(q=1e-9))
    vol = ckt.add("vol", hc.Volume(V=1e-4))
    leak = ckt.add("leak", hc.LaminarResistance(G=1e-14))   # slow: about -0.17 1/s
    tank = ckt.add("tank", hc.Tank())
    ckt.connect(src.port, vol.port, leak.a)
    ckt.connect(leak.b, tank.port)
    modes = an.linearize(hn.compile(ckt)).eig()
    assert len(modes) == 2
    dom = modes.dominant                          # the slow hydraulic mode
    assert dom.states == ["vol.port.p"] and dom.participation["vol.port.p"] == pytest.approx(1.0)
    assert set(modes[1].states) == {"mass.a.s", "mass.v"}
    assert modes[1].participation["vol.port.p"] == pytest.approx(0.0, abs=1e-12)


def _fd_jacobian(fun, x0, h):
    cols = []
    for i in range(len(x0)):
        e = np.zeros(len(x0)); e[i] = h[i]
        cols.append((fun(x0 + e) - fun(x0 - e)) / (2 * h[i]))
    return np.column_stack(cols)


def test_linearization_matches_finite_differences_of_nonlinear_valve():
    sys_ = hn.compile(ex.pressure_valve_circuit())
    op = hn.steady_state(sys_)
    lm = an.linearize(sys_, op, inputs=["supply.p", "preload.F"], outputs=["vol.port.p", "load.a.q"])
    f = sys_.f_ode
    fx = lambda x: np.array(f(0.0, x, op.z, op.p, op.u)).ravel()
    A_fd = _fd_jacobian(fx, op.x, 1e-6 * np.maximum(np.abs(op.x), sys_.x_nominal))
    np.testing.assert_allclose(lm.A, A_fd, rtol=1e-5, atol=1e-6 * np.abs(lm.A).max())
    ip = [sys_.parameters.index("supply.p"), sys_.parameters.index("preload.F")]

    def fp(pv):
        p = op.p.copy(); p[ip] = pv
        return np.array(f(0.0, op.x, op.z, p, op.u)).ravel()
    B_fd = _fd_jacobian(fp, op.p[ip], 1e-6 * np.abs(op.p[ip]))
    np.testing.assert_allclose(lm.B, B_fd, rtol=1e-5, atol=1e-7 * np.abs(lm.B).max())
    k = sys_.output_index("load.a.q")
    hx = lambda x: np.array(sys_.f_out(0.0, x, op.z, op.p, op.u)).ravel()[k]
    C_fd = _fd_jacobian(lambda x: np.atleast_1d(hx(x)), op.x, 1e-6 * np.maximum(np.abs(op.x), sys_.x_nominal))
    np.testing.assert_allclose(lm.C[1], C_fd[0], rtol=1e-5, atol=1e-12)
    # scipy conversion and frequency response agree with the direct formula
    ss = lm.to_scipy()
    w = 2 * np.pi * 300.0
    _, H = ss.freqresp([w]) if ss.inputs == 1 else (None, None)
    G = lm.C @ np.linalg.solve(1j * w * np.eye(3) - lm.A, lm.B) + lm.D
    np.testing.assert_allclose(lm.frequency_response([300.0], "preload.F", "vol.port.p")[0], G[0, 1], rtol=1e-9)
    assert ss.A.shape == (3, 3) and ss.B.shape == (3, 2)


def test_tear_variables_eliminated_by_implicit_function_theorem():
    """Two orifices in series without a volume between them: the middle pressure is torn."""
    ckt = hn.Circuit("series")
    sup = ckt.add("supply", hc.ControlledPressureSource())
    o1 = ckt.add("o1", hc.Orifice(A=1e-6))
    o2 = ckt.add("o2", hc.Orifice(A=2e-6))
    vol = ckt.add("vol", hc.Volume(V=1e-5, p0=30e5))
    load = ckt.add("load", hc.Orifice(A=1e-6))
    tank = ckt.add("tank", hc.Tank())
    ckt.connect(sup.port, o1.a)
    ckt.connect(o1.b, o2.a)
    ckt.connect(o2.b, vol.port, load.a)
    ckt.connect(load.b, tank.port)
    sys_ = hn.compile(ckt)
    assert sys_.nz >= 1
    op = hn.steady_state(sys_, inputs={"supply.u": 100e5})
    lm = an.linearize(sys_, op, outputs=["vol.port.p", "o1.b.p"])
    expl = sys_.explicit()
    fx = lambda x: np.array(expl(0.0, x, op.p, op.u)[0]).ravel()
    A_fd = _fd_jacobian(fx, op.x, 1e-6 * np.abs(op.x))
    np.testing.assert_allclose(lm.A, A_fd, rtol=1e-5)
    fu = lambda u: np.array(expl(0.0, op.x, op.p, u)[0]).ravel()
    np.testing.assert_allclose(lm.B, _fd_jacobian(fu, op.u, [1e-6 * op.u[0]]), rtol=1e-5)
    k = sys_.output_index("o1.b.p")
    hu = lambda u: np.atleast_1d(np.array(expl(0.0, op.x, op.p, u)[1]).ravel()[k])
    np.testing.assert_allclose(lm.D[1], _fd_jacobian(hu, op.u, [1e-6 * op.u[0]])[0], rtol=1e-5)


def test_bad_input_path_is_reported():
    sys_ = hn.compile(ex.mass_spring_damper_circuit())
    with pytest.raises(KeyError, match="neither an external input nor a parameter"):
        an.linearize(sys_, inputs=["nope.u"])


def test_batched_state_matrices_and_dominant_modes_equal_the_one_at_a_time_path():
    from hydronet.analysis.examples import feedback_loop_circuit
    from hydronet.analysis.linearize import dominant_modes, max_real_parts, modes_of, state_matrices
    system = hn.compile(feedback_loop_circuit())
    ops = [hn.steady_state(system, params={"damper.d": d}) for d in (1.0, 5.0, 30.0, 200.0)]
    A = state_matrices(system, np.array([o.x for o in ops]), np.array([o.z for o in ops]).reshape(len(ops), -1),
                       np.array([o.p for o in ops]), np.array([o.u for o in ops]).reshape(len(ops), -1))
    mr, fr, dm, st = dominant_modes(A, system.x_nominal)
    np.testing.assert_allclose(max_real_parts(A, system.x_nominal), mr, rtol=1e-12)
    for k, op in enumerate(ops):
        lm = an.linearize(system, op, inputs=[], outputs=[])
        np.testing.assert_allclose(A[k], lm.A, rtol=1e-12, atol=0)
        modes = lm.eig()
        assert (mr[k], fr[k], dm[k]) == (modes.max_real, modes.dominant.frequency, modes.dominant.damping)
        assert system.states[st[k]] == modes.dominant.states[0]
    # random matrices with real modes and conjugate pairs, against modes_of
    rng = np.random.default_rng(3)
    M = rng.normal(size=(40, 5, 5))
    mr, fr, dm, st = dominant_modes(M)
    for k in range(len(M)):
        modes = modes_of(M[k], list("abcde"))
        assert (mr[k], fr[k], dm[k]) == (modes.max_real, modes.dominant.frequency, modes.dominant.damping)
        assert "abcde"[st[k]] == modes.dominant.states[0]


def test_to_control_keeps_the_matrices_names_and_frequency_response():
    """python-control sees the same system: matrices, path names, poles and G(j w)."""
    import control
    system = hn.compile(hn.circuits.get("pressure_control_valve", solenoid="input"))
    op = hn.steady_state(system, inputs={"valve.F_M": 70.0})
    model = an.linearize(system, op, inputs=["valve.F_M"], outputs=["consumer.port.p"])
    ss = model.to_control()
    assert isinstance(ss, control.StateSpace)
    np.testing.assert_array_equal(ss.A, model.A)
    np.testing.assert_array_equal(ss.B, model.B)
    assert ss.state_labels == [p.replace(".", "_") for p in model.states]
    assert ss.input_labels == ["valve_F_M"] and ss.output_labels == ["consumer_port_p"]
    np.testing.assert_allclose(np.sort_complex(control.poles(ss)), np.sort_complex(model.poles), rtol=1e-9)
    f = np.array([1.0, 30.0, 300.0])
    g = np.array([ss(2j * np.pi * fk) for fk in f]).ravel()
    np.testing.assert_allclose(g, model.frequency_response(f), rtol=1e-9)
