"""The fast paths of simulate: hoisted parameter part, lazy outputs, buffered tears, progress."""
from __future__ import annotations

import pickle

import casadi as ca
import numpy as np
import pytest

import hydronet as hn
from hydronet.analysis.examples import orifice_chain as chain
from hydronet.fmu.testmodels import series_orifices_circuit
from hydronet.solvers.simulate import _problem


@pytest.fixture(scope="module")
def chain5():
    return hn.compile(chain(5))


@pytest.fixture(scope="module")
def loop():
    return hn.compile(series_orifices_circuit())


def test_hoisted_functions_equal_the_plain_ones_and_are_cheaper(chain5):
    prob = _problem(chain5)
    h = prob.hoisted()
    assert chain5.cache.get("hoisted", lambda: None) is h
    p = chain5.param_vector({"o2.A": 5e-6})
    xs = chain5.x_start() / prob.xn * 1.3
    args = (0.01, xs, np.zeros(0), p, chain5.u_default)
    ode_s, alg_s = prob.dae_functions()
    w = h.w(p)
    np.testing.assert_array_equal(np.array(h.ode(0.01, xs, np.zeros(0), w, chain5.u_default)),
                                  np.array(ode_s(*args)))
    np.testing.assert_array_equal(np.array(h.out(0.01, xs, np.zeros(0), w, chain5.u_default)),
                                  np.array(prob.output_function()(*args)))
    # the parameter-only work (orifice transition pressures, fluid factors) left the rhs
    assert h.ode.n_instructions() < ode_s.n_instructions()
    # system.f_ode keeps its public signature
    assert chain5.f_ode.name_in() == ["t", "x", "z", "p", "u"]


def test_outputs_are_lazy_and_match_f_out(chain5):
    res = hn.simulate(chain5, 0.02, n_points=41, params={"o1.A": 3e-6})
    assert res._values is None
    p_state = res["v0.port.p"]                 # a state alias: taken from the states
    assert res._values is None
    y = res.values                             # everything, evaluated once
    assert y.shape == (41, len(chain5.outputs))
    np.testing.assert_array_equal(p_state, res["v0.port.p"])
    p = chain5.param_vector({"o1.A": 3e-6})
    k = 17
    x = np.array([res[s][k] for s in chain5.states])
    ref = np.array(chain5.f_out(res.t[k], x, np.zeros(0), p, chain5.u_default)).ravel()
    np.testing.assert_allclose(y[k], ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))
    twin = pickle.loads(pickle.dumps(hn.simulate(chain5, 0.02, n_points=41, params={"o1.A": 3e-6})))
    np.testing.assert_array_equal(twin.values, y)
    assert twin["o1.a.q"].shape == (41,)


def test_tears_along_the_output_solve_the_loop(loop):
    res = hn.simulate(loop, 0.05, n_points=201, inputs={"src.u": 1e-4})
    prob = _problem(loop)
    z = res.values[:, [loop.output_index(a) for a in loop.algebraics]]
    for k in (0, 50, 200):
        x = np.array([res[s][k] for s in loop.states])
        r = np.array(loop.g_alg(res.t[k], x, z[k], loop.p_default, loop.input_vector({"src.u": 1e-4}))).ravel()
        assert np.all(np.abs(r) < 1e-6 * np.max(np.abs(prob.zn)) + 1e-3)
    # the series orifices carry the same flow
    np.testing.assert_allclose(res["o1.a.q"], res["o2.a.q"], rtol=1e-8)
    # idas returns the tears itself: the same trajectory within the tolerances
    ida = hn.simulate(loop, 0.05, n_points=201, inputs={"src.u": 1e-4}, solver="idas")
    np.testing.assert_allclose(ida["o1.b.p"], res["o1.b.p"], rtol=1e-4)


def test_progress_never_changes_the_result(chain5, loop):
    for system, kw in ((chain5, {}), (loop, {"inputs": {"src.u": 1e-4}})):
        for solver in ("cvodes", "bdf"):
            a = hn.simulate(system, 0.02, n_points=3001, solver=solver, **kw)
            b = hn.simulate(system, 0.02, n_points=3001, solver=solver, progress=True, **kw)
            np.testing.assert_array_equal(a.values, b.values)
            assert a.stats.get("nsteps") == b.stats.get("nsteps")


def test_progress_bar_is_shown_on_a_long_run(chain5, monkeypatch, capsys):
    import importlib
    sim = importlib.import_module("hydronet.solvers.simulate")
    clock = iter(np.arange(0.0, 1e6, 0.5))             # every reading half a second later
    monkeypatch.setattr(sim._Progress, "clock", staticmethod(lambda: float(next(clock))))
    hn.simulate(chain5, 0.02, n_points=11, progress=True)
    err = capsys.readouterr().err
    assert "simulating" in err and "100" in err


def test_dense_output_reuses_one_integrator_and_is_consistent(chain5):
    coarse = hn.simulate(chain5, 0.02, n_points=11)
    dense = hn.simulate(chain5, 0.02, n_points=1401)
    np.testing.assert_allclose(dense["v4.port.p"][::140], coarse["v4.port.p"], rtol=1e-5)
    misses = chain5.cache.misses
    hn.simulate(chain5, 0.02, n_points=1401)
    assert chain5.cache.misses == misses       # the integrator of that grid was cached


def test_integrator_options_extend_the_cache_key(chain5):
    from hydronet.solvers.casadi_backend import CasadiBackend
    prob = _problem(chain5)
    b = CasadiBackend(prob, "cvodes", 1e-6, 1e-8, None, options={"max_multistep_order": 2})
    xs0 = chain5.x_start() / prob.xn
    t_out = np.linspace(0, 0.01, 5)[1:]
    xo, _ = b.run(0.0, 0.01, t_out, xs0, np.zeros(0), chain5.p_default, chain5.u_default)
    ref = hn.simulate(chain5, 0.01, n_points=5)
    np.testing.assert_allclose(xo[-1] * prob.xn, [ref.final(s) for s in chain5.states], rtol=1e-4)
    assert isinstance(b._integrator(np.round(t_out / 0.01, 13), 0.01)[0], ca.Function)
