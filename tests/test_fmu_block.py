"""FMUBlock: a Co-Simulation FMU as a sampled block of a circuit.

The PI pressure controller of examples/fmu_cosimulation.py, exported by hydronet, drives the pressure
control valve (a) as an FMUBlock in hydronet, (b) as native components (continuous reference) and
(c) with the plant as an FMU too, by an fmpy master loop (and ecospy when it can run here).
"""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

import hydronet as hn  # noqa: E402
from hydronet.components import Constant, Integrator  # noqa: E402
from hydronet.errors import ParameterError  # noqa: E402
from hydronet.fmu import (FMUBlock, FMUError, NotAnFMUError, PlatformError,  # noqa: E402
                          UnsupportedFeatureError, VariableNameError)

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "examples" / "fmu_cosimulation.py"


def _load_example():
    spec = importlib.util.spec_from_file_location("fmu_cosimulation_example", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


ex = _load_example()



@pytest.fixture(scope="module")
def fmus(tmp_path_factory, fmu_cache):
    """(controller, plant) FMUs for FMI 2.0 and 3.0."""
    out = tmp_path_factory.mktemp("fmublock")
    return {v: ex.export_fmus(out, v) for v in ("2.0", "3.0")}


# -- interface and errors ------------------------------------------------------------------------

def test_interface_ports_parameters_and_names(fmus):
    ctrl, _ = fmus["2.0"]
    block = FMUBlock(ctrl, step=1e-4)
    assert [(p.fmu_name, p.port) for p in block.inputs] == [("error.u2", "error_u2")]
    assert [(p.fmu_name, p.port) for p in block.outputs] == [("pi.y", "pi_y")]
    assert block.parameters["setpoint.k"] == ex.SETPOINT and block.kinds == ["CoSimulation"]
    comp = block.component()
    assert comp.input_names() == ["error_u2"] and comp.output_names() == ["pi_y"]
    assert type(block.component()) is type(comp) and block.component() is not comp
    renamed = FMUBlock(ctrl, step=1e-4, ports={"error.u2": "p", "pi.y": "F"})
    assert renamed.port_of("pi.y") == "F" and renamed.component().input_names() == ["p"]


def test_bad_names_and_settings(fmus):
    ctrl, _ = fmus["3.0"]
    with pytest.raises(VariableNameError, match="did you mean setpoint.k"):
        FMUBlock(ctrl, parameters={"setpoint.kk": 1.0})
    with pytest.raises(VariableNameError, match="no Real, Integer or Boolean output 'pi.yy'"):
        FMUBlock(ctrl, outputs=["pi.yy"])
    with pytest.raises(VariableNameError, match="error.u2"):
        FMUBlock(ctrl, ports={"error.u3": "p"})
    with pytest.raises(ParameterError, match="Python identifier"):
        FMUBlock(ctrl, ports={"error.u2": "1p"})
    with pytest.raises(ParameterError, match="reserved"):
        FMUBlock(ctrl, ports={"error.u2": "step"})
    with pytest.raises(ParameterError, match="step must be"):
        FMUBlock(ctrl, step=0.0)
    with pytest.raises(FMUError, match="no communication step"):
        FMUBlock(ctrl).component()
    with pytest.raises(UnsupportedFeatureError, match="external function"):
        FMUBlock(ctrl, step=1e-4).component(interface="ModelExchange")


def _rewrite(src: Path, dst: Path, drop=lambda name: False, xml=None) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            if drop(item.filename):
                continue
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml" and xml is not None:
                data = xml(data.decode()).encode()
            zout.writestr(item, data)
    return dst


def test_bad_files(fmus, tmp_path):
    ctrl, _ = fmus["2.0"]
    text = tmp_path / "notes.fmu"
    text.write_text("not a zip")
    with pytest.raises(NotAnFMUError, match="not an FMU"):
        FMUBlock(text)
    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as zf:
        zf.writestr("readme.txt", "x")
    with pytest.raises(NotAnFMUError, match="without modelDescription.xml"):
        FMUBlock(empty)
    with pytest.raises(FileNotFoundError):
        FMUBlock(tmp_path / "missing.fmu")
    no_bin = _rewrite(ctrl, tmp_path / "nobin.fmu", drop=lambda n: n.startswith("binaries/"))
    with pytest.raises(PlatformError, match="no binary for this platform"):
        FMUBlock(no_bin)
    import re
    me_only = _rewrite(ctrl, tmp_path / "me.fmu",
                       xml=lambda s: re.sub(r"<CoSimulation .*?</CoSimulation>",
                                            '<ModelExchange modelIdentifier="pressure_pi" />', s, flags=re.S))
    block = FMUBlock(me_only, step=1e-4)
    assert block.kinds == ["ModelExchange"]
    with pytest.raises(UnsupportedFeatureError, match="no Co-Simulation interface"):
        block.component()


# -- runs --------------------------------------------------------------------------------------

@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_open_loop_sample_and_hold_is_exact(fmus, version):
    """Constant error e: the FMU output is K*e*(1 + t_k/Ti) at the communication points, held over
    the step; its integral in the circuit is the exact sum of the held values."""
    ctrl, _ = fmus[version]
    h, e = 1e-3, 1e5
    block = FMUBlock(ctrl, step=h, parameters={"pi.eps_rel": 1e-6}, ports={"error.u2": "p", "pi.y": "F"})
    c = hn.Circuit("open_loop")
    meas = c.add("meas", Constant(k=ex.SETPOINT - e))
    fmu = c.add("ctrl", block.component())
    integ = c.add("integ", Integrator())
    c.connect(meas.y, fmu.p)
    c.connect(fmu.F, integ.u)
    res = hn.simulate(hn.compile(c), 0.01, rtol=1e-10, atol=1e-12)
    tk = np.arange(11) * h
    out = ex.K * e * (1.0 + tk / ex.TI)        # the FMU output at t_k, held over [t_k, t_k+1)
    assert np.allclose(res.t, tk)
    # the result at t_k is the FMU's output at t_k, t_end included (no lag)
    assert np.max(np.abs(res["ctrl.F"] - out)) < 1e-6 * out.max()
    held = out[:-1]
    assert abs(res.final("integ.y") - h * held.sum()) < 1e-7 * h * held.sum()
    assert fmu._fmu is None                    # terminated and freed after the run


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_hydronet_fmublock_matches_fmu_master(fmus, version):
    """(a) vs (c): the same sample-and-hold, so only the plant integrators' tolerances differ."""
    ctrl, plant = fmus[version]
    a = ex.run_hydronet(ex.fmu_block_loop(ctrl, ex.STEP), ex.STEP)
    c = ex.run_fmpy_master(plant, ctrl, ex.STEP)
    assert ex.difference(a, c, "p") < 1e-6
    assert ex.difference(a, c, "x") < 1e-6
    assert np.max(np.abs(a["F"] - c["F"])) < 1e-4                # F exchanged at t_k, recorded at t_k
    assert abs(a["p"][-1] - ex.SETPOINT) < 5e-3 * ex.SETPOINT     # the loop settles at the setpoint


def test_fmublock_converges_to_native_controller(fmus):
    """(a) vs (b): the hold delays the controller by about h/2; the difference is first order in h."""
    ctrl, _ = fmus["2.0"]
    t_end = 0.04
    errors = []
    for h in (1e-4, 2e-5):
        a = ex.run_hydronet(ex.fmu_block_loop(ctrl, h), h, t_end)
        b = ex.run_hydronet(ex.native_loop(), h, t_end)
        errors.append(ex.difference(a, b))
    assert errors[1] < 2e-3
    assert 3.0 < errors[0] / errors[1] < 8.0, errors


def test_parameters_and_repeated_runs(fmus):
    ctrl, _ = fmus["3.0"]
    circuit = ex.fmu_block_loop(ctrl, 2e-4, parameters={"setpoint.k": 10e5})
    system = hn.compile(circuit)
    first = hn.simulate(system, 0.05, rtol=1e-8, atol=1e-10)
    second = hn.simulate(system, 0.05, rtol=1e-8, atol=1e-10)
    assert np.array_equal(first["consumer.port.p"], second["consumer.port.p"])   # fresh instance each run
    native = ex.run_hydronet(ex.native_loop(setpoint=10e5), 2e-4, 0.05)
    assert abs(first.final("consumer.port.p") - native["p"][-1]) < 2e-3 * 10e5
    assert abs(first.final("consumer.port.p") - 10e5) < 1e-2 * 10e5


def test_fmu_failure_names_the_block(fmus):
    ctrl, _ = fmus["2.0"]
    circuit = ex.fmu_block_loop(ctrl, 1e-4, parameters={"pi.Ti": 0.0})
    with pytest.raises(FMUError, match=r"ctrl \(pressure_pi_fmi2.fmu\): initialization failed"):
        hn.simulate(hn.compile(circuit), 0.01)


def test_ecospy_is_a_jacobi_master(fmus):
    """ecospy (libecos) transfers outputs after all FMUs stepped: it matches a Jacobi fmpy loop to
    round-off and (a) to first order in the step."""
    ctrl, plant = fmus["2.0"]
    try:
        e = ex.run_ecospy(plant, ctrl, ex.STEP)
    except (ImportError, OSError) as exc:
        pytest.skip(f"ecospy cannot run here: {exc}")
    jac = ex.run_fmpy_master(plant, ctrl, ex.STEP, order="jacobi")
    assert ex.difference(e, jac) < 1e-9
    a = ex.run_hydronet(ex.fmu_block_loop(ctrl, ex.STEP), ex.STEP)
    assert ex.difference(a, e) < 2e-2


def test_example_script_writes_plot_and_summary(tmp_path, fmu_cache):
    env = dict(os.environ, HYDRONET_FMU_CACHE=str(fmu_cache))
    run = subprocess.run([sys.executable, str(SCRIPT), "--out", str(tmp_path), "--no-ecospy"],
                         capture_output=True, text=True, timeout=300, env=env)
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout[run.stdout.index("{"):])
    assert summary["a_vs_c_p"] < 1e-6 and summary["a_vs_b_p"] < 2e-2
    png = tmp_path / "fmu_cosimulation.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10000
