"""Zero dynamics (hydronet.control.zero_dynamics) against the invariant zeros of the linearization.

At an equilibrium with the outputs held, the eigenvalues of the linearized zero dynamics are the
invariant zeros of the linearized plant (A, B, C, D): the finite generalized eigenvalues of the
Rosenbrock system matrix pencil ``([[A, B], [C, D]], [[I, 0], [0, 0]])``. Those are computed here
independently of the normal form (``hydronet.analysis.linearize`` and scipy's QZ), on the 13-state
MIMO transmission (relative degree (2, 2); refused before because the rows of d xi/dx differ by
fourteen decades), the vane pump servo with the spool position (r = 3) and with the solenoid force
(r = 5, spool inside its overlap), and a flow-driven cylinder with the pressure output whose zero
dynamics are the mass-spring-damper ``m l^2 + d l + k = 0``.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg

import hydronet as hn
from hydronet import control as ctl
from hydronet.analysis import linearize
from hydronet.circuits import transmission as T
from hydronet.circuits.vane_pump_servo import (RING_POSITION, SOLENOID_INPUT, SPOOL_INPUT, design_equilibrium,
                                               hold_point, ring_position_for_flow, vane_pump_servo)
from hydronet.errors import HydronetWarning

from test_control_affine import A, D, E, K, M, V0, cylinder


def invariant_zeros(a, b, c, d, x_scale, u_scale, y_scale) -> np.ndarray:
    """Finite generalized eigenvalues of the Rosenbrock pencil, in scaled units (``x = Dx x_s`` etc.:
    the pencil's zeros do not change, QZ's accuracy does)."""
    a = a / x_scale[:, None] * x_scale[None, :]
    b = b / x_scale[:, None] * u_scale[None, :]
    c = c / y_scale[:, None] * x_scale[None, :]
    d = d / y_scale[:, None] * u_scale[None, :]
    n, m = b.shape
    big = np.block([[a, b], [c, d]])
    eye = np.zeros_like(big)
    eye[:n, :n] = np.eye(n)
    lam = scipy.linalg.eigvals(big, eye)
    lam = lam[np.isfinite(lam) & (np.abs(lam) < 1e12)]
    return lam[np.lexsort((lam.imag, lam.real))]


def extend_first_input(a, b):
    """(A, B) with an integrator in front of input 0 (the model's dynamic extension)."""
    n, m = b.shape
    a_e = np.zeros((n + 1, n + 1))
    a_e[:n, :n], a_e[:n, n] = a, b[:, 0]
    b_e = np.zeros((n + 1, m))
    b_e[:n, 1:], b_e[n, 0] = b[:, 1:], 1.0
    return a_e, b_e


def assert_same_spectrum(got: np.ndarray, expected: np.ndarray, rtol: float) -> None:
    assert got.shape == expected.shape
    # match each eigenvalue to its nearest partner (robust to the order of a conjugate pair)
    left = list(expected)
    for lam in got:
        k = int(np.argmin([abs(lam - e) for e in left]))
        assert abs(lam - left[k]) <= rtol * max(abs(left[k]), 1.0), (lam, left[k])
        left.pop(k)


# --------------------------------------------------------------------------------------------
# the transmission, MIMO (2, 2)


@pytest.fixture(scope="module")
def transmission_design():
    ds = hn.compile(T.transmission(servo="ideal"))
    op_d = T.operating_point(ds, 11e5, 3.5e-4)
    m = ctl.affine(ds, [T.SERVO_INPUT, T.SOLENOID_INPUT], [T.CLUTCH_PRESSURE, T.SECONDARY_FLOW],
                   extend=[T.SERVO_INPUT])
    return ds, op_d, m


def test_transmission_zero_dynamics_are_the_invariant_zeros(transmission_design):
    ds, op, m = transmission_design
    assert m.nx == 13 and m.relative_degree(op) == (2, 2)
    with warnings.catch_warnings():
        warnings.simplefilter("error", HydronetWarning)          # op is an equilibrium of the held loop
        zd = m.zero_dynamics(op)
    assert zd.eigenvalues.shape == (13 - 4,) and len(zd.states) == 9
    assert zd.invariance_residual < 1e-8
    lin = linearize(ds, op, inputs=[T.SERVO_INPUT, T.SOLENOID_INPUT], outputs=[T.CLUTCH_PRESSURE, T.SECONDARY_FLOW])
    a, b = extend_first_input(lin.A, lin.B)
    x_scale = zd.scale
    zeros = invariant_zeros(a, b, lin.C @ np.eye(ds.nx, ds.nx + 1), lin.D, x_scale,
                            np.array([1e-4, 10.0]), np.array([1e6, 1e-4]))
    assert_same_spectrum(zd.eigenvalues, zeros, rtol=1e-6)
    # the three first-order loads (demand, clutch leak, servo bias) no input reaches: zeros at -1/tau_w
    tau_w = T.TRANSMISSION_DEFAULTS["tau_w"][0]
    assert np.sum(np.abs(zd.eigenvalues + 1.0 / tau_w) < 1e-6 / tau_w) == 3
    assert zd.minimum_phase


def test_transmission_normal_form_is_a_coordinate_change(transmission_design):
    _, op, m = transmission_design
    nf = m.normal_form(op)
    assert nf.jacobian.shape == (13, 13)
    scaled = nf.jacobian * m.zero_dynamics(op).scale[None, :]
    scaled /= np.linalg.norm(scaled, axis=1, keepdims=True)
    assert np.linalg.cond(scaled) < 1e8


# --------------------------------------------------------------------------------------------
# the vane pump servo, r = 3 (spool position) and r = 5 (solenoid force)


def test_vane_pump_servo_r3_zero_dynamics_are_the_invariant_zero():
    system = hn.compile(vane_pump_servo(edge="drop"))
    m = ctl.affine(system, [SPOOL_INPUT], [RING_POSITION])
    eq = design_equilibrium(ring_position_for_flow(4e-4))
    x = np.array([eq[s] for s in m.states])
    u_hold = float(m.zero_dynamics(x).u_star[0])
    op = hn.steady_state(system, inputs={SPOOL_INPUT: u_hold}, guess=x)
    np.testing.assert_allclose(op.x[:3], x[:3], rtol=1e-5)        # the closed-form equilibrium
    with warnings.catch_warnings():
        warnings.simplefilter("error", HydronetWarning)
        zd = m.zero_dynamics(op.x)
    assert m.relative_degree(op.x) == (3,) and zd.eigenvalues.shape == (1,)
    lin = linearize(system, op, inputs=[SPOOL_INPUT], outputs=[RING_POSITION])
    zeros = invariant_zeros(lin.A, lin.B, lin.C, lin.D, zd.scale, np.array([1e-4]), np.array([1e-3]))
    assert_same_spectrum(zd.eigenvalues, zeros, rtol=1e-6)
    assert zd.minimum_phase


@pytest.mark.parametrize("q", [3e-4, 6e-4])
def test_vane_pump_servo_r5_with_the_spool_in_its_overlap(q):
    """The hold point keeps the spool inside its overlap (leakage only): d xi/dx is badly scaled
    (its smallest equilibrated singular value ~1e-5) but of full rank, so the normal form exists."""
    system = hn.compile(vane_pump_servo(valve_dynamics=True))
    m = ctl.affine(system, [SOLENOID_INPUT], [RING_POSITION])
    op = hold_point(system, q)
    assert m.relative_degree(op) == (5,)
    zd = m.zero_dynamics(op)
    assert zd.eigenvalues.shape == (1,)
    lin = linearize(system, op, inputs=[SOLENOID_INPUT], outputs=[RING_POSITION])
    zeros = invariant_zeros(lin.A, lin.B, lin.C, lin.D, zd.scale, np.array([1.0]), np.array([1e-3]))
    assert_same_spectrum(zd.eigenvalues, zeros, rtol=1e-5)
    assert zd.minimum_phase


# --------------------------------------------------------------------------------------------
# closed form: the flow-driven cylinder, pressure output


def test_cylinder_pressure_output_closed_form_and_rosenbrock():
    m = ctl.affine(cylinder(), ["src.u"], ["ch.port.p"])
    x_eq = [1e6, A * 1e6 / K, 0.0]
    zd = m.zero_dynamics(x_eq)
    closed = np.roots([M, D, K])
    assert_same_spectrum(zd.eigenvalues, closed, rtol=1e-10)
    # the linearization written out by hand: p' = E/V (u - A v), s' = v, M v' = A p - K s - D v
    V = V0 + A * x_eq[1]
    a = np.array([[0.0, 0.0, -E * A / V], [0.0, 0.0, 1.0], [A / M, -K / M, -D / M]])
    b = np.array([[E / V], [0.0], [0.0]])
    c = np.array([[1.0, 0.0, 0.0]])
    zeros = invariant_zeros(a, b, c, np.zeros((1, 1)), zd.scale, np.array([1e-5]), np.array([1e6]))
    assert_same_spectrum(zeros, closed, rtol=1e-10)



def test_orthonormal_complement_gives_the_same_zero_dynamics(transmission_design, monkeypatch):
    """Where no set of states complements xi well the normal form falls back to eta = V^T D^-1 x
    (forced here for every point): a coordinate change, and the zero dynamics do not depend on it."""
    from hydronet.control import zero_dynamics as zd_mod
    _, op, m = transmission_design
    by_states = m.zero_dynamics(op)
    monkeypatch.setattr(zd_mod, "STATE_COMPLEMENT_COND", 0.0)
    nf = m.normal_form(op)
    assert len(nf.internal_states) == 9 and all("/D" in name for name in nf.internal_states)
    scaled = nf.jacobian * by_states.scale[None, :]
    scaled /= np.linalg.norm(scaled, axis=1, keepdims=True)
    assert np.linalg.cond(scaled) < 1e4
    # eta' from the internal dynamics equals the chain rule d eta/dx x' at the point
    u = np.zeros(m.nu)
    eta_dot = np.asarray(nf.internal_dynamics(nf.x, u, nf.p), dtype=float).ravel()
    xdot = np.asarray(m.f(nf.x, nf.p), dtype=float).ravel()
    np.testing.assert_allclose(eta_dot, nf.jacobian[4:] @ xdot, rtol=1e-9, atol=1e-9 * np.abs(eta_dot).max())
    assert_same_spectrum(m.zero_dynamics(op).eigenvalues, by_states.eigenvalues, rtol=1e-9)
