"""Continuation of steady states: natural-parameter and pseudo-arclength (through folds)."""
from __future__ import annotations

import numpy as np
import pytest

import hydronet as hn
import hydronet.components as hc
from hydronet import analysis as an
from hydronet.analysis.examples import fold_circuit, pressure_valve_circuit


def _orifice_circuit() -> hn.Circuit:
    ckt = hn.Circuit("orifice_branch")
    src = ckt.add("src", hc.FlowSource(q=1e-5))
    vol = ckt.add("vol", hc.Volume(V=1e-4))
    ori = ckt.add("ori", hc.Orifice(A=1e-6))
    tank = ckt.add("tank", hc.Tank())
    ckt.connect(src.port, vol.port, ori.a)
    ckt.connect(ori.b, tank.port)
    return ckt


def test_branch_matches_direct_solves_and_closed_form():
    sys_ = hn.compile(_orifice_circuit())
    q = np.linspace(1e-5, 2e-4, 15)
    br = an.follow_branch(sys_, "src.q", q)
    assert br.failed == [] and len(br) == len(q) and br.ok.all()
    p = br["vol.port.p"]
    gamma = 0.6 * np.sqrt(2 / 850)
    np.testing.assert_allclose(p - 1e5, (q / (gamma * 1e-6)) ** 2, rtol=1e-3)  # turbulent far from dp_t
    for k in (0, 7, 14):
        direct = hn.steady_state(sys_, params={"src.q": q[k]})
        assert br[k]["vol.port.p"] == pytest.approx(direct["vol.port.p"], rel=1e-9)
        assert br[k].params["src.q"] == q[k]


def test_branch_of_the_valve_follows_supply_pressure():
    sys_ = hn.compile(pressure_valve_circuit())
    ps = np.linspace(30e5, 150e5, 13)
    br = an.follow_branch(sys_, "supply.p", ps, params={"damper.d": 40.0})
    assert br.failed == [] and not br.jumps
    for k in (0, 6, 12):
        direct = hn.steady_state(sys_, params={"supply.p": ps[k], "damper.d": 40.0})
        np.testing.assert_allclose(br[k].x, direct.x, rtol=1e-7, atol=1e-12)
    # a pressure reducing valve: the controlled pressure hardly moves while the supply quadruples
    p = br["vol.port.p"]
    assert np.ptp(p) / p.mean() < 0.1
    assert np.all(np.diff(br["spool.a.s"]) < 0)          # the edge closes as the supply rises


def test_failures_past_a_fold_are_flagged_and_the_rest_kept():
    sys_ = hn.compile(fold_circuit())
    qf = 2 / 3 * 1e-11 * 1e5
    q = np.linspace(-2 * qf, 2 * qf, 21)          # the lower branch ends at q = +qf (index 15)
    seen = []
    br = an.follow_branch(sys_, "src.q", q, cold_restart=False, start={"vol.port.p": 1e5 - 3e5},
                          callback=lambda k, op: seen.append(k))
    assert seen == list(range(21))
    assert br.failed and min(br.failed) >= 15 and set(br.failed) == set(br.errors)
    good = [k for k in range(21) if k not in br.failed]
    assert good[:15] == list(range(15))
    dp = br["vol.port.p"][good] - 1e5
    # every point found solves -g1*dp + g3*dp^3 = q on the lower (dp < -p_ref) branch
    resid = -1e-11 * dp + 1e-11 / 3e10 * dp ** 3 - q[good]
    assert np.max(np.abs(resid)) < 1e-6 * qf
    assert np.all(dp[:15] < -1e5 * 0.999)
    assert np.isnan(br["vol.port.p"][br.failed]).all()
    assert all(br[k] is None for k in br.failed)


def test_unknown_parameter_is_refused():
    sys_ = hn.compile(_orifice_circuit())
    with pytest.raises(hn.errors.ParameterError, match="unknown parameter"):
        an.follow_branch(sys_, "src.qq", [1e-5, 2e-5])


# --------------------------------------------------------------------------------------------
# pseudo-arclength continuation

G1, P_REF = 1e-11, 1e5
QF = 2 / 3 * G1 * P_REF                 # |q| at the folds of fold_circuit, dp = -+P_REF


def _cubic_residual(dp, q):
    return -G1 * dp + G1 / (3 * P_REF ** 2) * dp ** 3 - q


@pytest.fixture(scope="module")
def s_branch():
    sys_ = hn.compile(fold_circuit())
    q = np.linspace(-2 * QF, 2 * QF, 21)
    seen = []
    br = an.follow_branch(sys_, "src.q", q, start={"vol.port.p": 1e5 - 3e5}, method="arclength",
                          callback=lambda k, op: seen.append(k))
    return sys_, br, seen


def test_arclength_passes_both_folds_of_the_s_curve(s_branch):
    sys_, br, seen = s_branch
    assert br.method == "arclength" and br.kind == "parameter" and "end of the range" in br.message
    assert br.ok.all() and not br.errors and seen == list(range(len(br)))
    lam = br.param_values
    np.testing.assert_array_equal(br.values, lam)
    assert lam[0] == -2 * QF and lam[-1] == pytest.approx(2 * QF, rel=1e-12)
    dp = br["vol.port.p"] - 1e5
    # all three branches were visited, in order: lower, middle (unstable), upper
    assert dp[0] < -P_REF and dp[-1] > P_REF and np.any(np.abs(dp) < 0.5 * P_REF)
    assert np.all(np.diff(dp) > 0)                   # the state increases monotonically along the S
    # every point solves F = 0: the analytic balance and the scaled residual of the solver
    assert np.max(np.abs(_cubic_residual(dp, lam))) < 1e-6 * QF
    assert max(op.residual for op in br) <= 1e-9
    for op in br.points[::5]:
        xdot = np.array(sys_.f_ode(op.t, op.x, op.z, op.p, op.u)).ravel()
        assert np.all(np.abs(xdot / sys_.x_nominal) < 1e-6)
    # two folds, at q = +QF (dp = -P_REF) then q = -QF (dp = +P_REF)
    assert len(br.folds) == 2
    np.testing.assert_allclose(br.fold_values, [QF, -QF], rtol=1e-9)
    fdp = [op["vol.port.p"] - 1e5 for op in br.fold_points]
    np.testing.assert_allclose(fdp, [-P_REF, P_REF], rtol=1e-6)
    for k in br.folds:                               # parameter turns back between k and k + 1
        assert br.tangent_param[k] * br.tangent_param[k + 1] < 0
    segs = np.split(np.arange(len(br)), [f + 1 for f in br.folds])
    assert all(np.all(np.diff(lam[s]) > 0) for s in (segs[0], segs[2]))
    assert np.all(np.diff(lam[segs[1]]) < 0)
    # numeric turning points: extremes of q(dp) on a dense grid, and the vertex of the parabola
    # q(dp) through the three branch points around each fold
    dense = np.linspace(-3 * P_REF, 3 * P_REF, 600001)
    qd = _cubic_residual(dense, 0.0)
    np.testing.assert_allclose(br.fold_values, [qd[dense < 0].max(), qd[dense > 0].min()], rtol=1e-9)
    assert lam[segs[0]].max() <= QF and lam[segs[1]].min() >= -QF
    for k, expect in zip(br.folds, (QF, -QF)):
        j = k if abs(lam[k] - expect) < abs(lam[k + 1] - expect) else k + 1
        a, b, c = np.polyfit(dp[j - 1:j + 2] / P_REF, lam[j - 1:j + 2], 2)
        assert c - b ** 2 / (4 * a) == pytest.approx(expect, rel=2e-2)
        assert -b / (2 * a) == pytest.approx(np.sign(-expect), abs=0.1)


def test_arclength_stability_along_the_s_curve(s_branch):
    sys_, br, _ = s_branch
    dp = br["vol.port.p"] - 1e5
    lam_exact = -(-G1 + 3 * G1 / (3 * P_REF ** 2) * dp ** 2) * 1.65e9 / 1e-4
    np.testing.assert_allclose(br.max_real, lam_exact, rtol=1e-7, atol=1e-6)
    np.testing.assert_array_equal(br.stable, np.abs(dp) > P_REF)
    assert np.all(br.frequency == 0.0) and br.hopf == []      # a real eigenvalue crosses at the folds
    for op in br.fold_points:                                   # ... and is zero there
        assert abs(an.linearize(sys_, op, inputs=[], outputs=[]).eig().max_real) < 1e-6 * np.abs(br.max_real).max()


def test_natural_branch_reports_values_and_no_folds():
    sys_ = hn.compile(fold_circuit())
    q = np.linspace(-2 * QF, 2 * QF, 21)
    br = an.follow_branch(sys_, "src.q", q, start={"vol.port.p": 1e5 - 3e5})
    assert br.method == "natural" and br.folds == [] and len(br.arclength) == 0
    np.testing.assert_array_equal(br.values, q)
    ok = br.ok
    np.testing.assert_array_equal(br.param_values[ok], q[ok])
    assert np.isnan(br.param_values[~ok]).all() and np.isnan(br.max_real).all()


def test_arclength_flags_the_hopf_point_of_the_feedback_loop():
    from hydronet.analysis import examples as ex
    m, c, a_f, v, g, kx = 0.015, 16000.0, 5e-5, 1e-5, 1e-11, 0.1
    sys_ = hn.compile(ex.feedback_loop_circuit(m=m, c=c, A_F=a_f, V=v, G=g, K_x=kx))
    d_crit = ex.feedback_loop_critical_damping(m, c, a_f, v, kx, g)
    d = np.linspace(1.0, 60.0, 30)
    br = an.follow_branch(sys_, "damper.d", d, method="arclength")
    assert br.folds == [] and np.all(np.diff(br.param_values) > 0) and br.param_values[-1] == pytest.approx(60.0)
    assert len(br.hopf) == 1 and np.all(br.frequency > 0)
    k = br.hopf[0]
    assert br.param_values[k] < d_crit < br.param_values[k + 1]
    assert br.hopf_values[0] == pytest.approx(d_crit, rel=1e-2)
    assert br.max_real[k] > 0 > br.max_real[k + 1]
    direct = hn.steady_state(sys_, params={"damper.d": br.param_values[3]})
    np.testing.assert_allclose(br[3].x, direct.x, rtol=1e-7, atol=1e-12)
    nat = an.follow_branch(sys_, "damper.d", d, stability=True)
    assert len(nat.hopf) == 1 and d[nat.hopf[0]] < d_crit < d[nat.hopf[0] + 1]


def test_arclength_validation():
    sys_ = hn.compile(_orifice_circuit())
    with pytest.raises(hn.errors.ParameterError, match="method"):
        an.follow_branch(sys_, "src.q", [1e-5, 2e-5], method="pseudo")
    with pytest.raises(hn.errors.ParameterError, match="values"):
        an.follow_branch(sys_, "src.q", [1e-5, 1e-5], method="arclength")
