"""Air release and cavitation in the default fluid: the law, its joins, and volumes drained below
atmospheric pressure (issue 11 item 1; fluid-power.md "Fluid: air and cavitation")."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import quad

import hydronet as hn
from hydronet.components import FlowSource, Fluid, Volume
from hydronet.errors import ParameterError, SolverError
from hydronet.solvers.operating_range import CavitationWarning

F = Fluid()


@given(st.floats(1e5, 5e7))
def test_above_release_the_thesis_law_holds_exactly(p):
    assert F.bulk_modulus(p) == F.E0 + F.Kp * p
    assert F.released_gas(p) == 0.0


def test_join_at_the_release_pressure_is_smooth():
    """E(p) and dE/dp are continuous at p_release: the added compliance grows as (p_release - p)^2."""
    pr = F.p_release
    assert F.bulk_modulus(pr - 1.0) == pytest.approx(F.bulk_modulus(pr + 1.0), rel=1e-7)
    c = [F.release_compliance(pr - d) for d in (1.0, 2.0, 4.0)]
    assert c[1] / c[0] == pytest.approx(4.0, rel=1e-3) and c[2] / c[1] == pytest.approx(4.0, rel=1e-3)
    assert F.release_compliance(pr) == 0.0


def test_modulus_falls_monotonically_towards_the_vapour_pressure():
    ps = np.geomspace(F.p_vap * 1.2, F.p_release * 0.999, 200)
    e = np.array([F.bulk_modulus(p) for p in ps])
    assert np.all(np.diff(e) > 0)
    assert e[0] < 1e-5 * (F.E0 + F.Kp * ps[0])            # orders of magnitude softer near p_vap
    assert F.released_gas(F.p_vap * 1.01) > 1.0            # more gas than oil near the floor


@given(st.floats(2e3, 9.9e4))
@settings(max_examples=30)
def test_compliance_is_the_derivative_of_the_released_gas(p):
    """release_compliance = -d ln(1 + phi)/dp (central difference of the closed form phi)."""
    h = 1e-3 * (p - F.p_vap)
    d = (math.log1p(F.released_gas(p + h)) - math.log1p(F.released_gas(p - h))) / (2 * h)
    assert F.release_compliance(p) == pytest.approx(-d, rel=1e-5)


def test_release_pressure_must_exceed_vapour_pressure():
    c = hn.Circuit("bad_fluid", fluid=Fluid(p_release=500.0))
    c.add("vol", Volume())
    with pytest.raises(ParameterError, match="p_release"):
        hn.compile(c)


def _sink(fluid: Fluid | None = None, q: float = -1e-5, V: float = 1e-4) -> hn.System:
    c = hn.Circuit("sink", **({"fluid": fluid} if fluid is not None else {}))
    v = c.add("vol", Volume(V=V, p0=1e5))
    s = c.add("sink", FlowSource(q=q))
    c.connect(s.port, v.port)
    return hn.compile(c)


@pytest.fixture(scope="module")
def sink() -> hn.System:
    return _sink()


def test_flow_sink_on_closed_volume_follows_the_capacitance_integral(sink):
    """V * integral_p^p0 dp'/E(p') = |q| t: the pressure at each time from the closed-form law."""
    times = np.array([0.0, 0.01, 0.1, 1.0, 10.0])
    r = hn.simulate(sink, t_end=10.0, rtol=1e-8, atol=1e-10, t_eval=times)
    V, q = 1e-4, 1e-5
    for t_k, p_k in zip(times[1:], r["vol.port.p"][1:]):
        drained = V * quad(lambda p: 1.0 / F.bulk_modulus(p), p_k, 1e5, points=[0.99e5, 5e4, 1e4], limit=200)[0]
        assert drained == pytest.approx(q * t_k, rel=2e-3)


def test_flow_sink_ends_near_vapour_pressure_not_below_vacuum(sink):
    """Drained by twice its volume, the volume sits just above p_vap (it used to reach -157 bar)."""
    r = hn.simulate(sink, t_end=20.0)
    p = r["vol.port.p"]
    assert p.min() > F.p_vap
    assert p[-1] < 3 * F.p_vap
    assert np.all(np.diff(p) <= 0)


def test_draining_more_than_the_floor_holds_is_refused_clearly(sink):
    with pytest.raises(SolverError, match=r"vol\.port\.p.*vapour pressure.*draws more fluid"):
        hn.simulate(sink, t_end=200.0)


def test_turned_off_the_pressure_goes_below_vacuum_with_a_warning():
    system = _sink(Fluid(air_release=0.0))
    with pytest.warns(CavitationWarning, match="below vacuum"):
        r = hn.simulate(system, t_end=1.0)
    # without gas the oil alone: E0 + Kp*p, so p(t) from V/E dp/dt = q in closed form
    V, q, E0, Kp = 1e-4, -1e-5, F.E0, F.Kp
    p_exact = ((E0 + Kp * 1e5) * math.exp(Kp * q * 1.0 / V) - E0) / Kp
    assert r["vol.port.p"][-1] == pytest.approx(p_exact, rel=1e-4)
    assert p_exact < 0


def test_gas_release_is_a_tunable_parameter(sink):
    """Turning the law off by a parameter value works without recompiling."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CavitationWarning)
        r = hn.simulate(sink, t_end=1.0, params={"fluid.air_release": 0.0})
    assert r["vol.port.p"][-1] < 0


def test_heavy_cylinder_reversal_stays_above_vapour_pressure():
    """A 2 t load on the cylinder drive stopped and reversed by a closed-centre valve: the
    chamber the piston runs away from cavitates at p_vap instead of going to -290 bar absolute,
    and the rod retracts no faster on average than the pump can fill the rod side (Q/A_rod)."""
    from hydronet.circuits.cylinder_drive import _settings, cylinder_drive, drive_metrics
    settings = dict(m_load=2000.0, sigma=200.0, t_ramp=0.005)
    c = cylinder_drive(**settings)
    r = hn.simulate(hn.compile(c), 1.1, n_points=2201)
    p_min = min(r["cylinder.p_A"].min(), r["cylinder.p_B"].min())
    assert F.p_vap < p_min < F.p_release                    # it does cavitate, and stays physical
    m = drive_metrics(r, _settings(settings))
    assert 0 < m.retract_speed <= 1.01 * m.retract_expected
    c_off = cylinder_drive(**settings)
    c_off.fluid = Fluid(air_release=0.0)
    with pytest.warns(CavitationWarning):
        r_off = hn.simulate(hn.compile(c_off), 1.1, n_points=2201)
    assert r_off["cylinder.p_A"].min() < -1e6               # the old behaviour: far below vacuum
