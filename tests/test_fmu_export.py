"""FMU export: archive layout, fmpy validation, hydronet's structural checks, build cache, errors."""
from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.validation import validate_fmu  # noqa: E402

from hydronet.errors import HydronetError  # noqa: E402
from hydronet.fmu import (UnsupportedFeatureError, VariableNameError, check_model_description,  # noqa: E402
                          export, last_export_info)
from hydronet.fmu.testmodels import MODELS, build_model  # noqa: E402



@pytest.fixture(scope="module")
def systems():
    return {name: build_model(name) for name in MODELS}


@pytest.mark.parametrize("version", ["2.0", "3.0"])
@pytest.mark.parametrize("name", list(MODELS))
def test_export_validates(systems, tmp_path, name, version):
    path = export(systems[name], tmp_path / f"{name}.fmu", fmi_version=version)
    assert validate_fmu(str(path)) == []
    assert check_model_description(path) == []
    md = fmpy.read_model_description(str(path))
    assert md.fmiVersion == version
    assert md.modelExchange is not None and md.coSimulation is not None
    vrs = [v.valueReference for v in md.modelVariables]
    assert len(vrs) == len(set(vrs))
    system = systems[name]
    by_name = {v.name: v for v in md.modelVariables}
    for p in system.parameters:
        assert by_name[p].causality == "parameter" and by_name[p].variability == "tunable"
    for u in system.inputs:
        assert by_name[u].causality == "input"
    for s in system.states:
        assert by_name[s].causality == "output"
        assert by_name[f"der({s})"].derivative is by_name[s]
    # default outputs: every state, port pressure/flow and RealOutput
    for out in system.outputs:
        if out.endswith(".p") or out.endswith(".q"):
            assert by_name[out].causality in ("output", "input"), out
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    folder = "linux64" if version == "2.0" else "x86_64-linux"
    ident = md.coSimulation.modelIdentifier
    assert f"binaries/{folder}/{ident}.so" in names
    assert "sources/hn_core.c" in names and "sources/hn_casadi.c" in names
    assert ("sources/buildDescription.xml" in names) == (version == "3.0")


def test_units_and_real_output(systems, tmp_path):
    path = export(systems["series_orifices"], tmp_path / "so.fmu")
    md = fmpy.read_model_description(str(path))
    units = {u.name: u for u in md.unitDefinitions}
    assert units["Pa"].baseUnit.kg == 1 and units["Pa"].baseUnit.m == -1 and units["Pa"].baseUnit.s == -2
    assert units["m^3/s"].baseUnit.m == 3 and units["m^3/s"].baseUnit.s == -1
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["sine.y"].causality == "output"           # a RealOutput
    assert by_name["vol1.port.p"].unit == "Pa"


def test_parameter_ranges_in_the_description(systems, tmp_path):
    """Declared bounds become min/max; every parameter, breakpoint times included, is tunable."""
    path = export(systems["step_pi_flow"], tmp_path / "spf.fmu", fmi_version="3.0")
    root = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    by_name = {v.get("name"): v for v in root.iter("Float64")}
    assert (by_name["ctrl.eps_rel"].get("min"), by_name["ctrl.eps_rel"].get("max")) == ("0.0", "0.1")
    assert by_name["fluid.T"].get("min") == "-273.15" and by_name["fluid.T"].get("max") is None
    assert by_name["step.t0"].get("min") is None
    for name in ("step.t0", "ctrl.y_max", "ctrl.y_min"):
        assert (by_name[name].get("causality"), by_name[name].get("variability")) == ("parameter", "tunable")


def test_dependencies_follow_the_loop(systems, tmp_path):
    """der(vol1.port.p) depends on vol2.port.p only through the torn node pressure: the loop must be seen."""
    path = export(systems["series_orifices"], tmp_path / "so.fmu", fmi_version="3.0")
    md = fmpy.read_model_description(str(path))
    der1 = next(d for d in md.derivatives if d.variable.name == "der(vol1.port.p)")
    names = {v.name for v in der1.dependencies}
    assert names == {"vol1.port.p", "vol2.port.p", "src.u"}
    y = next(o for o in md.outputs if o.variable.name == "o3.a.q")
    assert {v.name for v in y.dependencies} == {"vol2.port.p"}
    init = next(o for o in md.initialUnknowns if o.variable.name == "o3.a.q")
    assert {v.name for v in init.dependencies} >= {"vol2.port.p", "tank.p", "o3.A"}


def test_chosen_outputs(systems, tmp_path):
    path = export(systems["series_orifices"], tmp_path / "so.fmu", outputs=["vol2.port.p", "o2.a.q"])
    md = fmpy.read_model_description(str(path))
    outs = sorted(v.name for v in md.modelVariables if v.causality == "output")
    assert outs == ["o2.a.q", "vol2.port.p"]
    assert validate_fmu(str(path)) == [] and check_model_description(path) == []


def test_build_cache(systems, tmp_path):
    export(systems["stiff_msd_circuit"], tmp_path / "a.fmu")
    export(systems["stiff_msd_circuit"], tmp_path / "b.fmu")
    info = last_export_info()
    assert info.cached_binary
    with zipfile.ZipFile(tmp_path / "a.fmu") as za, zipfile.ZipFile(tmp_path / "b.fmu") as zb:
        assert za.read("modelDescription.xml") == zb.read("modelDescription.xml")


def test_sources_rebuild_with_fmpy(systems, tmp_path):
    """fmpy's CMake build of sources/ gives a working binary (FMI 3: buildDescription.xml)."""
    import shutil
    if shutil.which("cmake") is None:
        pytest.skip("cmake not installed")
    from fmpy import extract
    from fmpy.build import build_platform_binary
    path = export(systems["series_orifices"], tmp_path / "so3.fmu", fmi_version="3.0")
    unzipdir = extract(str(path), str(tmp_path / "so3"))
    binary = tmp_path / "so3" / "binaries" / "x86_64-linux" / "series_orifices.so"
    binary.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(unzipdir, build_dir=str(tmp_path / "build"))
    assert binary.is_file()
    res = fmpy.simulate_fmu(unzipdir, fmi_type="CoSimulation", stop_time=0.01, output_interval=1e-3,
                            start_values={"src.u": 1e-4})
    assert np.all(np.isfinite(res["vol1.port.p"])) and res["vol1.port.p"][-1] > 1e5


def test_errors(systems, tmp_path):
    s = systems["series_orifices"]
    with pytest.raises(ValueError, match="fmi_version"):
        export(s, tmp_path / "x.fmu", fmi_version="1.0")
    with pytest.raises(ValueError, match="kinds"):
        export(s, tmp_path / "x.fmu", kinds=("Scheduled",))
    with pytest.raises(VariableNameError, match="vol2.port.p"):
        export(s, tmp_path / "x.fmu", outputs=["vol2.port.pp"])
    with pytest.raises(ValueError, match="parameter"):
        export(s, tmp_path / "x.fmu", outputs=["vol1.V"])
    with pytest.raises(HydronetError, match="object"):
        export(object(), tmp_path / "x.fmu")


def test_unsupported_feature_names_component(systems, tmp_path):
    """A co-simulated block (an FMU inside the circuit) cannot go into a standalone FMU."""
    import hydronet as hn
    from hydronet.components import Constant
    from hydronet.fmu import FMUBlock
    inner = export(systems["stiff_msd_circuit"], tmp_path / "msd.fmu", kinds=("CoSimulation",))
    c = hn.Circuit("with_block")
    force = c.add("force", Constant(k=1.0))
    plant = c.add("plant", FMUBlock(inner, step=1e-3, ports={"force.u": "f"}).component())
    c.connect(force.y, plant.f)
    with pytest.raises(UnsupportedFeatureError, match="plant"):
        export(hn.compile(c), tmp_path / "x.fmu")


def test_flat_naming_for_odd_names(systems, tmp_path):
    """Paths that are not structured names switch the naming convention to flat."""
    from hydronet import System
    state = systems["stiff_msd_circuit"].__getstate__()
    state["parameters"] = ["k1.c (stiff)" if p == "k1.c" else p for p in state["parameters"]]
    state["declarations"] = {("k1.c (stiff)" if k == "k1.c" else k): v for k, v in state["declarations"].items()}
    odd = object.__new__(System)
    odd.__setstate__(state)           # a System whose path lists say otherwise than any circuit can
    path = export(odd, tmp_path / "odd.fmu")
    root = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    assert root.get("variableNamingConvention") == "flat"
    assert validate_fmu(str(path)) == []
