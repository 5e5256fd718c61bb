"""Input-affine form, Lie derivatives, relative degree, normal form and zero dynamics
(hydronet.control, issue 10) against closed forms."""
from __future__ import annotations

import warnings

import casadi as ca
import numpy as np
import pytest

import hydronet as hn
from hydronet import control as ctl
from hydronet.components import ControlledFlowSource, Damper, Fixed, Force, Mass, PistonVolume, Spring, Volume
from hydronet.errors import HydronetError, ModelError, UnknownPathError

from conftest import constant_e_fluid, fed_series_orifices

E, A, V0, M, K, D = 1.5e9, 1e-4, 1e-5, 2.0, 1e4, 50.0


def cylinder() -> hn.System:
    """Controlled flow into a piston chamber; piston mass on a spring and damper to the housing:
    p' = E/(V0 + A s) (u - A v), s' = v, m v' = A p - k s - d v."""
    c = hn.Circuit("cylinder", fluid=constant_e_fluid(E))
    src = c.add("src", ControlledFlowSource())
    ch = c.add("ch", PistonVolume(V0=V0, A=A, p0=1e6))
    m = c.add("m", Mass(m=M))
    sp = c.add("sp", Spring(c=K))
    d = c.add("d", Damper(d=D))
    w = c.add("w", Fixed())
    c.connect(src.port, ch.port)
    c.connect(ch.flange, m.a)
    c.connect(m.b, sp.b, d.b)
    c.connect(sp.a, d.a, w.flange)
    return hn.compile(c)


@pytest.fixture(scope="module")
def cyl() -> hn.System:
    return cylinder()


def test_cylinder_position_output_relative_degree_three(cyl):
    m = ctl.affine(cyl, ["src.u"], ["m.a.s"])
    assert m.states == ["ch.port.p", "m.a.s", "m.v"] and m.inputs == ["src.u"] and m.outputs == ["m.a.s"]
    assert m.relative_degree() == (3,)
    assert m.relative_degree_method == ("symbolic",)
    p = m.p_default
    for x in ([1e6, 0.0, 0.0], [3e6, 2e-2, 0.1]):
        volume = V0 + A * x[1]
        assert float(m.lie_g(2)(x, p)) == pytest.approx(A * E / (M * volume), rel=1e-12)
        assert float(m.lie_g(1)(x, p)) == 0.0 and float(m.lie_g(0)(x, p)) == 0.0
        assert float(m.lie(1)(x, p)) == pytest.approx(x[2])
        assert float(m.lie(2)(x, p)) == pytest.approx((A * x[0] - K * x[1] - D * x[2]) / M, rel=1e-12)
        # f, g, h are the compiled equations split at u = 0
        xdot = np.asarray(cyl.f_ode(0.0, x, [], p, [3e-5])).ravel()
        split = np.asarray(m.f(x, p)).ravel() + np.asarray(m.g(x, p)).ravel() * 3e-5
        np.testing.assert_allclose(split, xdot, rtol=1e-12)
        assert float(m.h(x, p)) == x[1]
    assert m.decoupling_matrix([1e6, 0.0, 0.0]) == pytest.approx(np.array([[A * E / (M * V0)]]))
    zd = m.zero_dynamics()
    assert zd.eigenvalues.size == 0 and zd.states == [] and zd.minimum_phase


def test_cylinder_pressure_output_zero_dynamics_are_the_mass_spring_damper(cyl):
    m = ctl.affine(cyl, ["src.u"], ["ch.port.p"])
    assert m.relative_degree() == (1,)
    x_eq = [1e6, A * 1e6 / K, 0.0]                       # A p = k s: an equilibrium
    assert float(m.lie_g(0)(x_eq, m.p_default)) == pytest.approx(E / (V0 + A * x_eq[1]), rel=1e-12)
    zd = m.zero_dynamics(x_eq)
    expected = np.sort_complex(np.roots([M, D, K]))
    np.testing.assert_allclose(np.sort_complex(zd.eigenvalues), expected, rtol=1e-10)
    assert zd.states == ["m.a.s", "m.v"] and zd.minimum_phase
    assert zd.u_star == pytest.approx([0.0], abs=1e-20)   # v = 0: no flow holds the pressure
    nf = m.normal_form(x_eq)
    assert nf.xi_names == ["ch.port.p"] and nf.internal_states == ["m.a.s", "m.v"]
    xi, eta = nf.transform(x_eq, m.p_default)
    assert float(xi) == 1e6 and list(np.asarray(eta).ravel()) == x_eq[1:]
    # the internal dynamics depend on the input only through the states here (non-BI form kept)
    eta_dot = np.asarray(nf.internal_dynamics([1e6, 0.0, 0.1], [1e-5], m.p_default)).ravel()
    np.testing.assert_allclose(eta_dot, [0.1, (A * 1e6 - D * 0.1) / M])


class CurvedOutput(hn.Component):
    """Test component: a' = -a + u, c' = -c + a^2, output y = a + c^2 (a curved zero-dynamics manifold)."""

    u = hn.RealInput("input [1]", unit="1")
    a = hn.Variable(0.5, nominal=1.0, unit="1", description="first state")
    c = hn.Variable(0.25, nominal=1.0, unit="1", description="second state")
    y = hn.Variable(0.0, nominal=1.0, unit="1", description="output")

    def equations(self):
        return [hn.Eq(hn.der(self.a), -self.a + self.u), hn.Eq(hn.der(self.c), -self.c + self.a ** 2),
                hn.Eq(self.y, self.a + self.c ** 2)]


def test_zero_dynamics_on_a_curved_manifold():
    c = hn.Circuit("curved")
    c.add("k", CurvedOutput())
    m = ctl.affine(hn.compile(c), ["k.u"], ["k.y"])
    assert m.states == ["k.a", "k.c"] and m.relative_degree() == (1,)
    # y held: a = y0 - c^2, c' = -c + a^2, so d c'/dc = -1 - 4 a c on the manifold (equilibrium c = a^2)
    for a in (0.5, -0.7):
        zd = m.zero_dynamics([a, a * a])
        assert zd.states == ["k.c"]
        assert zd.eigenvalues.real == pytest.approx([-1.0 - 4.0 * a ** 3], rel=1e-10)
        assert zd.u_star == pytest.approx([a], rel=1e-12)   # the equilibrium input
    assert ctl.affine(hn.compile(c), ["k.u"], ["k.y"]).zero_dynamics([0.5, 0.25]).minimum_phase
    assert not m.zero_dynamics([-0.7, 0.49]).minimum_phase
    with pytest.warns(hn.errors.HydronetWarning, match="not an equilibrium"):
        m.zero_dynamics([0.5, 0.9])


def chain(n: int, masses, springs) -> hn.System:
    """n masses in a row joined by springs; a force on the first, the first tied to the wall."""
    c = hn.Circuit(f"chain{n}")
    ms = [c.add(f"m{i}", Mass(m=masses[i])) for i in range(n)]
    f = c.add("F", Force())
    wall = c.add("wall", Fixed())
    tie = c.add("tie", Spring(c=5e3))
    c.connect(wall.flange, tie.a)
    c.connect(tie.b, ms[0].a, f.flange)
    for i in range(n - 1):
        s = c.add(f"s{i}", Spring(c=springs[i]))
        c.connect(ms[i].b, s.a)
        c.connect(s.b, ms[i + 1].a)
    return hn.compile(c)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_chain_of_masses_relative_degree_two_n(n):
    masses, springs = [1.0, 2.0, 0.5][:n], [3e3, 7e3][: n - 1]
    system = chain(n, masses, springs)
    m = ctl.affine(system, ["F.u"], [f"m{n - 1}.a.s"])
    assert m.relative_degree() == (2 * n,)
    x = system.x_start()
    gain = float(m.lie_g(2 * n - 1)(x, m.p_default))
    assert gain == pytest.approx(np.prod(springs) / np.prod(masses), rel=1e-12)
    assert m.zero_dynamics().eigenvalues.size == 0


class SquareFlowSource(hn.Component):
    """Test component: delivers K*u^2 [m^3/s] (the input enters nonlinearly)."""

    port = hn.HydraulicPort("outlet")
    u = hn.RealInput("signal [1]", unit="1", nominal=1e-2)
    K = hn.Parameter(1.0, "m^3/s", description="gain")

    def equations(self):
        return [hn.Eq(-self.port.q, self.K * self.u ** 2)]


def square_source_volume() -> hn.System:
    c = hn.Circuit("square", fluid=constant_e_fluid(E))
    src = c.add("src", SquareFlowSource())
    vol = c.add("vol", Volume(V=1e-4, p0=1e6))
    c.connect(src.port, vol.port)
    return hn.compile(c)


def test_nonlinear_input_refused_then_extended():
    system = square_source_volume()
    with pytest.raises(ModelError, match=r"src\.u.*component src.*vol\.port\.p.*extend=True") as err:
        ctl.affine(system, ["src.u"], ["vol.port.p"])
    assert isinstance(err.value, HydronetError)
    m = ctl.affine(system, ["src.u"], ["vol.port.p"], extend=True)
    assert m.states == ["vol.port.p", "src.u.ext"] and m.inputs == ["der(src.u.ext)"]
    assert m.extended == {"src.u": "src.u.ext"}
    x = [1e6, 1e-2]
    assert m.relative_degree(x) == (2,)                  # one more than an affine flow source
    assert float(m.lie_g(1)(x, m.p_default)) == pytest.approx(E / 1e-4 * 2 * 1e-2, rel=1e-12)
    # at u = 0 the gain 2 K u vanishes: the relative degree is not defined there
    with pytest.raises(ModelError, match="not defined at"):
        m.relative_degree()
    # held-input start value through params
    m2 = ctl.affine(system, ["src.u"], ["vol.port.p"], extend=True, params={"src.u": 0.02})
    assert m2.x0[-1] == 0.02 and m2.relative_degree() == (2,)


def two_masses(shared_force: bool) -> hn.System:
    c = hn.Circuit("two_masses")
    m1, m2 = c.add("m1", Mass(m=1.0)), c.add("m2", Mass(m=4.0))
    f1, f2 = c.add("F1", Force()), c.add("F2", Force())
    s = c.add("s", Spring(c=1e3))
    c.connect(m1.b, s.a)
    c.connect(s.b, m2.a)
    c.connect(f1.flange, m1.a)
    c.connect(f2.flange, m1.b if shared_force else m2.b)
    return hn.compile(c)


def test_mimo_vector_relative_degree_and_decoupling_matrix():
    m = ctl.affine(two_masses(False), ["F1.u", "F2.u"], ["m1.a.s", "m2.a.s"])
    assert m.relative_degree() == (2, 2)
    np.testing.assert_allclose(m.decoupling_matrix(m.x0), np.diag([1.0, 0.25]), rtol=1e-12)
    assert isinstance(m.decoupling_matrix(), ca.Function)
    assert m.zero_dynamics().eigenvalues.size == 0


def test_mimo_singular_decoupling_matrix_refused():
    m = ctl.affine(two_masses(True), ["F1.u", "F2.u"], ["m1.a.s", "m2.a.s"])
    with pytest.raises(ModelError, match="decoupling matrix.*singular"):
        m.relative_degree()


def series_orifices() -> hn.System:
    """Controlled flow into a volume drained through two orifices in series (a torn node)."""
    return hn.compile(fed_series_orifices(E))


def test_tear_variables_eliminated_by_the_implicit_function_theorem():
    system = series_orifices()
    assert system.nz > 0
    m = ctl.affine(system, ["src.u"], ["vol.port.p"])
    assert m.relative_degree() == (1,)
    p = m.p_default
    expl = system.explicit()
    for pv in (50e5, 20e5):
        x = [pv]
        assert float(m.lie_g(0)(x, p)) == pytest.approx(E / 1e-4, rel=1e-12)
        xdot = float(expl(0.0, x, p, [0.0])[0])
        assert float(m.lie(1)(x, p)) == pytest.approx(xdot, rel=1e-9)
        # L_f^2 h = d(L_f h)/dp * f: compare with a central difference of L_f h along p
        dp = 1.0
        slope = (float(m.lie(1)([pv + dp], p)) - float(m.lie(1)([pv - dp], p))) / (2 * dp)
        assert float(m.lie(2)(x, p)) == pytest.approx(slope * xdot, rel=1e-5)


class TimedFlow(hn.Component):
    """Test component: a flow u + 1e-6*t (explicit time dependence)."""

    port = hn.HydraulicPort("outlet")
    u = hn.RealInput("flow [m^3/s]", unit="m^3/s")

    def equations(self):
        return [hn.Eq(-self.port.q, self.u + 1e-6 * hn.time)]


def test_refusals_name_the_path_and_the_fix(cyl):
    with pytest.raises(UnknownPathError, match="src.uu"):
        ctl.affine(cyl, ["src.uu"], ["m.a.s"])
    with pytest.raises(UnknownPathError, match="not an output"):
        ctl.affine(cyl, ["src.u"], ["m.a.s"]).lie(0, "m.q")
    with pytest.raises(ModelError, match="depend on the inputs directly"):
        ctl.affine(cyl, ["src.u"], ["src.port.q"])
    c = hn.Circuit("timed", fluid=constant_e_fluid(E))
    src, vol = c.add("src", TimedFlow()), c.add("vol", Volume(V=1e-4))
    c.connect(src.port, vol.port)
    with pytest.raises(ModelError, match=r"time explicitly in der\(vol\.port\.p\)"):
        ctl.affine(hn.compile(c), ["src.u"], ["vol.port.p"])
    # an output the input does not reach
    c2 = hn.Circuit("unreached", fluid=constant_e_fluid(E))
    s2, v2 = c2.add("src", ControlledFlowSource()), c2.add("v2", Volume(V=1e-4))
    c2.add("v3", Volume(V=1e-4))                  # a volume no input reaches
    c2.connect(s2.port, v2.port)
    c2.add("other", Fixed())
    with pytest.raises(ModelError, match="not reached"):
        ctl.affine(hn.compile(c2), ["src.u"], ["v3.port.p"]).relative_degree()


def test_operating_point_as_evaluation_point(cyl):
    op = hn.steady_state(cyl, inputs={"src.u": 0.0}, start={"ch.port.p": 2e6}, hold=["ch.port.p"])
    assert op["m.a.s"] == pytest.approx(A * 2e6 / K, rel=1e-9)
    m = ctl.affine(cyl, ["src.u"], ["ch.port.p"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        zd = m.zero_dynamics(op)
    assert zd.invariance_residual < 1e-9
    np.testing.assert_allclose(np.sort_complex(zd.eigenvalues), np.sort_complex(np.roots([M, D, K])), rtol=1e-10)
    assert m.relative_degree(op) == (1,)
