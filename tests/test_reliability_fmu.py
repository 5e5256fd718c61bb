"""Reliability of the FMU layer: bad FMU files, bad export targets, discontinuous models.

Each refusal asserts the exception type (a hydronet FMUError that also subclasses the matching
builtin) and that the message names the culprit (file, archive entry, path). The switched system with
the unstable law (``law=-1``) is simulated as Co-Simulation and Model Exchange FMU, FMI 2 and 3, and
compared with the native run.
"""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

import hydronet as hn  # noqa: E402
import hydronet.circuits  # noqa: E402
from hydronet.errors import HydronetError  # noqa: E402
from hydronet.fmu import (FMUBlock, FMUError, FMUFileError, NotAnFMUError, check_model_description,  # noqa: E402
                          compare, export)
from hydronet.fmu.check import unsafe_entry  # noqa: E402
from hydronet.fmu.events import switching_functions  # noqa: E402
from hydronet.fmu.model import build_export_model  # noqa: E402
from hydronet.fmu.structure import model_symbols  # noqa: E402


@pytest.fixture(scope="module")
def switched():
    return hn.compile(hn.circuits.get("switched_system", law=-1))


@pytest.fixture(scope="module")
def fmus(switched, tmp_path_factory):
    folder = tmp_path_factory.mktemp("fmus")
    return {v: export(switched, folder / f"sw{v[0]}.fmu", fmi_version=v) for v in ("2.0", "3.0")}


@pytest.fixture(scope="module")
def native(switched):
    r = hn.simulate(switched, 1.0, n_points=1001, rtol=1e-10, atol=1e-10)
    return np.asarray(r.t), {k: np.asarray(r[k]) for k in ("sys.x1", "sys.x2")}


def _copy_with(src: Path, dst: Path, extra: dict[str, bytes] | None = None,
               replace: dict[str, bytes] | None = None) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            data = (replace or {}).get(info.filename, zin.read(info.filename))
            zout.writestr(info, data)
        for name, data in (extra or {}).items():
            zi = zipfile.ZipInfo("x")
            zi.filename = name   # ZipInfo normalises the name given to its constructor
            zout.writestr(zi, data)
    return dst


# ------------------------------------------------------------------------------------------------
# archive entries outside the FMU's folder

@pytest.mark.parametrize("entry,why", [("/tmp/evil.txt", "absolute"), ("../evil.txt", "'..'"),
                                       ("resources/../../evil.txt", "'..'"), ("C:evil.txt", "drive letter"),
                                       ("\\\\server\\share\\evil.txt", "absolute")])
def test_unsafe_entries_refused_at_construction(fmus, tmp_path, entry, why):
    bad = _copy_with(fmus["2.0"], tmp_path / "bad.fmu", extra={entry: b"x"})
    for make in (lambda: FMUBlock(bad), lambda: check_model_description(bad)):
        with pytest.raises(NotAnFMUError) as info:
            make()
        assert isinstance(info.value, ValueError) and isinstance(info.value, HydronetError)
        assert repr(entry) in str(info.value) and "bad.fmu" in str(info.value) and why in str(info.value)
    assert not (tmp_path / "evil.txt").exists()


def test_unsafe_entry_refused_by_compare_before_simulating(switched, fmus, tmp_path):
    bad = _copy_with(fmus["2.0"], tmp_path / "bad.fmu", extra={"/abs/evil.txt": b"x"})
    with pytest.raises(NotAnFMUError, match="'/abs/evil.txt'"):
        compare(switched, bad, t_end=0.01)


def test_unsafe_entry_rules():
    assert unsafe_entry("binaries/linux64/m.so") is None
    assert unsafe_entry("resources/a..b.txt") is None
    assert unsafe_entry("/x") and unsafe_entry("a/../x") and unsafe_entry("D:/x") and unsafe_entry("a\\..\\x")


# ------------------------------------------------------------------------------------------------
# an XML that is not an FMI model description

def test_xml_not_a_model_description_says_what_it_is(fmus, tmp_path):
    bad = _copy_with(fmus["2.0"], tmp_path / "odd.fmu",
                     replace={"modelDescription.xml": b'<?xml version="1.0"?><fmiBuildDescription fmiVersion="3.0"/>'})
    with pytest.raises(NotAnFMUError) as info:
        FMUBlock(bad)
    assert "<fmiBuildDescription>" in str(info.value) and "odd.fmu" in str(info.value)
    assert "binary" not in str(info.value)
    with pytest.raises(NotAnFMUError, match="fmiBuildDescription"):
        check_model_description(bad)


def test_plain_xml_file_with_other_root(tmp_path):
    xml = tmp_path / "modelDescription.xml"
    xml.write_text('<?xml version="1.0"?><project name="x"/>')
    with pytest.raises(NotAnFMUError, match=r"<project>"):
        check_model_description(xml)


def test_not_a_zip_names_the_file(tmp_path):
    bad = tmp_path / "text.fmu"
    bad.write_text("not a zip")
    with pytest.raises(NotAnFMUError, match="text.fmu"):
        FMUBlock(bad)


# ------------------------------------------------------------------------------------------------
# export targets

def test_export_onto_a_directory(switched, tmp_path):
    target = tmp_path / "x.fmu"
    target.mkdir()
    with pytest.raises(FMUFileError) as info:
        export(switched, target)
    assert isinstance(info.value, OSError) and isinstance(info.value, FMUError)
    assert str(target) in str(info.value) and "folder" in str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.fmu"]     # no x.fmu.part left
    assert list(target.iterdir()) == []


def test_export_into_read_only_folder(switched, tmp_path, monkeypatch):
    """A folder that refuses new files (monkeypatched: the tests may run as root, who ignores modes)."""
    import tempfile
    folder = tmp_path / "ro"
    folder.mkdir()

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    with pytest.raises(FMUFileError) as info:
        export(switched, folder / "m.fmu")
    assert isinstance(info.value, OSError)
    assert str(folder) in str(info.value) and "writable" in str(info.value)
    assert list(folder.iterdir()) == []


def test_export_below_a_file(switched, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(FMUFileError, match="cannot be created") as info:
        export(switched, blocker / "m.fmu")
    assert str(blocker) in str(info.value)


def test_export_replaces_atomically_and_leaves_nothing(switched, fmus, tmp_path):
    out = tmp_path / "m.fmu"
    out.write_bytes(b"old")
    export(switched, out)
    assert zipfile.is_zipfile(out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.fmu"]


def test_failed_block_unpack_leaves_no_temporary_folder(fmus, tmp_path, monkeypatch):
    import tempfile
    made: list[str] = []
    real = tempfile.mkdtemp

    def spy(*args, **kwargs):
        made.append(real(*args, **kwargs))
        return made[-1]

    block = FMUBlock(fmus["2.0"])
    monkeypatch.setattr(tempfile, "mkdtemp", spy)
    monkeypatch.setattr(fmpy, "extract", lambda *a, **k: (_ for _ in ()).throw(OSError("disk full")))
    with pytest.raises(NotAnFMUError, match="sw2.fmu"):
        block._unzip_directory()
    assert made and not any(Path(p).exists() for p in made)


# ------------------------------------------------------------------------------------------------
# discontinuities: event indicators and the CS integrator

def test_switching_functions_of_switched_system(switched):
    model = build_export_model(switched)
    sy = model_symbols(model)
    e = switching_functions([sy["xdot"], sy["g"]], sy)
    # law*x1*x2 >= 0 is split into its moving factors x1 and x2 (law is a parameter)
    assert e.numel() == 2 and model.n_indicators == 2
    assert {str(e[0]), str(e[1])} == {"x_0", "x_1"}


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_event_indicators_declared(fmus, version):
    md = fmpy.read_model_description(str(fmus[version]))
    assert md.numberOfEventIndicators == 2


@pytest.mark.parametrize("version", ["2.0", "3.0"])
@pytest.mark.parametrize("kind", ["CoSimulation", "ModelExchange"])
def test_switched_unstable_law_crosses_the_switching_surface(fmus, native, version, kind):
    t, ref = native
    res = fmpy.simulate_fmu(str(fmus[version]), fmi_type=kind, stop_time=1.0, output_interval=1e-3,
                            relative_tolerance=1e-8)
    assert res["time"][-1] == pytest.approx(1.0)
    for k, v in ref.items():
        err = np.max(np.abs(np.interp(t, res["time"], res[k]) - v)) / np.max(np.abs(v))
        assert err < 1e-4, (k, err)
    # the solution spirals out through about 40 switching surfaces and grows to ~4e9
    assert np.max(np.abs(res["sys.x1"])) > 1e9
