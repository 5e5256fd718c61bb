"""``hydronet export-fmu`` and ``hydronet compare`` through the command line (subprocesses)."""
from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

fmpy = pytest.importorskip("fmpy")


@pytest.fixture(scope="module")
def env(fmu_cache):
    return dict(os.environ, HYDRONET_FMU_CACHE=str(fmu_cache))


def run(env, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hydronet.cli", *args], capture_output=True, text=True,
                          env=env, timeout=300)


@pytest.fixture(scope="module")
def demo_fmu(env, tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "demo.fmu"
    res = run(env, "export-fmu", "demo_pump_volume", "-o", str(path))
    assert res.returncode == 0, res.stderr
    assert f"wrote {path}: FMI 2.0" in res.stdout
    return path


def test_export_default_is_fmi2_me_and_cs(demo_fmu):
    from hydronet.fmu import check_model_description
    md = fmpy.read_model_description(str(demo_fmu))
    assert md.fmiVersion == "2.0" and md.modelExchange is not None and md.coSimulation is not None
    assert md.defaultExperiment.stopTime is not None         # from the circuit's scenario
    assert check_model_description(demo_fmu) == []


def test_export_fmi3_with_export_options_and_circuit_settings(env, tmp_path):
    path = tmp_path / "pcv.fmu"
    res = run(env, "export-fmu", "pressure_control_valve", "-o", str(path), "--fmi", "3.0",
              "--option", "solenoid=input", "--option", "kinds=cs", "--option", "outputs=consumer.port.p,valve.x",
              "--option", "rtol=1e-8", "--option", "A_load=4e-7")
    assert res.returncode == 0, res.stderr
    md = fmpy.read_model_description(str(path))
    assert md.fmiVersion == "3.0" and md.modelExchange is None and md.coSimulation is not None
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["valve.F_M"].causality == "input"                          # solenoid=input
    assert {n for n, v in by_name.items() if v.causality == "output"} == {"consumer.port.p", "valve.x"}
    assert float(by_name["load.A"].start) == 4e-7                             # a circuit setting
    assert float(md.defaultExperiment.tolerance) == 1e-8


def test_compare_prints_table_writes_plot_and_honours_tol(env, demo_fmu, tmp_path):
    png = tmp_path / "cmp.png"
    res = run(env, "compare", "demo_pump_volume", str(demo_fmu), "--t-end", "0.05", "--plot", str(png))
    assert res.returncode == 0, res.stderr
    assert "vol.port.p" in res.stdout and f"wrote {png}" in res.stdout
    worst = float(re.search(r"largest relative difference (\S+)", res.stdout).group(1))
    assert worst < 1e-4
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    strict = run(env, "compare", "demo_pump_volume", str(demo_fmu), "--t-end", "0.05", "--tol", "1e-15",
                 "--fmi-type", "CoSimulation", "--step-size", "1e-3")
    assert strict.returncode == 1 and "exceeds --tol" in strict.stderr


def test_bad_input_exits_nonzero_with_one_line(env, demo_fmu, tmp_path):
    text = tmp_path / "notes.fmu"
    text.write_text("hello")
    cases = [
        (("export-fmu", "nope", "-o", str(tmp_path / "x.fmu")), "no circuit named 'nope'"),
        (("compare", "nope", str(demo_fmu)), "no circuit named 'nope'"),
        (("compare", "demo_pump_volume", str(text)), "not an FMU"),
        (("compare", "demo_pump_volume", str(tmp_path / "missing.fmu")), "no such file"),
        (("export-fmu", "demo_pump_volume", "-o", str(tmp_path / "x.zip")), "must end in .fmu"),
        (("export-fmu", "demo_pump_volume", "-o", str(tmp_path / "x.fmu"), "--option", "rtol"),
         "must look like key=value"),
        (("export-fmu", "pressure_control_valve", "-o", str(tmp_path / "x.fmu"), "--option", "p_SS=1"),
         "unknown setting 'p_SS"),
        (("export-fmu", "demo_pump_volume", "-o", str(tmp_path / "x.fmu"), "--option", "outputs=vol.pp"),
         "did you mean"),
    ]
    for args, needle in cases:
        res = run(env, *args)
        assert res.returncode == 2, (args, res.stdout, res.stderr)
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], (args, res.stderr)
        assert lines[0].startswith(f"hydronet {args[0]}: error:")
