"""Estimators on the thesis' identification case (clutch + pressure control valve, chapter 10 [R]),
reduced to the first 60 ms of the cycle (fast fill, kiss point at ~23 ms, plateau) to stay short."""
from __future__ import annotations

import numpy as np
import pytest

import hydronet as hn
from hydronet.estimation import Estimate, ExtendedKalmanFilter, UnscentedKalmanFilter, fit_parameters
from hydronet.estimation import thesis_case as tc
from hydronet.estimation.iterated import IteratedExtendedKalmanFilter
from hydronet.estimation.multistart import fit_multistart

P, X = "clutch.p_K", "clutch.x_K"
T_SHORT = 0.06


@pytest.fixture(scope="module")
def case():
    system = hn.compile(tc.clutch_fill_circuit())
    t = np.arange(0.0, T_SHORT + 1e-12, tc.DT)
    y, clean = tc.measurements(system, t, seed=1)
    return system, t, y, clean


def _filter(cls, system, chosen, outputs=(P,), factors=None, **kw):
    g, fixed = tc.guesses(chosen, factors)
    noise = {P: tc.SIGMA_P, X: tc.SIGMA_X}
    return cls(system, list(outputs), params={p: (v, 0.3 * v) for p, v in g.items()},
               measurement_noise={o: noise[o] for o in outputs}, fixed=fixed, **kw)


def test_ekf_from_30_percent_with_kiss_point_known(case):
    """Preload, leakage and bulk modulus from ±30 % wrong guesses (kiss point held): the truth lies
    within 3 sigma, the NEES of the three parameters inside its 95 % band, the NIS consistent."""
    system, t, y, _ = case
    chosen = ["clutch.F_K0", "clutch.G_leak", "fluid.E0"]
    est = _filter(ExtendedKalmanFilter, system, chosen).run(t, {P: y[P]})
    for p in chosen:
        assert abs(est.final(p) - tc.TRUTH[p]) < 3 * est.sigma(p)[-1], (p, est.final(p), est.sigma(p)[-1])
    # the preload is pinned by the pressure that starts the piston: better than 5 %
    assert est.sigma("clutch.F_K0")[-1] < 0.05 * tc.TRUTH["clutch.F_K0"]
    lo, hi = Estimate.nees_band(len(chosen))
    assert lo < est.nees({p: tc.TRUTH[p] for p in chosen})[-1] < hi
    mean, (nlo, nhi) = est.nis_mean()
    assert nlo < mean < nhi


def test_kiss_point_sensitivity_vanishes_before_contact(case):
    """Why the EKF cannot start from a late kiss point: over an interval in which the piston does
    not reach x_fill, the exact sensitivity of the clutch pressure to x_fill is zero (the
    contact force is the only place x_fill enters), so a first-order filter gets no information
    on it; once the piston is past x_fill, it is large."""
    system, t, _, clean = case
    f = _filter(ExtendedKalmanFilter, system, ["clutch.x_fill"], factors={"clutch.x_fill": 1.0})
    m = f.model
    res = hn.simulate(system, T_SHORT, t_eval=t, params=tc.TRUTH)
    xs = np.array([res[s] for s in system.states]).T / m.xn
    ip = system.states.index(P)
    breaks = system.breakpoints(f.p_base)
    x_fill = tc.TRUTH["clutch.x_fill"]
    before = int(np.flatnonzero(clean[X] < 0.5 * x_fill)[-1])       # free travel: far from contact
    after = int(np.flatnonzero(clean[X] > x_fill)[0]) + 2             # plates pressed
    scale = m.dtheta(f.z0[m.nx:])[0]                                   # d x_fill / d coordinate
    for k, expect_zero in ((before - 1, True), (after, False)):
        _, J = m.advance(xs[k], f.z0[m.nx:], f.p_base, system.input_vector({}), t[k], t[k + 1], breaks)
        dp_dxfill = J[ip, m.nx] * m.xn[ip] / scale                    # Pa per m of x_fill
        if expect_zero:
            # a kiss point moved by its whole prior sigma (0.6 mm) changes nothing measurable
            assert abs(dp_dxfill) * 0.6e-3 < 1e-6 * tc.SIGMA_P, (t[k], dp_dxfill)
        else:
            # a kiss point 10 um later changes the pressure by more than the sensor noise
            assert abs(dp_dxfill) * 1e-5 > tc.SIGMA_P, (t[k], dp_dxfill)


def test_iterated_ekf_with_one_iteration_is_the_ekf(case):
    system, t, y, _ = case
    chosen = ["clutch.F_K0", "fluid.E0"]
    k = slice(0, 16)
    a = _filter(ExtendedKalmanFilter, system, chosen).run(t[k], {P: y[P][k]})
    b = _filter(IteratedExtendedKalmanFilter, system, chosen, max_iterations=1).run(t[k], {P: y[P][k]})
    # the same update in another algebraic arrangement: equal to rounding (amplified by the stiff
    # contact to ~1e-8 here)
    for p in chosen:
        np.testing.assert_allclose(b[p], a[p], rtol=1e-6)
        np.testing.assert_allclose(b.sigma(p), a.sigma(p), rtol=1e-5)
    np.testing.assert_allclose(b.nis, a.nis, rtol=1e-5, atol=1e-9)


def test_batched_ukf_equals_looped(case):
    """The sigma points through one mapped integrator call give the looped filter's numbers."""
    system, t, y, _ = case
    chosen = ["clutch.F_K0", "clutch.x_fill", "fluid.E0"]
    k = slice(0, 14)                          # through the start of the fill
    loop = _filter(UnscentedKalmanFilter, system, chosen, batched=False).run(t[k], {P: y[P][k]})
    many = _filter(UnscentedKalmanFilter, system, chosen, batched=True).run(t[k], {P: y[P][k]})
    for p in chosen + [P, "clutch.x_K"]:
        np.testing.assert_allclose(many[p], loop[p], rtol=1e-12, atol=0.0)
        np.testing.assert_allclose(many.sigma(p), loop.sigma(p), rtol=1e-9)
    np.testing.assert_allclose(many.nis, loop.nis, rtol=1e-9)


def test_travel_sensor_separates_kiss_point_from_discharge_coefficient(case):
    """Fisher information at the truth: with the pressure alone the kiss point and the discharge
    coefficient are nearly confounded (both set when the fill ends); the piston travel measures the
    stroke directly, so the correlation drops and both standard errors shrink."""
    system, t, _, clean = case
    chosen = ["clutch.F_K0", "clutch.x_fill", "fluid.alpha_d"]
    fixed = {p: v for p, v in tc.TRUTH.items() if p not in chosen}
    weights = {P: 1 / tc.SIGMA_P, X: 1 / tc.SIGMA_X}
    fits = {}
    for outs in ((P,), (P, X)):
        fits[outs] = fit_parameters(system, t, {o: clean[o] for o in outs}, {p: tc.TRUTH[p] for p in chosen},
                                    weights={o: weights[o] for o in outs}, absolute_sigma=True, fixed=fixed,
                                    max_nfev=1)
    one, two = fits[(P,)], fits[(P, X)]
    i, j = chosen.index("clutch.x_fill"), chosen.index("fluid.alpha_d")
    assert abs(one.correlation[i, j]) > 0.9
    assert abs(two.correlation[i, j]) < abs(one.correlation[i, j]) - 0.1
    for p in ("clutch.x_fill", "fluid.alpha_d"):
        assert two.stderr[p] < 0.5 * one.stderr[p], p
    # on clean data at the truth the fit's integrator reproduces simulate() to far below the noise
    assert two.sigma_residual < 1e-2


def test_multistart_fit_escapes_the_late_kiss_point_minimum(case):
    """From a kiss point guessed 30 % late, Levenberg-Marquardt trades it for a higher preload and
    stops in a local minimum (measured: F_K0 935 N, weighted residual rms 46). Screening the
    one-at-a-time ±30 % design by its cost picks the early kiss point start, and the fit from it
    reaches the truth within 3 standard errors with residuals at the noise level."""
    system, t, y, clean = case
    k = t <= 0.04 + 1e-12                      # fill and kiss point
    chosen = ["clutch.F_K0", "clutch.x_fill"]
    g, fixed = tc.guesses(chosen)
    fit = fit_multistart(system, t[k], {P: y[P][k]}, g, keep=1, weights={P: 1 / tc.SIGMA_P},
                         absolute_sigma=True, fixed=fixed)
    for p in chosen:
        assert abs(fit.values[p] - tc.TRUTH[p]) < 3 * fit.stderr[p], (p, fit.values[p], fit.stderr[p])
    # residuals at the level of the noise actually drawn (this draw: rms 0.56 sigma over 21 samples)
    m = int(k.sum())
    drawn = np.sqrt(np.mean(((y[P] - clean[P])[k] / tc.SIGMA_P) ** 2) * m / (m - len(chosen)))
    assert 0.8 * drawn < fit.sigma_residual < 1.05 * drawn, (fit.sigma_residual, drawn)
    costs = [c for _, c in fit.starts]
    assert len(costs) == 2 * len(chosen) + 1
    # the chosen start is the one with the kiss point moved early, far below the central guess
    best = fit.starts[int(np.argmin(costs))][0]
    assert best["clutch.x_fill"] < g["clutch.x_fill"] and min(costs) < 0.5 * costs[0]
