"""Directional valves (hydronet.components.directional): the datasheet law at sample points, centre
types, symmetry, the regularized root, spool dynamics against the analytic step response, 4/2 and
3/2 positions, conservation of flow."""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from component_helpers import evaluate, sensitivity

import hydronet as hn
from hydronet.components import PressureSource, Step
from hydronet.components.directional import (DirectionalValve32, DirectionalValve42, DirectionalValve43,
                                              ProportionalValve43, ServoValve43)
from hydronet.errors import ParameterError

Q_NOM = 40.0 / 60000.0          # default rating: 40 l/min per edge ...
DP_NOM = 35e5                   # ... at 35 bar
EDGES = ("q_PA", "q_BT", "q_PB", "q_AT")
P_DEFAULT = {"P.p": 101e5, "A.p": 51e5, "B.p": 31e5, "T.p": 1e5}


def bench(valve, ports: str = "PTAB") -> hn.System:
    """``valve`` ("v") with a pressure source on every port (P, T, A, B at P_DEFAULT)."""
    c = hn.Circuit("dv_bench")
    v = c.add("v", valve)
    for port in ports:
        src = c.add(port, PressureSource(p=P_DEFAULT[f"{port}.p"]))
        c.connect(src.port, getattr(v, port))
    return hn.compile(c)


@functools.lru_cache(maxsize=None)
def system(cls=DirectionalValve43, **opts) -> hn.System:
    ports = "PAT" if cls is DirectionalValve32 else "PTAB"
    return bench(cls(**opts), ports)


def flows(s: hn.System, x: float, pressures: dict | None = None, params: dict | None = None) -> dict[str, float]:
    params = {**(pressures or {}), **(params or {})}
    names = [n for n in ("q_PA", "q_BT", "q_PB", "q_AT", "q_PT", "P.q", "T.q", "A.q", "B.q")
             if f"v.{n}" in s.outputs]
    return {n: evaluate(s, f"v.{n}", params, {"v.u": x}) for n in names}


def root(dp: float) -> float:
    return math.copysign(math.sqrt(abs(dp)), dp)


def reg(dp: float, dp_t: float = 1e3) -> float:
    return dp / (dp * dp + dp_t * dp_t + 1e-6) ** 0.25


# ---- the datasheet law -------------------------------------------------------------------------


@pytest.mark.parametrize("x", [0.1, 0.25, 0.5, 0.8, 1.0])
@pytest.mark.parametrize("p_P, p_A", [(36e5, 1e5), (101e5, 51e5), (211e5, 11e5)])
def test_servo_valve_passes_q_nom_x_sqrt_dp_over_dp_nom(x, p_P, p_A):
    """Zero lap: q = Q_nom*(x/x_max)*sqrt(dp/dp_nom) on P -> A and B -> T at +x, P -> B and A -> T at -x."""
    s = system(ServoValve43, spool="signal")
    pr = {"P.p": p_P, "A.p": p_A, "B.p": p_A, "T.p": 1e5}
    f = flows(s, x, pr)
    assert f["q_PA"] == pytest.approx(Q_NOM * x * math.sqrt((p_P - p_A) / DP_NOM), rel=1e-6)
    assert f["q_BT"] == pytest.approx(Q_NOM * x * math.sqrt((p_A - 1e5) / DP_NOM), rel=1e-6)
    assert f["q_PB"] == 0.0 and f["q_AT"] == 0.0
    # exactly the regularized root: q = Q_nom*x*reg_root(dp, dp_t)/sqrt(dp_nom)
    assert f["q_PA"] == pytest.approx(Q_NOM * x * reg(p_P - p_A) / math.sqrt(DP_NOM), rel=1e-12)
    g = flows(s, -x, pr)
    assert g["q_PB"] == pytest.approx(f["q_PA"], rel=1e-12) and g["q_AT"] == pytest.approx(f["q_BT"], rel=1e-12)
    assert g["q_PA"] == 0.0 and g["q_BT"] == 0.0


def test_rating_is_q_nom_at_dp_nom_whatever_the_fluid():
    s = system(ServoValve43, spool="signal")
    pr = {"P.p": 1e5 + DP_NOM, "A.p": 1e5, "B.p": 1e5 + DP_NOM, "T.p": 1e5}
    for rho, alpha in ((850.0, 0.6), (1000.0, 0.7), (870.0, 0.61)):
        f = flows(s, 1.0, pr, {"fluid.rho": rho, "fluid.alpha_d": alpha})
        assert f["q_PA"] == pytest.approx(Q_NOM, rel=1e-6) and f["q_BT"] == pytest.approx(Q_NOM, rel=1e-6)


@pytest.mark.parametrize("lap", [0.0, 0.1, 0.25])
def test_overlap_is_a_dead_band_and_full_stroke_still_gives_q_nom(lap):
    s = system(DirectionalValve43)
    laps = {f"v.lap_{e}": lap for e in ("PA", "PB", "AT", "BT")}
    dp = 101e5 - 51e5
    for x in (0.0, 0.5 * lap, 0.99 * lap, lap + 0.1, 0.6, 1.0, 1.3):
        q = flows(s, x, params=laps)["q_PA"]
        opening = min(max((x - lap) / (1 - lap), 0.0), 1.0)       # saturates on the stop beyond x = 1
        assert q == pytest.approx(Q_NOM * opening * reg(dp) / math.sqrt(DP_NOM), rel=1e-12, abs=0.0)


def test_geometry_sizing_is_the_orifice_law_of_the_area_gradient():
    s = system(DirectionalValve43, sizing="geometry")
    w, x_max, alpha, rho = 0.015, 4e-4, 0.65, 850.0
    params = {"v.w": w, "v.x_max": x_max, "v.alpha_d": alpha, "v.lap_PA": 0.0, "v.lap_BT": 0.0}
    for x in (0.2, 0.7, 1.0):
        f = flows(s, x, params=params)
        area = w * x_max * x
        assert f["q_PA"] == pytest.approx(alpha * area * math.sqrt(2 * 50e5 / rho), rel=1e-6)
        assert f["q_BT"] == pytest.approx(alpha * area * math.sqrt(2 * 30e5 / rho), rel=1e-6)


def test_regularized_root_is_continuous_odd_and_finite_sloped_at_zero_drop():
    s = system(ServoValve43, spool="signal")
    x, p_A = 0.5, 51e5
    qs = []
    for dp in (-1e4, -1e3, -10.0, -1e-3, 0.0, 1e-3, 10.0, 1e3, 1e4):
        qs.append(flows(s, x, {"P.p": p_A + dp, "A.p": p_A})["q_PA"])
    qs = np.array(qs)
    assert np.allclose(qs, -qs[::-1], rtol=1e-12, atol=0)           # odd in dp
    assert qs[4] == 0.0 and np.all(np.diff(qs) > 0)                 # monotonic through 0
    # slope at dp = 0: Q_nom*x/sqrt(dp_nom)/sqrt(dp_t), finite (the exact root has an infinite one)
    slope = sensitivity(s, "v.q_PA", "P.p", {"P.p": p_A, "A.p": p_A}, {"v.u": x})
    assert slope == pytest.approx(Q_NOM * x / math.sqrt(DP_NOM) / math.sqrt(1e3), rel=1e-6)
    # no jump across dp = 0: within +-1 mPa the flow is the linear (laminar) law
    assert qs[5] == pytest.approx(slope * 1e-3, rel=1e-6) and qs[3] == pytest.approx(-slope * 1e-3, rel=1e-6)
    # far from dp_t it is the square-root law (relative error (dp_t/dp)^2/4)
    assert qs[-1] == pytest.approx(Q_NOM * x * math.sqrt(1e4 / DP_NOM), rel=0.0026)


# ---- centre types ------------------------------------------------------------------------------

OPEN_AT_CENTRE = {"closed": set(), "open": {"q_PA", "q_BT", "q_PB", "q_AT"}, "tandem": {"q_PT"},
                  "float": {"q_AT", "q_BT"}}


@pytest.mark.parametrize("centre", sorted(OPEN_AT_CENTRE))
def test_centre_types_open_and_closed_edges_at_x_0(centre):
    s = system(DirectionalValve43, centre=centre)
    f = flows(s, 0.0)
    edges = {k: v for k, v in f.items() if k.startswith("q_")}
    for name, q in edges.items():
        if name in OPEN_AT_CENTRE[centre]:
            assert q > 1e-5, (name, q)
        else:
            assert q == 0.0, (name, q)
    if centre == "tandem":
        # the centre path is fully open at x = 0: Q_nom*sqrt(dp/dp_nom) P -> T, closed at |x| >= x_centre
        assert f["q_PT"] == pytest.approx(Q_NOM * math.sqrt(100e5 / DP_NOM), rel=1e-6)
        assert flows(s, 0.15)["q_PT"] == 0.0 and flows(s, -0.2)["q_PT"] == 0.0
        assert flows(s, 0.075)["q_PT"] == pytest.approx(0.5 * f["q_PT"], rel=1e-12)
    if centre == "open":
        # underlap 0.1: each edge is open 0.1/1.1 at the centre
        assert f["q_PA"] == pytest.approx(Q_NOM * (0.1 / 1.1) * math.sqrt(50e5 / DP_NOM), rel=1e-6)


@pytest.mark.parametrize("centre", sorted(OPEN_AT_CENTRE))
def test_every_centre_is_the_same_valve_at_full_stroke(centre):
    ref = flows(system(ServoValve43, spool="signal"), 1.0)
    f = flows(system(DirectionalValve43, centre=centre), 1.0)
    for name in EDGES:
        assert f[name] == pytest.approx(ref[name], rel=1e-12, abs=0.0)


@pytest.mark.parametrize("centre", sorted(OPEN_AT_CENTRE))
def test_p_to_a_at_plus_x_mirrors_p_to_b_at_minus_x(centre):
    s = system(DirectionalValve43, centre=centre)
    pr = {"A.p": 41e5, "B.p": 41e5}
    for x in (0.05, 0.12, 0.3, 0.75, 1.0):
        plus, minus = flows(s, x, pr), flows(s, -x, pr)
        assert plus["q_PA"] == pytest.approx(minus["q_PB"], rel=1e-14, abs=0.0)
        assert plus["q_BT"] == pytest.approx(minus["q_AT"], rel=1e-14, abs=0.0)
        assert plus["A.q"] == pytest.approx(minus["B.q"], rel=1e-14, abs=0.0)
        assert plus["P.q"] == pytest.approx(minus["P.q"], rel=1e-14) and plus["T.q"] == pytest.approx(minus["T.q"], rel=1e-14)


@pytest.mark.parametrize("cls, opts", [(DirectionalValve43, {"centre": "closed"}), (DirectionalValve43, {"centre": "open"}),
                                       (DirectionalValve43, {"centre": "tandem"}), (DirectionalValve43, {"centre": "float"}),
                                       (ServoValve43, {"spool": "signal"}), (DirectionalValve42, {}),
                                       (DirectionalValve32, {})])
def test_flow_is_conserved_at_every_spool_position(cls, opts):
    s = system(cls, **opts)
    for x in np.linspace(-1.2, 1.2, 13):
        f = flows(s, float(x))
        ports = [f[k] for k in ("P.q", "T.q", "A.q", "B.q") if k in f]
        assert abs(sum(ports)) <= 1e-15 * max(abs(p) for p in ports) + 1e-20
        # and each port is the sum of its edges
        assert f["P.q"] == pytest.approx(f["q_PA"] + f.get("q_PB", 0.0) + f.get("q_PT", 0.0), rel=1e-14, abs=1e-20)


def test_centre_leakage_is_laminar():
    s = system(DirectionalValve43)
    G = 2e-13
    f = flows(s, 0.0, params={"v.G_leak": G})
    assert f["q_PA"] == pytest.approx(G * 50e5, rel=1e-12) and f["q_AT"] == pytest.approx(G * 50e5, rel=1e-12)
    assert f["q_PB"] == pytest.approx(G * 70e5, rel=1e-12) and f["q_BT"] == pytest.approx(G * 30e5, rel=1e-12)


# ---- two-position valves -----------------------------------------------------------------------


def test_four_two_valve_positions():
    s = system(DirectionalValve42)
    rest, on = flows(s, 0.0), flows(s, 1.0)
    assert rest["q_PA"] == 0.0 and rest["q_BT"] == 0.0
    assert rest["q_PB"] == pytest.approx(Q_NOM * math.sqrt(70e5 / DP_NOM), rel=1e-6)
    assert rest["q_AT"] == pytest.approx(Q_NOM * math.sqrt(50e5 / DP_NOM), rel=1e-6)
    assert on["q_PB"] == 0.0 and on["q_AT"] == 0.0
    assert on["q_PA"] == pytest.approx(Q_NOM * math.sqrt(50e5 / DP_NOM), rel=1e-6)
    # zero laps: all closed at the crossover, half open a quarter of the stroke either side
    assert all(v == 0.0 for k, v in flows(s, 0.5).items() if k.startswith("q_"))
    assert flows(s, 0.75)["q_PA"] == pytest.approx(0.5 * on["q_PA"], rel=1e-12)


def test_three_two_valve_positions():
    s = system(DirectionalValve32)
    rest, on = flows(s, 0.0), flows(s, 1.0)
    assert rest["q_PA"] == 0.0 and rest["q_AT"] == pytest.approx(Q_NOM * math.sqrt(50e5 / DP_NOM), rel=1e-6)
    assert on["q_AT"] == 0.0 and on["q_PA"] == pytest.approx(Q_NOM * math.sqrt(50e5 / DP_NOM), rel=1e-6)
    assert on["A.q"] == pytest.approx(-on["q_PA"], rel=1e-14) and rest["A.q"] == pytest.approx(rest["q_AT"], rel=1e-14)


# ---- spool dynamics ----------------------------------------------------------------------------


def step_response(t: np.ndarray, w: float, zeta: float) -> np.ndarray:
    """Unit step response of x'' = w^2 (1 - x) - 2 zeta w x' from rest."""
    if zeta < 1:
        wd = w * math.sqrt(1 - zeta ** 2)
        return 1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t))
    if zeta == 1:
        return 1 - np.exp(-w * t) * (1 + w * t)
    r1, r2 = -w * (zeta - math.sqrt(zeta ** 2 - 1)), -w * (zeta + math.sqrt(zeta ** 2 - 1))
    return 1 + (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r1 - r2)


@pytest.fixture(scope="module")
def spool_system():
    c = hn.Circuit("spool_step")
    v = c.add("v", ProportionalValve43())
    cmd = c.add("cmd", Step(offset=0.0, height=0.8, t0=0.01))
    for port in "PTAB":
        src = c.add(port, PressureSource(p=P_DEFAULT[f"{port}.p"]))
        c.connect(src.port, getattr(v, port))
    c.connect(cmd.y, v.u)
    return hn.compile(c)


@pytest.mark.parametrize("f_v, zeta", [(30.0, 0.8), (60.0, 0.3), (20.0, 1.0), (10.0, 2.0)])
def test_spool_step_response_is_the_second_order_solution(spool_system, f_v, zeta):
    w = 2 * math.pi * f_v
    t = np.linspace(0.0, 0.2, 2001)
    res = hn.simulate(spool_system, 0.2, params={"v.w_v": w, "v.zeta_v": zeta}, t_eval=t, rtol=1e-10, atol=1e-12)
    expected = np.where(t >= 0.01, 0.8 * step_response(np.maximum(t - 0.01, 0.0), w, zeta), 0.0)
    assert np.max(np.abs(res["v.x"] - expected)) < 1e-6
    # the flow follows the spool: the A port is fed as the P -> A edge opens past the 10 % overlap
    x = res["v.x"]
    q = Q_NOM * np.clip((x - 0.1) / 0.9, 0.0, 1.0) * reg(50e5) / math.sqrt(DP_NOM)
    assert np.allclose(res["v.q_PA"], q, rtol=1e-9, atol=1e-15)


def test_servo_valve_defaults_are_faster_than_the_proportional_valve():
    servo, prop = ServoValve43(), ProportionalValve43()
    assert servo.w_v == pytest.approx(2 * math.pi * 120) and prop.w_v == pytest.approx(2 * math.pi * 30)
    assert all(getattr(servo, f"lap_{e}") == 0.0 for e in ("PA", "PB", "AT", "BT"))


# ---- bad input ---------------------------------------------------------------------------------


def test_lap_of_a_full_stroke_is_refused_naming_the_parameter():
    s = system(DirectionalValve43)
    with pytest.raises(ParameterError, match="lap_PA"):
        s.param_vector({"v.lap_PA": 1.0})


def test_unknown_centre_is_refused():
    with pytest.raises(ParameterError, match="centre must be one of"):
        DirectionalValve43(centre="Y")
    with pytest.raises(ParameterError, match="Q_nom"):
        system(DirectionalValve43).param_vector({"v.Q_nom": 0.0})
