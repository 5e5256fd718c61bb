"""closed_loop with an observer of several measurements (hydronet.control, issue 10): a
PlacedGainObserver measuring the piston position *and* the chamber pressure of the flow-driven
cylinder, inside the loop of a FeedbackLinearization law -- every measurement wired, the
estimation error decaying at the slowest placed pole, separation of the loop's poles, refusals."""
from __future__ import annotations

import numpy as np
import pytest

import hydronet as hn
from hydronet import analysis as an
from hydronet import control as ctl
from hydronet.components import Step
from hydronet.control.blocks import mangle
from hydronet.control.observers_multi import PlacedGainObserver
from hydronet.errors import ConnectionError_, ModelError

from test_control_feedback import FILTER, POLES, S0, char_poly_close, cylinder

MEASURED = ["m.a.s", "ch.port.p"]       # position and chamber pressure
OBS_POLES = [-100.0, -400.0, -500.0]    # slowest -100 1/s, the others die out 300 1/s faster
T_END = 0.2


@pytest.fixture(scope="module")
def models():
    system = hn.compile(cylinder())
    return ctl.affine(system, ["src.u"], ["m.a.s"]), ctl.affine(system, ["src.u"], MEASURED)


def build(models, measure=None):
    law_model, obs_model = models
    # 20 % off in every state, plus a velocity of 0.01 m/s (the true start is at rest)
    x_wrong = np.asarray(obs_model.x0) * 1.2 + np.array([0.0, 0.0, 0.01])
    obs = PlacedGainObserver(obs_model, poles=OBS_POLES, x0=x_wrong)
    law = ctl.FeedbackLinearization(law_model, poles=POLES, filter_poles=FILTER)
    # the reference step comes after the run: the loop holds the design point (S0, P0) of the gain
    loop = ctl.closed_loop(cylinder(), law, reference=Step(offset=S0, height=1e-3, t0=10.0), observer=obs,
                           measure=measure)
    return obs, hn.compile(loop)


@pytest.fixture(scope="module")
def run(models):
    obs, system = build(models)
    res = hn.simulate(system, t_end=T_END, rtol=1e-10, atol=1e-13, t_eval=np.linspace(0.0, T_END, 401))
    return obs, system, res


def scaled_error(obs, res) -> np.ndarray:
    """x - x_hat per state, divided by the state's nominal magnitude (rows in model.states order)."""
    m = obs.model
    return np.vstack([(res[s] - res["observer.x_hat_" + mangle(s)]) / m.x_nominal[k]
                      for k, s in enumerate(m.states)])


def test_every_measurement_is_wired(run):
    obs, system, res = run
    assert obs.measured == MEASURED
    # both measurement inputs carry their plant variable (ideal taps), none is a free system input
    assert system.inputs == []
    np.testing.assert_array_equal(res["observer.y_0"], res["m.a.s"])
    np.testing.assert_array_equal(res["observer.y_1"], res["ch.port.p"])
    assert set(system.states) >= {"observer.xh_" + mangle(s) for s in obs.model.states}


def test_error_decays_at_the_slowest_placed_pole(run):
    obs, _, res = run
    err = scaled_error(obs, res)
    assert np.all(np.abs(err[:, 0]) >= 0.01)                   # a real start error in every state
    assert np.abs(err[:, -1]).max() < 1e-7 * np.abs(err[:, 0]).max()
    # the gain is exact for the linearization at the design point; the wrong estimate kicks the
    # piston ~70 % off S0 first (rate then ~-95 1/s over 0.03..0.06 s, measured), the law brings it
    # back at -50..-70 1/s,
    # and late in the run the error dynamics are those of the design point: every component decays
    # as exp(lambda_slow t) (measured -99.4 .. -99.7 1/s over this window)
    lam = max(OBS_POLES)
    i1, i2 = np.searchsorted(res.t, [0.12, 0.18])
    dt = res.t[i2] - res.t[i1]
    # back near the design point: 11 % off S0 at the window's start, 1 % at its end (measured)
    assert abs(res["m.a.s"][i1] - S0) < 0.15 * S0 and abs(res["m.a.s"][i2] - S0) < 0.02 * S0
    for k, s in enumerate(obs.model.states):
        ratio = abs(err[k, i2]) / abs(err[k, i1])
        assert ratio == pytest.approx(np.exp(lam * dt), rel=0.05), s     # 5 % in the ratio ~ 1.4 % in the rate
        rate = np.log(ratio) / dt
        assert rate == pytest.approx(lam, rel=0.02), s
    # the faster placed poles are really faster: no component decays slower than the slowest pole
    # (+5 %) over the first half of the window either
    im = (i1 + i2) // 2
    assert np.all(np.abs(err[:, im]) <= 1.05 * np.abs(err[:, i1]) * np.exp(lam * (res.t[im] - res.t[i1])))


def test_loop_linearization_has_law_filter_and_observer_poles(run):
    obs, system, _ = run
    np.testing.assert_allclose(np.sort(np.real(obs.placed_poles)), np.sort(OBS_POLES), rtol=1e-9)
    op = hn.steady_state(system)
    assert op["m.a.s"] == pytest.approx(S0, rel=1e-9)
    lin = an.linearize(system, op)
    assert lin.A.shape == (9, 9)            # plant 3 + law filter 3 + observer 3
    eig = np.linalg.eigvals(lin.A)
    for lam in POLES + OBS_POLES:          # simple poles: exact as eigenvalues
        assert np.min(np.abs(eig - lam)) < 1e-6 * abs(lam), lam
    char_poly_close(lin.A, POLES + OBS_POLES + [FILTER] * 3, rtol=1e-6)   # the triple filter pole too


def test_explicit_measure_and_refusals(models, run):
    _, _, res = run
    # measure= naming the same variables gives the same loop
    _, system = build(models, measure=list(MEASURED))
    res2 = hn.simulate(system, t_end=0.02, rtol=1e-10, atol=1e-13, t_eval=res.t[:41])
    np.testing.assert_allclose(res2["observer.x_hat_ch_port_p"], res["observer.x_hat_ch_port_p"][:41],
                               rtol=1e-7)
    with pytest.raises(ModelError, match="measures 2 variables"):
        build(models, measure=["m.a.s"])
    # an observer that claims a measurement it has no port for is refused, not left unconnected
    law_model, obs_model = models
    obs = PlacedGainObserver(obs_model, poles=OBS_POLES)
    obs.measured = MEASURED + ["m.v"]
    law = ctl.FeedbackLinearization(law_model, poles=POLES, filter_poles=FILTER)
    with pytest.raises(ConnectionError_, match="no measurement port 2"):
        ctl.closed_loop(cylinder(), law, reference=Step(offset=S0), observer=obs)
