"""Stability maps: analytic boundary, failures, process pool and Dask give identical results."""
from __future__ import annotations

import numpy as np
import pytest

import hydronet as hn
from hydronet import analysis as an
from hydronet.analysis import examples as ex

M, C_SPRING, A_F, V, G = 0.015, 16000.0, 5e-5, 1e-5, 1e-11
D_VALUES = np.linspace(1.0, 60.0, 24)          # followed axis (continuation)
KX_VALUES = np.linspace(0.06, 0.2, 8)


@pytest.fixture(scope="module")
def loop():
    return hn.compile(ex.feedback_loop_circuit(m=M, c=C_SPRING, A_F=A_F, V=V, G=G))


@pytest.fixture(scope="module")
def serial_map(loop):
    calls = []
    m = an.stability_map(loop, {"damper.d": D_VALUES}, {"edge.K_x": KX_VALUES}, workers=0,
                         outputs=["vol.port.p"], progress=lambda done, total: calls.append((done, total)))
    m.progress_calls = calls
    return m


def _d_crit(kx):
    return ex.feedback_loop_critical_damping(M, C_SPRING, A_F, V, kx, G)


def test_map_matches_analytic_hurwitz_boundary(serial_map, tmp_path):
    m = serial_map
    assert m.shape == (len(D_VALUES), len(KX_VALUES)) and m.ok.all() and not m.failures
    # the sign of max Re(lambda) at every grid point agrees with the Hurwitz criterion
    for j, kx in enumerate(KX_VALUES):
        dc = _d_crit(kx)
        expect_stable = D_VALUES > dc if np.isfinite(dc) else np.ones(len(D_VALUES), bool)
        assert np.array_equal(m.stable[:, j], expect_stable)
        # max Re(lambda) equals the largest real root of the characteristic polynomial
        for i in (0, len(D_VALUES) // 2, len(D_VALUES) - 1):
            roots = np.roots(ex.feedback_loop_characteristic(M, C_SPRING, D_VALUES[i], A_F, V, kx, G))
            assert m.max_real[i, j] == pytest.approx(roots.real.max(), rel=1e-7, abs=1e-6)
    # refined crossings lie on the analytic boundary
    assert len(m.crossings) == sum(np.isfinite(_d_crit(k)) and D_VALUES[0] < _d_crit(k) < D_VALUES[-1]
                                   for k in KX_VALUES) >= 4
    for d, kx in m.crossings:
        assert d == pytest.approx(_d_crit(kx), rel=1e-6)
    # the contour line (grid interpolation) is close to it as well
    (line,) = m.boundary
    err = [abs(d - _d_crit(kx)) for d, kx in line if np.isfinite(_d_crit(kx))]
    assert max(err) < 0.5 * (D_VALUES[1] - D_VALUES[0])
    # recorded outputs, dominant mode, progress, plot
    assert np.all(m.values["vol.port.p"] > 0)
    assert set(np.unique(m.dominant_state)) <= set(m.state_names)
    assert m.progress_calls[-1] == (m.max_real.size, m.max_real.size)
    out = tmp_path / "map.png"
    m.plot(out)
    assert out.stat().st_size > 1000
    assert "stable" in m.summary()


def test_points_past_a_fold_land_on_the_other_branch(tmp_path):
    """Past the fold of the lower branch the steady state (Newton, then pseudo-transient
    continuation) is found on the upper branch; every point obeys the branch eigenvalue law."""
    sys_ = hn.compile(ex.fold_circuit())
    qf = 2 / 3 * 1e-11 * 1e5
    q = np.linspace(-2 * qf, 2 * qf, 21)
    m = an.stability_map(sys_, {"src.q": q}, workers=0, start={"vol.port.p": 1e5 - 3e5})
    assert not m.failures and np.isfinite(m.max_real).all()
    dp = m.states[:, 0] - 1e5
    assert (dp[:15] < -1e5).all() and (dp[16:] > 1e5).all()     # lower branch, then the upper one
    # on a branch lambda = -(dq/dp) E/V with dq/dp = -g1 + 3 g3 dp^2
    lam = -(-1e-11 + 3 * 1e-11 / 3e10 * dp ** 2) * 1.65e9 / 1e-4
    np.testing.assert_allclose(m.max_real, lam, rtol=1e-8, atol=1e-3)
    m.plot(tmp_path / "map1d.png")


def test_process_pool_and_dask_give_identical_maps(loop, serial_map):
    distributed = pytest.importorskip("distributed")
    pool = an.stability_map(loop, {"damper.d": D_VALUES}, {"edge.K_x": KX_VALUES}, workers=2,
                            outputs=["vol.port.p"])
    assert pool.backend == "processes" and pool.workers == 2
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        dmap = an.stability_map(loop, {"damper.d": D_VALUES}, {"edge.K_x": KX_VALUES}, client=client,
                                outputs=["vol.port.p"])
    assert dmap.backend == "dask" and dmap.workers == 2
    for other in (pool, serial_map):
        np.testing.assert_array_equal(dmap.max_real, other.max_real)
        np.testing.assert_array_equal(dmap.states, other.states)
        np.testing.assert_array_equal(dmap.crossings, other.crossings)
        np.testing.assert_array_equal(dmap.values["vol.port.p"], other.values["vol.port.p"])
        assert dmap.failures == other.failures


def test_follow_the_other_axis_and_validation(loop):
    m = an.stability_map(loop, {"damper.d": D_VALUES[::4]}, {"edge.K_x": KX_VALUES}, follow="edge.K_x", workers=0)
    assert m.follow == "edge.K_x" and m.shape == (len(D_VALUES[::4]), len(KX_VALUES))
    for d, kx in m.crossings:                     # refined along K_x now
        assert d == pytest.approx(_d_crit(kx), rel=1e-6)
    with pytest.raises(hn.errors.ParameterError, match="damper.d"):
        an.stability_map(loop, {"damper.d": [-1.0, 1.0]}, workers=0)      # d >= 0 checked up front
    with pytest.raises(hn.errors.ParameterError):
        an.stability_map(loop, {"damper.d": [1.0]}, {"damper.d": [2.0]}, workers=0)


# --------------------------------------------------------------------------------------------
# an external input (unconnected RealInput) as a swept axis

F_M = np.linspace(20.0, 60.0, 9)


@pytest.fixture(scope="module")
def pcv():
    return hn.compile(hn.circuits.get("pressure_control_valve", solenoid="input"))


def test_input_axis_matches_direct_solves(pcv):
    assert "valve.F_M" in pcv.inputs
    m = an.stability_map(pcv, {"valve.F_M": F_M}, workers=0, params={"valve.d": 2.0},
                         inputs={"valve.F_M": 1.0}, outputs=["consumer.port.p"])
    assert m.ok.all() and not m.failures and m.follow == "valve.F_M"
    for k, f in enumerate(F_M):
        op = hn.steady_state(pcv, params={"valve.d": 2.0}, inputs={"valve.F_M": f})
        np.testing.assert_allclose(m.states[k], op.x, rtol=1e-7, atol=1e-9 * pcv.x_nominal.max())
        lm = an.linearize(pcv, op, inputs=[], outputs=[])
        assert m.max_real[k] == pytest.approx(lm.eig().max_real, rel=1e-7, abs=1e-6)
        assert m.values["consumer.port.p"][k] == pytest.approx(op["consumer.port.p"], rel=1e-9)
    # one refined crossing (an oscillatory mode goes unstable as the solenoid force rises)
    (fc,) = m.crossings[:, 0]
    assert F_M[0] < fc < F_M[-1] and not m.stable[-1]
    at = hn.steady_state(pcv, params={"valve.d": 2.0}, inputs={"valve.F_M": fc})
    modes = an.linearize(pcv, at, inputs=[], outputs=[]).eig()
    assert abs(modes.max_real) < 1e-6 * np.abs(m.max_real).max() and modes.dominant.frequency > 0
    # the branch sees it as a Hopf candidate, with both methods and the input routed to u
    for method in ("natural", "arclength"):
        br = an.follow_branch(pcv, "valve.F_M", F_M, params={"valve.d": 2.0}, method=method, stability=True)
        assert br.kind == "input" and br.ok.all() and len(br.hopf) == 1
        assert br.hopf_values[0] == pytest.approx(fc, rel=2e-2)
        k = pcv.inputs.index("valve.F_M")
        np.testing.assert_allclose([op.u[k] for op in br], br.param_values, rtol=1e-12)
        assert all(op.params["valve.d"] == 2.0 for op in br)


def test_input_axis_in_a_2d_map_either_way_followed(pcv):
    d = np.array([1.0, 2.0, 5.0])
    by_input = an.stability_map(pcv, {"valve.d": d}, {"valve.F_M": F_M}, follow="valve.F_M", workers=0)
    by_param = an.stability_map(pcv, {"valve.d": d}, {"valve.F_M": F_M}, workers=0)
    assert by_input.ok.all() and by_param.ok.all()
    np.testing.assert_allclose(by_input.max_real, by_param.max_real, rtol=1e-7, atol=1e-6)
    np.testing.assert_allclose(by_input.states, by_param.states, rtol=1e-7, atol=1e-12)
    for dv, fc in by_input.crossings:                  # refined along the input
        at = hn.steady_state(pcv, params={"valve.d": dv}, inputs={"valve.F_M": fc})
        assert abs(an.linearize(pcv, at, inputs=[], outputs=[]).eig().max_real) < 1e-3
    op = hn.steady_state(pcv, params={"valve.d": 5.0}, inputs={"valve.F_M": F_M[4]})
    assert by_param.max_real[2, 4] == pytest.approx(an.linearize(pcv, op, inputs=[], outputs=[]).eig().max_real,
                                                    rel=1e-7)
    with pytest.raises(hn.errors.ParameterError):
        an.stability_map(pcv, {"valve.F_MM": F_M}, workers=0)


# --------------------------------------------------------------------------------------------
# the batched machinery equals the point-by-point path


def test_batched_map_equals_point_by_point_solves(loop, serial_map):
    m = serial_map
    assert m.backend == "serial"
    for i in (0, 7, 15, 23):
        for j in (0, 3, 7):
            op = hn.steady_state(loop, params={"damper.d": D_VALUES[i], "edge.K_x": KX_VALUES[j]})
            modes = an.linearize(loop, op, inputs=[], outputs=[]).eig()
            assert m.max_real[i, j] == pytest.approx(modes.max_real, rel=1e-9, abs=1e-9)
            assert m.frequency[i, j] == pytest.approx(modes.dominant.frequency, rel=1e-9, abs=1e-9)
            assert m.damping[i, j] == pytest.approx(modes.dominant.damping, rel=1e-9, abs=1e-12)
            assert m.dominant_state[i, j] == modes.dominant.states[0]
            assert m.rank_deficiency[i, j] == op.rank_deficiency
            np.testing.assert_allclose(m.states[i, j], op.x, rtol=1e-10, atol=1e-12 * loop.x_nominal.max())


def test_newton_batch_rows_are_independent_and_match_steady_state(loop):
    from hydronet.solvers.initialization import _scales, newton_batch
    d = np.linspace(2.0, 50.0, 5)
    P = np.array([loop.param_vector({"damper.d": v}) for v in d])
    U = np.zeros((len(d), len(loop.inputs)))
    w0 = np.repeat((np.concatenate([loop.x_start(), loop.z_guess()]) / _scales(loop))[None], len(d), axis=0)
    sol = newton_batch(loop, w0, P, U)
    assert sol.ok.all() and np.all(sol.residual <= 1e-9) and np.all(sol.rank_deficiency == 0)
    for k, v in enumerate(d):
        alone = newton_batch(loop, w0[k:k + 1], P[k:k + 1], U[k:k + 1])
        np.testing.assert_array_equal(alone.w[0], sol.w[k])           # bit for bit, whatever the batch
        op = hn.steady_state(loop, params={"damper.d": v})
        np.testing.assert_allclose(sol.x(loop)[k], op.x, rtol=1e-10, atol=1e-12 * loop.x_nominal.max())
    # a problem it cannot settle is reported, not raised
    bad = newton_batch(loop, w0[:1] + np.nan, P[:1], U[:1])
    assert not bad.ok[0] and bad.rank_deficiency[0] == -1


def test_brent_generator_takes_the_steps_of_scipy_brentq():
    from scipy.optimize import brentq

    from hydronet.analysis.sweep import _brent
    for f, a, b in [(lambda x: x ** 3 - 2 * x - 5, 2.0, 3.0), (np.tanh, -1.0, 3.0), (lambda x: np.exp(x) - 1e3, 0, 20)]:
        seen = []
        gen = _brent(a, b, 1e-10, 1e-12, 60)
        x = next(gen)
        try:
            while True:
                seen.append(x)
                x = gen.send(f(x))
        except StopIteration as stop:
            root = stop.value
        calls = []
        assert root == brentq(lambda x: calls.append(x) or f(x), a, b, xtol=1e-10, rtol=1e-12, maxiter=60)
        assert seen == calls


def test_automatic_workers_stay_in_process_for_a_small_map(loop, serial_map):
    m = an.stability_map(loop, {"damper.d": D_VALUES}, {"edge.K_x": KX_VALUES}, workers=None,
                         outputs=["vol.port.p"])
    assert m.backend == "serial" and m.workers == 0
    np.testing.assert_array_equal(m.max_real, serial_map.max_real)
    np.testing.assert_array_equal(m.crossings, serial_map.crossings)


def test_map_with_a_tear_variable_equals_point_by_point_solves():
    """Two orifices in series (the middle pressure torn): batched Newton in (xs, zs) and g_z
    elimination of the batched state matrices."""
    import hydronet.components as hc
    ckt = hn.Circuit("series")
    sup = ckt.add("supply", hc.ControlledPressureSource())
    o1, o2 = ckt.add("o1", hc.Orifice(A=1e-6)), ckt.add("o2", hc.Orifice(A=2e-6))
    vol, load, tank = ckt.add("vol", hc.Volume(V=1e-5, p0=30e5)), ckt.add("load", hc.Orifice(A=1e-6)), ckt.add("tank", hc.Tank())
    ckt.connect(sup.port, o1.a)
    ckt.connect(o1.b, o2.a)
    ckt.connect(o2.b, vol.port, load.a)
    ckt.connect(load.b, tank.port)
    s = hn.compile(ckt)
    assert s.nz >= 1
    u_sup = np.linspace(50e5, 150e5, 6)
    areas = [5e-7, 1e-6, 3e-6]
    m = an.stability_map(s, {"supply.u": u_sup}, {"load.A": areas}, workers=0, outputs=["o1.b.p"])
    assert m.ok.all() and not m.failures
    for i, uv in enumerate(u_sup):
        for j, a in enumerate(areas):
            op = hn.steady_state(s, params={"load.A": a}, inputs={"supply.u": uv})
            assert m.max_real[i, j] == pytest.approx(an.linearize(s, op, inputs=[], outputs=[]).eig().max_real,
                                                     rel=1e-9)
            assert m.values["o1.b.p"][i, j] == pytest.approx(op["o1.b.p"], rel=1e-9)
