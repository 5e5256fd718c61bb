"""Exported FMUs simulated by fmpy (ME and CS) and ecospy (CS), against a reference simulation."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

from hydronet.fmu import export  # noqa: E402
from hydronet.fmu.reference import simulate_reference  # noqa: E402
from hydronet.fmu.testmodels import MODELS, build_model  # noqa: E402


@pytest.fixture(scope="module")
def exported(tmp_path_factory, fmu_cache):
    """Every test model as FMI 2.0 and 3.0, with a reference solution at rtol 1e-10."""
    out = tmp_path_factory.mktemp("fmus")
    items = {}
    for name, (_, inputs, t_end) in MODELS.items():
        system = build_model(name)
        times = np.linspace(0.0, t_end, 201)
        ref = simulate_reference(system, t_end, rtol=1e-10, times=times, inputs=inputs)
        for version in ("2.0", "3.0"):
            path = export(system, out / f"{name}_{version[0]}.fmu", fmi_version=version)
            items[(name, version)] = (system, path, inputs, t_end, ref)
    return items


def _rel_errors(system, res, ref, paths=None):
    errors = {}
    for p in paths or system.states:
        b = np.interp(ref["time"], res["time"], res[p])
        errors[p] = float(np.max(np.abs(b - ref[p])) / np.max(np.abs(ref[p])))
    return errors


def _instance(path, md, fmi_type, tmp_path):
    from fmpy import extract, instantiate_fmu
    unzipdir = extract(str(path), str(tmp_path / "unzip"))
    return instantiate_fmu(unzipdir, md, fmi_type=fmi_type)


CASES = [(name, v) for name in MODELS for v in ("2.0", "3.0")]


@pytest.mark.parametrize("name,version", CASES)
def test_model_exchange_matches_reference(exported, name, version):
    system, path, inputs, t_end, ref = exported[(name, version)]
    res = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=t_end, relative_tolerance=1e-8,
                            output_interval=t_end / 200, start_values=inputs, output=list(system.states))
    errors = _rel_errors(system, res, ref)
    assert max(errors.values()) < 1e-4, errors


@pytest.mark.parametrize("name,version", CASES)
def test_co_simulation_matches_reference(exported, name, version):
    system, path, inputs, t_end, ref = exported[(name, version)]
    res = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=t_end, output_interval=1e-3,
                            start_values=inputs, output=list(system.states))
    idx = [int(np.argmin(np.abs(res["time"] - t))) for t in ref["time"]]
    for p in system.states:
        err = np.max(np.abs(res[p][idx] - ref[p])) / np.max(np.abs(ref[p]))
        assert err < 1e-3, (p, err)


@pytest.mark.parametrize("step", [1e-5, 1e-4, 1e-2])
@pytest.mark.parametrize("name", ["series_orifices", "stiff_msd_circuit"])
def test_co_simulation_stiff_steps(exported, name, step):
    """Stable and accurate on stiff models from 1e-5 to 1e-2 s communication steps."""
    system, path, inputs, t_end, ref = exported[(name, "2.0")]
    stop = 0.02 if step < 1e-4 else t_end
    res = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=stop, output_interval=step,
                            start_values=inputs, output=list(system.states))
    assert abs(res["time"][-1] - stop) < 1e-9
    sel = ref["time"] <= stop + 1e-12
    for p in system.states:
        expected = np.asarray(ref[p])[sel][-1]
        got = res[p][-1]
        assert np.isfinite(res[p]).all()
        assert abs(got - expected) <= 1e-3 * np.max(np.abs(ref[p])), (p, got, expected)


def test_variable_communication_step(exported, tmp_path):
    """Irregular steps through the FMI 2 API give the same end state as regular ones."""
    from fmpy import read_model_description
    system, path, inputs, t_end, ref = exported[("series_orifices", "2.0")]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = _instance(path, md, "CoSimulation", tmp_path)
    fmu.setupExperiment(startTime=0.0)
    fmu.setReal([vr[k] for k in inputs], list(inputs.values()))
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    t = 0.0
    rng = np.random.default_rng(1)
    while t < t_end - 1e-12:
        h = min(float(rng.choice([1e-5, 3e-4, 2e-3, 7e-3])), t_end - t)
        fmu.doStep(t, h)
        t += h
    x = fmu.getReal([vr[s] for s in system.states])
    fmu.terminate()
    fmu.freeInstance()
    for p, value in zip(system.states, x):
        assert abs(value - ref[p][-1]) < 1e-3 * np.max(np.abs(ref[p]))


def test_tunable_parameter_changes_result(exported):
    system, path, inputs, t_end, _ = exported[("series_orifices", "3.0")]
    ref = simulate_reference(system, 0.05, rtol=1e-10, n_out=11, params={"o3.A": 6e-6}, inputs=inputs)
    base = simulate_reference(system, 0.05, rtol=1e-10, n_out=11, inputs=inputs)
    res = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=0.05, relative_tolerance=1e-8,
                            output_interval=0.005, start_values={"o3.A": 6e-6, **inputs}, output=["vol2.port.p"])
    assert abs(ref["vol2.port.p"][-1] - base["vol2.port.p"][-1]) > 1e-2 * base["vol2.port.p"][-1]
    assert abs(res["vol2.port.p"][-1] - ref["vol2.port.p"][-1]) < 1e-5 * ref["vol2.port.p"][-1]


def test_fmu_state_roundtrip(exported, tmp_path):
    """canGetAndSetFMUstate: a restored (and a serialized) state repeats the same step exactly."""
    from fmpy import read_model_description
    system, path, inputs, t_end, _ = exported[("series_orifices", "2.0")]
    md = read_model_description(str(path))
    vr = [v.valueReference for v in md.modelVariables if v.name in system.states]
    fmu = _instance(path, md, "CoSimulation", tmp_path)
    fmu.setupExperiment(startTime=0.0)
    fmu.setReal([v.valueReference for v in md.modelVariables if v.name in inputs], list(inputs.values()))
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.01)
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    fmu.doStep(0.01, 0.01)
    first = fmu.getReal(vr)
    fmu.setFMUstate(state)
    fmu.doStep(0.01, 0.01)
    assert fmu.getReal(vr) == first
    restored = fmu.deSerializeFMUstate(blob)
    fmu.setFMUstate(restored)
    fmu.doStep(0.01, 0.01)
    assert fmu.getReal(vr) == first
    fmu.freeFMUstate(state)
    fmu.freeFMUstate(restored)
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_directional_derivatives_match_finite_differences(exported, version, tmp_path):
    from fmpy import read_model_description
    system, path, inputs, t_end, _ = exported[("series_orifices", version)]
    md = read_model_description(str(path))
    by_name = {v.name: v.valueReference for v in md.modelVariables}
    x_vr = [by_name[s] for s in system.states]
    u_vr = [by_name[u] for u in system.inputs]
    d_vr = [by_name[f"der({s})"] for s in system.states]
    y_vr = [by_name[p] for p in ("o1.b.p", "o2.a.q", "o3.a.q")]
    fmu = _instance(path, md, "ModelExchange", tmp_path)
    fmi3 = version == "3.0"
    get = fmu.getFloat64 if fmi3 else fmu.getReal
    setv = fmu.setFloat64 if fmi3 else fmu.setReal
    if fmi3:
        fmu.enterInitializationMode(startTime=0.0)
    else:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    if fmi3:
        fmu.updateDiscreteStates()
    else:
        fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()
    x0 = np.array([3e6, 1.2e6])
    from ctypes import c_double
    arr = (c_double * 2)(*x0)
    if fmi3:
        fmu.fmi3SetContinuousStates(fmu.component, arr, 2)
    else:
        fmu.fmi2SetContinuousStates(fmu.component, arr, 2)
    u0 = inputs["src.u"]
    setv(u_vr, [u0])
    unknowns = d_vr + y_vr
    knowns = x_vr + u_vr
    J = np.zeros((len(unknowns), len(knowns)))
    for j, k in enumerate(knowns):
        J[:, j] = fmu.getDirectionalDerivative(unknowns, [k], [1.0])
    fd = np.zeros_like(J)
    for j in range(len(knowns)):
        vals = []
        for sign in (+1, -1):
            if j < 2:
                h = 1e-4 * x0[j]
                x = x0.copy()
                x[j] += sign * h
                arr = (c_double * 2)(*x)
                (fmu.fmi3SetContinuousStates if fmi3 else fmu.fmi2SetContinuousStates)(fmu.component, arr, 2)
                setv(u_vr, [u0])
            else:
                h = 1e-2 * u0
                arr = (c_double * 2)(*x0)
                (fmu.fmi3SetContinuousStates if fmi3 else fmu.fmi2SetContinuousStates)(fmu.component, arr, 2)
                setv(u_vr, [u0 + sign * h])
            vals.append(np.array(get(unknowns)))
        fd[:, j] = (vals[0] - vals[1]) / (2 * h)
    fmu.terminate()
    fmu.freeInstance()
    # compare in scaled units (each known scaled by its value), row by row
    nominal = np.abs(np.concatenate([x0, [u0]]))
    row_scale = np.max(np.abs(fd) * nominal, axis=1, keepdims=True)
    tol = 1e-5 * np.abs(fd) + 1e-7 * row_scale / nominal
    assert np.all(np.abs(J - fd) <= tol), (J, fd)
    assert J[1, 2] == 0.0      # der(vol2.p) does not depend on the source flow: structural zero


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_ecospy_co_simulation(exported, version, tmp_path):
    """ecospy (Vico) runs the CS FMU; it needs Debian's libtbb12 (skip with the reason otherwise)."""
    system, path, inputs, t_end, ref = exported[("series_orifices", version)]
    script = textwrap.dedent(f"""
        from ecospy import EcosSimulation, EcosSimulationStructure
        ss = EcosSimulationStructure()
        ss.add_model("m", {str(path)!r})
        ss.add_parameter_set("init", {{"m::src.u": {inputs["src.u"]!r}}})
        sim = EcosSimulation(structure=ss, step_size=1e-3)
        sim.init(parameter_set="init")
        sim.step_until(0.1)
        print("RESULT", sim.get_time(), sim.get_real("m::vol1.port.p"), sim.get_real("m::vol2.port.p"))
        sim.terminate()
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    if "libtbb" in proc.stderr or "No module named 'ecospy'" in proc.stderr:
        pytest.skip(f"ecospy cannot run here: {proc.stderr.strip().splitlines()[-1]}")
    line = next((ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT")), None)
    assert line is not None, proc.stdout + proc.stderr
    t, p1, p2 = map(float, line.split()[1:])
    expected = simulate_reference(system, t, rtol=1e-10, n_out=2, inputs=inputs)
    assert abs(p1 - expected["vol1.port.p"][-1]) < 1e-3 * expected["vol1.port.p"][-1]
    assert abs(p2 - expected["vol2.port.p"][-1]) < 1e-3 * expected["vol2.port.p"][-1]


# -- tunable breakpoints and parameter checks (step_pi_flow: a step at step.t0 into a limited PI) --

def _events(t: np.ndarray) -> list[float]:
    """fmpy records a row before and after each event: the duplicated times."""
    return sorted(set(t[1:][np.diff(t) == 0.0]))


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_step_time_is_tunable(exported, version):
    """A changed step.t0 moves the FMU's time event and its step response, in ME and CS, as it moves
    the native simulation's."""
    import hydronet as hn
    system, path, inputs, t_end, _ = exported[("step_pi_flow", version)]
    times = np.linspace(0.0, t_end, 201)
    for t0 in (0.0505, 0.1237):
        native = hn.simulate(system, t_end, params={"step.t0": t0}, rtol=1e-10, atol=1e-10, t_eval=times)
        me = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=t_end, relative_tolerance=1e-8,
                               output_interval=1e-3, start_values={"step.t0": t0}, output=list(system.states))
        assert _events(me["time"]) == pytest.approx([t0], abs=1e-12)
        keep = np.concatenate([np.diff(me["time"]) > 0, [True]])
        cs = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=t_end, output_interval=1e-3,
                               relative_tolerance=1e-8, start_values={"step.t0": t0}, output=list(system.states))
        for s in system.states:
            ref = np.asarray(native[s], dtype=float)
            scale = np.max(np.abs(ref))
            # tolerances of the other ME / CS comparisons; a step 1 ms off is a 1e-2 error here
            assert np.max(np.abs(np.interp(times, me["time"][keep], me[s][keep]) - ref)) < 1e-4 * scale, (s, t0)
            assert np.max(np.abs(np.interp(times, cs["time"], cs[s]) - ref)) < 1e-4 * scale, (s, t0)
    # the default step time gives a visibly different trajectory: the parameter did act
    base = hn.simulate(system, t_end, rtol=1e-10, atol=1e-10, t_eval=times)
    assert np.max(np.abs(np.asarray(base["ctrl.I"]) - np.asarray(native["ctrl.I"]))) > 0.1 * np.max(base["ctrl.I"])


_REFUSAL_SCRIPT = textwrap.dedent("""
    import json, sys
    import fmpy
    from fmpy.fmi1 import FMICallException
    path, fmi_type, values = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
    try:
        fmpy.simulate_fmu(path, fmi_type=fmi_type, stop_time=0.01, output_interval=1e-3, start_values=values)
        print("NO-EXCEPTION")
    except FMICallException as exc:
        print("EXCEPTION:", exc)
""")


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_violating_parameters_are_refused(exported, version, fmi_type):
    """Out-of-range values are refused when set, cross-parameter constraints when initialization ends;
    the log names the parameter / the constraint owner.parameter, as hydronet's own check does.

    Each refused run goes through fmpy in a fresh interpreter: fmpy's FMI 2 variadic-logger proxy
    keeps a C pointer to the logger of an earlier instance, and the FMU's error message would be
    sent through that stale pointer (a segmentation fault that depends on test order)."""
    import json
    from hydronet.errors import ParameterError
    system, path, inputs, t_end, _ = exported[("step_pi_flow", version)]
    fmi3 = version == "3.0"
    cases = [({"ori.A": -1e-6}, "SetReal" if not fmi3 else "SetFloat64", "parameter ori.A: must be > 0, got -1e-06"),
             ({"ctrl.eps_rel": 0.5}, "SetReal" if not fmi3 else "SetFloat64", "ctrl.eps_rel: must be <= 0.1, got 0.5"),
             ({"ctrl.y_min": 1.0}, "ExitInitializationMode", "ctrl.y_max: must be > y_min = 1.0, got 0.0002")]
    for values, call, text in cases:
        with pytest.raises(ParameterError) as native:
            system.param_vector(values)
        assert native.value.args[0].split(": ", 1)[0] in text     # the same culprit as the native check
        run = subprocess.run([sys.executable, "-c", _REFUSAL_SCRIPT, str(path), fmi_type, json.dumps(values)],
                             capture_output=True, text=True, timeout=120)
        printed = run.stdout
        assert "EXCEPTION:" in printed and call in printed.split("EXCEPTION:", 1)[1], (values, printed, run.stderr)
        assert f"[ERROR] {'fmi3' if fmi3 else 'fmi2'}{call}: " in printed and text in printed, (text, printed)


def _refused_change_body(path: str, version: str, tmp: str) -> None:
    """Body of the next test, run in a fresh interpreter (see test_violating_parameters_are_refused)."""
    from pathlib import Path

    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = _instance(path, md, "ModelExchange", Path(tmp))
    fmi3 = version == "3.0"
    get = fmu.getFloat64 if fmi3 else fmu.getReal
    setv = fmu.setFloat64 if fmi3 else fmu.setReal
    if fmi3:
        fmu.enterInitializationMode(startTime=0.0)
    else:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    info = fmu.updateDiscreteStates() if fmi3 else fmu.newDiscreteStates()
    assert info[-2] and abs(info[-1] - 0.05) < 1e-12          # (..., nextEventTimeDefined, nextEventTime)
    try:
        setv([vr["ctrl.K"], vr["ctrl.y_min"]], [2e-4, 1.0])
        raise AssertionError("the change breaking ctrl.y_max > ctrl.y_min was accepted")
    except FMICallException:
        pass
    assert get([vr["ctrl.K"], vr["ctrl.y_min"]]) == [1e-4, 0.0]
    setv([vr["step.t0"]], [0.07])
    info = fmu.updateDiscreteStates() if fmi3 else fmu.newDiscreteStates()
    assert info[-2] and abs(info[-1] - 0.07) < 1e-12
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_refused_parameter_change_after_initialization_keeps_the_old_values(exported, version, tmp_path):
    """In event mode (ME) a change that breaks ctrl.y_max > ctrl.y_min is refused as a whole; a valid
    change of step.t0 moves the next time event. (In a fresh interpreter: the refusal logs an error.)"""
    from pathlib import Path
    _, path, _, _, _ = exported[("step_pi_flow", version)]
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from test_fmu_simulate import _refused_change_body; "
            "_refused_change_body(sys.argv[2], sys.argv[3], sys.argv[4]); print('OK')")
    run = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent), str(path), version, str(tmp_path)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and "OK" in run.stdout, run.stdout + run.stderr
