"""Control-edge components (reference section 2): closed forms, continuity, monotonic opening,
flow reversal, finite Jacobians, mass conservation, bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest
from component_helpers import GAMMA, evaluate, integral, ode_jacobian, sensitivity, storage, two_port_bench

import hydronet as hn
from hydronet.components import (CircularEdge, Fluid, Orifice, PressureSource, Ramp, RectangularEdge, Tank,
                                 TriangularEdge, Volume)
from hydronet.errors import ParameterError

U, D, A4, B4, R, DR, ETA, N = 5e-4, 0.01, 0.002, 0.002, 0.001, 15e-6, 0.01, 4
B = math.pi * D
DP = 20e5
EDGES = {"rectangular": RectangularEdge, "triangular": TriangularEdge, "circular": CircularEdge}


def bench(kind: str, **opts) -> hn.System:
    return hn.compile(two_port_bench(EDGES[kind](**opts)))


def q_at(system: hn.System, x: float, dp: float = DP, path: str = "dut.a.q") -> float:
    return evaluate(system, path, {"pos.s0": x, "pa.p": 1e5 + dp, "pb.p": 1e5})


# ---- independent closed forms of the reference (thesis) equations -------------------------


def series_textbook(dp, A_TL, l_LL, b_LL):
    """q_L = -K*l + sqrt(G*dp + (K*l)^2), the textbook form of eq. (2.1)."""
    G = (GAMMA * A_TL) ** 2
    K = 6 * G * ETA / (b_LL * DR ** 3)
    return -K * l_LL + math.sqrt(G * dp + (K * l_LL) ** 2)


def a_seg(s):
    c = math.sqrt(s * (2 * R - s))
    return 0.5 * math.pi * R ** 2 + (s - R) * c - R ** 2 * math.asin((R - s) / R)


def test_thesis_figure_values_at_half_a_millimetre_past_the_overlap():
    # reference 2.6: x = 1 mm, dp = 20 bar, n_N = 4, gamma_F = 0.029104
    expected = {"rectangular": 6.468e-4, "triangular": 2.181e-5, "circular": 1.015e-4}
    for kind, q_ref in expected.items():
        assert q_at(bench(kind), 1e-3) == pytest.approx(q_ref, rel=1e-3), kind


def test_ideal_edges_follow_the_closed_forms():
    sq = math.sqrt(DP)
    rect, tri, circ = (bench(k, leakage=False) for k in ("rectangular", "triangular", "circular"))
    for s in (1e-5, 3e-4, 1.7e-3):
        assert q_at(rect, U + s) == pytest.approx(GAMMA * B * s * sq, rel=1e-6)
    for s in (2e-4, 1.5e-3):              # inside the notch
        assert q_at(tri, U + s) == pytest.approx(0.5 * GAMMA * N * A4 / B4 * s ** 2 * sq, rel=1e-6)
    for s in (2.5e-3, 4e-3):              # past the notch: full edge plus notch area
        assert q_at(tri, U + s) == pytest.approx(GAMMA * (B * (s - B4) + 0.5 * N * A4 * B4) * sq, rel=1e-6)
    for s in (1e-4, 0.9e-3, 1.6e-3):
        assert q_at(circ, U + s) == pytest.approx(N * GAMMA * a_seg(s) * sq, rel=1e-6)
    assert q_at(circ, U + 3e-3) == pytest.approx(N * GAMMA * math.pi * R ** 2 * sq, rel=1e-6)
    for sys_ in (rect, tri, circ):        # covered: no flow at all
        assert q_at(sys_, U - 1e-4) == 0.0


def test_leakage_edges_follow_the_closed_forms():
    sq = math.sqrt(DP)
    rect, tri, circ = (bench(k) for k in ("rectangular", "triangular", "circular"))
    # rectangular, eq. (2.7): covered -> gap l_LL = -s in series with A_TL = b*dr; open -> truncated cone
    for s in (-4e-4, -5e-5):
        assert q_at(rect, U + s) == pytest.approx(series_textbook(DP, B * DR, -s, B), rel=1e-6)
    assert q_at(rect, U + 2e-4) == pytest.approx(GAMMA * B * math.hypot(2e-4, DR) * sq, rel=1e-6)
    # triangular, eqs. (2.9)-(2.14)
    w = N * A4
    s = -3e-4
    l_ll = ((B - w) * (B4 - s) + w * (B4 / 2 - s)) / B
    assert q_at(tri, U + s) == pytest.approx(series_textbook(DP, B * DR, l_ll, B), rel=1e-6)
    s = 8e-4
    b_ll = B - N * A4 / B4 * s
    l_ll = (B4 - s) * (B - 0.5 * w * (1 + s / B4)) / b_ll
    a_vo = 0.5 * N * A4 / B4 * s * math.hypot(s, DR)
    assert q_at(tri, U + s) == pytest.approx(series_textbook(DP, b_ll * DR, l_ll, b_ll) + GAMMA * a_vo * sq,
                                             rel=1e-6)
    s = 2.6e-3
    a_vo = 0.5 * w * math.hypot(B4, DR) + w * (s - B4) + (B - w) * math.hypot(s - B4, DR)
    assert q_at(tri, U + s) == pytest.approx(GAMMA * a_vo * sq, rel=1e-6)
    # circular, eqs. (2.17)-(2.23) with the reference's corrected factors, per notch times n_N
    s = -2e-4
    assert q_at(circ, U + s) == pytest.approx(N * series_textbook(DP, 2 * R * DR, R - s - math.pi * R / 4, 2 * R),
                                              rel=1e-6)
    s = 0.4e-3
    c = math.sqrt(s * (2 * R - s))
    b_ll = 2 * (R - c)
    l_ll = (2 * (s - R) * c + 2 * R ** 2 * math.asin(c / R) - 4 * R * (s - R) - math.pi * R ** 2) / (4 * (R - c))
    a_vo = a_seg(s) * math.hypot(s, DR) / s
    expected = N * (series_textbook(DP, b_ll * DR, l_ll, b_ll) + GAMMA * a_vo * sq)
    assert q_at(circ, U + s) == pytest.approx(expected, rel=1e-6)
    s = 1.5e-3
    assert q_at(circ, U + s) == pytest.approx(N * GAMMA * a_seg(s) * math.hypot(s, DR) / s * sq, rel=1e-6)


@pytest.mark.parametrize("kind, joints", [("rectangular", [0.0]), ("triangular", [0.0, B4]),
                                          ("circular", [0.0, R, 2 * R])])
def test_flow_is_continuous_where_regimes_meet(kind, joints):
    system = bench(kind)
    for s in joints:
        left, right = q_at(system, U + s - 1e-12), q_at(system, U + s + 1e-12)
        assert left > 0
        assert abs(right - left) < 1e-4 * left, (kind, s, left, right)
    # the ideal law is continuous at the opening too: zero flow there
    ideal = bench(kind, leakage=False)
    assert q_at(ideal, U + 1e-12) < 1e-9 * q_at(ideal, U + 1e-3)


@pytest.mark.parametrize("kind", list(EDGES))
@pytest.mark.parametrize("leakage", [True, False])
def test_opening_is_monotonic_in_x(kind, leakage):
    system = bench(kind, leakage=leakage)
    xs = np.linspace(-2e-3, 4e-3, 241)
    q = np.array([q_at(system, x) for x in xs])
    assert np.all(np.diff(q) >= -1e-12 * q.max())
    assert q[-1] > 100 * max(q[0], 1e-300) or q[0] == 0.0
    # the other opening direction is the mirror image: x -> -x
    mirror = bench(kind, leakage=leakage, direction=-1)
    for x, qx in zip(xs[::40], q[::40]):
        assert q_at(mirror, -x) == pytest.approx(qx, rel=1e-12, abs=1e-300)


@pytest.mark.parametrize("kind", list(EDGES))
def test_flow_reverses_with_the_pressure_difference(kind):
    system = bench(kind)
    for x in (-1e-3, U, 7e-4, 1.4e-3, 3e-3):
        for dp in (1.0, 5e2, 3e4, 20e5):
            fwd = evaluate(system, "dut.a.q", {"pos.s0": x, "pa.p": 1e5 + dp, "pb.p": 1e5})
            rev = evaluate(system, "dut.a.q", {"pos.s0": x, "pa.p": 1e5, "pb.p": 1e5 + dp})
            assert fwd > 0
            assert rev == pytest.approx(-fwd, rel=1e-12)
    # sign convention: q enters at a and leaves at b; the edge exerts no force on the spool
    params = {"pos.s0": 1e-3}
    assert evaluate(system, "dut.b.q", params) == pytest.approx(-evaluate(system, "dut.a.q", params))
    assert evaluate(system, "pos.flange.f", params) == 0.0


@pytest.mark.parametrize("kind", list(EDGES))
@pytest.mark.parametrize("leakage", [True, False])
def test_jacobian_is_finite_at_zero_pressure_drop_and_at_the_opening(kind, leakage):
    system = bench(kind, leakage=leakage)
    for x in (U - 1e-4, U, U + 1e-4):
        for dp in (0.0, 1e5):
            params = {"pos.s0": x, "pa.p": 1e5 + dp, "pb.p": 1e5}
            dq_dp = sensitivity(system, "dut.a.q", "pa.p", params)
            dq_dx = sensitivity(system, "dut.a.q", "pos.s0", params)
            assert math.isfinite(dq_dp) and math.isfinite(dq_dx), (x, dp, dq_dp, dq_dx)
            assert dq_dp >= 0
    # laminar at dp = 0: the open edge's conductance is gamma*A/sqrt(dp_t), finite and positive
    g0 = sensitivity(system, "dut.a.q", "pa.p", {"pos.s0": U + 1e-3, "pa.p": 1e5, "pb.p": 1e5})
    assert 0 < g0 < 1e-6


def test_compiled_system_has_a_finite_jacobian_where_the_edge_opens():
    # volume fed through a signal-driven edge, at the same pressure as the source (dp = 0)
    c = hn.Circuit("fed")
    src = c.add("src", PressureSource(p=30e5))
    edge = c.add("edge", TriangularEdge(position="signal"))
    vol = c.add("vol", Volume(V=1e-5, p0=30e5))
    c.connect(src.port, edge.a)
    c.connect(edge.b, vol.port)
    system = hn.compile(c)
    assert system.inputs == ["edge.x"]
    for x in (U, U + 1e-9, 1e-3):
        J = ode_jacobian(system, np.array([30e5]), inputs={"edge.x": x})
        assert np.all(np.isfinite(J)) and J[0, 0] < 0


def test_signal_and_flange_positions_give_the_same_flow():
    by_flange = bench("circular")
    by_signal = hn.compile(two_port_bench(CircularEdge(position="signal")))
    for x in (0.0, 8e-4, 2e-3):
        assert evaluate(by_signal, "dut.a.q", inputs={"dut.x": x}) == pytest.approx(q_at(by_flange, x), rel=1e-14)


def test_mass_is_conserved_in_a_fill_and_drain_bench():
    # supply -> rectangular edge (spool ramped open) -> volume -> orifice -> tank
    c = hn.Circuit("fill")
    src = c.add("src", PressureSource(p=21e5))
    ramp = c.add("ramp", Ramp(offset=-1e-3, height=2e-3, t0=0.01, duration=0.04))
    edge = c.add("edge", RectangularEdge(position="signal"))
    vol = c.add("vol", Volume(V=2e-4, p0=1e5))
    out = c.add("out", Orifice(A=1e-5))
    tank = c.add("tank", Tank())
    c.connect(ramp.y, edge.x)
    c.connect(src.port, edge.a)
    c.connect(edge.b, vol.port, out.a)
    c.connect(out.b, tank.port)
    res = hn.simulate(hn.compile(c), 0.1, rtol=1e-10, atol=1e-12, n_points=20001)
    q_in, q_out = integral(res.t, res["edge.a.q"]), integral(res.t, res["out.a.q"])
    stored = storage(2e-4, 1e5, res.final("vol.port.p"))
    assert res.final("vol.port.p") > 5e5            # the edge really opened
    assert q_in - q_out == pytest.approx(stored, rel=2e-4)


# ---- bad input ---------------------------------------------------------------------------------


def refused(circuit: hn.Circuit, *needles: str) -> str:
    with pytest.raises(ParameterError) as err:
        hn.compile(circuit)
    for n in needles:
        assert n in str(err.value), str(err.value)
    return str(err.value)


def test_bad_geometry_is_refused_at_compile_time_naming_component_and_parameter():
    refused(two_port_bench(TriangularEdge(n_N=20, a4=0.002)), "dut.a4", "circumference")   # 0.04 > pi*0.01
    refused(two_port_bench(CircularEdge(n_N=6, r=0.003)), "dut.r", "circumference")
    refused(two_port_bench(TriangularEdge(n_N=2.5)), "dut.n_N", "integer")
    refused(two_port_bench(RectangularEdge(u=-1e-4)), "dut.u", ">= 0")
    refused(two_port_bench(RectangularEdge(dr=-1e-6)), "dut.dr", "> 0")
    refused(two_port_bench(RectangularEdge(dr=10e-6, ecc=12e-6)), "dut.ecc", "dr")


def test_zero_viscosity_is_refused_only_with_leakage():
    inviscid = Fluid(eta=0.0)
    refused(two_port_bench(RectangularEdge(), fluid=inviscid), "dut.", "viscosity")
    system = hn.compile(two_port_bench(RectangularEdge(leakage=False), fluid=inviscid))
    assert q_at(system, 1e-3) == pytest.approx(GAMMA * B * 5e-4 * math.sqrt(DP), rel=1e-6)


def test_bad_constructor_options_are_refused():
    with pytest.raises(ParameterError, match="position"):
        RectangularEdge(position="spring")
    with pytest.raises(ParameterError, match="direction"):
        TriangularEdge(direction=0)
    with pytest.raises(ParameterError, match="leakage"):
        CircularEdge(leakage="yes")
