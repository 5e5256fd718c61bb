"""simulate: bad arguments refused up front, a bounded work budget, failures that name the real
time, state and cause, and physical-range guards on the result (issue 9)."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import hydronet as hn
from conftest import blow_up, pump_into_closed_volume
from conftest import drain as drain_circuit
from hydronet.components import (ControlledPressureSource, Orifice, Sine, Tank, Volume)
from hydronet.errors import (HydronetWarning, InitializationError, ModelError, ParameterError, SolverError,
                             UnknownPathError)
from hydronet.solvers.operating_range import CavitationWarning, trajectory_violations


@pytest.fixture(scope="module")
def drain():
    return hn.compile(drain_circuit(p0=5e5))


@pytest.fixture(scope="module")
def sine_volume():
    """Sine(2e4 Pa, 50 Hz) -> orifice -> Volume(1e-6) -> orifice(1e-7) -> tank: ~8000 steps/s."""
    c = hn.Circuit("sine_volume")
    s = c.add("sine", Sine(amplitude=2e4, f=50, offset=1e5))
    src = c.add("src", ControlledPressureSource())
    o1 = c.add("o1", Orifice())
    v = c.add("v", Volume(V=1e-6))
    o2 = c.add("o2", Orifice(A=1e-7))
    t = c.add("tank", Tank())
    c.connect(s.y, src.u)
    c.connect(src.port, o1.a)
    c.connect(o1.b, v.port)
    c.connect(v.port, o2.a)
    c.connect(o2.b, t.port)
    return hn.compile(c)


# -- arguments refused up front ---------------------------------------------------------------
@pytest.mark.parametrize("kw, pattern", [
    (dict(max_step=-1e-3), r"max_step must be > 0"),
    (dict(max_step=math.inf), r"max_step must be finite"),
    (dict(max_step=0.0), r"max_step must be > 0"),
    (dict(n_points=0), r"n_points must be >= 2, got 0"),
    (dict(n_points=2.5), r"n_points must be an integer"),
    (dict(t_start=math.nan), r"t_start must be finite"),
    (dict(rtol=math.inf), r"rtol must be finite"),
    (dict(atol=-1.0), r"atol must be > 0"),
    (dict(start={"v.port.p": math.nan}), r"start\['v\.port\.p'\] must be finite"),
    (dict(start={"v.port.p": "abc"}), r"start\['v\.port\.p'\] must be a number"),
    (dict(params={"o.A": math.inf}), r"o\.A: must be finite"),
    (dict(t_eval=np.array([0.0, math.nan, 0.01])), r"t_eval must be .*finite"),
    (dict(t_eval=np.array([0.0, 0.02])), r"t_eval must be .*inside \[0, 0.01\]"),
    (dict(max_steps=0), r"max_steps must be an integer >= 1"),
    (dict(max_wall=-1.0), r"max_wall must be > 0"),
])
def test_bad_arguments_are_parameter_errors_naming_the_argument(drain, kw, pattern):
    with pytest.raises(ParameterError, match=pattern):
        hn.simulate(drain, 0.01, **kw)


def test_t_end_not_finite(drain):
    with pytest.raises(ParameterError, match="t_end must be finite"):
        hn.simulate(drain, math.inf)


def test_nan_input_refused_naming_the_input(sine_volume):
    c = hn.Circuit("inp")
    src = c.add("src", ControlledPressureSource())
    o = c.add("o", Orifice())
    t = c.add("t", Tank())
    c.connect(src.port, o.a)
    c.connect(o.b, t.port)
    system = hn.compile(c)
    name = system.inputs[0]
    with pytest.raises(ParameterError, match=rf"inputs\['{name}'\] must be finite"):
        hn.simulate(system, 0.01, inputs={name: math.nan})


def test_unknown_event_path_is_unknown_path_error(drain):
    with pytest.raises(UnknownPathError, match=r"'v\.port\.pp'.*did you mean: v\.port\.p"):
        hn.simulate(drain, 0.01, solver="bdf", events=[hn.Event("v.port.pp", 2e5)])


def test_uncompiled_circuit_says_compile_it_first():
    with pytest.raises(ModelError, match=r"compile it first: system = hn\.compile\(circuit\)") as err:
        hn.simulate(drain_circuit(), 0.1)
    assert "'drain'" in str(err.value)
    with pytest.raises(ModelError, match="compiled System"):
        hn.simulate("drain", 0.1)


def test_loose_atol_warns_naming_the_state(drain):
    with pytest.warns(HydronetWarning, match=r"atol = 1000 is loose.*v\.port\.p"):
        hn.simulate(drain, 0.01, atol=1e3, n_points=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", HydronetWarning)
        hn.simulate(drain, 0.01, atol=1e-3, n_points=3)      # the limit itself is fine


def test_start_below_vacuum_refused_naming_the_state():
    system = hn.compile(drain_circuit(p0=-1e5))
    with pytest.raises(InitializationError, match=r"v\.port\.p = -100000 Pa \(component v\) is below the vapour "
                                                   r"pressure of its fluid, 1000 Pa"):
        hn.simulate(system, 0.01)
    # with gas release off the fluid has no floor but vacuum: the message says so
    with pytest.raises(InitializationError, match=r"v\.port\.p = -100000 Pa \(component v\) is below vacuum.*"
                                                   r"air_release = 0"):
        hn.simulate(system, 0.01, params={"fluid.air_release": 0.0})


def test_source_below_vacuum_refused_at_start():
    c = hn.Circuit("neg_source")
    s = c.add("s", hn.components.PressureSource(p=-5e5))
    o = c.add("o", Orifice())
    t = c.add("t", Tank())
    c.connect(s.port, o.a)
    c.connect(o.b, t.port)
    with pytest.raises(InitializationError, match=r"o\.a\.p = -500000 Pa.*the node of .*\bs\.port\.p"):
        hn.simulate(hn.compile(c), 0.01)


# -- work budget and failure location -----------------------------------------------------------
def test_former_hang_finishes(sine_volume):
    """One output interval of 30 s needs ~2.4e5 steps: more than CVODES' former 2e5 per interval,
    within the run's budget (it used to walk on past t_end forever). ``max_wall`` only guards the
    test run against a regression to the hang: it ends the run with a SolverError instead."""
    res = hn.simulate(sine_volume, 30.0, n_points=2, max_wall=120.0)
    assert res.t[-1] == 30.0 and res.stats["nsteps"] < 5e6         # within the default step budget
    assert 0.8e5 < res.final("v.port.p") < 1.2e5


def test_wall_budget_stops_at_the_real_time(sine_volume):
    """The budget ends the run early (t < 30 s reached) with the state it had there."""
    with pytest.raises(SolverError, match=r"wall-time budget max_wall = 0\.2 s is spent") as err:
        hn.simulate(sine_volume, 30.0, n_points=2, max_wall=0.2)
    assert 0 < err.value.t < 30
    assert f"stopped at t = {err.value.t:.6g} s" in str(err.value)
    assert 0.5e5 < err.value.state["v.port.p"] < 1.5e5


@pytest.mark.parametrize("n_points", [2, 501])
def test_step_budget_on_a_long_run_names_rate_and_need(sine_volume, n_points):
    """The run to 2e4 s needs ~1.6e8 steps: with max_steps = 1e5 it stops early, at the time
    really reached (not a made-up bisection point), and says how many steps it would need."""
    with pytest.raises(SolverError, match=r"work budget max_steps = 100000 steps is spent.*steps per simulated "
                                          r"second.*raise max_steps") as err:
        hn.simulate(sine_volume, 2e4, n_points=n_points, max_steps=100_000)
    assert 5 < err.value.t < 30          # ~8000 steps/s
    assert "v.port.p" in err.value.state and err.value.state["v.port.p"] > 5e4
    assert "dominated by v.port.p (component v)" in str(err.value)


def test_blow_up_located_at_its_time_with_cause():
    system = hn.compile(blow_up())
    for solver in ("cvodes", "bdf"):
        with pytest.raises(SolverError, match=r"failed at t = .*b\.x = .*Likely cause: .*b\.x \(component b\)") \
                as err:
            hn.simulate(system, 2.0, solver=solver)
        assert 0.9 < err.value.t <= 1.01, solver


# -- physical-range guards on the result --------------------------------------------------------
def test_pump_into_closed_volume_is_an_error_naming_the_volume():
    c = pump_into_closed_volume()
    with pytest.raises(SolverError, match=r"vol\.port\.p \(component vol\) (grows without bound|is inf)") as err:
        hn.simulate(hn.compile(c), 10.0, n_points=3)
    assert 0 < err.value.t < 10
    assert f"t = {err.value.t:.6g} s" in str(err.value)


def test_trajectory_guard_finds_first_row_and_kind(drain):
    p = drain.p_default
    x = np.array([[5e5], [2e5], [-1e3], [np.nan]])
    error, vacuum = trajectory_violations(drain, x, p)        # default fluid: floored at p_vap
    assert error[0] == 2 and error[1].kind == "pressure" and error[1].limit == 1e3 and vacuum is None
    p_off = p.copy()
    p_off[drain.parameters.index("fluid.air_release")] = 0.0   # gas release off: vacuum is only warned
    error, vacuum = trajectory_violations(drain, x, p_off)
    assert error[0] == 3 and error[1].kind == "nonfinite" and error[1].path == "v.port.p"
    assert vacuum[0] == 2 and vacuum[1].kind == "vacuum"
    e0, kp = p[drain.parameters.index("fluid.E0")], p[drain.parameters.index("fluid.Kp")]
    x = np.array([[5e5], [-e0 / kp * 1.01]])
    error, _ = trajectory_violations(drain, x, p)
    assert error[0] == 1 and error[1].kind == "bulk_modulus"


def test_result_guard_errors_and_warnings(drain):
    from hydronet.solvers.guards import result_violations
    p = drain.p_default.copy()
    t = np.array([0.0, 1.0, 2.0])
    with pytest.raises(SolverError, match=r"at t = 1 s: v\.port\.p = -1000 Pa \(component v\) is below the vapour"):
        result_violations(drain, t, np.array([[5e5], [-1e3], [2e5]]), p, None)
    p[drain.parameters.index("fluid.air_release")] = 0.0
    with pytest.warns(CavitationWarning, match=r"at t = 1 s, v\.port\.p = -1000 Pa \(component v\) is below vacuum"):
        result_violations(drain, t, np.array([[5e5], [-1e3], [2e5]]), p, None)
    with pytest.raises(SolverError, match=r"not physical at t = 2 s: v\.port\.p \(component v\) is inf") as err:
        result_violations(drain, t, np.array([[5e5], [2e5], [np.inf]]), p, None)
    assert err.value.t == 2.0


def test_clean_run_has_no_warning(drain):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = hn.simulate(drain, 0.05, n_points=11)
    assert np.all(np.isfinite(res.values))


def test_range_guards_on_a_system_without_parameters():
    """A system with no parameter at all (no fluid) passes the trajectory checks (used to IndexError)."""
    from hydronet.solvers.operating_range import trajectory_in_range, trajectory_violations

    class Decay(hn.Component):
        x = hn.Variable(1.0)

        def equations(self):
            return [hn.Eq(hn.der(self.x), -self.x)]

    c = hn.Circuit("bare")
    c.add("d", Decay())
    system = hn.compile(c)
    assert system.parameters == [] or len(system.p_default) == 0
    x = np.array([[1.0], [0.5]])
    assert trajectory_violations(system, x, system.p_default) == (None, None)
    assert trajectory_in_range(system, x, np.ones(1), system.p_default)
    assert hn.simulate(system, 1.0).final("d.x") == pytest.approx(np.exp(-1.0), rel=1e-5)
