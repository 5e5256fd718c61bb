"""Observers as blocks (hydronet.control, issue 10): error dynamics against the closed form on a
linear plant, the designed decay rate, convergence from a wrong start on the nonlinear cylinder
(also with another measured variable), separation of the closed loop's poles, refusals."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

import hydronet as hn
from hydronet import analysis as an
from hydronet import control as ctl
from hydronet.components import Damper, Fixed, Force, Mass, Sine, Spring, Step
from hydronet.control.taps import copy_circuit, tapped
from hydronet.errors import ModelError, ParameterError, UnknownPathError
from hydronet.solvers.operating_range import CavitationWarning

from test_control_feedback import FILTER, POLES, S0, cylinder, two_masses

MASS, STIFF, DAMP = 2.0, 1e3, 20.0
A_MSD = np.array([[0.0, 1.0], [-STIFF / MASS, -DAMP / MASS]])
C_MSD = np.array([[1.0, 0.0]])
OBS_POLES = [-100.0, -400.0]


def msd() -> hn.Circuit:
    c = hn.Circuit("msd")
    m, f = c.add("m", Mass(m=MASS)), c.add("F", Force())
    sp, d, w = c.add("sp", Spring(c=STIFF)), c.add("d", Damper(d=DAMP)), c.add("w", Fixed())
    c.connect(f.flange, m.a)
    c.connect(m.b, sp.b, d.b)
    c.connect(sp.a, d.a, w.flange)
    return c


@pytest.fixture(scope="module")
def msd_model():
    return ctl.affine(hn.compile(msd()), ["F.u"], ["m.a.s"])


def run_msd(model, observer, t_end=0.05):
    law = ctl.FeedbackLinearization(model, poles=[-20.0, -30.0], filter_poles=-15.0)
    system = hn.compile(ctl.closed_loop(msd(), law, reference=Step(height=0.01, t0=0.0), observer=observer))
    res = hn.simulate(system, t_end=t_end, rtol=1e-10, atol=1e-14, t_eval=np.linspace(0, t_end, 101))
    err = np.vstack([res["m.a.s"] - res["observer.x_hat_m_a_s"], res["m.v"] - res["observer.x_hat_m_v"]])
    return system, res, err


E0 = np.array([-1e-3, -0.05])          # x - x_hat at t = 0


@pytest.mark.parametrize("cls", [ctl.ExtendedLuenberger, ctl.TrackingObserver])
def test_error_dynamics_are_the_luenberger_closed_form(msd_model, cls):
    obs = cls(msd_model, poles=OBS_POLES, x0=[1e-3, 0.05])
    system, res, err = run_msd(msd_model, obs)
    # independent gain: scipy's pole placement on the dual pair
    L = scipy.signal.place_poles(A_MSD.T, C_MSD.T, OBS_POLES).gain_matrix.T
    Ae = A_MSD - L @ C_MSD
    want = np.column_stack([scipy.linalg.expm(Ae * t) @ E0 for t in res.t])
    np.testing.assert_allclose(err, want, atol=1e-9 * np.abs(E0).max() + 1e-12)
    # the designed decay rate: the slow pole dominates once the fast one has died out
    i1, i2 = np.searchsorted(res.t, [0.03, 0.05])
    rate = np.log(abs(err[0, i2]) / abs(err[0, i1])) / (res.t[i2] - res.t[i1])
    assert rate == pytest.approx(OBS_POLES[0], rel=2e-3)
    assert abs(err[0, i2]) <= 1.01 * abs(err[0, i1]) * np.exp(OBS_POLES[0] * (res.t[i2] - res.t[i1]))
    # separation: closed loop = placed law poles, filter, observer poles
    lin = an.linearize(system, hn.steady_state(system))
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(lin.A).real),
                               np.sort([-20.0, -30.0, -15.0, -15.0] + OBS_POLES), rtol=1e-5)


def test_high_gain_observer_brunovsky_closed_form(msd_model):
    chi = 150.0
    obs = ctl.HighGainObserver(msd_model, chi=chi, x0=[1e-3, 0.05])
    system, res, err = run_msd(msd_model, obs)
    # Q = d/dx (h, L_f h) = I here; injection (chi k1, chi^2 k2) with s^2 + k1 s + k2 = (s + 1)^2
    L = np.array([[2 * chi], [chi ** 2]])
    Ae = A_MSD - L @ C_MSD
    want = np.column_stack([scipy.linalg.expm(Ae * t) @ E0 for t in res.t])
    np.testing.assert_allclose(err, want, atol=1e-9 * np.abs(E0).max() + 1e-12)
    # chi is tunable: the error poles (the two largest of the closed loop) approach -chi (the
    # Brunovsky part's double pole) as chi grows, relatively
    devs = []
    for g in (1e2, 1e3, 1e4):
        lin = an.linearize(system, hn.steady_state(system, params={"observer.chi": g}))
        eig = np.linalg.eigvals(lin.A)
        fast = eig[np.argsort(-np.abs(eig))[:2]]
        np.testing.assert_allclose(np.sort_complex(fast), np.sort_complex(np.linalg.eigvals(
            A_MSD - np.array([[2 * g], [g ** 2]]) @ C_MSD)), rtol=1e-6)
        devs.append(np.max(np.abs(fast + g)) / g)
    assert devs[0] > devs[1] > devs[2]


@pytest.fixture(scope="module")
def cyl_model():
    return ctl.affine(hn.compile(cylinder()), ["src.u"], ["m.a.s"])


@pytest.mark.parametrize("cls,kw", [(ctl.ExtendedLuenberger, {"poles": [-200.0, -250.0, -300.0]}),
                                    (ctl.TrackingObserver, {"poles": [-200.0, -250.0, -300.0]}),
                                    (ctl.HighGainObserver, {"chi": 1000.0})])
def test_nonlinear_cylinder_observers_converge_from_twenty_percent_off(cyl_model, cls, kw):
    x_wrong = np.asarray(cyl_model.x0) * 1.2 + np.array([0.0, 0.0, 0.01])
    obs = cls(cyl_model, x0=x_wrong, **kw)
    law = ctl.FeedbackLinearization(cyl_model, poles=POLES, filter_poles=FILTER)
    system = hn.compile(ctl.closed_loop(cylinder(), law, reference=Step(offset=S0, height=1e-3, t0=0.05),
                                        observer=obs))
    if cls is ctl.HighGainObserver:
        # peaking: the high-gain estimate overshoots in the first milliseconds and the law, acting on
        # it, drives the (cavitation-free) chamber below vacuum for a moment -- the known price of
        # the high gain, reported by the cavitation check
        with pytest.warns(CavitationWarning, match="ch.port.p"):
            res = hn.simulate(system, t_end=0.4)
    else:
        res = hn.simulate(system, t_end=0.4)
        assert res["ch.port.p"].min() > 0
    for s in ("ch.port.p", "m.a.s", "m.v"):
        tag = "observer.x_hat_" + s.replace(".", "_")
        scale = max(abs(res[s]).max(), 1e-3)
        assert abs(res[s][-1] - res[tag][-1]) < 1e-6 * scale
    assert res["m.a.s"][-1] == pytest.approx(S0 + 1e-3, rel=1e-4)
    if cls is not ctl.HighGainObserver:     # separation: Luenberger-type poles exactly
        lin = an.linearize(system, hn.steady_state(system))
        eig = np.linalg.eigvals(lin.A)
        for lam in kw["poles"] + POLES:
            assert np.min(np.abs(eig - lam)) < 1e-5 * abs(lam)


def test_tracking_observer_from_another_measured_state():
    # any observable variable may be the measurement: here the chamber pressure, with the plant
    # driven by a sine flow (open loop; the observer is wired by hand with a tap on the chamber)
    m_p = ctl.affine(hn.compile(cylinder()), ["src.u"], ["ch.port.p"])
    rates = {}
    for cls in (ctl.TrackingObserver, ctl.ExtendedLuenberger):
        obs = cls(m_p, poles=[-150.0, -200.0, -250.0], x0=np.asarray(m_p.x0) * [1.0, 1.2, 1.0])
        assert obs.measured == ["ch.port.p"]
        plant = cylinder()
        chamber, taps, remap = tapped(plant.ch, ["port.p"], "ch")
        c = copy_circuit(plant, {id(plant.ch): chamber}, remap)
        c.add("observer", obs)
        flow = c.add("flow", Sine(amplitude=2e-5, f=5.0))
        c.connect(flow.y, c.src.u, obs.input_port(0))
        c.connect(taps["port.p"], obs.measurement_port(0))
        res = hn.simulate(hn.compile(c), t_end=0.3, rtol=1e-9, atol=1e-12, t_eval=np.linspace(0, 0.3, 301))
        e_s = np.abs(res["m.a.s"] - res["observer.x_hat_m_a_s"])
        assert e_s[0] == pytest.approx(0.2 * S0) and e_s[-1] < 1e-4 * e_s[0]
        i1, i2 = np.searchsorted(res.t, [0.02, 0.06])
        rates[cls] = np.log(e_s[i2] / e_s[i1]) / (res.t[i2] - res.t[i1])
    # the time-varying design keeps the designed slowest rate while the plant moves; the frozen
    # (extended Luenberger) design only near rest
    assert rates[ctl.TrackingObserver] == pytest.approx(-150.0, rel=0.1)
    assert rates[ctl.TrackingObserver] < rates[ctl.ExtendedLuenberger]


def test_refusals(msd_model, cyl_model):
    with pytest.raises(ParameterError, match="2 poles are needed"):
        ctl.ExtendedLuenberger(msd_model, poles=[-1.0, -2.0, -3.0])
    with pytest.raises(ParameterError, match="2 poles are needed"):
        ctl.TrackingObserver(msd_model, poles=[-1.0])
    with pytest.raises(ParameterError, match="2 base poles"):
        ctl.HighGainObserver(msd_model, chi=10.0, poles=[-1.0])
    with pytest.raises(ParameterError, match="chi"):
        ctl.HighGainObserver(msd_model, chi=0.0)
    with pytest.raises(ParameterError, match="x0 needs 2"):
        ctl.ExtendedLuenberger(msd_model, poles=[-1.0, -2.0], x0=[0.0])
    with pytest.raises(ParameterError, match="negative real part"):
        ctl.ExtendedLuenberger(msd_model, poles=[-1.0, 2.0])
    # two decoupled masses: the second is invisible from the first one's position
    m2 = ctl.affine(hn.compile(two_masses(False)), ["F1.u", "F2.u"], ["m1.a.s"])
    with pytest.raises(ModelError, match="not observable"):
        ctl.ExtendedLuenberger(m2, poles=[-1.0, -2.0, -3.0, -4.0])
    m3 = ctl.affine(hn.compile(two_masses(True)), ["F1.u", "F2.u"], ["m1.a.s", "m2.a.s"])
    with pytest.raises(ModelError, match="one measured output"):
        ctl.TrackingObserver(m3, poles=[-1.0] * 4)
    obs = ctl.ExtendedLuenberger(cyl_model, poles=[-1.0, -2.0, -3.0])
    with pytest.raises(UnknownPathError):
        obs.estimate_port("m.w")
    law = ctl.FeedbackLinearization(cyl_model, poles=POLES)
    with pytest.raises(ModelError, match="measures 1"):
        ctl.closed_loop(cylinder(), law, reference=Step(), observer=obs, measure=["m.a.s", "m.v"])
    with pytest.raises(UnknownPathError, match="not a variable of the plant"):
        ctl.closed_loop(cylinder(), law, reference=Step(), observer=obs, measure=["m.xx"])


def test_observer_on_a_plant_with_torn_loops():
    # the plant's torn node (two orifices in series) becomes an algebraic loop of the observer too
    from test_control_feedback import series_orifices
    m = ctl.affine(hn.compile(series_orifices()), ["src.u"], ["vol.port.p"])
    obs = ctl.ExtendedLuenberger(m, poles=[-500.0], x0=[40e5])
    law = ctl.FeedbackLinearization(m, poles=[-100.0], filter_poles=-30.0)
    system = hn.compile(ctl.closed_loop(series_orifices(), law, reference=Step(offset=50e5, height=-10e5, t0=0.01),
                                        observer=obs))
    assert "observer.z_o1_b_p" in system.algebraics
    res = hn.simulate(system, t_end=0.05, t_eval=np.linspace(0, 0.05, 11), rtol=1e-9, atol=1e-12)
    e = np.abs(res["vol.port.p"] - res["observer.x_hat_vol_port_p"])
    assert e[0] == pytest.approx(10e5)
    # first-order error dynamics linearized along the (nonlinear) orifice law: rate -500 1/s
    assert e[2] / e[1] == pytest.approx(np.exp(-500.0 * 0.005), rel=2e-2)
    lin = an.linearize(system, hn.steady_state(system))
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(lin.A).real), [-500.0, -100.0, -30.0], rtol=1e-8)
