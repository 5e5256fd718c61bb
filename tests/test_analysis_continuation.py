"""Natural-parameter continuation of steady states."""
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
    br = an.follow_branch(sys_, "src.q", q, start={"vol.port.p": 1e5 - 3e5},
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
