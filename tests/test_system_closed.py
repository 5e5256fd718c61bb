"""The compiled System is a closed value: compiling changes nothing, the System is immutable,
pickles into a fresh process, compiles from many threads, and holds one cache of derived functions."""
from __future__ import annotations

import concurrent.futures as cf
import copy
import pickle
import subprocess
import sys

import numpy as np
import pytest

import hydronet as hn
from hydronet.errors import ModelError, ParameterError


def _pcv(**kw):
    return hn.circuits.get("pressure_control_valve", **kw)


def _state_of_components(circuit):
    """Everything a compile could have written into the components (their __dict__ minus ports)."""
    out = {}
    for name, comp in circuit.components.items():
        d = {k: v for k, v in comp.__dict__.items() if k != "_ports"}
        out[name] = pickle.dumps(d)
    return out


def test_compile_leaves_circuit_and_components_unchanged():
    c = _pcv(geometry="circular")
    before = _state_of_components(c)
    hn.compile(c)
    assert _state_of_components(c) == before
    # no symbols leak out: outside a compile a port variable is not symbolic
    with pytest.raises(AttributeError, match="symbolic only while the circuit compiles"):
        c.components["consumer"].port.p


def test_compiling_twice_gives_the_same_system():
    c = _pcv()
    a, b = hn.compile(c), hn.compile(c)
    assert a.report == b.report and a.states == b.states and a.parameters == b.parameters
    x0, p = a.x_start(), a.p_default
    np.testing.assert_array_equal(np.array(a.f_ode(0, x0, [], p, [])), np.array(b.f_ode(0, x0, [], p, [])))


def test_compile_is_thread_safe():
    """60 compiles on 4 threads (the derivative registry used to be one global stack; CasADi graph
    building segfaulted in 1 of 8 runs before compiles took SYMBOLIC_LOCK)."""
    circuits = [_pcv(geometry=g) for g in ("rectangular", "triangular", "circular", "rectangular")]
    ref = {id(c): hn.compile(c).report for c in circuits}

    def work(k):
        c = circuits[k % 4]
        return id(c), hn.compile(c).report

    with cf.ThreadPoolExecutor(4) as ex:
        results = list(ex.map(work, range(60)))
    assert all(ref[i] == rep for i, rep in results)


def test_simulate_from_many_threads_agrees_with_serial():
    system = hn.compile(_pcv())
    loads = [1e-7, 2e-7, 3e-7, 4e-7]
    serial = [hn.simulate(system, 0.02, params={"load.A": a})["consumer.port.p"] for a in loads]
    with cf.ThreadPoolExecutor(4) as ex:
        threaded = list(ex.map(lambda a: hn.simulate(system, 0.02, params={"load.A": a})["consumer.port.p"], loads))
    for s, t in zip(serial, threaded):
        np.testing.assert_allclose(t, s, rtol=1e-12, atol=0)


def test_system_is_immutable():
    system = hn.compile(_pcv())
    with pytest.raises(AttributeError, match="immutable"):
        system.states = []
    with pytest.raises(ValueError):
        system.p_default[0] = 1.0           # read-only array
    with pytest.raises(AttributeError, match="immutable"):
        del system.name


def test_system_pickles_and_simulates_the_same():
    system = hn.compile(_pcv(geometry="triangular"))
    ref = hn.simulate(system, 0.03)
    twin = pickle.loads(pickle.dumps(system))
    assert twin.report == system.report and len(twin.cache) == 0
    res = hn.simulate(twin, 0.03)
    np.testing.assert_array_equal(res.values, ref.values)
    with pytest.raises(ParameterError, match="valve.n_N"):     # constraints travel with it
        twin.param_vector({"valve.n_N": 2.5})


def test_system_unpickles_in_a_fresh_process(tmp_path):
    """A fresh interpreter that has never imported the circuit's builder simulates the pickle."""
    system = hn.compile(_pcv())
    blob = tmp_path / "system.pkl"
    blob.write_bytes(pickle.dumps(system))
    ref = hn.simulate(system, 0.02)["consumer.port.p"][-1]
    code = ("import pickle, sys, hydronet as hn; s = pickle.loads(open(sys.argv[1], 'rb').read()); "
            "print(repr(float(hn.simulate(s, 0.02)['consumer.port.p'][-1])))")
    out = subprocess.run([sys.executable, "-c", code, str(blob)], capture_output=True, text=True, check=True)
    assert float(out.stdout.strip()) == ref


def test_circuits_and_configurable_components_pickle():
    for name in hn.circuits.names():
        c = hn.circuits.get(name)
        twin = pickle.loads(pickle.dumps(c))
        assert hn.compile(twin).report == hn.compile(c).report, name
    edge = hn.components.CircularEdge(r=8e-4)
    twin = copy.deepcopy(edge)
    assert type(twin) is type(edge) and twin.parameters == edge.parameters


def test_one_cache_shared_by_simulate_and_analysis():
    from hydronet import analysis as an
    system = hn.compile(_pcv(solenoid="input"))
    assert len(system.cache) == 0
    hn.simulate(system, 0.01, inputs={"valve.F_M": 70.0})
    n_sim = len(system.cache)
    hn.simulate(system, 0.01, inputs={"valve.F_M": 60.0})
    assert len(system.cache) == n_sim                      # same integrator and problem reused
    op = hn.steady_state(system, inputs={"valve.F_M": 70.0})
    an.linearize(system, op, inputs=["valve.F_M"], outputs=["consumer.port.p"])
    assert {"scaled_problem", "steady_functions", "linearization"} <= set(system.cache._items)


def test_breakpoints_follow_the_parameters():
    system = hn.compile(_pcv())
    t0 = [k for k in system.parameters if k.endswith(".t0")]
    assert t0, "the default scenario has a step"
    base = system.breakpoints(system.p_default)
    moved = system.breakpoints(system.param_vector({t0[0]: 0.0123}))
    assert 0.0123 in moved and moved != base


def test_constraint_messages_name_component_parameter_and_values():
    system = hn.compile(_pcv(geometry="circular"))
    with pytest.raises(ParameterError, match=r"valve\.r: the holes do not fit on the circumference: "
                                             r"n_N\*2\*r = 0\.16 m > pi\*D = 0\.0314159 m"):
        system.param_vector({"valve.r": 0.02})
    with pytest.raises(ParameterError, match=r"valve\.n_N: the number of notches must be an integer, got 3\.5"):
        system.param_vector({"valve.n_N": 3.5})


def test_constraints_may_read_only_parameters():
    class Bad(hn.Component):
        port = hn.HydraulicPort()
        k = hn.Parameter(1.0)

        def constraints(self):
            return [hn.Require(self.port.p > 0, "k", "pressure must be positive")]

        def equations(self):
            return [hn.Eq(self.port.q, 0)]

    c = hn.Circuit("bad")
    c.add("b", Bad())
    with pytest.raises(ModelError, match="other than parameters"):
        hn.compile(c)


def test_component_repr_names_class_and_path():
    c = hn.Circuit("r")
    v = c.add("vol", hn.components.Volume())
    assert repr(v) == "<Volume at vol>" and repr(hn.components.Orifice()) == "<Orifice>"


def test_volume_fixed_by_an_external_input_is_refused():
    """The capacitive flow would need du/dt of an external input, which is unknown (it was zero)."""
    from hydronet.errors import StructureError
    c = hn.Circuit("driven")
    src = c.add("src", hn.components.ControlledPressureSource())
    vol = c.add("v", hn.components.Volume())
    c.connect(src.port, vol.port)
    with pytest.raises(StructureError, match=r"v\.port\.p is fixed by src, which follows the external input"
                                             r"\(s\) src\.u.*signal block"):
        hn.compile(c)
