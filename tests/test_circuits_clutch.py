"""Clutch actuation (thesis chapter 4): fill, kiss point, pressure build-up, effect of the notch type."""
from __future__ import annotations

import numpy as np
import pytest

import hydronet as hn
from hydronet.circuits.clutch_actuation import CLUTCH_DEFAULTS, demand_profile, shift_metrics


@pytest.fixture(scope="module")
def runs():
    out = {}
    for g in ("rectangular", "triangular", "circular"):
        system = hn.compile(hn.circuits.get("clutch_actuation", geometry=g))
        out[g] = (system, hn.simulate(system, 0.6, n_points=2401, rtol=1e-7, atol=1e-9))
    return out


def test_fill_reaches_kiss_point_and_pressure_follows_demand(runs):
    system, res = runs["triangular"]
    m = shift_metrics(res)
    v = {k: d[0] for k, d in CLUTCH_DEFAULTS.items()}
    # the kiss point needs at least the spring force at the fill stroke
    p_kiss_min = 1e5 + (v["F_K0"] + v["c_K"] * v["x_fill"]) / v["A_K"]
    assert m.kiss_pressure >= p_kiss_min
    # filling A_K*x_fill = 10 cm^3 with a pump of V_g*n = 0.32 l/s cannot take less than 31 ms
    assert v["A_K"] * v["x_fill"] / (v["V_g"] * v["n"]) <= m.fill_time < 0.1
    # at the end the valve's force balance sets the clutch pressure: A_F*(p - p_T) = F_M - F0 - c*x
    x_end = res.final("valve.x")
    p_demand = 1e5 + (v["F_full"] - 20.0 - 5000.0 * x_end) / 5e-5
    assert res.final("clutch.p_K") == pytest.approx(p_demand, rel=0.02)
    # the main regulator holds the line near its set pressure once the clutch is full
    line = res["line.port.p"][res.t > 0.3]
    assert np.all(np.abs(line - v["p_line"]) < 0.15 * v["p_line"])


def test_fill_volume_balance(runs):
    """Volume delivered through the feed orifice = piston displacement + oil compression."""
    system, res = runs["triangular"]
    t, q = res.t, res["feed.a.q"]
    delivered = np.concatenate([[0.0], np.cumsum(0.5 * (q[1:] + q[:-1]) * np.diff(t))])
    A_K, V_K0 = CLUTCH_DEFAULTS["A_K"][0], 5e-5
    p, x = res["clutch.p_K"], res["clutch.x_K"]
    E = 1.65e9 + 9.558 * p
    # compression: integral of (V/E) dp, trapezoidal along the run
    V = V_K0 + A_K * x
    dp = np.diff(p)
    compressed = np.concatenate([[0.0], np.cumsum(0.5 * (V[1:] / E[1:] + V[:-1] / E[:-1]) * dp)])
    stored = A_K * x + compressed
    assert np.max(np.abs(delivered - stored)) < 2e-3 * A_K * CLUTCH_DEFAULTS["x_fill"][0] * 10


def test_notch_type_changes_the_kiss_overshoot(runs):
    metrics = {g: shift_metrics(r) for g, (_, r) in runs.items()}
    over = {g: m.overshoot for g, m in metrics.items()}
    # all three fill in about the same time (the edge is fully open during the pulse) ...
    fills = [m.fill_time for m in metrics.values()]
    assert np.ptp(fills) < 0.2 * np.mean(fills)
    # ... but the pressure overshoot at the kiss point depends on the notch type
    assert max(over.values()) - min(over.values()) > 0.1 * np.mean(list(over.values()))
    assert all(o > 0 for o in over.values())


def test_demand_profile_is_fill_plateau_ramp():
    v = {k: d[0] for k, d in CLUTCH_DEFAULTS.items()}
    t, f = demand_profile(v)
    assert np.all(np.diff(t) > 0)
    assert f[2] == v["F_fill"] and f[4] == v["F_plateau"] and f[-1] == v["F_full"]
    with pytest.raises(hn.errors.ParameterError, match="did you mean: A_K"):
        hn.circuits.get("clutch_actuation", A_k=1.0)
