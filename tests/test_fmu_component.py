"""FMUComponent: hydronet's own Model Exchange FMUs (FMI 2.0 and 3.0) re-imported into a circuit.

The FMU's states become states of the host circuit and are integrated by the circuit's solver;
the result must equal the same circuit built natively to solver tolerance.
"""
from __future__ import annotations

import pickle
import re
import threading
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

import hydronet as hn  # noqa: E402
from hydronet.components import (Add, Constant, ControlledFlowSource, Force, Gain, Mass, Orifice,  # noqa: E402
                                 PressureSensor, Sine, Tank, Volume)
from hydronet.components.mechanics_extra import EndStop  # noqa: E402
from hydronet.errors import HydronetWarning, ModelError, ParameterError  # noqa: E402
from hydronet.fmu import UnsupportedFeatureError, VariableNameError, export  # noqa: E402
from hydronet.fmu import FMUComponent  # noqa: E402

RTOL, ATOL, T_END = 1e-8, 1e-10, 0.1
X_MAX, EPS_STOP, T_STOP = 1e-3, 1e-6, 0.02     # EndStop defaults; two contacts in T_STOP
V, A, P_TANK = 1e-5, 3e-6, 1e5


def plant(c: hn.Circuit, prefix: str = "", area: float = A):
    """Flow source (input ``src.u``) -> volume -> orifice -> tank: the model exported as an FMU."""
    src = c.add(prefix + "src", ControlledFlowSource())
    vol = c.add(prefix + "vol", Volume(V=V))
    ori = c.add(prefix + "ori", Orifice(A=area))
    tank = c.add(prefix + "tank", Tank(p=P_TANK))
    c.connect(src.port, vol.port, ori.a)
    c.connect(ori.b, tank.port)
    return src, vol


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """The plant exported once per module: ME FMI 2.0 and 3.0, and a CS-only FMI 2.0."""
    folder = tmp_path_factory.mktemp("fmucomponent")
    c = hn.Circuit("vo_plant")
    plant(c)
    system = hn.compile(c)
    out = {}
    for version in ("2.0", "3.0"):
        out[version] = export(system, folder / f"vo_me{version[0]}.fmu", fmi_version=version,
                              kinds=["ModelExchange"])
    out["cs"] = co_simulation_only(out["2.0"], folder / "vo_cs.fmu")
    stop = hn.compile(end_stop_circuit(hn.Circuit("stop_plant"))[0])
    for version in ("2.0", "3.0"):
        out[f"stop{version[0]}"] = export(stop, folder / f"stop{version[0]}.fmu", fmi_version=version,
                                          kinds=["ModelExchange"])
    out["stop"] = out["stop2"]
    return out


def co_simulation_only(src, dst):
    """A copy of the FMU whose model description offers only Co-Simulation (the refusal happens
    before any binary is loaded, so the ME binary inside does not matter; saves a C build)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb"<ModelExchange (modelIdentifier=\"[^\"]+\").*?</ModelExchange>",
                              rb"<CoSimulation \1 />", data, flags=re.S)
                assert b"<CoSimulation" in data and b"<ModelExchange" not in data
            zout.writestr(item, data)
    return dst


def end_stop_circuit(c: hn.Circuit):
    """Force (input ``force.u``) on a 1 kg mass against an end stop at 1 mm: the stop's contact law
    switches on ``s >= x_max``, which the exporter marks with event indicators."""
    f = c.add("force", Force())
    m = c.add("m", Mass(m=1.0))
    stop = c.add("stop", EndStop())
    c.connect(f.flange, m.a)
    c.connect(m.b, stop.flange)
    return c, f


def sine():
    return Sine(amplitude=2e-5, f=20.0, offset=1e-4)


def native_open_loop(area: float = A):
    c = hn.Circuit("native")
    s = c.add("sig", sine())
    src, _ = plant(c, area=area)
    c.connect(s.y, src.u)
    return hn.compile(c)


def fmu_open_loop(path, **kwargs):
    c = hn.Circuit("host")
    s = c.add("sig", sine())
    comp = c.add("plant", FMUComponent(path, **kwargs))
    c.connect(s.y, comp.src_u)
    return hn.compile(c), comp


@pytest.fixture(scope="module")
def native():
    return hn.simulate(native_open_loop(), T_END, rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_open_loop_equals_native(fmus, native, version):
    """A sine flow drives the FMU plant: pressure and outflow equal the native circuit's."""
    system, comp = fmu_open_loop(fmus[version])
    assert comp.directional_derivatives            # hydronet's exports provide them (FMI 2 and 3)
    assert "plant.x_vol_port_p" in system.states    # the FMU's state is a state of the circuit
    assert system.inputs == []                      # the hidden inputs are unknowns of the DAE now
    res = hn.simulate(system, T_END, rtol=RTOL, atol=ATOL)
    p_ref = native["vol.port.p"]
    assert np.ptp(p_ref) > 1e5                       # the transient is not trivial
    assert np.max(np.abs(res["plant.vol_port_p"] - p_ref)) < 1e-6 * np.max(p_ref)
    assert np.max(np.abs(res["plant.x_vol_port_p"] - p_ref)) < 1e-6 * np.max(p_ref)
    q_ref = native["ori.a.q"]
    assert np.max(np.abs(res["plant.ori_a_q"] - q_ref)) < 1e-6 * np.max(np.abs(q_ref))
    # the FMU's derivative, as recorded, is the native volume's pressure balance E/V*(q_in - q_out)
    p_dot = np.gradient(p_ref, native.t)
    assert np.max(np.abs(res["plant.fmu_der_0"][5:-5] - p_dot[5:-5])) < 2e-2 * np.max(np.abs(p_dot))
    # the FMU input is the circuit's sine
    assert np.allclose(res["plant.src_u"], res["sig.y"], rtol=0, atol=1e-18)


def test_solvers_agree(fmus, native):
    """The scipy BDF solver integrates the same DAE (explicit form with the FMU's Jacobian)."""
    system, _ = fmu_open_loop(fmus["2.0"])
    res = hn.simulate(system, T_END, rtol=RTOL, atol=ATOL, solver="bdf")
    assert np.max(np.abs(res["plant.vol_port_p"] - native["vol.port.p"])) < 1e-5 * np.max(native["vol.port.p"])


def test_closed_loop_feedback_through_circuit(fmus):
    """The FMU's pressure output feeds hydronet components (gain, sum) that set its inflow: a loop
    through the FMU's output, solved with the DAE. Equal to the native loop, and at the end at the
    equilibrium q_in(p) = q_orifice(p) of both."""
    k, q0 = -2e-10, 3e-4

    def loop(c, p_signal, u_port):
        g = c.add("gain", Gain(k=k))
        const = c.add("q0", Constant(k=q0))
        add = c.add("sum", Add())
        c.connect(p_signal, g.u)
        c.connect(g.y, add.u1)
        c.connect(const.y, add.u2)
        c.connect(add.y, u_port)

    nat = hn.Circuit("native_loop")
    src, vol = plant(nat)
    sensor = nat.add("sensor", PressureSensor())
    nat.connect(vol.port, sensor.port)
    loop(nat, sensor.p, src.u)
    host = hn.Circuit("fmu_loop")
    comp = host.add("plant", FMUComponent(fmus["3.0"]))
    loop(host, comp.vol_port_p, comp.src_u)
    t_end = 0.05
    rn = hn.simulate(hn.compile(nat), t_end, rtol=RTOL, atol=ATOL)
    rf = hn.simulate(hn.compile(host), t_end, rtol=RTOL, atol=ATOL)
    assert np.max(np.abs(rf["plant.vol_port_p"] - rn["vol.port.p"])) < 1e-6 * np.max(rn["vol.port.p"])
    q_in = q0 + k * rf["plant.vol_port_p"]
    assert np.allclose(rf["plant.src_u"], q_in, rtol=1e-9, atol=1e-15)
    # settled: inflow = outflow (the volume's balance), from the FMU's own outputs
    assert abs(rf.final("plant.ori_a_q") - q_in[-1]) < 1e-6 * q0


def test_unconnected_input_is_an_input_of_the_circuit(fmus):
    """An FMU input left unconnected is an external input of the host System, set by simulate()."""
    host = hn.Circuit("host_input")
    host.add("plant", FMUComponent(fmus["2.0"]))
    # a System without any parameter trips solvers/operating_range.trajectory_in_range (p[0] of an
    # empty p; reported to the lead): one unconnected constant gives the host a parameter
    host.add("spare", Constant(k=0.0))
    system = hn.compile(host)
    assert system.inputs == ["plant.src_u"]
    c = hn.Circuit("vo_plant")
    plant(c)
    ref = hn.simulate(hn.compile(c), 0.02, rtol=RTOL, atol=ATOL, inputs={"src.u": 1.5e-4})
    res = hn.simulate(system, 0.02, rtol=RTOL, atol=ATOL, inputs={"plant.src_u": 1.5e-4})
    assert np.max(np.abs(res["plant.vol_port_p"] - ref["vol.port.p"])) < 1e-6 * np.max(ref["vol.port.p"])


@pytest.fixture(scope="module")
def native_stop():
    """The native end-stop circuit under 50 N, with the solver's own events where the mass reaches
    the stop (``s = x_max``) and where its contact law starts (``s = x_max + eps_stop``, the edge of
    the smoothing kernel)."""
    native, f = end_stop_circuit(hn.Circuit("native_stop"))
    k = native.add("k", Constant(k=50.0))
    native.connect(k.y, f.u)
    events = [hn.Event("m.a.s", X_MAX, direction=1), hn.Event("m.a.s", X_MAX + EPS_STOP, direction=1)]
    return hn.simulate(hn.compile(native), T_STOP, rtol=RTOL, atol=ATOL, solver="radau", events=events)


def stop_host(path, **kwargs):
    host = hn.Circuit("host_stop")
    k = host.add("k", Constant(k=50.0))
    comp = host.add("fmu", FMUComponent(path, **kwargs))
    host.connect(k.y, comp.force_u)
    return hn.compile(host), comp


def crossings(res, prefix):
    return np.array(sorted(t for name, t in res.events if name.startswith(prefix)))


@pytest.mark.parametrize("version, solver", [("2.0", "bdf"), ("3.0", "lsoda"), ("2.0", "radau")])
def test_state_events_handled_equal_native(fmus, native_stop, version, solver):
    """The end stop's FMU with its 4 event indicators handled: the solver stops at every crossing,
    the FMU goes through event mode, the run restarts; positions and velocities equal the native
    circuit's to solver tolerance, and the crossings are where the native solver finds the contact
    (s = x_max + eps_stop, rising), with the mass reaching the stop (s = x_max) between the two
    crossings that bracket the smoothing kernel."""
    system, comp = stop_host(fmus[f"stop{version[0]}"])
    assert comp.handles_events and comp.n_indicators == 4
    assert sorted(system.states) == ["fmu.x_m_a_s", "fmu.x_m_v"]
    reach = hn.Event("fmu.m_a_s", X_MAX, direction=1)      # a user event beside the FMU's own
    rf = hn.simulate(system, T_STOP, rtol=RTOL, atol=ATOL, solver=solver, events=[reach])
    rn = native_stop
    assert rn.final("m.a.s") > 0.9 * X_MAX and np.max(np.abs(rn["m.v"])) > 0.2       # hits and bounces
    assert np.max(np.abs(rf["fmu.m_a_s"] - rn["m.a.s"])) < 1e-5 * X_MAX
    assert np.max(np.abs(rf["fmu.m_v"] - rn["m.v"])) < 2e-5 * np.max(np.abs(rn["m.v"]))
    t_fmu = crossings(rf, "fmu.event_indicator[")
    assert len(t_fmu) >= 4 and comp._runtime.n_events == len(t_fmu)       # one event mode per crossing
    t_reach = [t for name, t in rn.events if name == "m.a.s"]
    # the two native events share the path: told apart by the position there
    t_at = sorted(t for t in t_reach if abs(np.interp(t, rn.t, rn["m.a.s"]) - X_MAX) < 0.5 * EPS_STOP)
    t_contact = sorted(set(t_reach) - set(t_at))
    assert len(t_contact) >= 2
    for tc in t_contact:                 # each contact of the native run is an FMU event
        assert np.min(np.abs(t_fmu - tc)) < 1e-8
    for ta in t_at:                      # the stop is reached inside a bracket of FMU events
        assert np.any(t_fmu < ta) and np.min(t_fmu[t_fmu > ta] - ta) < 1e-5
    t_user = [t for name, t in rf.events if name == "fmu.m_a_s"]
    assert len(t_user) == len(t_at) and np.max(np.abs(np.array(t_user) - t_at)) < 1e-8
    # the closed form of the free flight before the first contact: s = F/(2 m) t^2
    t0 = t_at[0]
    assert abs(t0 - np.sqrt(2 * X_MAX / 50.0)) < 1e-8


def test_state_events_across_segments(fmus):
    """A force step from +50 N to -30 N at 8 ms (a breakpoint: the run is integrated in two
    segments) throws the mass from the upper stop onto the lower one: the handled FMU equals the
    native circuit across the segment boundary and through both stops' events."""
    from hydronet.components.signals import Step

    def drive(c, port):
        st = c.add("st", Step(offset=50.0, height=-80.0, t0=0.008))
        c.connect(st.y, port)
    native, f = end_stop_circuit(hn.Circuit("native_step"))
    drive(native, f.u)
    rn = hn.simulate(hn.compile(native), T_STOP, rtol=RTOL, atol=ATOL, solver="radau")
    host = hn.Circuit("host_step")
    comp = host.add("fmu", FMUComponent(fmus["stop"]))
    drive(host, comp.force_u)
    rf = hn.simulate(hn.compile(host), T_STOP, rtol=RTOL, atol=ATOL, solver="radau")
    assert rf.stats["segments"] == 2 and len(crossings(rf, "fmu.event_indicator[")) >= 4
    assert rn["m.a.s"].max() > X_MAX and rn["m.a.s"].min() < -X_MAX      # hits the upper, then the lower stop
    hit = {name for name, _ in rf.events}
    assert len(hit) == 4                 # all four indicators (both edges of both stops) crossed
    assert np.max(np.abs(rf["fmu.m_a_s"] - rn["m.a.s"])) < 1e-5 * X_MAX
    assert np.max(np.abs(rf["fmu.m_v"] - rn["m.v"])) < 2e-5 * np.max(np.abs(rn["m.v"]))


def test_event_solvers_and_policies(fmus, native_stop):
    """cvodes (no zero-crossing location) refuses the handled FMU naming the component and the
    solvers that work; ``event_indicators="ignore"`` is the explicit opt-out (right here: the end
    stop is continuous across its indicators) and keeps cvodes; ``"refuse"`` refuses at once."""
    system, _ = stop_host(fmus["stop"])
    with pytest.raises(UnsupportedFeatureError, match="'cvodes'.*fmu \\(4 event indicator.*'bdf' / 'radau' / 'lsoda'"
                                                      ".*event_indicators='ignore'"):
        hn.simulate(system, T_STOP)
    with pytest.raises(UnsupportedFeatureError, match="4 event indicator.*event_indicators='refuse'"):
        FMUComponent(fmus["stop"], event_indicators="refuse")
    system, comp = stop_host(fmus["stop"], event_indicators="ignore")
    assert not comp.handles_events
    rf = hn.simulate(system, T_STOP, rtol=RTOL, atol=ATOL)
    rn = native_stop
    assert rf.events == [] and np.max(np.abs(rn["stop.flange.f"])) > 10.0          # in contact
    assert np.max(np.abs(rf["fmu.m_a_s"] - rn["m.a.s"])) < 1e-5 * X_MAX
    assert np.max(np.abs(rf["fmu.m_v"] - rn["m.v"])) < 2e-5 * np.max(np.abs(rn["m.v"]))


@pytest.fixture(scope="module")
def bouncing(tmp_path_factory):
    from fmu_me_bouncing import build_bouncing_ball
    return build_bouncing_ball(tmp_path_factory.mktemp("bouncing"))


@pytest.mark.parametrize("solver", ["radau", "bdf"])
def test_state_event_reinitializes_a_state(bouncing, solver):
    """A hand-written FMI 2 ME bouncing ball (h0 = 1 m, g = 9.81 m/s2, e = 0.7): at each impact the
    FMU reverses and damps the velocity (valuesOfContinuousStatesChanged) and the circuit's states
    take the new values. Impacts at the closed-form times t_n = t1 (1 + 2e + ... + 2e^(n-1)),
    t1 = sqrt(2 h0/g); between them h = v_n (t - t_n) - g/2 (t - t_n)^2 with v_n = e^n g t1."""
    g, e = 9.81, 0.7
    c = hn.Circuit("ball")
    ball = c.add("ball", FMUComponent(bouncing))
    c.add("spare", Constant(k=0.0))      # a System needs a parameter (see the input test above)
    system = hn.compile(c)
    assert ball.n_indicators == 1 and not ball._runtime.completed_not_needed
    res = hn.simulate(system, 1.6, rtol=RTOL, atol=ATOL, solver=solver)
    t1 = np.sqrt(2.0 / g)
    impacts = [t1, t1 * (1 + 2 * e), t1 * (1 + 2 * e + 2 * e ** 2)]
    found = crossings(res, "ball.event_indicator[0]")
    # each impact: h crosses 0 falling (the reset), then from h = 0 rising (no reset)
    clusters = [found[0]] + [t for a, t in zip(found[:-1], found[1:]) if t - a > 1e-3]
    tol = 1e-12 if solver == "radau" else 1e-7              # radau is exact on this quadratic flight
    assert len(clusters) == 3 and np.max(np.abs(np.array(clusters) - impacts)) < tol
    bounds = [0.0] + impacts + [np.inf]
    h_ref, v_ref = np.empty_like(res.t), np.empty_like(res.t)
    for n in range(4):
        on = (res.t >= bounds[n]) & (res.t < bounds[n + 1])
        v0, h0 = (0.0, 1.0) if n == 0 else (e ** n * g * t1, 0.0)
        dt = res.t[on] - bounds[n]
        h_ref[on], v_ref[on] = h0 + v0 * dt - 0.5 * g * dt ** 2, v0 - g * dt
    assert np.max(np.abs(res["ball.h"] - h_ref)) < 1e3 * tol + 1e-9
    assert np.max(np.abs(res["ball.x_v"] - v_ref)) < 1e3 * tol + 1e-8
    assert res["ball.h"].min() > -1e-9          # never below the floor
    # the FMU's discrete output (impacts so far) as recorded at each time, not its final value
    assert np.array_equal(res["ball.n"], np.searchsorted(impacts, res.t, side="right").astype(float))


def test_time_event_and_terminate_request(bouncing):
    """The same FMU with a velocity kick dv = 2 m/s at t_kick = 0.3 s (a time event the FMU
    announces with nextEventTime) and a stop request from t_stop = 1.2 s on (completedIntegratorStep
    returns terminateSimulation): the kick is applied exactly at t_kick, the flight after it and the
    first impact follow the closed form, and the run ends at the first accepted step past t_stop
    with the values up to there and a warning."""
    g, t_k, dv, t_stop = 9.81, 0.3, 2.0, 1.2
    c = hn.Circuit("kicked")
    c.add("ball", FMUComponent(bouncing, parameters={"t_kick": t_k, "dv": dv, "t_stop": t_stop}))
    c.add("spare", Constant(k=0.0))
    with pytest.warns(HydronetWarning, match="ball asked to terminate"):
        res = hn.simulate(hn.compile(c), 1.6, rtol=RTOL, atol=ATOL, solver="radau")
    assert ("ball.time_event", t_k) in res.events
    h_k, v_k = 1.0 - 0.5 * g * t_k ** 2, -g * t_k + dv           # just after the kick
    t_hit = t_k + (v_k + np.sqrt(v_k ** 2 + 2 * g * h_k)) / g     # h_k + v_k s - g/2 s^2 = 0
    found = crossings(res, "ball.event_indicator[0]")
    assert abs(found[0] - t_hit) < 1e-10
    before, after = res.t < t_k, (res.t >= t_k) & (res.t < t_hit)
    assert np.max(np.abs(res["ball.h"][before] - (1.0 - 0.5 * g * res.t[before] ** 2))) < 1e-9
    dt = res.t[after] - t_k
    assert np.max(np.abs(res["ball.h"][after] - (h_k + v_k * dt - 0.5 * g * dt ** 2))) < 1e-9
    assert np.max(np.abs(res["ball.v"][after] - (v_k - g * dt))) < 1e-8
    t_end = [t for name, t in res.events if name == "ball.terminate"]
    assert len(t_end) == 1 and t_stop <= t_end[0] < 1.6
    assert res.t[-1] <= t_end[0] and t_end[0] - res.t[-1] < 1.6 / 500 + 1e-12    # the rows up to there


def test_parameters_and_start_values(fmus):
    """FMU parameters and start values are set before its initialization: the plant with a larger
    orifice from 3 bar equals the native circuit with the same values."""
    system, comp = fmu_open_loop(fmus["2.0"], parameters={"ori.A": 4e-6}, start={"vol.port.p": 3e5})
    assert comp.fmu_states[0].start == 3e5
    res = hn.simulate(system, 0.02, rtol=RTOL, atol=ATOL)
    ref = hn.simulate(native_open_loop(area=4e-6), 0.02, rtol=RTOL, atol=ATOL, start={"vol.port.p": 3e5})
    assert res["plant.vol_port_p"][0] == 3e5
    assert np.max(np.abs(res["plant.vol_port_p"] - ref["vol.port.p"])) < 1e-6 * 3e5
    # a start override of the circuit state reaches the FMU through its states
    res2 = hn.simulate(system, 0.02, rtol=RTOL, atol=ATOL, start={"plant.x_vol_port_p": 2e5})
    ref2 = hn.simulate(native_open_loop(area=4e-6), 0.02, rtol=RTOL, atol=ATOL, start={"vol.port.p": 2e5})
    assert np.max(np.abs(res2["plant.vol_port_p"] - ref2["vol.port.p"])) < 1e-6 * 2e5


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_jacobian_directional_equals_finite_differences(fmus, version):
    """The callback's Jacobian from the FMU's directional derivatives equals forward differences
    (the fallback for FMUs without them) and the native circuit's exact Jacobian."""
    _, comp = fmu_open_loop(fmus[version])
    rt = comp._runtime
    t, x, u = 0.0, np.array([2.5e5]), np.array([1.2e-4])
    w = rt.evaluate(t, x, u)
    jt, jx, ju = rt.jacobian(t, x, u, w, np.array([1e5]))
    rt.provides_dd = False
    try:
        jt_fd, jx_fd, ju_fd = rt.jacobian(t, x, u, w, np.array([1e5]))
    finally:
        rt.provides_dd = True
    assert np.allclose(jx, jx_fd, rtol=1e-5, atol=1e-9 * np.max(np.abs(jx)))
    assert np.allclose(ju, ju_fd, rtol=1e-5, atol=1e-9 * np.max(np.abs(ju)))
    assert np.max(np.abs(jt)) <= 1e-6 * np.max(np.abs(w))          # the plant does not depend on time
    # and the exact (symbolic) Jacobian of the native plant, whose pressure balance is
    # der(p) = E(p)/V*(q_in - q_orifice(p)) with src.u = q_in as input
    c = hn.Circuit("vo_plant")
    plant(c)
    ref = hn.compile(c)
    import casadi as ca
    xs, us = ca.SX.sym("x", 1), ca.SX.sym("u", 1)
    f = ref.f_ode(t, xs, ca.SX(0, 1), ref.p_default, us)
    jac = ca.Function("j", [xs, us], [ca.jacobian(f, xs), ca.jacobian(f, us)])
    jx_ref, ju_ref = (np.array(m) for m in jac(x, u))
    assert np.allclose(jx[0], jx_ref[0], rtol=1e-10) and np.allclose(ju[0], ju_ref[0], rtol=1e-10)


def test_threads_share_one_instance_safely(fmus, native):
    """Two threads simulating the same System (one FMU instance, its lock) get the same result."""
    system, _ = fmu_open_loop(fmus["2.0"])
    results: dict[int, np.ndarray] = {}

    def run(k: int) -> None:
        results[k] = hn.simulate(system, T_END, rtol=RTOL, atol=ATOL)["plant.vol_port_p"]
    threads = [threading.Thread(target=run, args=(k,)) for k in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert set(results) == {0, 1}
    for k in (0, 1):
        assert np.max(np.abs(results[k] - native["vol.port.p"])) < 1e-6 * np.max(native["vol.port.p"])


# -- refusals ------------------------------------------------------------------------------------
def test_co_simulation_only_fmu_is_refused(fmus):
    with pytest.raises(UnsupportedFeatureError, match="no Model Exchange interface.*FMUBlock"):
        FMUComponent(fmus["cs"])


def test_unknown_names_are_refused(fmus):
    with pytest.raises(VariableNameError, match="no parameter 'ori.AA'.*ori.A"):
        FMUComponent(fmus["2.0"], parameters={"ori.AA": 1e-6})
    with pytest.raises(VariableNameError, match="start: .*'vol.port.pp'|'vol.port.pp'"):
        FMUComponent(fmus["2.0"], start={"vol.port.pp": 2e5})
    with pytest.raises(ParameterError, match="must be finite"):
        FMUComponent(fmus["2.0"], parameters={"ori.A": float("nan")})
    with pytest.raises(ParameterError, match="event_indicators"):
        FMUComponent(fmus["2.0"], event_indicators="locate")


def test_pickle_export_and_symbolic_uses_are_refused(fmus, tmp_path):
    system, _ = fmu_open_loop(fmus["2.0"])
    with pytest.raises(ModelError, match="Model Exchange FMU component.*plant.*cannot be pickled"):
        pickle.dumps(system)
    with pytest.raises(UnsupportedFeatureError, match="^plant: .*cannot be exported"):
        export(system, tmp_path / "again.fmu")
    with pytest.raises(UnsupportedFeatureError, match="plant.*use solver='cvodes'"):
        hn.simulate(system, 0.01, solver="idas")
    with pytest.raises(ModelError, match="steady state is not possible.*plant"):
        hn.simulate(system, 0.01, init="steady")
