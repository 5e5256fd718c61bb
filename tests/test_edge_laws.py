"""Control-edge flow laws (hydronet.components.edge_laws) against the reference equations.

The reference page (thesis-models.md, sections 1 and 2) is re-implemented here in its literal
form, scalar by scalar (textbook root with its subtraction, l_LL divided out, asin forms), so that
the module's rewritten, cancellation-free forms are checked against an independent evaluation.
"""
from __future__ import annotations

import math
import warnings

import casadi as ca
import numpy as np
import pytest

from hydronet.components import edge_laws as el
from hydronet.errors import ParameterError

# Table 2.1 [T] and the figure conditions of reference 2.6 (gamma_F, n_N inferred [I])
U, D, A4, B4, R, DR, ETA = 0.0005, 0.01, 0.002, 0.002, 0.001, 15e-6, 0.01
DP = 20e5
N = 4
GF = 0.6 * math.sqrt(2.0 / 850.0)
B = math.pi * D

LEAK = dict(leakage=True, dr=DR, eta=ETA)


def rect(x, ph=DP, pl=0.0, **kw):
    return el.rectangular_flow(x, ph, pl, **{"d": D, "u": U, **kw})


def tri(x, ph=DP, pl=0.0, **kw):
    return el.triangular_flow(x, ph, pl, **{"d": D, "a4": A4, "b4": B4, "n_N": N, "u": U, **kw})


def circ(x, ph=DP, pl=0.0, **kw):
    return el.circular_flow(x, ph, pl, **{"r": R, "n_N": N, "d": D, "u": U, **kw})


LAWS = {"rectangular": rect, "triangular": tri, "circular": circ}
#: regime boundaries of each law in x (with overlap U)
BOUNDS = {"rectangular": [U], "triangular": [U, U + B4], "circular": [U, U + R, U + 2 * R]}


# ------------------------------------------------------------------------------------------
# literal reference implementation (scalar, math module)

def ref_leak(dp, A_TL, b_LL, l_LL, gF=GF):
    """Reference 2.1, textbook root (dp >= 0)."""
    K = 6 * gF ** 2 * A_TL ** 2 * ETA / (b_LL * DR ** 3)
    return -K * l_LL + math.sqrt(gF ** 2 * A_TL ** 2 * dp + (K * l_LL) ** 2)


def ref_rect(s, dp, leak):
    if not leak:
        return 0.0 if s < 0 else GF * B * s * math.sqrt(dp)
    if s < 0:
        return ref_leak(dp, B * DR, B, -s)
    return GF * B * math.sqrt(s * s + DR * DR) * math.sqrt(dp)


def ref_tri(s, dp, leak, n=N):
    if not leak:
        if s < 0:
            return 0.0
        if s < B4:
            return 0.5 * GF * n * (A4 / B4) * s * s * math.sqrt(dp)
        return GF * (B * (s - B4) + 0.5 * n * A4 * B4) * math.sqrt(dp)
    if s < 0:
        l_ll = ((B - n * A4) * (B4 - s) + n * A4 * (B4 / 2 - s)) / B
        return ref_leak(dp, B * DR, B, l_ll)
    if s < B4:
        b_ll = B - n * (A4 / B4) * s
        l_ll = (B4 - s) * (B - 0.5 * n * A4 * (1 + s / B4)) / b_ll
        a_vo = 0.5 * n * (A4 / B4) * s * math.sqrt(s * s + DR * DR)
        return ref_leak(dp, b_ll * DR, b_ll, l_ll) + GF * a_vo * math.sqrt(dp)
    a_vo = (0.5 * n * A4 * math.sqrt(B4 ** 2 + DR ** 2) + n * A4 * (s - B4)
            + (B - n * A4) * math.sqrt((s - B4) ** 2 + DR ** 2))
    return GF * a_vo * math.sqrt(dp)


def ref_seg(s):
    c = math.sqrt(s * (2 * R - s))
    return 0.5 * math.pi * R ** 2 + (s - R) * c - R ** 2 * math.asin((R - s) / R)


def ref_circ(s, dp, leak, n=N):
    """Per reference 2.4 (corrected factors), times n_N; not valid exactly at s = 0 or s = r."""
    if not leak:
        if s < 0:
            return 0.0
        return n * GF * (ref_seg(s) if s < 2 * R else math.pi * R ** 2) * math.sqrt(dp)
    if s < 0:
        return n * ref_leak(dp, 2 * R * DR, 2 * R, R - s - math.pi * R / 4)
    a_vo = ref_seg(min(s, 2 * R)) * math.sqrt(min(s, 2 * R) ** 2 + DR ** 2) / min(s, 2 * R)
    q = GF * a_vo * math.sqrt(dp)
    if s < R:
        c = math.sqrt(s * (2 * R - s))
        l_ll = (2 * (s - R) * c + 2 * R ** 2 * math.asin(c / R) - 4 * R * (s - R) - math.pi * R ** 2) / (4 * (R - c))
        b_ll = 2 * (R - c)
        q += ref_leak(dp, b_ll * DR, b_ll, l_ll)
    return n * q


REFS = {"rectangular": ref_rect, "triangular": ref_tri, "circular": ref_circ}


# ------------------------------------------------------------------------------------------
# basic resistances

def test_gamma_f_and_orifice_law():
    assert el.gamma_f(0.6, 850.0) == pytest.approx(0.029104, abs=5e-7)
    assert el.GAMMA_F_DEFAULT == pytest.approx(0.029104, abs=5e-7)
    alpha, rho, A = 0.62, 870.0, 3e-6
    for dp in (1e5, 37e5, -12e5):
        expected = alpha * A * math.sqrt(2 / rho * abs(dp)) * math.copysign(1.0, dp)
        got = el.orifice_flow(A, 1e5 + dp, 1e5, gamma_F=el.gamma_f(alpha, rho))
        assert got == pytest.approx(expected, rel=1e-13)


def test_orifice_regularized_root_is_laminar_near_zero_and_exact_far_away():
    A, dpt = 1e-6, 1e4
    # far above dp_t the regularized root is the turbulent law (rel. error ~ (dp_t/dp)^2/4)
    q_far = el.orifice_flow(A, 1e7, 0.0, dp_t=dpt)
    assert q_far == pytest.approx(GF * A * math.sqrt(1e7), rel=1e-6)
    # near zero it is linear with slope gamma_F*A/sqrt(dp_t)
    q_small = el.orifice_flow(A, 1.0, 0.0, dp_t=dpt)
    assert q_small == pytest.approx(GF * A / math.sqrt(dpt), rel=1e-8)


def test_throttle_is_hagen_poiseuille():
    Dc, lc = 1e-3, 0.02
    q = el.throttle_flow(3e5, 1e5, D=Dc, l=lc, eta=ETA)
    assert q == pytest.approx(math.pi * Dc ** 4 / (128 * ETA * lc) * 2e5, rel=1e-14)
    # D^4 law and linearity in dp
    assert el.throttle_flow(3e5, 1e5, D=2 * Dc, l=lc, eta=ETA) == pytest.approx(16 * q, rel=1e-14)
    assert el.throttle_flow(1e5, 3e5, D=Dc, l=lc, eta=ETA) == pytest.approx(-q, rel=1e-14)


def test_annular_gap_eccentricity_factor():
    q0 = el.annular_gap_flow(DP, 0.0, D=D, dr=DR, l=0.005, eta=ETA)
    assert q0 == pytest.approx(math.pi * D * DR ** 3 / (12 * ETA * 0.005) * DP, rel=1e-14)
    assert q0 == pytest.approx(el.laminar_gap_flow(DP, 0.0, b=B, dr=DR, l=0.005, eta=ETA), rel=1e-14)
    # a spool lying against the bore leaks 2.5 times as much as a centred one
    q1 = el.annular_gap_flow(DP, 0.0, D=D, dr=DR, l=0.005, eta=ETA, ecc=DR)
    assert q1 / q0 == pytest.approx(2.5, rel=1e-14)


# ------------------------------------------------------------------------------------------
# generic leakage (reference 2.1)

@pytest.mark.parametrize("l_gap", [0.0, 1e-5, 3e-4, 2e-3])
@pytest.mark.parametrize("dp", [1e3, 20e5, 3e7])
def test_leakage_solves_the_series_equation(l_gap, dp):
    b, A = 0.02, 0.02 * DR
    q = el.leakage_flow(dp, 0.0, l_gap=l_gap, b_gap=b, dr=DR, eta=ETA)
    # dp = q^2/(gamma_F*A)^2 + q*12*eta*l/(b*dr^3): orifice and gap carry the same flow
    dp_back = q ** 2 / (GF * A) ** 2 + q * 12 * ETA * l_gap / (b * DR ** 3)
    assert dp_back == pytest.approx(dp, rel=1e-12)
    if l_gap > 0:
        assert q == pytest.approx(ref_leak(dp, A, b, l_gap), rel=1e-9)


def test_leakage_limits_orifice_and_laminar_gap():
    b = 0.03
    # l -> 0: the orifice of area b*dr
    q0 = el.leakage_flow(DP, 0.0, l_gap=0.0, b_gap=b, dr=DR, eta=ETA)
    assert q0 == pytest.approx(el.orifice_flow(b * DR, DP, 0.0), rel=1e-14)
    # long gap: the laminar gap law
    q_long = el.leakage_flow(DP, 0.0, l_gap=0.5, b_gap=b, dr=DR, eta=ETA)
    q_lam = el.laminar_gap_flow(DP, 0.0, b=b, dr=DR, l=0.5, eta=ETA)
    assert q_long == pytest.approx(q_lam, rel=1e-6)
    assert q_long < q_lam   # the orifice only adds resistance


def test_eccentric_spool_leaks_more():
    # long gap: the series law tends to the eccentric laminar gap law (factor 1 + 1.5*(e/dr)^2)
    q_lam = el.laminar_gap_flow(DP, 0.0, b=B, dr=DR, l=0.5, eta=ETA, ecc=DR)
    q = el.leakage_flow(DP, 0.0, l_gap=0.5, b_gap=B, dr=DR, eta=ETA, ecc=DR)
    assert q == pytest.approx(q_lam, rel=1e-5)
    # a covered rectangular edge is exactly that law with l_LL = -s, b_LL = b_Reg
    for ecc in (0.0, 0.4 * DR, DR):
        q_edge = rect(U - 3e-4, **LEAK, ecc=ecc)
        assert q_edge == pytest.approx(
            el.leakage_flow(DP, 0.0, l_gap=3e-4, b_gap=B, dr=DR, eta=ETA, ecc=ecc), rel=1e-14)
    assert rect(U - 3e-4, **LEAK, ecc=DR) > rect(U - 3e-4, **LEAK)
    # the opening itself does not depend on the eccentricity
    assert rect(U + 1e-3, **LEAK, ecc=DR) == rect(U + 1e-3, **LEAK)


def test_leakage_form_has_no_cancellation():
    b, l_gap, dp = 0.03, 1.0, 1e-3   # long gap, tiny dp: q is far below ulp(K*l)
    A = b * DR
    K = 6 * GF ** 2 * A ** 2 * ETA / (b * DR ** 3)
    G = GF ** 2 * A ** 2
    naive = -K * l_gap + math.sqrt(G * dp + (K * l_gap) ** 2)
    eps = G * dp / (K * l_gap) ** 2
    exact = G * dp / (2 * K * l_gap) * 2 / (1 + math.sqrt(1 + eps))
    q = el.leakage_flow(dp, 0.0, l_gap=l_gap, b_gap=b, dr=DR, eta=ETA)
    assert q == pytest.approx(exact, rel=1e-14)
    assert abs(naive - exact) > 0.5 * exact   # the textbook form loses every digit here


def test_leakage_slope_at_zero_dp():
    b, l_gap = 0.03, 2e-4
    P = ca.SX.sym("p")
    q = el.leakage_flow(P, 0.0, l_gap=l_gap, b_gap=b, dr=DR, eta=ETA)
    slope = float(ca.Function("f", [P], [ca.jacobian(q, P)])(0.0))
    # laminar at small dp: the gap conductance b*dr^3/(12*eta*l)
    assert slope == pytest.approx(b * DR ** 3 / (12 * ETA * l_gap), rel=1e-12)
    # pure orifice (l = 0) needs dp_t: slope gamma_F*A/sqrt(dp_t)
    q = el.leakage_flow(P, 0.0, l_gap=0.0, b_gap=b, dr=DR, eta=ETA, dp_t=1e4)
    slope = float(ca.Function("f", [P], [ca.jacobian(q, P)])(0.0))
    assert slope == pytest.approx(GF * b * DR / math.sqrt(1e4), rel=1e-12)


# ------------------------------------------------------------------------------------------
# notch laws: closed forms, Table 2.1, continuity, monotonicity, symmetry

SAMPLES = {  # opening coordinates s = x - u in every regime (away from the 0/0 points of the reference)
    "rectangular": [-3e-4, -1e-5, -1e-7, 1e-7, 2e-5, 5e-4, 4e-3],
    "triangular": [-3e-4, -1e-6, 1e-6, 3e-4, 1.2e-3, 1.999e-3, 2.001e-3, 4e-3],
    "circular": [-3e-4, -1e-6, 1e-6, 1e-4, 5e-4, 0.97e-3, 1.03e-3, 1.7e-3, 1.999e-3, 2.5e-3],
}


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("leak", [False, True])
@pytest.mark.parametrize("dp", [3e4, DP, 250e5])
def test_closed_forms_against_reference(name, leak, dp):
    law, ref = LAWS[name], REFS[name]
    kw = LEAK if leak else {}
    for s in SAMPLES[name]:
        assert law(U + s, dp, 0.0, **kw) == pytest.approx(ref(s, dp, leak), rel=1e-9, abs=1e-20), (name, s)


def test_table_2_1_reference_values():
    """Reference 2.6: x = 0.001 m, dp = 20 bar, gamma_F = 0.029104, n_N = 4, four digits."""
    x = 0.001
    four = lambda q: float(f"{q:.3e}")  # noqa: E731
    assert four(rect(x, **LEAK)) == 6.468e-4
    assert four(tri(x, **LEAK)) == 2.181e-5
    assert four(circ(x, **LEAK)) == 1.015e-4


def test_figure_magnitudes():
    """Plot ranges of thesis Figs. 2.4, 2.7, 2.9 (axes 0..6e-3, 0..6e-3, 0..6e-4 m^3/s)."""
    x = 5e-3
    assert 5e-3 < rect(x) < 6e-3
    assert 3e-3 < tri(x) < 6e-3
    full = N * GF * math.pi * R ** 2 * math.sqrt(DP)
    assert circ(x) == pytest.approx(full, rel=1e-14) and 5e-4 < full < 6e-4
    # zoomed Fig. 2.7b: the flow at x = b4 + u lies between 3e-4 and 4.5e-4
    assert 3e-4 < tri(U + B4) < 4.5e-4


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("leak", [False, True])
def test_continuous_at_regime_boundaries(name, leak):
    law = LAWS[name]
    kw = LEAK if leak else {}
    for xb in BOUNDS[name]:
        q_b = law(xb, **kw)
        for h in (1e-10, 1e-12):
            left, right = law(xb - h, **kw), law(xb + h, **kw)
            # the steepest bounded slope here is gamma_F*b_Reg*sqrt(dp) ~ 1.3 m^2/s; the leaking
            # circular notch rises like sqrt(s) after s = 0 (~4e-6*sqrt(h), see below). A jump
            # (a missing or doubled leakage term) would be ~1e-5 m^3/s.
            tol = 2.0 * h + 1e-5 * math.sqrt(h) + 1e-12 * abs(q_b)
            assert abs(right - left) <= tol, (name, leak, xb, h, right - left)
            assert abs(q_b - left) <= tol and abs(right - q_b) <= tol


def test_triangle_opening_area_jump_made_up_by_leakage():
    """Reference 2.3: A_VO jumps by (b_Reg - n_N*a4)*dr at s = b4; the leakage makes up for it."""
    h = 1e-13
    a_left = el.triangular_area(U + B4 - h, d=D, a4=A4, b4=B4, n_N=N, u=U, dr=DR)
    a_right = el.triangular_area(U + B4, d=D, a4=A4, b4=B4, n_N=N, u=U, dr=DR)
    assert a_right - a_left == pytest.approx((B - N * A4) * DR, rel=1e-6)
    q_leak_only = tri(U + B4 - h, **LEAK) - GF * a_left * math.sqrt(DP)
    assert q_leak_only == pytest.approx(GF * (B - N * A4) * DR * math.sqrt(DP), rel=1e-6)


X_GRID = np.unique(np.concatenate([
    np.linspace(-1e-3, 6e-3, 140001),
    U + np.geomspace(1e-14, 1e-3, 4000), U - np.geomspace(1e-14, 1e-3, 4000),
    U + R - np.geomspace(1e-14, 1e-3, 4000), U + B4 - np.geomspace(1e-14, 1e-3, 4000),
]))


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("leak", [False, True])
def test_monotonic_opening(name, leak):
    q = LAWS[name](X_GRID, **(LEAK if leak else {}))
    steps = np.diff(q)
    assert np.all(steps >= -1e-14 * np.abs(q[1:])), (name, leak, steps.min())
    assert q[-1] > 100 * q[0] if leak else q[0] == 0.0


def test_monotonic_areas():
    areas = [
        el.rectangular_area(X_GRID, d=D, u=U), el.rectangular_area(X_GRID, d=D, u=U, dr=DR),
        el.triangular_area(X_GRID, d=D, a4=A4, b4=B4, n_N=N, u=U),
        el.circular_area(X_GRID, r=R, n_N=N, u=U), el.circular_area(X_GRID, r=R, n_N=N, u=U, dr=DR),
    ]
    for a in areas:
        assert np.all(np.diff(a) >= -1e-14 * np.abs(a[1:]))
        assert a[0] == 0.0 and a[-1] > 0.0
    assert el.circular_area(U + 2 * R, r=R, n_N=N, u=U) == pytest.approx(N * math.pi * R ** 2, rel=1e-15)
    assert el.circular_area(U + R, r=R, n_N=1, u=U) == pytest.approx(0.5 * math.pi * R ** 2, rel=1e-15)


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("kw", [{}, LEAK, dict(LEAK, dp_t=5e3), {"dp_t": 5e3}])
def test_flow_reversal_antisymmetric(name, kw):
    law = LAWS[name]
    x = np.linspace(-1e-3, 4e-3, 2001)
    for p_a, p_b in ((DP, 0.0), (3e6, 2.9e6), (1e5, 1e5 + 1.0)):
        q_ab, q_ba = law(x, p_a, p_b, **kw), law(x, p_b, p_a, **kw)
        np.testing.assert_allclose(q_ba, -q_ab, rtol=1e-14, atol=0.0)
        assert np.all(np.sign(q_ab[law(x, p_a, p_b, **kw) != 0]) == np.sign(p_a - p_b))


def test_leakage_at_least_ideal_and_converging():
    x = np.linspace(-1e-3, 6e-3, 70001)
    for name, law in LAWS.items():
        q_i, q_l = law(x), law(x, **LEAK)
        assert np.all(q_l >= q_i), name
        # covered edge: only leakage flows, and it grows towards the opening
        closed = x < U
        assert np.all(q_i[closed] == 0.0) and np.all(q_l[closed] > 0.0)
        assert np.all(np.diff(q_l[closed]) > 0)
    # far from the opening the curves coincide (reference 2.6)
    s = 4.5e-3
    assert rect(U + s, **LEAK) / rect(U + s) - 1 == pytest.approx(math.sqrt(1 + (DR / s) ** 2) - 1, rel=1e-6)
    assert rect(U + s, **LEAK) / rect(U + s) - 1 < 1e-5
    assert tri(U + s, **LEAK) / tri(U + s) - 1 < 2e-5
    # circular: a constant tilt factor sqrt(1 + dr^2/(4 r^2)) once fully open
    assert circ(U + s, **LEAK) / circ(U + s) == pytest.approx(math.sqrt(1 + DR ** 2 / (4 * R ** 2)), rel=1e-13)
    # relative difference shrinks with the opening
    for law in (rect, tri):
        rel = [law(U + s, **LEAK) / law(U + s) - 1 for s in (1e-4, 1e-3, 4e-3)]
        assert rel[0] > rel[1] > rel[2]


def test_overlap_and_opening_direction():
    x = np.linspace(-3e-3, 3e-3, 6001)
    for law in LAWS.values():
        for kw in ({}, LEAK):
            np.testing.assert_allclose(law(x, direction=-1, **kw), law(-x, **kw), rtol=1e-15, atol=0.0)
        # ideal edge closed over the whole overlap, open beyond it
        q = law(x)
        assert np.all(q[x < U] == 0.0) and np.all(q[x > U + 1e-6] > 0.0)
        q_mirror = law(x, direction=-1)
        assert np.all(q_mirror[x > -U] == 0.0) and np.all(q_mirror[x < -U - 1e-6] > 0.0)
    # the overlap only shifts the law
    assert rect(2e-3, u=0.0) == pytest.approx(rect(2e-3 + U), rel=1e-15)


def test_more_notches_more_flow():
    for law in (tri, circ):
        q1, q4 = law(U + 5e-4, n_N=1), law(U + 5e-4, n_N=4)
        assert q4 == pytest.approx(4 * q1, rel=1e-14)


def test_numpy_returns_float_for_scalars_and_keeps_shape():
    assert isinstance(rect(1e-3), float)
    x = np.linspace(0, 1e-3, 12).reshape(3, 4)
    assert tri(x, **LEAK).shape == (3, 4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # no 0/0 or invalid sqrt in branches not taken
        for law in LAWS.values():
            law(X_GRID, **LEAK)
            law(X_GRID, 0.0, 0.0, **LEAK)
            law(X_GRID)


# ------------------------------------------------------------------------------------------
# CasADi: agreement with numpy, symbolic parameters, finite derivatives

def _casadi_function(name, kw, symbolic_params=False):
    X, PH, PL = ca.SX.sym("x"), ca.SX.sym("ph"), ca.SX.sym("pl")
    params, values = [], []
    if symbolic_params:   # parameters as the engine passes them: SX symbols
        kw = dict(kw)
        for key in ("dr", "eta", "dp_t", "u", "gamma_F"):
            if key in kw or key in ("u", "gamma_F"):
                sym = ca.SX.sym(key)
                values.append(kw.get(key, {"u": U, "gamma_F": GF}.get(key)))
                params.append(sym)
                kw[key] = sym
    q = LAWS[name](X, PH, PL, **kw)
    assert isinstance(q, ca.SX)
    f = ca.Function("q", [X, PH, PL] + params, [q, ca.jacobian(q, X), ca.jacobian(q, PH)])
    return (lambda x, ph, pl: [float(v) for v in f(x, ph, pl, *values)])


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("kw", [{}, LEAK, dict(LEAK, dp_t=2e3)])
@pytest.mark.parametrize("symbolic_params", [False, True])
def test_numpy_and_casadi_agree(name, kw, symbolic_params):
    f = _casadi_function(name, kw, symbolic_params)
    xs = sorted(set(np.linspace(-1e-3, 5e-3, 61)) | set(BOUNDS[name])
                | {b + h for b in BOUNDS[name] for h in (-1e-9, 1e-9)})
    for ph in (DP, -5e5, 0.0):
        q_np = LAWS[name](np.array(xs), ph, 0.0, **kw)
        q_ca = [f(x, ph, 0.0)[0] for x in xs]
        np.testing.assert_allclose(q_ca, q_np, rtol=1e-12, atol=1e-22)


def test_symbolic_dp_t_zero_is_exact():
    X, T = ca.SX.sym("x"), ca.SX.sym("dp_t")
    q = rect(X, 4e5, 0.0, dp_t=T, **LEAK)
    f = ca.Function("q", [X, T], [q])
    for x in (U - 1e-4, U + 3e-4):
        assert float(f(x, 0.0)) == pytest.approx(rect(x, 4e5, 0.0, **LEAK), rel=1e-14)
        assert float(f(x, 1e3)) == pytest.approx(rect(x, 4e5, 0.0, dp_t=1e3, **LEAK), rel=1e-14)
    assert float(f(U + 3e-4, 0.0)) != float(f(U + 3e-4, 1e5))


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("leak", [False, True])
def test_finite_slope_at_zero_dp_with_transition_pressure(name, leak):
    dpt = 1e4
    kw = dict(LEAK if leak else {}, dp_t=dpt)
    f = _casadi_function(name, kw)
    xs = list(np.linspace(-1e-3, 5e-3, 121)) + BOUNDS[name]
    for x in xs:
        q, _, dq_dp = f(x, 3e5, 3e5)
        assert q == 0.0
        assert math.isfinite(dq_dp) and dq_dp >= 0.0
        # the slope is that of the linearized law: q(dp) ~ slope*dp for |dp| << dp_t
        q_small = LAWS[name](x, 3e5 + 1e-2, 3e5, **kw)
        assert q_small == pytest.approx(dq_dp * 1e-2, rel=1e-6, abs=1e-30)
    # open ideal rectangular edge: gamma_F*A/sqrt(dp_t), the regularized orifice
    if name == "rectangular" and not leak:
        assert f(U + 1e-3, 0.0, 0.0)[2] == pytest.approx(GF * B * 1e-3 / math.sqrt(dpt), rel=1e-12)
    # without dp_t a covered leaking edge is still laminar, hence smooth, at dp = 0
    if leak:
        g = _casadi_function(name, LEAK)
        assert math.isfinite(g(U - 1e-4, 0.0, 0.0)[2]) and g(U - 1e-4, 0.0, 0.0)[2] > 0


def test_slopes_in_x_at_the_opening():
    # rectangular with leakage: a kink, slope 6*gamma_F^2*b_Reg*eta/dr just before s = 0 (independent
    # of dp: the leakage becomes orifice-limited), 0 at s = 0 (cone surface has zero slope)
    K = 6 * GF ** 2 * B * ETA / DR
    for dp in (DP, 50e5):
        f = _casadi_function("rectangular", LEAK)
        assert f(U - 1e-12, dp, 0.0)[1] == pytest.approx(K, rel=1e-6)
        assert f(U, dp, 0.0)[1] == 0.0
    # ideal rectangular: slope jumps from 0 to gamma_F*b_Reg*sqrt(dp)
    f = _casadi_function("rectangular", {})
    assert f(U - 1e-9, DP, 0.0)[1] == 0.0
    assert f(U, DP, 0.0)[1] == pytest.approx(GF * B * math.sqrt(DP), rel=1e-14)
    # triangular, ideal and leaking; circular ideal: finite everywhere including the boundaries
    for name, kw in (("triangular", {}), ("triangular", LEAK), ("circular", {}), ("circular", LEAK)):
        f = _casadi_function(name, kw)
        for xb in BOUNDS[name]:
            for x in (xb - 1e-9, xb, xb + 1e-9):
                assert math.isfinite(f(x, DP, 0.0)[1]), (name, kw, x)
    assert _casadi_function("triangular", {})(U, DP, 0.0)[1] == 0.0
    assert _casadi_function("circular", {})(U, DP, 0.0)[1] == 0.0


def test_circular_leakage_slope_grows_like_inverse_root():
    """The uncovered chord c = sqrt(s*(2r - s)) makes dq/dx ~ s^(-1/2) just after s = 0 (value stays
    continuous): the difference quotient times sqrt(h) tends to a constant."""
    q0 = circ(U, **LEAK)
    scaled = [(circ(U + h, **LEAK) - q0) / h * math.sqrt(h) for h in (1e-12, 1e-11, 1e-10)]
    assert scaled[0] > 0
    assert scaled[1] == pytest.approx(scaled[0], rel=0.02)
    assert scaled[2] == pytest.approx(scaled[0], rel=0.05)


# ------------------------------------------------------------------------------------------
# bad input

BAD = [
    (lambda: rect(1e-3, d=-0.01), "d"),
    (lambda: rect(1e-3, d=0.0), "d"),
    (lambda: rect(1e-3, u=-1e-4), "u"),
    (lambda: rect(1e-3, leakage=True, dr=DR, eta=0.0), "eta"),
    (lambda: rect(1e-3, leakage=True, dr=DR), "eta"),
    (lambda: rect(1e-3, leakage=True, eta=ETA), "dr"),
    (lambda: rect(1e-3, leakage=True, dr=-DR, eta=ETA), "dr"),
    (lambda: rect(1e-3, gamma_F=0.0), "gamma_F"),
    (lambda: rect(1e-3, dp_t=-1.0), "dp_t"),
    (lambda: rect(1e-3, direction=0), "direction"),
    (lambda: rect(1e-3, leakage=True, dr=DR, eta=ETA, ecc=2 * DR), "ecc"),
    (lambda: tri(1e-3, n_N=20), "n_N*a4"),
    (lambda: tri(1e-3, n_N=2.5), "n_N"),
    (lambda: tri(1e-3, n_N=0), "n_N"),
    (lambda: el.triangular_flow(1e-3, DP, 0.0, d=D, a4=-A4, b4=B4), "a4"),
    (lambda: el.triangular_flow(1e-3, DP, 0.0, d=D, a4=A4, b4=0.0), "b4"),
    (lambda: el.circular_flow(1e-3, DP, 0.0, r=-R), "r"),
    (lambda: circ(1e-3, n_N=16), "2*r"),
    (lambda: circ(1e-3, leakage=True, dr=DR, eta=0.0), "eta"),
    (lambda: el.leakage_flow(DP, 0.0, l_gap=-1e-3, b_gap=0.01, dr=DR, eta=ETA), "l_gap"),
    (lambda: el.leakage_flow(DP, 0.0, l_gap=1e-3, b_gap=0.01, dr=DR, eta=0.0), "eta"),
    (lambda: el.throttle_flow(DP, 0.0, D=1e-3, l=0.0, eta=ETA), "l"),
    (lambda: el.annular_gap_flow(DP, 0.0, D=D, dr=DR, l=1e-3, eta=-1.0), "eta"),
    (lambda: el.orifice_flow(-1e-6, DP, 0.0), "area"),
    (lambda: el.rectangular_area(1e-3, d=D, dr=-1e-6), "dr"),
    (lambda: rect(1e-3, d=float("nan")), "d"),
]


@pytest.mark.parametrize("call, param", BAD)
def test_bad_parameters_raise_parameter_error(call, param):
    with pytest.raises(ParameterError) as info:
        call()
    msg = str(info.value)
    assert param in msg
    assert ";" in msg   # the message goes on to say what to do
    assert isinstance(info.value, ValueError)


def test_symbolic_parameters_are_not_checked_here():
    # the engine range-checks symbolic parameters; building the expression must not fail
    q = el.triangular_flow(0.001, DP, 0.0, d=ca.SX.sym("d"), a4=A4, b4=B4, n_N=N, **LEAK)
    assert isinstance(q, ca.SX)
