"""Kalman filters and batch fits of hydronet.estimation against closed forms and statistics."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import hydronet as hn
from hydronet.components import FlowSource, LaminarResistance, Tank, Volume
from hydronet.errors import HydronetError, ModelError, ParameterError, UnknownPathError
from hydronet.estimation import Estimate, ExtendedKalmanFilter, UnscentedKalmanFilter, fit_parameters
from hydronet.estimation.iterated import IteratedExtendedKalmanFilter
from hydronet.estimation.multistart import fit_multistart

E0 = 1.65e9          # bulk modulus [Pa]; Kp = 0 makes the two-volume circuit linear
G_TRUE = 2e-12       # leak conductance [m^3/(s Pa)]
P = "vol.port.p"


# --------------------------------------------------------------------------------------------
# a linear circuit: flow source -> V1 -G1- V2 -G2- tank, constant bulk modulus


V1, V2, G1, G2, Q0, PT = 1e-4, 2e-4, 1e-11, 5e-12, 1e-5, 1e5


@pytest.fixture(scope="module")
def linear():
    c = hn.Circuit("two_volumes", fluid=hn.components.Fluid(E0=E0, Kp=0.0))
    src = c.add("src", FlowSource(q=Q0))
    v1, v2 = c.add("v1", Volume(V=V1)), c.add("v2", Volume(V=V2))
    r1, r2 = c.add("r1", LaminarResistance(G=G1)), c.add("r2", LaminarResistance(G=G2))
    tank = c.add("tank", Tank(p=PT))
    c.connect(src.port, v1.port, r1.a)
    c.connect(r1.b, v2.port, r2.a)
    c.connect(r2.b, tank.port)
    return hn.compile(c)


def _textbook_kf(t, y, sig, x0, P0, qc):
    """The discrete Kalman filter of x' = A x + b sampled with a zero-order hold (expm); a NaN
    sample is a prediction only."""
    C1, C2 = V1 / E0, V2 / E0
    A = np.array([[-G1 / C1, G1 / C1], [G1 / C2, -(G1 + G2) / C2]])
    b = np.array([Q0 / C1, G2 * PT / C2])
    H = np.array([[0.0, 1.0]])
    x, Pk = np.array(x0, float), np.array(P0, float)
    xs, ps = [], []
    for k in range(len(t)):
        if k:
            dt = t[k] - t[k - 1]
            M = np.zeros((3, 3))
            M[:2, :2], M[:2, 2] = A * dt, b * dt
            E = scipy.linalg.expm(M)
            Ad, bd = E[:2, :2], E[:2, 2]
            x = Ad @ x + bd
            Pk = Ad @ Pk @ Ad.T + np.diag(qc ** 2 * dt)
        if np.isfinite(y[k]):
            S = H @ Pk @ H.T + sig ** 2
            K = Pk @ H.T / S
            x = x + (K * (y[k] - H @ x)).ravel()
            Pk = (np.eye(2) - K @ H) @ Pk
        xs.append(x.copy())
        ps.append(Pk.copy())
    return np.array(xs), np.array(ps)


@pytest.mark.parametrize("cls", [ExtendedKalmanFilter, IteratedExtendedKalmanFilter, UnscentedKalmanFilter])
def test_linear_system_equals_textbook_kalman_filter(linear, cls):
    t = np.concatenate([np.linspace(0.0, 0.03, 31), [0.0325, 0.037, 0.05]])    # uneven sampling too
    rng = np.random.default_rng(3)
    y = 8e5 + 1e5 * np.sin(200 * t) + 3e4 * rng.standard_normal(len(t))
    y[5] = np.nan                                                            # one missing sample
    x0, s0, qc, sig = np.array([6e5, 4e5]), np.array([2e5, 1e5]), np.array([3e5, 1e5]), 3e4
    f = cls(linear, ["v2.port.p"], measurement_noise={"v2.port.p": sig},
            process_noise={"v1.port.p": qc[0], "v2.port.p": qc[1]},
            start={"v1.port.p": x0[0], "v2.port.p": x0[1]},
            start_sigma={"v1.port.p": s0[0], "v2.port.p": s0[1]}, rtol=1e-11, atol=1e-12)
    est = f.run(t, {"v2.port.p": y})
    xs, ps = _textbook_kf(t, y, sig, x0, np.diag(s0 ** 2), qc)
    np.testing.assert_allclose(est["v1.port.p"], xs[:, 0], rtol=1e-7)
    np.testing.assert_allclose(est["v2.port.p"], xs[:, 1], rtol=1e-7)
    np.testing.assert_allclose(est.sigma("v1.port.p"), np.sqrt(ps[:, 0, 0]), rtol=1e-6)
    np.testing.assert_allclose(est.sigma("v2.port.p"), np.sqrt(ps[:, 1, 1]), rtol=1e-6)
    assert np.isnan(est.innovations["v2.port.p"][5]) and est.nis_dof[5] == 0 and np.isnan(est.nis[5])
    # an output that is not a state: the flow through r2 follows as G2*(p2 - p_T), with its sigma
    np.testing.assert_allclose(est["r2.a.q"], G2 * (xs[:, 1] - PT), rtol=1e-7)
    np.testing.assert_allclose(est.sigma("r2.a.q"), G2 * np.sqrt(ps[:, 1, 1]), rtol=1e-6)


# --------------------------------------------------------------------------------------------
# a volume drained by a laminar leak: p' = -E(p)/V * G * (p - p_T)


@pytest.fixture(scope="module")
def leak():
    c = hn.Circuit("leak")
    v = c.add("vol", Volume(V=1e-4, p0=50e5))
    r = c.add("leak", LaminarResistance(G=G_TRUE))
    tank = c.add("tank", Tank(p=1e5))
    c.connect(v.port, r.a)
    c.connect(r.b, tank.port)
    system = hn.compile(c)
    t = np.linspace(0.0, 0.1, 101)
    clean = hn.simulate(system, 0.1, t_eval=t, rtol=1e-10, atol=1e-12)[P]
    return system, t, clean


SIG = 0.2e5


def test_leak_conductance_within_three_sigma(leak):
    system, t, clean = leak
    y = clean + SIG * np.random.default_rng(11).standard_normal(len(t))
    for cls in (ExtendedKalmanFilter, UnscentedKalmanFilter):
        f = cls(system, [P], params={"leak.G": (1.3 * G_TRUE, 0.4 * G_TRUE)}, measurement_noise={P: SIG})
        est = f.run(t, {P: y})
        g, s = est.final("leak.G"), est.sigma("leak.G")[-1]
        assert abs(g - G_TRUE) < 3 * s, (cls.__name__, g, s)
        assert s < 0.01 * G_TRUE          # the decay pins the conductance to better than 1 %
        # the pressure estimate follows the true pressure within its own bands
        assert np.all(np.abs(est[P] - clean) < 4 * est.sigma(P) + 1.0)
        mean, (lo, hi) = est.nis_mean()
        assert lo < mean < hi


@pytest.mark.parametrize("cls, rel", [(ExtendedKalmanFilter, 0.1), (UnscentedKalmanFilter, 0.3),
                                      (IteratedExtendedKalmanFilter, 0.3)])
def test_nees_inside_band_over_repeated_draws(leak, cls, rel):
    """Run-averaged NEES of the conductance inside the 95 % band of chi2(runs)/runs.

    The EKF is consistent for a 10 % prior; at 30 % its first updates linearize too far from the
    truth and it is overconfident (average NEES 2.8 measured, inside the band at 10 % of the
    samples), which neither the UKF (~0.9) nor the iterated EKF (0.91, 98 % inside: it
    relinearizes each interval's prediction at the updated estimate) is."""
    system, t, clean = leak
    t, clean = t[::2], clean[::2]           # 500 Hz keeps the test short
    rng = np.random.default_rng(2026)
    runs = 12
    nees = []
    for _ in range(runs):
        # the truth is a draw from the filter's prior (log-normal around the guess)
        guess = G_TRUE * np.exp(rel * rng.standard_normal())
        y = clean + SIG * rng.standard_normal(len(t))
        f = cls(system, [P], params={"leak.G": (guess, rel * guess)}, measurement_noise={P: SIG})
        nees.append(f.run(t, {P: y}).nees({"leak.G": G_TRUE}))
    avg = np.mean(nees, axis=0)
    lo, hi = Estimate.nees_band(1, runs)
    inside = (avg > lo) & (avg < hi)
    assert inside.mean() > 0.85, inside.mean()
    # over the whole record (correlated in time, so only loosely): the average is near dof = 1
    assert 0.6 < avg.mean() < 1.5


def test_batch_fit_recovers_parameters_and_agrees_with_ekf(leak):
    system, t, clean = leak
    y = clean + SIG * np.random.default_rng(5).standard_normal(len(t))
    truth = {"leak.G": G_TRUE, "tank.p": 1e5}
    for factor in (0.7, 1.3):
        fit = fit_parameters(system, t, {P: y}, {k: factor * v for k, v in truth.items()},
                             weights={P: 1 / SIG}, absolute_sigma=True)
        assert fit.success
        for k, v in truth.items():
            assert abs(fit.values[k] - v) < 3 * fit.stderr[k], (k, fit.values[k], fit.stderr[k])
        assert 0.8 < fit.sigma_residual < 1.2         # weighted residuals ~ unit noise
        assert abs(np.nanstd(fit.residuals[P]) - SIG) < 0.2 * SIG
        assert np.allclose(np.diag(fit.correlation), 1.0) and abs(fit.correlation[0, 1]) < 1.0
    # the batch standard error and the EKF's final sigma are two views of the same Fisher information
    fit = fit_parameters(system, t, {P: y}, {"leak.G": 1.3 * G_TRUE}, weights={P: 1 / SIG}, absolute_sigma=True)
    est = ExtendedKalmanFilter(system, [P], params={"leak.G": (1.3 * G_TRUE, 0.5 * G_TRUE)},
                               measurement_noise={P: SIG}).run(t, {P: y})
    assert est.sigma("leak.G")[-1] == pytest.approx(fit.stderr["leak.G"], rel=0.1)
    assert est.final("leak.G") == pytest.approx(fit.values["leak.G"], abs=2 * fit.stderr["leak.G"])


def test_unidentifiable_pair_is_reported(leak):
    system, t, clean = leak
    # only G/V enters p' (at Kp*p << E0 nearly): the fit reports a correlation near -1... or +-inf stderr
    fit = fit_parameters(system, t, {P: clean}, {"leak.G": 1.2 * G_TRUE, "vol.V": 0.9e-4})
    assert fit.condition > 1e6
    assert abs(fit.correlation[0, 1]) > 0.99 or not np.isfinite(fit.stderr["leak.G"])


def test_nan_sample_is_a_skipped_measurement(leak):
    system, t, clean = leak
    y = clean + SIG * np.random.default_rng(8).standard_normal(len(t))
    gap = y.copy()
    gap[10:40:3] = np.nan
    f = ExtendedKalmanFilter(system, [P], params={"leak.G": (1.3 * G_TRUE, 0.4 * G_TRUE)}, measurement_noise={P: SIG})
    est = f.run(t, {P: gap})
    keep = np.isfinite(gap)
    sub = f.run(t[keep], {P: gap[keep]})
    # a missing sample is a prediction only: same estimates as the record without those times
    np.testing.assert_allclose(est["leak.G"][keep], sub["leak.G"], rtol=1e-6)
    np.testing.assert_allclose(est.sigma("leak.G")[keep], sub.sigma("leak.G"), rtol=1e-5)
    assert np.all(est.nis_dof[~keep] == 0) and np.all(np.isnan(est.innovations[P][~keep]))
    # between updates the parameter's uncertainty does not shrink
    k = int(np.flatnonzero(~keep)[0])
    assert est.sigma("leak.G")[k] >= est.sigma("leak.G")[k - 1] * (1 - 1e-9)
    fit = fit_parameters(system, t, {P: gap}, {"leak.G": 0.7 * G_TRUE}, weights={P: 1 / SIG}, absolute_sigma=True)
    assert abs(fit.values["leak.G"] - G_TRUE) < 3 * fit.stderr["leak.G"]
    assert np.all(np.isnan(fit.residuals[P][~keep]))
    df = est.to_pandas()
    assert list(df.index) == list(t) and "sigma(leak.G)" in df and "innovation(vol.port.p)" in df


def test_bad_input_refused(leak):
    system, t, clean = leak
    ok = dict(params={"leak.G": (G_TRUE, G_TRUE)}, measurement_noise={P: SIG})
    with pytest.raises(UnknownPathError, match="leak.GG"):
        ExtendedKalmanFilter(system, [P], params={"leak.GG": (1.0, 1.0)}, measurement_noise={P: SIG})
    with pytest.raises(UnknownPathError, match="vol.port.pp"):
        ExtendedKalmanFilter(system, ["vol.port.pp"], params=ok["params"], measurement_noise={"vol.port.pp": 1.0})
    with pytest.raises(ParameterError, match="no sigma for the measured output 'vol.port.p'"):
        ExtendedKalmanFilter(system, [P], params=ok["params"], measurement_noise={})
    with pytest.raises(ParameterError, match="sigma of leak.G must be > 0"):
        UnscentedKalmanFilter(system, [P], params={"leak.G": (G_TRUE, 0.0)}, measurement_noise={P: SIG})
    with pytest.raises(ParameterError, match="leak.G"):
        ExtendedKalmanFilter(system, [P], params={"leak.G": (-1e-12, 1e-12)}, measurement_noise={P: SIG})
    with pytest.raises(UnknownPathError, match="process_noise names 'vol.V'"):
        ExtendedKalmanFilter(system, [P], process_noise={"vol.V": 1.0}, **ok)
    f = ExtendedKalmanFilter(system, [P], **ok)
    with pytest.raises(ParameterError, match="not strictly increasing"):
        f.run(t[::-1], {P: clean})
    with pytest.raises(ParameterError, match=r"has shape \(100,\), but t has 101"):
        f.run(t, {P: clean[:-1]})
    with pytest.raises(ParameterError, match="no series for 'vol.port.p'"):
        f.run(t, {})
    with pytest.raises(UnknownPathError, match="leak.a.q"):
        f.run(t, {P: clean, "leak.a.q": clean})
    with pytest.raises(ParameterError, match="not finite"):
        f.run(t, {P: np.where(t > 0.05, np.inf, clean)})
    with pytest.raises(ModelError, match="compile it first"):
        ExtendedKalmanFilter(hn.Circuit("empty"), [P], **ok)
    with pytest.raises(UnknownPathError, match="tank.pp"):
        fit_parameters(system, t, {P: clean}, {"tank.pp": 1e5})
    with pytest.raises(ParameterError, match="not strictly increasing"):
        fit_parameters(system, np.r_[t[:50], t[49:]][:101], {P: clean}, {"tank.p": 1e5})
    with pytest.raises(ParameterError, match="strictly inside its bounds"):
        fit_parameters(system, t, {P: clean}, {"tank.p": 1e5}, bounds={"tank.p": (2e5, 3e5)})
    with pytest.raises(UnknownPathError, match="weights names 'vol.p'"):
        fit_parameters(system, t, {P: clean}, {"tank.p": 1e5}, weights={"vol.p": 1.0})
    with pytest.raises(ParameterError, match="max_iterations must be an integer >= 1"):
        IteratedExtendedKalmanFilter(system, [P], max_iterations=0, **ok)
    with pytest.raises(ParameterError, match="threads must be an integer >= 1"):
        UnscentedKalmanFilter(system, [P], threads=0, **ok)
    with pytest.raises(ParameterError, match=r"spread must be in \(0, 1\)"):
        fit_multistart(system, t, {P: clean}, {"tank.p": 1e5}, spread=1.5)
    with pytest.raises(UnknownPathError, match="tank.pp"):
        fit_multistart(system, t, {P: clean}, {"tank.pp": 1e5})
    # every refusal is a HydronetError
    with pytest.raises(HydronetError):
        f.run(t[:1], {P: clean[:1]})
