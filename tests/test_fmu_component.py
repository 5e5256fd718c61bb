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
from hydronet.errors import ModelError, ParameterError  # noqa: E402
from hydronet.fmu import UnsupportedFeatureError, VariableNameError, export  # noqa: E402
from hydronet.fmu import FMUComponent  # noqa: E402

RTOL, ATOL, T_END = 1e-8, 1e-10, 0.1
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
    out["stop"] = export(hn.compile(end_stop_circuit(hn.Circuit("stop_plant"))[0]), folder / "stop.fmu",
                         fmi_version="2.0", kinds=["ModelExchange"])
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


def test_event_indicators_refused_or_ignored(fmus):
    """An FMU with event indicators is refused unless told to ignore them; hydronet's end stop is
    continuous across its indicators, so ignored it equals the native circuit (the mass reaches the
    stop: the contact force is active)."""
    with pytest.raises(UnsupportedFeatureError, match="4 event indicator.*event_indicators='ignore'"):
        FMUComponent(fmus["stop"])
    native, f = end_stop_circuit(hn.Circuit("native_stop"))
    k = native.add("k", Constant(k=50.0))
    native.connect(k.y, f.u)
    rn = hn.simulate(hn.compile(native), 0.1, rtol=RTOL, atol=ATOL)
    host = hn.Circuit("host_stop")
    k = host.add("k", Constant(k=50.0))
    comp = host.add("fmu", FMUComponent(fmus["stop"], event_indicators="ignore"))
    host.connect(k.y, comp.force_u)
    system = hn.compile(host)
    assert sorted(system.states) == ["fmu.x_m_a_s", "fmu.x_m_v"]
    rf = hn.simulate(system, 0.1, rtol=RTOL, atol=ATOL)
    assert rn.final("m.a.s") > 1e-3 and np.max(np.abs(rn["stop.flange.f"])) > 10.0     # in contact
    assert np.max(np.abs(rf["fmu.m_a_s"] - rn["m.a.s"])) < 1e-6 * np.max(np.abs(rn["m.a.s"]))
    assert np.max(np.abs(rf["fmu.m_v"] - rn["m.v"])) < 1e-6 * np.max(np.abs(rn["m.v"]))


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
        FMUComponent(fmus["2.0"], event_indicators="handle")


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
