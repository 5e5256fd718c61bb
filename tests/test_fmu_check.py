"""hydronet's structural checker catches deliberately broken model descriptions; compare() and errors."""
from __future__ import annotations

import re
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

from hydronet.fmu import NotAnFMUError, PlatformError, VariableNameError, check_model_description  # noqa: E402
from hydronet.fmu import compare, export  # noqa: E402
from hydronet.fmu.testmodels import MODELS, build_model  # noqa: E402

INPUTS = MODELS["series_orifices"][1]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory, fmu_cache):
    out = tmp_path_factory.mktemp("check")
    system = build_model("series_orifices")
    # the states, the loop pressure and two flows are outputs; every other path is a local
    outputs = list(system.states) + ["o1.b.p", "o2.a.q", "o3.a.q", "o2.b.p"]
    return system, {v: export(system, out / f"so{v[0]}.fmu", fmi_version=v, outputs=outputs)
                    for v in ("2.0", "3.0")}


def _xml(path) -> str:
    with zipfile.ZipFile(path) as zf:
        return zf.read("modelDescription.xml").decode()


def _write(tmp_path, text: str):
    p = tmp_path / "modelDescription.xml"
    p.write_text(text)
    return p


def _index(xml: str, name: str) -> int:
    names = re.findall(r'<ScalarVariable name="([^"]+)"', xml)
    return names.index(name) + 1


def _vr(xml: str, name: str) -> int:
    return int(re.search(rf'name="{re.escape(name)}" valueReference="(\d+)"', xml).group(1))


def test_clean_descriptions_pass(fmus):
    _, paths = fmus
    for p in paths.values():
        assert check_model_description(p) == []


def test_derivative_pointing_at_a_parameter(fmus, tmp_path):
    xml = _xml(fmus[1]["2.0"])
    i_state, i_param = _index(xml, "vol1.port.p"), _index(xml, "vol1.V")
    broken = xml.replace(f'derivative="{i_state}"', f'derivative="{i_param}"', 1)
    problems = check_model_description(_write(tmp_path, broken))
    assert any("der(vol1.port.p)" in p and "not a state" in p for p in problems), problems


def test_derivative_pointing_nowhere_fmi3(fmus, tmp_path):
    xml = _xml(fmus[1]["3.0"])
    broken = xml.replace(f'derivative="{_vr(xml, "vol2.port.p")}"', 'derivative="9999"', 1)
    problems = check_model_description(_write(tmp_path, broken))
    assert any("does not refer to a variable" in p for p in problems), problems


def test_output_depending_on_a_local(fmus, tmp_path):
    xml = _xml(fmus[1]["2.0"])
    i_out = _index(xml, "o3.a.q")
    i_local = _index(xml, "o1.a.q")      # exported with causality local
    broken = re.sub(rf'(<Outputs>.*?<Unknown index="{i_out}" dependencies=")[^"]*"',
                    rf'\g<1>{i_local}"', xml, count=1, flags=re.S)
    assert broken != xml
    problems = check_model_description(_write(tmp_path, broken))
    assert any('"o3.a.q" depends on "o1.a.q"' in p for p in problems), problems


def test_initial_unknowns_incomplete_and_unsorted(fmus, tmp_path):
    xml = _xml(fmus[1]["2.0"])
    block = re.search(r"<InitialUnknowns>(.*?)</InitialUnknowns>", xml, re.S).group(1)
    entries = re.findall(r"<Unknown [^>]*/>", block)
    shuffled = "\n".join([entries[1], entries[0]] + entries[3:])     # swap two, drop one
    broken = xml.replace(block, shuffled)
    problems = check_model_description(_write(tmp_path, broken))
    assert any("incomplete" in p for p in problems), problems
    assert any("not sorted" in p for p in problems), problems


def test_duplicate_value_reference(fmus, tmp_path):
    for version in ("2.0", "3.0"):
        xml = _xml(fmus[1][version])
        vr_a, vr_b = _vr(xml, "vol1.V"), _vr(xml, "vol2.V")
        broken = xml.replace(f'name="vol2.V" valueReference="{vr_b}"', f'name="vol2.V" valueReference="{vr_a}"')
        problems = check_model_description(_write(tmp_path, broken))
        assert any("value reference" in p and "vol2.V" in p for p in problems), (version, problems)


def test_missing_output_entry(fmus, tmp_path):
    xml = _xml(fmus[1]["3.0"])
    vr = _vr(xml, "vol2.port.p")
    broken = re.sub(rf'<Output valueReference="{vr}" [^>]*/>', "", xml, count=1)
    problems = check_model_description(_write(tmp_path, broken))
    assert any('output "vol2.port.p"' in p for p in problems), problems


def test_not_an_fmu(tmp_path):
    bogus = tmp_path / "model.fmu"
    bogus.write_text("not a zip")
    with pytest.raises(NotAnFMUError, match="not an FMU"):
        check_model_description(bogus)
    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as zf:
        zf.writestr("readme.txt", "x")
    with pytest.raises(NotAnFMUError, match="modelDescription"):
        check_model_description(empty)


def test_no_binary_for_platform(fmus, tmp_path):
    system, paths = fmus
    stripped = tmp_path / "nobin.fmu"
    with zipfile.ZipFile(paths["2.0"]) as src, zipfile.ZipFile(stripped, "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                dst.writestr(item, src.read(item.filename))
    with pytest.raises(PlatformError, match="no binary for this platform"):
        compare(system, stripped, t_end=0.01, inputs=INPUTS)


def test_compare_reports_and_plots(fmus, tmp_path):
    system, paths = fmus
    result = compare(system, paths["3.0"], t_end=0.1, rtol=1e-8, plot=tmp_path / "overlay.png", inputs=INPUTS)
    assert result.plot.is_file() and result.plot.stat().st_size > 10000
    assert {"vol1.port.p", "vol2.port.p", "o1.b.p", "o1.a.q"} <= {v.name for v in result.variables}
    assert result.max_rel < 1e-4
    assert "max rel" in str(result)
    cs = compare(system, paths["2.0"], t_end=0.1, rtol=1e-6, fmi_type="CoSimulation", step_size=1e-3,
                 inputs=INPUTS)
    assert cs["vol2.port.p"].max_rel < 1e-3
    assert np.allclose(np.diff(cs.time), 1e-3)


def test_compare_name_map_and_bad_names(fmus):
    system, paths = fmus
    res = compare(system, paths["2.0"], t_end=0.05, variables=["vol2.port.q"], name_map={"vol2.port.q": "o2.a.q"},
                  inputs=INPUTS)
    assert res["vol2.port.q"].fmu_name == "o2.a.q"
    assert res["vol2.port.q"].max_rel > 0.5        # a different variable: the map is applied
    res = compare(system, paths["2.0"], t_end=0.05, variables=["o2.b.p"], name_map={"o2.b.p": "vol2.port.p"},
                  inputs=INPUTS)
    assert res["o2.b.p"].fmu_name == "vol2.port.p" and res["o2.b.p"].max_rel < 1e-4
    with pytest.raises(VariableNameError, match="vol2.port.p"):
        compare(system, paths["2.0"], t_end=0.05, variables=["vol2.port.pp"])
    with pytest.raises(VariableNameError, match="not a variable"):
        compare(system, paths["2.0"], t_end=0.05, name_map={"vol2.port.p": "nope"})
    with pytest.raises(VariableNameError, match="parameter"):
        compare(system, paths["2.0"], t_end=0.05, params={"vol3.V": 1.0})


def test_compare_with_engine_circuit(tmp_path):
    """compare() on a real circuit uses hydronet.simulate as the native simulation."""
    pytest.importorskip("hydronet.solvers")
    system = build_model("series_orifices")
    path = export(system, tmp_path / "so.fmu")
    res = compare(system, path, t_end=0.1, rtol=1e-8, inputs={"src.u": 1e-4})
    for state in system.states:
        assert res[state].max_rel < 1e-4


def test_fmu_block_interface(fmus, tmp_path):
    from hydronet.fmu import FMUBlock, UnsupportedFeatureError
    _, paths = fmus
    block = FMUBlock(paths["3.0"], parameters={"vol1.V": 2e-6})
    assert [p.fmu_name for p in block.inputs] == ["src.u"]
    assert block.inputs[0].port == "src_u"
    assert "vol2.port.p" in {p.fmu_name for p in block.outputs}
    assert block.parameters["vol1.V"] == 2e-6
    with pytest.raises(VariableNameError, match="vol1.V"):
        FMUBlock(paths["2.0"], parameters={"vol1.VV": 1.0})
    with pytest.raises(UnsupportedFeatureError, match="external function"):
        block.component(interface="ModelExchange")


def test_breakpoint_parameters_are_tunable(tmp_path):
    """The event times are C functions of the parameters: the solenoid step time stays tunable and
    moving it moves the FMU's time event."""
    import xml.etree.ElementTree as ET

    import hydronet as hn
    system = hn.compile(hn.circuits.get("pressure_control_valve"))
    path = export(system, tmp_path / "pcv.fmu")
    root = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    by_name = {v.get("name"): v for v in root.iter("ScalarVariable")}
    for name in ("solenoid.t0", "solenoid.height"):
        assert (by_name[name].get("causality"), by_name[name].get("variability")) == ("parameter", "tunable")
    t0 = float(system.p_default[system.parameters.index("solenoid.t0")])
    res = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=0.04, output_interval=1e-3,
                            start_values={"solenoid.t0": t0 + 0.0105}, output=list(system.states)[:1])
    t = res["time"]
    events = np.array(sorted(set(t[1:][np.diff(t) == 0.0])))
    # the moved time event is among the events (the others are state events of the valve's switching laws)
    assert np.min(np.abs(events - (t0 + 0.0105))) <= 1e-12
    assert not np.any(np.abs(events - t0) <= 1e-9), "the event did not move"
