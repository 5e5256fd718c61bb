"""Double-acting Cylinder (reference fluid-power.md, Actuators): static force with the ambient
pressure on the rod, unloaded speeds q/A, hydraulic stiffness and eigenfrequency, end stops, end
cushions, internal leakage, volume balance, refused parameters."""
from __future__ import annotations

import math

import numpy as np
import pytest
from component_helpers import evaluate, integral, ode_jacobian

import hydronet as hn
from hydronet import analysis as an
from hydronet.components import ConstantForce, Fixed, FlowSource, Fluid, Mass, PressureSource, Tank
from hydronet.components.cylinders import Cylinder
from hydronet.errors import ParameterError

BORE, ROD, STROKE = 0.05, 0.028, 0.2
A_CAP = math.pi * BORE ** 2 / 4
A_ROD = math.pi * (BORE ** 2 - ROD ** 2) / 4
E_CONST = 1.5e9


def blocked(**cyl) -> hn.Circuit:
    """Cylinder between pressure sources pa/pb, rod held by a Fixed at mid stroke."""
    c = hn.Circuit("blocked")
    pa, pb = c.add("pa", PressureSource(p=50e5)), c.add("pb", PressureSource(p=10e5))
    cy = c.add("cyl", Cylinder(**cyl))
    wall = c.add("wall", Fixed(s0=0.1))
    c.connect(pa.port, cy.a)
    c.connect(pb.port, cy.b)
    c.connect(wall.flange, cy.flange)
    return c


@pytest.fixture(scope="module")
def blocked_system():
    return hn.compile(blocked(G_int=2e-12))


@pytest.mark.parametrize("p_a, p_b", [(50e5, 10e5), (1e5, 1e5), (200e5, 200e5), (3e5, 120e5)])
def test_static_force_is_gauge_pressure_times_area_with_ambient_on_the_rod(blocked_system, p_a, p_b):
    for p_amb in (1e5, 0.0):
        params = {"pa.p": p_a, "pb.p": p_b, "cyl.p_amb": p_amb}
        F = evaluate(blocked_system, "cyl.F", params)
        # absolute pressures: p_A on A_cap, p_B on the annulus, p_amb on the rod cross-section
        expect = p_a * A_CAP - p_b * A_ROD - p_amb * math.pi * ROD ** 2 / 4
        assert F == pytest.approx(expect, rel=1e-12, abs=1e-9)
        assert F == pytest.approx((p_a - p_amb) * A_CAP - (p_b - p_amb) * A_ROD, rel=1e-12, abs=1e-9)
        # the wall takes it: -flange.f is the force on the connected body
        assert -evaluate(blocked_system, "cyl.flange.f", params) == pytest.approx(F, rel=1e-12, abs=1e-9)
    # equal pressures on both sides push with the rod cross-section only (regenerative force)
    F = evaluate(blocked_system, "cyl.F", {"pa.p": 80e5, "pb.p": 80e5})
    assert F == pytest.approx((80e5 - 1e5) * math.pi * ROD ** 2 / 4, rel=1e-12)


def test_internal_leakage_is_laminar_from_cap_to_rod_chamber(blocked_system):
    for p_a, p_b in ((50e5, 10e5), (5e5, 90e5)):
        q = evaluate(blocked_system, "cyl.a.q", {"pa.p": p_a, "pb.p": p_b})
        assert q == pytest.approx(2e-12 * (p_a - p_b), rel=1e-12)
        assert evaluate(blocked_system, "cyl.b.q", {"pa.p": p_a, "pb.p": p_b}) == pytest.approx(-q, rel=1e-12)


def drive(q: float, into: str = "a", **cyl) -> hn.Circuit:
    """Flow source into port ``into``, the other port to a tank at 1 bar, rod on a 10 kg mass."""
    c = hn.Circuit("drive")
    src, tank = c.add("src", FlowSource(q=q)), c.add("tank", Tank(p=1e5))
    cy = c.add("cyl", Cylinder(x0=0.1, **cyl))
    m = c.add("m", Mass(m=10.0))
    c.connect(src.port, getattr(cy, into))
    c.connect(tank.port, cy.b if into == "a" else cy.a)
    c.connect(cy.flange, m.a)
    return c


@pytest.mark.parametrize("into, area, sign", [("a", A_CAP, 1.0), ("b", A_ROD, -1.0)])
def test_unloaded_speed_is_flow_over_area_and_viscous_friction_sets_the_pressure(into, area, sign):
    q, sigma = 1e-4, 1e4
    res = hn.simulate(hn.compile(drive(q, into, sigma=sigma)), 0.3, rtol=1e-9, atol=1e-12)
    v = res.final("m.v")
    assert v == pytest.approx(sign * q / area, rel=1e-7)
    # steady: the driven chamber's gauge pressure carries the viscous friction sigma*v
    p = res.final("cyl.p_A" if into == "a" else "cyl.p_B")
    assert (p - 1e5) * area == pytest.approx(sigma * abs(v), rel=1e-6)
    assert res.final("cyl.F_fric") == pytest.approx(sigma * v, rel=1e-6)


def test_fed_chamber_balances_displacement_and_compression():
    q = 1e-4
    res = hn.simulate(hn.compile(drive(q, "a", sigma=5e3, V_dead_a=1e-4)), 0.1, rtol=1e-10, atol=1e-12,
                      n_points=4001)
    x, p = res["m.a.s"], res["cyl.p_A"]
    V = 1e-4 + A_CAP * x
    E = 1.65e9 + 9.558 * p
    compressed = integral(res.t, V / E * np.gradient(p, res.t))
    assert q * res.t[-1] == pytest.approx(A_CAP * (x[-1] - x[0]) + compressed, rel=1e-4)


def oscillator(m: float = 5.0, x: float = 0.1, p_B: float = 60e5) -> tuple[hn.Circuit, float]:
    """Closed ports, rod on a mass, chambers at the pressures that balance at ``x``; constant E."""
    p_A = 1e5 + (p_B - 1e5) * A_ROD / A_CAP
    c = hn.Circuit("osc", fluid=Fluid(E0=E_CONST, Kp=0.0))
    cy = c.add("cyl", Cylinder(x0=x, p_A0=p_A, p_B0=p_B))
    mass = c.add("m", Mass(m=m))
    c.connect(cy.flange, mass.a)
    return c, p_A


def test_hydraulic_stiffness_sets_the_eigenfrequency_on_a_mass():
    for m, x in ((5.0, 0.1), (50.0, 0.03)):
        c, p_A = oscillator(m, x)
        system = hn.compile(c)
        # the start is an equilibrium (forces balanced, v = 0); it is not isolated (any x with the
        # matching chamber fluid), so hold the positions and pressures while v is solved
        op = hn.steady_state(system, hold=["cyl.p_A", "cyl.p_B", "m.a.s"])
        lam = np.asarray(an.linearize(system, op).eig().eigenvalues)
        w = np.max(np.abs(lam.imag))
        assert np.allclose(np.sort(np.abs(lam.imag)), np.sort(np.abs(np.linalg.eigvals(
            ode_jacobian(system, system.x_start())).imag)), rtol=1e-9, atol=1e-6)
        V_A, V_B = 2e-5 + A_CAP * x, 2e-5 + A_ROD * (STROKE - x)
        k_h = E_CONST * (A_CAP ** 2 / V_A + A_ROD ** 2 / V_B)
        assert w == pytest.approx(math.sqrt(k_h / m), rel=1e-10)
        assert np.max(np.abs(lam.real)) < 1e-6 * w          # closed, frictionless: undamped
        assert c.cyl.hydraulic_stiffness(x, E_CONST) == pytest.approx(k_h, rel=1e-14)


def test_closed_chambers_oscillate_at_that_frequency_conserving_their_fluid():
    m, x0 = 5.0, 0.1
    c, p_A = oscillator(m, x0)
    c.m.set_start("v", 0.01)
    res = hn.simulate(hn.compile(c), 0.02, rtol=1e-10, atol=1e-12, n_points=20001)
    x = res["m.a.s"]
    up = np.where((x[:-1] < x0) & (x[1:] >= x0))[0]
    k_h = E_CONST * (A_CAP ** 2 / (2e-5 + A_CAP * x0) + A_ROD ** 2 / (2e-5 + A_ROD * (STROKE - x0)))
    assert 1 / np.mean(np.diff(res.t[up])) == pytest.approx(math.sqrt(k_h / m) / (2 * math.pi), rel=2e-3)
    # each closed chamber keeps its fluid: with constant E, V*exp(p/E) is constant
    for name, V in (("cyl.p_A", 2e-5 + A_CAP * x), ("cyl.p_B", 2e-5 + A_ROD * (STROKE - x))):
        inv = V * np.exp(res[name] / E_CONST)
        assert np.allclose(inv, inv[0], rtol=1e-8)


def test_end_stop_holds_the_pushed_rod_at_stroke_plus_force_over_stiffness():
    c = hn.Circuit("stop")
    pa, tank = c.add("pa", PressureSource(p=50e5)), c.add("tank", Tank(p=1e5))
    cy = c.add("cyl", Cylinder(x0=0.19, sigma=2e4, k_stop=1e8))
    m = c.add("m", Mass(m=10.0))
    c.connect(pa.port, cy.a)
    c.connect(tank.port, cy.b)
    c.connect(cy.flange, m.a)
    res = hn.simulate(hn.compile(c), 0.3, rtol=1e-10, atol=1e-12)
    F = (50e5 - 1e5) * A_CAP
    # penetrations beyond the smoothing width eps_stop = 1e-5 m: the linear contact spring, exactly
    assert res.final("m.a.s") - STROKE == pytest.approx(F / 1e8, rel=1e-6)
    assert res.final("m.v") == pytest.approx(0.0, abs=1e-9)
    # retracting end: a pushing load rests on the cap-end stop at -F/k
    c2 = hn.Circuit("stop0")
    t1, t2 = c2.add("t1", Tank(p=1e5)), c2.add("t2", Tank(p=1e5))
    cy2, m2 = c2.add("cyl", Cylinder(x0=0.01, sigma=2e4, k_stop=1e8)), c2.add("m", Mass(m=10.0))
    load = c2.add("load", ConstantForce(F=-3000.0))
    c2.connect(t1.port, cy2.a)
    c2.connect(t2.port, cy2.b)
    c2.connect(cy2.flange, m2.a, load.flange)
    res2 = hn.simulate(hn.compile(c2), 0.3, rtol=1e-10, atol=1e-12)
    assert res2.final("m.a.s") == pytest.approx(-3000.0 / 1e8, rel=1e-6)


def cushioned(**cyl) -> hn.Circuit:
    """A 2 kN load retracts the rod against 1e4 N s/m of viscous friction (0.2 m/s); port a drains
    to a tank, port b refills from a tank."""
    c = hn.Circuit("cushion")
    ta, tb = c.add("ta", Tank(p=1e5)), c.add("tb", Tank(p=1e5))
    cy = c.add("cyl", Cylinder(cushion=True, x0=0.1, sigma=1e4, **cyl))
    m = c.add("m", Mass(m=1.0, v0=-0.2))
    load = c.add("load", ConstantForce(F=-2000.0))
    c.connect(ta.port, cy.a)
    c.connect(tb.port, cy.b)
    c.connect(cy.flange, m.a, load.flange)
    return c


def test_cushion_throttles_the_cap_outflow_through_the_bleed_area():
    L, A_p, A_c = 0.02, 7.85e-5, 1e-6
    res = hn.simulate(hn.compile(cushioned(L_cush=L, A_port=A_p, A_cush=A_c)), 1.5,
                      rtol=1e-9, atol=1e-12, n_points=3001)
    x, v, pA, pB = res["m.a.s"], res["m.v"], res["cyl.p_A"], res["cyl.p_B"]
    gamma = 0.6 * math.sqrt(2 / 850)
    # quasi-steady outflow of the cap chamber: A_cap*|v| = gamma*A(x)*sqrt(p_A - p_tank)
    for xi in (0.5 * L, 0.25 * L, 0.1 * L):
        i = np.argmin(np.abs(x - xi))
        t = xi / L
        area = A_c + (A_p - A_c) * t * t * (3 - 2 * t)
        assert A_CAP * -v[i] == pytest.approx(gamma * area * math.sqrt(pA[i] - 1e5), rel=2e-2)
    # outside the cushions the two open port orifices and the friction share the load:
    # F = sigma*v + rho/2*(A_cap^3 + A_rod^3)*v^2/(alpha_d*A_port)^2
    k = 850 / 2 * (A_CAP ** 3 + A_ROD ** 3) / (0.6 * A_p) ** 2
    v_free = (-1e4 + math.sqrt(1e8 + 4 * k * 2000.0)) / (2 * k)
    free = (x > 1.5 * L) & (res.t > 0.02)
    assert np.allclose(-v[free], v_free, rtol=1e-3)
    assert v_free == pytest.approx(0.2, rel=0.05)
    assert np.all(pB > 0.8e5)                   # the refilling rod side stays near the tank pressure
    # inside, the closing spear brakes the rod hard
    assert abs(v[np.argmin(np.abs(x - 0.1 * L))]) < 0.25 * v_free


def test_bad_parameters_are_refused_naming_them():
    with pytest.raises(ParameterError, match=r"cyl\.rod"):
        hn.compile(blocked(rod=0.05))
    with pytest.raises(ParameterError, match=r"cyl\.V_dead_a"):
        hn.compile(blocked(V_dead_a=0.0))
    with pytest.raises(ParameterError, match=r"cyl\.F_s"):
        hn.compile(blocked(F_c=200.0, F_s=100.0))
    with pytest.raises(ParameterError, match=r"cyl\.L_cush"):
        hn.compile(blocked(cushion=True, L_cush=0.15))
    with pytest.raises(ParameterError, match="cushion must be"):
        Cylinder(cushion=1)


def test_a_rod_pulled_out_of_a_closed_cap_chamber_cavitates_above_vapour_pressure():
    # the default fluid (cavitation on): the cap chamber empties into gas, it is not pulled below vacuum
    c = hn.Circuit("cav")
    tank = c.add("tank", Tank(p=1e5))
    cy = c.add("cyl", Cylinder(x0=0.05, sigma=2e4))
    m, pull = c.add("m", Mass(m=10.0)), c.add("pull", ConstantForce(F=2000.0))
    c.connect(tank.port, cy.b)
    c.connect(cy.flange, m.a, pull.flange)
    res = hn.simulate(hn.compile(c), 0.5, rtol=1e-8, atol=1e-10)
    assert np.min(res["cyl.p_A"]) > 1e3                      # the default vapour pressure p_vap
    assert res.final("cyl.p_A") < 0.1e5
    # the rod moves at the speed friction allows against the (nearly) lost ambient push on A_cap
    v = res.final("m.v")
    assert 2e4 * v == pytest.approx(2000.0 + (res.final("cyl.p_A") - 1e5) * A_CAP, rel=1e-5)


@pytest.mark.parametrize("push, F_c, F_s", [(300.0, 500.0, 500.0), (2000.0, 500.0, 800.0)])
def test_seal_friction_holds_below_breakaway_and_slides_at_coulomb_above(push, F_c, F_s):
    c = hn.Circuit("seal")
    pa, tank = c.add("pa", PressureSource(p=1e5 + push / A_CAP)), c.add("tank", Tank(p=1e5))
    cy = c.add("cyl", Cylinder(x0=0.05, F_c=F_c, F_s=F_s, v_s=0.01, v_eps=1e-4))
    m = c.add("m", Mass(m=10.0))
    c.connect(pa.port, cy.a)
    c.connect(tank.port, cy.b)
    c.connect(cy.flange, m.a)
    res = hn.simulate(hn.compile(c), 0.05, rtol=1e-10, atol=1e-12, n_points=51)
    if push < F_s:
        # held: only the creep of the smoothed law, v_eps*artanh(F/F_c) (plain Coulomb here)
        assert res.final("m.v") == pytest.approx(1e-4 * math.atanh(push / F_c), rel=1e-6)
    else:
        # sliding far beyond v_s: accelerates at (F - F_c)/m
        fast = res["m.v"] > 0.1
        assert np.allclose(np.gradient(res["m.v"][fast], res.t[fast]), (push - F_c) / 10.0, rtol=1e-4)
        assert np.allclose(res["cyl.F_fric"][fast], F_c, rtol=1e-9)


def test_cvodes_and_scipy_bdf_agree_on_a_cushioned_stroke():
    system = hn.compile(cushioned())
    a = hn.simulate(system, 0.6, rtol=1e-8, atol=1e-11, n_points=61)
    b = hn.simulate(system, 0.6, solver="bdf", rtol=1e-8, atol=1e-11, n_points=61)
    assert np.allclose(a["m.a.s"], b["m.a.s"], rtol=1e-5, atol=1e-7)
    assert np.allclose(a["cyl.p_A"], b["cyl.p_A"], rtol=1e-4, atol=10.0)
