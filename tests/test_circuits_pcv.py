"""Pressure control valve (thesis chapter 3, reference section 4) with the library's PCV circuit.

Dimensionless model (derived here for hydronet's circuit)
---------------------------------------------------------
The circuit ``pressure_control_valve`` has the states ``p`` (consumer pressure), ``x`` (spool
position, the supply edge P -> A opens for ``x > u``) and ``v = x'``:

    m*x'' + d*x' + c*x = F_M - A_F*(p - p_T) - F0                       (spool, stops not touched)
    V/E(p) * p' = Q(x, p) + A_F*x',   Q = q_PA(x, p_S, p) - q_AT(x, p, p_T) - q_load(p - p_T)

(the ``+A_F*x'`` is the feedback chamber emptying into A while the spool opens the supply edge).
The reference writes the spool in ``x_r = -x`` (``m*x_r'' + d*x_r' + c*x_r = A_F*p - F_M + F0``,
``-A_F*x_r'`` in the pressure equation). At an equilibrium ``(p0, x0, v = 0)`` the factor
``E(p)/V`` multiplies a vanishing bracket, so its derivative drops out and ``E = E0 + Kp*p0``.
With the thesis' scaling ``X = x_r/u`` (the overlap is ``|X| <= 1``), ``P = p/p_hat``,
``tau = t/T`` (any ``T`` [s], ``p_hat`` [Pa]) the deviations obey

    P' = dQ/dP*P + dQ/dX*X - A2*X',     X'' = A1*P - w^2*X - 2*D*w*X'

    w = T*sqrt(c/m),   D = d/(2*sqrt(m*c)),   A1 = A_F*p_hat*T^2/(m*u),   A2 = E*A_F*u/(V*p_hat),
    dQ/dX = -E*T*u/(V*p_hat) * dQ/dx,          dQ/dP = E*T/V * dQ/dp,

with the flow gain ``dQ/dx`` [m^2/s] and the flow-pressure coefficient ``dQ/dp`` [m^3/(s Pa)]
of the edges and the load orifice, taken here by exact (CasADi) differentiation of the edge-law
functions of :mod:`hydronet.components.edge_laws`, not from the assembled system. Expanding
``det(l*I - J)``:

    l^3 + (2Dw - dQ/dP)*l^2 + (A1*A2 + w^2 - 2Dw*dQ/dP)*l - (A1*dQ/dX + w^2*dQ/dP) = 0      (*)

For ``dQ/dP = 0`` this is the thesis' ``l^3 + 2Dw*l^2 + (A1*A2 + w^2)*l - A1*dQ/dX = 0``. The
Hurwitz conditions of (*) (all coefficients > 0, ``a2*a1 > a0``) have the margin

    a2*a1 - a0 = [2Dw*(w^2 + A1*A2) - A1*|dQ/dX|] + |dQ/dP|*(4*D^2*w^2 + A1*A2) + 2Dw*|dQ/dP|^2,

the thesis' margin (bracket) plus a non-negative term: the pressure-flow coefficient, which the
thesis' cubic leaves out, can only stabilize; the thesis' criterion is sufficient for this model.
Dimensionally the bracket is ``d*(c + k_h) > m*A_F*E*|dQ/dx|/V``, ``k_h = E*A_F^2/V``.

Zero load flow (no load orifice, ideal edges covered): ``Q = 0`` for every ``X`` in the overlap,
the Jacobian is ``[[0, 0, -A2], [0, 0, 1], [A1, -w^2, -2Dw]]`` with eigenvalues ``0`` and
``-D*w +- j*sqrt(w^2*(1 - D^2) + A1*A2)``.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

import hydronet as hn
from hydronet.analysis import linearize, stability_map
from hydronet.circuit import Circuit
from hydronet.circuits.pressure_control_valve import PCV_DEFAULTS, operating_settings
from hydronet.components import Fluid, PressureControlValve, PressureSource, Tank, Volume, edge_laws
from hydronet.core.smooth import reg_root

GEOMETRIES = ("rectangular", "triangular", "circular")
_SYSTEMS: dict[tuple, object] = {}


def pcv_system(geometry: str, leakage: bool = False, solenoid: str = "input"):
    """Compiled registered PCV circuit (cached per option set)."""
    key = (geometry, leakage, solenoid)
    if key not in _SYSTEMS:
        _SYSTEMS[key] = hn.compile(hn.circuits.get("pressure_control_valve", geometry=geometry,
                                                   leakage=leakage, solenoid=solenoid))
    return _SYSTEMS[key]


def values(system, op) -> dict[str, float]:
    """Parameters of the operating point by path."""
    return dict(zip(system.parameters, op.p))


def state(system, op, path: str) -> float:
    return float(op.x[system.states.index(path)])


def flow_gains(system, op, geometry: str, leakage: bool, load: bool = True) -> tuple[float, float, float]:
    """Net flow into the consumer ``Q`` [m^3/s], ``dQ/dx`` [m^2/s] and ``dQ/dp`` [m^3/(s Pa)] at ``op``.

    ``Q = q_PA - q_AT - q_load`` from the edge-law functions (same fluid, gap and regularization
    parameters as the circuit's valve) and the load orifice law ``gamma_F*A*reg_root(dp, dp_t(A))``
    with the fluid's laminar transition pressure; derivatives by CasADi's exact differentiation.
    """
    P = values(system, op)
    x, p = ca.SX.sym("x"), ca.SX.sym("p")
    p_S, p_T, rho = P["supply.p"], P["tank.p"], P["fluid.rho"]
    eta = P["fluid.eta"] * math.exp(-P["fluid.visc_slope"] * (P["fluid.T"] - P["fluid.T_ref"]))
    gamma = P["fluid.alpha_d"] * math.sqrt(2.0 / rho)
    common = dict(gamma_F=gamma, leakage=leakage, dr=P["valve.dr"], eta=eta, ecc=P["valve.ecc"],
                  dp_t=P["valve.dp_t"])
    if geometry == "rectangular":
        shape = dict(d=P["valve.D"])
        law = edge_laws.rectangular_flow
    elif geometry == "triangular":
        shape = dict(d=P["valve.D"], a4=P["valve.a4"], b4=P["valve.b4"], n_N=P["valve.n_N"])
        law = edge_laws.triangular_flow
    else:
        shape = dict(r=P["valve.r"], n_N=P["valve.n_N"], d=P["valve.D"])
        law = edge_laws.circular_flow
    q_pa = law(x, p_S, p, u=P["valve.u_PA"], direction=1, **shape, **common)
    q_at = law(x, p, p_T, u=P["valve.u_AT"], direction=-1, **shape, **common)
    Q = q_pa - q_at
    if load:
        area = P["load.A"]
        dp_t = (P["fluid.Re_crit"] * eta / rho / (gamma * math.sqrt(4.0 * area / math.pi))) ** 2
        Q = Q - gamma * area * reg_root(p - p_T, dp_t)
    fn = ca.Function("gains", [x, p], [Q, ca.jacobian(Q, x), ca.jacobian(Q, p)])
    q, kx, kp = fn(state(system, op, "valve.x"), state(system, op, "consumer.port.p"))
    return float(q), float(kx), float(kp)


def groups(system, op, geometry: str, leakage: bool, T: float, p_hat: float, load: bool = True) -> dict[str, float]:
    """Dimensionless groups of the module docstring at ``op`` for time scale ``T`` and pressure ``p_hat``."""
    P = values(system, op)
    _, kx, kp = flow_gains(system, op, geometry, leakage, load)
    E = P["fluid.E0"] + P["fluid.Kp"] * state(system, op, "consumer.port.p")
    m, d, c, A_F = P["valve.m"], P["valve.d"], P["valve.c"], P["valve.A_F"]
    V, u = P["consumer.V"], P["valve.u_PA"]
    return dict(w=T * math.sqrt(c / m), D=d / (2.0 * math.sqrt(m * c)), A1=A_F * p_hat * T ** 2 / (m * u),
                A2=E * A_F * u / (V * p_hat), QX=-E * T * u / (V * p_hat) * kx, QP=E * T / V * kp, E=E)


def cubic(g: dict[str, float], with_qp: bool = True) -> list[float]:
    """Coefficients of the characteristic polynomial (*) (thesis' cubic for ``with_qp=False``)."""
    w, D, A1, A2, QX = g["w"], g["D"], g["A1"], g["A2"], g["QX"]
    QP = g["QP"] if with_qp else 0.0
    return [1.0, 2 * D * w - QP, A1 * A2 + w * w - 2 * D * w * QP, -(A1 * QX + w * w * QP)]


def hurwitz_stable(coef: list[float]) -> bool:
    _, a2, a1, a0 = coef
    return a2 > 0 and a1 > 0 and a0 > 0 and a2 * a1 > a0


def match_error(roots: np.ndarray, eig: np.ndarray) -> float:
    """Largest relative distance from a root to the nearest eigenvalue (and back)."""
    a = max(np.min(np.abs(eig - r)) / abs(r) for r in roots)
    b = max(np.min(np.abs(roots - e)) / abs(e) for e in eig)
    return max(a, b)


def to_dimensionless(system, A: np.ndarray, T: float, p_hat: float, u: float) -> np.ndarray:
    """``T*S*A*S^-1`` for ``(P, X, X') = (dp/p_hat, -dx/u, -T*dv/u)``."""
    S = np.zeros((3, 3))
    S[0, system.states.index("consumer.port.p")] = 1.0 / p_hat
    S[1, system.states.index("valve.x")] = -1.0 / u
    S[2, system.states.index("valve.v")] = -T / u
    return T * S @ A @ np.linalg.inv(S)


# --------------------------------------------------------------------------------------------
# non-zero load flow: linearization = the cubic


# operating points outside the overlap: (opening x - u [m], p_S - p [Pa]) at p = 10 bar; and the
# spool damping d [N s/m]: 20 (the default) and 300 (stabilizes every geometry)
CASES = [(geo, leak, d) for geo in GEOMETRIES for leak in (False, True) for d in (20.0, 300.0)]
POINTS = [(0.1e-3, 15e5), (0.35e-3, 30e5)]


@pytest.mark.parametrize("geometry, leakage, d", CASES)
def test_eigenvalues_are_roots_of_the_dimensionless_cubic(geometry, leakage, d):
    system = pcv_system(geometry, leakage)
    signs = []
    for opening, dp in POINTS:
        st = operating_settings(system, x=5e-4 + opening, dp=dp, p=10e5, params={"valve.d": d})
        op = hn.steady_state(system, **st)
        x0 = state(system, op, "valve.x")
        assert x0 == pytest.approx(5e-4 + opening, abs=1e-12)     # outside the overlap: supply edge open
        lm = linearize(system, op)
        P = values(system, op)
        lam = lm.eig().eigenvalues
        for T, p_hat in ((math.sqrt(P["valve.m"] / P["valve.c"]), P["supply.p"]), (1e-3, 1e5)):
            g = groups(system, op, geometry, leakage, T, p_hat)
            # the Jacobian itself, entry by entry, in the scaled coordinates
            J = to_dimensionless(system, lm.A, T, p_hat, P["valve.u_PA"])
            J_model = np.array([[g["QP"], g["QX"], -g["A2"]], [0.0, 0.0, 1.0],
                                [g["A1"], -g["w"] ** 2, -2 * g["D"] * g["w"]]])
            assert np.allclose(J, J_model, rtol=1e-7, atol=1e-9 * np.abs(J_model).max())
            coef = cubic(g)
            roots = np.roots(coef)
            assert match_error(roots, lam * T) < 1e-6
            # Hurwitz predicts the sign of the largest real part
            assert hurwitz_stable(coef) == (lm.eig().max_real < 0)
            # the margin identity: model margin = thesis margin + |dQ/dP|*(4D^2w^2 + A1A2) + 2Dw dQ/dP^2
            th = cubic(g, with_qp=False)
            q = -g["QP"]
            assert q > 0 and g["QX"] < 0
            extra = q * (4 * g["D"] ** 2 * g["w"] ** 2 + g["A1"] * g["A2"]) + 2 * g["D"] * g["w"] * q * q
            assert coef[1] * coef[2] - coef[3] == pytest.approx(th[1] * th[2] - th[3] + extra, rel=1e-9)
            if hurwitz_stable(th):          # the thesis' criterion is sufficient here
                assert lm.eig().max_real < 0
        signs.append(lm.eig().max_real < 0)
    if d == 300.0:
        assert all(signs)                    # enough damping stabilizes every notch
    if d == 20.0 and geometry == "rectangular":
        # unstable at the small opening; at 0.35 mm and 30 bar the large load flow (pressure-flow
        # coefficient) stabilizes it, see test_rectangular_boundary_vs_spool_position
        assert signs == [False, True]


def test_default_operating_points_separate_the_geometries():
    """At the default scenario's operating point (F_M = 70 N) and default damping only the
    triangular notch is stable; rectangular and circular are not (ideal edges)."""
    stable = {}
    for geo in GEOMETRIES:
        system = pcv_system(geo)
        op = hn.steady_state(system, inputs={"valve.F_M": 70.0}, start={"consumer.port.p": 10e5, "valve.x": 6e-4})
        assert state(system, op, "valve.x") > PCV_DEFAULTS["u"][0]
        stable[geo] = linearize(system, op).eig().max_real < 0
    assert stable == {"rectangular": False, "triangular": True, "circular": False}


# --------------------------------------------------------------------------------------------
# stability maps over (p_S - p, X)


LOAD_AREAS = np.geomspace(1e-8, 3e-7, 8)           # load orifice area [m^2]
SUPPLY = np.linspace(15e5, 50e5, 8)                # supply pressure [Pa]


def pcv_map(geometry: str, d: float):
    system = pcv_system(geometry)
    smap = stability_map(system, {"load.A": LOAD_AREAS}, {"supply.p": SUPPLY}, params={"valve.d": d},
                         inputs={"valve.F_M": 70.0}, start={"consumer.port.p": 10e5, "valve.x": 6e-4},
                         workers=0, refine=False)
    return system, smap


def test_stability_map_ordering_and_damping():
    """Same duty grid (load area x supply pressure, F_M = 70 N) for every notch: the operating
    points sweep (p_S - p, X) with the supply edge open; stable shares as in the thesis:
    rectangular <= circular <= triangular (strict at the default-like dampings), and more damping
    never shrinks a region (stable shares [%] at d = 5/10/20/80 N s/m: rectangular 0/0/0/1.6,
    circular 0/23/80/100, triangular 69/100/100/100)."""
    dampings = (5.0, 10.0, 20.0, 80.0)
    frac = {}
    for d in dampings:
        for geo in GEOMETRIES:
            system, smap = pcv_map(geo, d)
            assert smap.ok.all(), smap.failures
            X = smap.states[..., system.states.index("valve.x")] / PCV_DEFAULTS["u"][0]
            p = smap.states[..., system.states.index("consumer.port.p")]
            assert X.min() > 1.0 and X.max() < 1.95                # outside the overlap, off the stop
            dp = SUPPLY[None, :] - p
            assert dp.min() > 3e5 and dp.max() > 39e5              # the map spans 4..40 bar
            frac[geo, d] = float(smap.stable.mean())
    for d in dampings:
        assert frac["rectangular", d] <= frac["circular", d] <= frac["triangular", d], frac
    for d in (10.0, 20.0):
        assert frac["rectangular", d] < frac["circular", d] < frac["triangular", d], frac
    assert frac["circular", 5.0] < frac["triangular", 5.0]
    for geo in GEOMETRIES:
        shares = [frac[geo, d] for d in dampings]
        assert shares == sorted(shares), frac
    assert frac["triangular", 5.0] < frac["triangular", 10.0]
    assert frac["circular", 10.0] < frac["circular", 20.0] < frac["circular", 80.0]
    assert frac["rectangular", 20.0] == 0.0 < frac["rectangular", 80.0] < 0.1   # unstable for nearly all dp


def test_rectangular_boundary_vs_spool_position():
    """Thesis: the rectangular notch's boundary does not depend on X. With the thesis' cubic
    (dQ/dP = 0) that holds exactly here too (the flow gain gamma_F*pi*D*sqrt(p_S - p) has no X in
    it); the model's pressure-flow coefficient, proportional to the opening, moves the boundary to
    higher p_S - p as the valve opens and meets the thesis' boundary as the opening -> 0."""
    system = pcv_system("rectangular")
    d, p = 150.0, 10e5

    def max_real(opening: float, dp: float) -> float:
        st = operating_settings(system, x=5e-4 + opening, dp=dp, p=p, params={"valve.d": d})
        return linearize(system, hn.steady_state(system, **st)).eig().max_real

    def thesis_margin(opening: float, dp: float) -> float:
        st = operating_settings(system, x=5e-4 + opening, dp=dp, p=p, params={"valve.d": d})
        op = hn.steady_state(system, **st)
        P = values(system, op)
        c = cubic(groups(system, op, "rectangular", False, math.sqrt(P["valve.m"] / P["valve.c"]), 1e5), False)
        return c[1] * c[2] - c[3]

    lo, hi = math.log(0.5e5), math.log(40e5)
    thesis = [math.exp(brentq(lambda s: thesis_margin(o, math.exp(s)), lo, hi, xtol=1e-10)) for o in (1e-8, 1e-4)]
    assert thesis[0] == pytest.approx(thesis[1], rel=1e-6)         # X-independent
    model = [math.exp(brentq(lambda s: max_real(o, math.exp(s)), lo, hi, xtol=1e-10)) for o in (1e-8, 1e-6, 3e-6)]
    assert model[0] == pytest.approx(thesis[0], rel=0.01)
    assert model[0] < model[1] < model[2] and model[2] > 1.3 * thesis[0]


# --------------------------------------------------------------------------------------------
# zero load flow


def no_load_circuit(leakage: bool, geometry: str = "triangular") -> Circuit:
    """Supply, valve and consumer volume without a load orifice (defaults of the PCV circuit)."""
    v = {k: val[0] for k, val in PCV_DEFAULTS.items()}
    c = Circuit("pcv_no_load", fluid=Fluid(eta=v["eta"]))
    sup = c.add("supply", PressureSource(p=v["p_S"]))
    tank = c.add("tank", Tank(p=v["p_T"]))
    valve = c.add("valve", PressureControlValve(
        geometry=geometry, leakage=leakage, m=v["m"], d=v["d"], c=v["c"], F0=v["F0"], A_F=v["A_F"],
        u_PA=v["u"], u_AT=v["u"], D=v["D"], dr=v["dr"]))
    vol = c.add("consumer", Volume(V=v["V"], p0=v["p_T"]))
    c.connect(sup.port, valve.P)
    c.connect(valve.A, vol.port)
    c.connect(valve.T, tank.port)
    return c


F_NO_LOAD = 65.0      # N: controlled pressure ~10 bar with the spool inside the overlap


def test_zero_load_ideal_valve_is_neutral():
    system = hn.compile(no_load_circuit(leakage=False))
    u = PCV_DEFAULTS["u"][0]
    for x_start in (-3e-4, 0.0, 3e-4):
        op = hn.steady_state(system, inputs={"valve.F_M": F_NO_LOAD},
                             start={"valve.x": x_start, "consumer.port.p": 8e5})
        x0 = state(system, op, "valve.x")
        assert abs(x0) < u                                          # inside the overlap
        assert op.rank_deficiency == 1                              # a line of equilibria
        assert {"valve.x", "consumer.port.p"} <= set(op.free_directions[0])
        lam = linearize(system, op).eig().eigenvalues
        P = values(system, op)
        T, p_hat = math.sqrt(P["valve.m"] / P["valve.c"]), P["supply.p"]
        g = groups(system, op, "triangular", False, T, p_hat, load=False)
        assert g["QX"] == 0.0 and g["QP"] == 0.0
        zero = lam[np.argmin(np.abs(lam))]
        assert abs(zero) * T < 1e-9
        w, D = g["w"], g["D"]
        pair = -D * w + 1j * math.sqrt(w * w * (1 - D * D) + g["A1"] * g["A2"])
        rest = lam[np.abs(lam) * T > 1e-6] * T
        assert match_error(np.array([pair, pair.conjugate()]), rest) < 1e-6


@pytest.mark.parametrize("geometry", GEOMETRIES)
def test_zero_load_with_leakage_unique_and_asymptotically_stable(geometry):
    """With leakage the line of equilibria collapses to one point and the zero eigenvalue moves
    into the left half plane (about -218, -109, -28 1/s for rectangular, triangular, circular).
    Rectangular and circular edges balance their leakages inside the overlap; the triangular
    notches' lands are ~b4 longer than the overlap, so the spool settles just past the tank
    edge's opening (the tank notch passes the supply leakage)."""
    system = hn.compile(no_load_circuit(leakage=True, geometry=geometry))
    P = dict(zip(system.parameters, system.p_default))
    u = P["valve.u_PA"]
    # along the force balance p(x) over the whole stroke the net flow into the consumer changes
    # sign exactly once, from draining (tank edge side) to filling (supply edge side)
    margin = 3 * P["valve.eps_stop"]
    xs = np.linspace(P["valve.x_min"] + margin, P["valve.x_max"] - margin, 801)
    i_p, i_x = system.states.index("consumer.port.p"), system.states.index("valve.x")
    u_in = system.input_vector({"valve.F_M": F_NO_LOAD})
    rate = []
    for x in xs:
        st = np.zeros(system.nx)
        st[i_p] = (F_NO_LOAD - P["valve.F0"] - P["valve.c"] * x) / P["valve.A_F"] + P["tank.p"]
        st[i_x] = x
        rate.append(float(np.array(system.f_ode(0.0, st, [], system.p_default, u_in)).ravel()[i_p]))
    rate = np.array(rate)
    assert np.all(np.diff(rate) > 0)                                # strictly monotone: one root
    assert rate[0] < 0 < rate[-1]
    root = float(np.interp(0.0, rate, xs))
    found = []
    for x_start, p_start in ((-4e-4, 5e5), (0.0, 10e5), (4e-4, 20e5)):
        op = hn.steady_state(system, inputs={"valve.F_M": F_NO_LOAD},
                             start={"valve.x": x_start, "consumer.port.p": p_start})
        assert op.rank_deficiency == 0
        found.append(state(system, op, "valve.x"))
        modes = linearize(system, op).eig()
        assert modes.max_real < -10.0
    assert np.ptp(found) < 1e-10
    assert found[0] == pytest.approx(root, abs=2e-6)
    if geometry != "triangular":
        assert abs(found[0]) < u                                    # inside the overlap
    else:
        assert -u - 0.1e-3 < found[0] < -u


# --------------------------------------------------------------------------------------------
# default scenario


def test_default_scenario_settles_and_conserves_mass():
    circuit = hn.circuits.get("pressure_control_valve")               # triangular, leakage, step
    system = hn.compile(circuit)
    res = hn.simulate(system, circuit.metadata["t_end"], n_points=6001, rtol=1e-8, atol=1e-10)
    v = {k: val[0] for k, val in PCV_DEFAULTS.items()}
    t, p, x = res.t, res["consumer.port.p"], res["valve.x"]
    for t_check, force in ((0.9 * v["t_step"], v["F_M0"]), (t[-1], v["F_M1"])):
        i = int(np.argmin(np.abs(t - t_check)))
        expected = (force - v["F0"] - v["c"] * x[i]) / v["A_F"] + v["p_T"]
        assert p[i] == pytest.approx(expected, rel=1e-4)
        assert x[i] > v["u"]                                          # supply edge open
        assert abs(res["valve.v"][i]) < 1e-5
    # the end state is the steady state for F_M1
    op = hn.steady_state(system, params={"solenoid.offset": v["F_M1"]},
                         start={"valve.x": x[-1], "consumer.port.p": p[-1]})
    assert p[-1] == pytest.approx(state(system, op, "consumer.port.p"), rel=1e-5)
    # mass: int(q_PA - q_AT + A_F*v - q_load) dt = int V/E(p) dp = V/Kp*ln(E(p_end)/E(p_0))
    net = res["valve.q_PA"] - res["valve.q_AT"] + v["A_F"] * res["valve.v"] - res["load.a.q"]
    delivered = np.trapezoid(net, t)
    P = dict(zip(system.parameters, system.p_default))
    E = lambda pp: P["fluid.E0"] + P["fluid.Kp"] * pp
    stored = v["V"] / P["fluid.Kp"] * math.log(E(p[-1]) / E(p[0]))
    assert delivered == pytest.approx(stored, rel=5e-4)
    assert abs(delivered - stored) < 1e-4 * np.trapezoid(np.abs(res["valve.q_PA"]), t)


# --------------------------------------------------------------------------------------------
# the example


def test_example_script_quick(tmp_path):
    script = Path(__file__).resolve().parents[1] / "examples" / "pcv_stability.py"
    out = subprocess.run([sys.executable, str(script), "--out", str(tmp_path), "--quick"], capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stderr
    for geo in GEOMETRIES:
        assert (tmp_path / f"pcv_map_{geo}.png").stat().st_size > 5000
    assert "eigenvalue [1/s]" in (tmp_path / "eigenvalues.txt").read_text()
    summary = json.loads((tmp_path / "summary.json").read_text())
    share = summary["stable_share"]["20"]
    assert share["rectangular"] < share["circular"] < share["triangular"]
    for geo in GEOMETRIES:
        entry = summary["default"][geo]
        system = pcv_system(geo)
        op = hn.steady_state(system, inputs={"valve.F_M": 70.0}, start={"consumer.port.p": 10e5, "valve.x": 6e-4})
        lam = linearize(system, op).eig().eigenvalues
        got = np.array([complex(*e) for e in entry["eigenvalues"]])
        assert match_error(lam, got) < 1e-9
        assert (entry["max_real"] < 0) == (geo == "triangular")
