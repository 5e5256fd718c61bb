"""Bode data from the linearization against closed forms and against simulated forced responses."""
from __future__ import annotations

import numpy as np
import pytest

import hydronet as hn
from hydronet import analysis as an
from hydronet.analysis import examples as ex

M, C, D = 1.0, 1e4, 20.0                 # f_n = 15.9 Hz, zeta = 0.1


@pytest.fixture(scope="module")
def msd():
    return hn.compile(ex.mass_spring_damper_circuit(m=M, c=C, d=D, sine=True))


def test_bode_of_mass_spring_damper_closed_form(msd):
    f = np.logspace(0, 2, 40)
    b = an.bode(msd, "sine.offset", "mass.a.s", f)
    w = 2 * np.pi * f
    G = 1.0 / (C - M * w ** 2 + 1j * D * w)
    np.testing.assert_allclose(b.response, G, rtol=1e-10)
    assert b.phase_deg[0] == pytest.approx(np.degrees(np.angle(G[0])), abs=1e-8)
    assert b.phase_deg[-1] < -170 and np.all(np.diff(b.phase_deg) < 0)
    np.testing.assert_allclose(b.magnitude_db, 20 * np.log10(np.abs(G)), rtol=1e-10)


def test_forced_response_agrees_with_bode_on_linear_circuit(msd, tmp_path):
    f = np.array([4.0, 15.0, 40.0])      # below, at and above the resonance
    lm = an.linearize(msd, params={"sine.amplitude": 0.0}, inputs=["sine.offset"], outputs=["mass.a.s"])
    b = an.bode(lm, "sine.offset", "mass.a.s", f)
    fr = an.forced_response(msd, "sine", "mass.a.s", f, amplitude=2.0)
    cmp_ = an.compare_responses(b, fr)
    assert cmp_["max_gain_error"] < 0.02 and cmp_["max_phase_error_deg"] < 2.0
    assert cmp_["max_gain_error"] < 1e-4        # linear circuit, tight tolerances: much better than required
    assert np.all(fr.residual < 1e-3)
    fig = an.bode(lm, "sine.offset", "mass.a.s", np.logspace(0, 2, 50)).plot(tmp_path / "bode.png", forced=fr)
    assert (tmp_path / "bode.png").exists() and fig is not None


def test_hydraulic_rc_forced_response_and_corner_frequency():
    V, G = 1e-4, 1e-11
    sys_ = hn.compile(ex.leaky_volume_circuit(V=V, G=G, sine=True, q0=1e-4))
    op = hn.steady_state(sys_, params={"sine.amplitude": 0.0})
    E = 1.65e9 + 9.558 * op["vol.port.p"]
    fc = G * E / V / (2 * np.pi)                 # corner frequency of the RC circuit [Hz]
    f = np.array([0.3 * fc, fc, 3 * fc])
    b = an.bode(sys_, "sine.offset", "vol.port.p", f, op=op)
    np.testing.assert_allclose(np.abs(b.response), (1 / G) / np.sqrt(1 + (f / fc) ** 2), rtol=1e-9)
    assert b.phase_deg[1] == pytest.approx(-45.0, abs=1e-6)
    fr = an.forced_response(sys_, "sine", "vol.port.p", f, amplitude=1e-6, op=op)   # 1 % of the mean flow
    cmp_ = an.compare_responses(b, fr)
    assert cmp_["max_gain_error"] < 0.02 and cmp_["max_phase_error_deg"] < 2.0


def test_harmonic_fit_recovers_amplitude_and_phase():
    t = np.linspace(0, 3, 901)
    y = 0.5 + 2.0 * np.sin(2 * np.pi * 2.0 * t - 0.7)
    c, amp, ph, res = an.fit_harmonic(t, y, 2.0)
    assert (c, amp, ph) == pytest.approx((0.5, 2.0, -0.7), rel=1e-12, abs=1e-12)
    assert res < 1e-12


def test_bode_at_an_operating_point_set_by_input_values():
    """The PCV's static gain dp/dF_M from the Bode data equals the steady-state sensitivity."""
    import hydronet as hn
    from hydronet import analysis as an
    system = hn.compile(hn.circuits.get("pressure_control_valve", solenoid="input"))
    b = an.bode(system, "valve.F_M", "consumer.port.p", [1e-3], input_values={"valve.F_M": 70.0})
    p1 = hn.steady_state(system, inputs={"valve.F_M": 70.0 + 1e-3})["consumer.port.p"]
    p0 = hn.steady_state(system, inputs={"valve.F_M": 70.0 - 1e-3})["consumer.port.p"]
    assert b.magnitude[0] == pytest.approx((p1 - p0) / 2e-3, rel=1e-4)
