"""Limit-cycle detection on a hydraulic van der Pol oscillator (a user-defined component)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import hydronet as hn
from hydronet import analysis as an
from hydronet.analysis import examples as ex

F0 = 10.0


@pytest.fixture(scope="module")
def vdp():
    return hn.compile(ex.van_der_pol_circuit(f0=F0, mu=1.0, p_ref=1e5, p_tank=50e5))


def test_van_der_pol_period_and_amplitude(vdp):
    modes = an.linearize(vdp).eig()               # the equilibrium is an unstable focus: mu/2 * omega0
    assert modes.max_real == pytest.approx(0.5 * 2 * math.pi * F0, rel=1e-9)
    res = hn.simulate(vdp, 2.0, n_points=8001)
    lc = an.detect_limit_cycle(res, "vol.port.p", t_from=0.8)
    assert lc.kind == "sustained" and lc.sustained
    assert lc.period == pytest.approx(ex.VDP_PERIOD_MU1 / (2 * math.pi * F0), rel=2e-3)
    assert lc.amplitude == pytest.approx(ex.VDP_AMPLITUDE_MU1 * 1e5, rel=5e-3)
    assert lc.mean == pytest.approx(50e5, abs=0.02e5)
    assert lc.n_cycles >= 8 and lc.period_spread < 1e-3
    assert "sustained" in str(lc)


def test_growing_oscillation_out_of_the_unstable_focus():
    mu = 0.2                                      # slow growth: amplitude x exp(pi mu / sqrt(1 - mu^2/4)) per cycle
    sys_ = hn.compile(ex.van_der_pol_circuit(f0=F0, mu=mu))
    res = hn.simulate(sys_, 0.5, n_points=5001, start={"vol.port.p": 50e5 + 1e3})
    lc = an.detect_limit_cycle(res, "vol.port.p", n_cycles=3)
    assert lc.kind == "growing"
    assert lc.growth_per_cycle == pytest.approx(math.exp(math.pi * mu / math.sqrt(1 - mu * mu / 4)), rel=0.05)
    assert lc.period == pytest.approx(1 / (F0 * math.sqrt(1 - mu * mu / 4)), rel=0.02)
    assert lc.growth_rate == pytest.approx(mu / 2 * 2 * math.pi * F0, rel=0.05)


def test_damped_oscillation_is_decaying_and_steady_is_none():
    sys_ = hn.compile(ex.mass_spring_damper_circuit(m=1.0, c=1e4, d=4.0))
    res = hn.simulate(sys_, 1.5, n_points=6001, start={"mass.a.s": 1e-3})
    lc = an.detect_limit_cycle(res, "mass.a.s")
    assert lc.kind == "decaying"
    # amplitude ratio per cycle exp(-zeta*omega_n*T_d)
    wd = math.sqrt(1e4 - 4.0)
    assert lc.period == pytest.approx(2 * math.pi / wd, rel=1e-3)
    assert lc.growth_per_cycle == pytest.approx(math.exp(-2.0 * 2 * math.pi / wd), rel=1e-2)
    assert lc.growth_rate == pytest.approx(-2.0, rel=1e-2)
    steady = an.detect_limit_cycle((res.t, np.full_like(res.t, 3.0)), "const")
    assert steady.kind == "none" and "constant" in steady.message
    mono = an.detect_limit_cycle((res.t, np.exp(-res.t)), "exp")
    assert mono.kind == "none"
