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


def test_failed_points_are_nan_and_recorded(tmp_path):
    sys_ = hn.compile(ex.fold_circuit())
    qf = 2 / 3 * 1e-11 * 1e5
    q = np.linspace(-2 * qf, 2 * qf, 21)
    m = an.stability_map(sys_, {"src.q": q}, workers=0, start={"vol.port.p": 1e5 - 3e5})
    bad = [k[0] for k in m.failures]
    assert bad and min(bad) >= 15
    assert np.isnan(m.max_real[bad]).all() and np.isfinite(m.max_real[:15]).all()
    # on the lower branch lambda = -(dq/dp) E/V with dq/dp = -g1 + 3 g3 dp^2
    dp = m.states[:15, 0] - 1e5
    lam = -(-1e-11 + 3 * 1e-11 / 3e10 * dp ** 2) * 1.65e9 / 1e-4
    np.testing.assert_allclose(m.max_real[:15], lam, rtol=1e-8)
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
