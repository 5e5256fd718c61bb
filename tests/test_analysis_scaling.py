"""Non-dimensionalization (thesis eq. 6.15 style) improves the Jacobian's conditioning."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import hydronet as hn
from hydronet import analysis as an
from hydronet.analysis import examples as ex


def test_scaling_reduces_condition_number_and_keeps_eigenvalues():
    sys_ = hn.compile(ex.pressure_valve_circuit(d=40.0))
    op = hn.steady_state(sys_)
    T = 1e-3                                       # about the period of the spool mode
    l_s = 1e-4
    sc = an.nondimensionalize(sys_, {"Pa": 20e5, "spool.a.s": l_s, "spool.v": l_s / T}, time=T,
                              parameters={"supply.p": 50e5, "preload.F": 100.0}, op=op)
    assert sc.unscaled == []
    assert sc.cond_before > 1e12 and sc.cond_after < 1e3
    assert sc.improvement > 1e10
    lam = np.sort_complex(np.linalg.eigvals(sc.A))
    np.testing.assert_allclose(np.sort_complex(sc.eigenvalues_scaled), T * lam, rtol=1e-9)
    # the scaled right-hand side has exactly A_scaled as Jacobian, and vanishes at the op
    f = sc.function()
    X = ca.SX.sym("X", 3)
    J = ca.Function("J", [X], [ca.jacobian(f(0.0, X, op.z, sc.scale_parameters(op.p), op.u), X)])
    np.testing.assert_allclose(np.array(J(sc.to_scaled(op.x))), sc.A_scaled, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(np.array(f(0.0, sc.to_scaled(op.x), op.z, sc.scale_parameters(op.p), op.u)).ravel(), 0.0,
                               atol=1e-6)
    # parameter sensitivities in scaled units
    assert sc.B_p_scaled.shape == (3, 2)
    np.testing.assert_allclose(sc.B_p_scaled, T * sc.B_p / sc.x_ref[:, None] * [50e5, 100.0], rtol=1e-12)
    assert "improvement" in sc.report()


def test_nominal_references_and_errors():
    sys_ = hn.compile(ex.feedback_loop_circuit())
    sc = an.nondimensionalize(sys_, "nominal")
    np.testing.assert_allclose(sc.x_ref, sys_.x_nominal)
    assert sc.cond_after < sc.cond_before
    with pytest.raises(KeyError, match="neither a state nor the unit"):
        an.nondimensionalize(sys_, {"bar": 1e5})
    with pytest.raises(ValueError):
        an.nondimensionalize(sys_, {"Pa": -1.0})
