"""``modelDescription.xml`` (FMI 2.0 and 3.0) and ``buildDescription.xml`` (FMI 3.0) writers."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Iterable

import numpy as np

from .model import ExportModel, ScalarVariable
from .structure import Dependencies
from .units import parse_unit

__all__ = ["model_description_xml", "build_description_xml"]

_GENERATOR = "hydronet.fmu"


def _fmt(value: float) -> str:
    return repr(float(value))


def _units(variables: Iterable[ScalarVariable]) -> list[str]:
    seen: list[str] = []
    for v in variables:
        if v.unit and v.unit != "1" and v.unit not in seen:
            seen.append(v.unit)
    return seen


def _unit_definitions(parent: ET.Element, units: Iterable[str]) -> None:
    units = list(units)
    if not units:
        return
    defs = ET.SubElement(parent, "UnitDefinitions")
    for name in units:
        unit = ET.SubElement(defs, "Unit", name=name)
        base = parse_unit(name)
        if base is not None:
            ET.SubElement(unit, "BaseUnit", base.attributes())


def _depends(row: int, deps: Dependencies, states: list[int], inputs: list[int], params: list[int] | None) -> list[int]:
    """Sorted references (indices or VRs, given per known) that unknown ``row`` depends on."""
    out = [states[j] for j in np.nonzero(deps.on_x[row])[0]]
    out += [inputs[j] for j in np.nonzero(deps.on_u[row])[0]]
    if params is not None:
        out += [params[j] for j in np.nonzero(deps.on_p[row])[0]]
    return sorted(out)


def _row(model: ExportModel, v: ScalarVariable) -> int:
    """Row of a derivative or y variable in ``[xdot; y]``."""
    return v.index if v.role == "derivative" else model.nx + v.index


def _structure(model: ExportModel, deps: Dependencies, ref: dict[int, int]) -> tuple[list, list, list]:
    """(outputs, derivatives, initial unknowns) as lists of (reference, dependency references)."""
    by_role: dict[str, list[ScalarVariable]] = {}
    for v in model.variables:
        by_role.setdefault(v.role, []).append(v)
    states = [ref[v.vr] for v in by_role.get("state", [])]
    inputs = [ref[v.vr] for v in by_role.get("input", [])]
    params = [ref[v.vr] for v in by_role.get("parameter", [])]
    outputs, derivatives, initial = [], [], []
    for v in model.variables:
        if v.causality == "output":
            if v.role == "state":
                outputs.append((ref[v.vr], [ref[v.vr]]))
            else:
                outputs.append((ref[v.vr], _depends(_row(model, v), deps, states, inputs, None)))
                initial.append((ref[v.vr], _depends(_row(model, v), deps, states, inputs, params)))
        if v.role == "derivative":
            derivatives.append((ref[v.vr], _depends(_row(model, v), deps, states, inputs, None)))
            initial.append((ref[v.vr], _depends(_row(model, v), deps, states, inputs, params)))
    initial.sort(key=lambda item: item[0])
    return outputs, derivatives, initial


def _to_text(root: ET.Element) -> str:
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def model_description_xml(model: ExportModel, deps: Dependencies, *, fmi_version: str, guid: str,
                          kinds: tuple[str, ...], source_files: list[str], rtol: float,
                          stop_time: float | None = None, description: str = "") -> str:
    """Text of ``modelDescription.xml``.

    Parameters
    ----------
    model : ExportModel
        The variable table.
    deps : Dependencies
        Structural dependencies (see :mod:`hydronet.fmu.structure`).
    fmi_version : {"2.0", "3.0"}
    guid : str
        GUID (FMI 2) or instantiation token (FMI 3).
    kinds : tuple of str
        Interfaces to declare.
    source_files : list of str
        Compile units listed under ``SourceFiles`` (FMI 2).
    rtol : float
        DefaultExperiment tolerance.
    stop_time : float, optional
        DefaultExperiment stop time.
    description : str
        Model description text.
    """
    fmi3 = fmi_version.startswith("3")
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0" if fmi3 else "2.0",
        "modelName": model.model_name,
        ("instantiationToken" if fmi3 else "guid"): guid,
        "description": description or f"hydronet model {model.model_name}",
        "generationTool": _GENERATOR,
        "variableNamingConvention": model.naming,
    })
    if not fmi3:
        root.set("numberOfEventIndicators", str(model.n_indicators))
    common = {"modelIdentifier": model.identifier,
              ("providesDirectionalDerivatives" if fmi3 else "providesDirectionalDerivative"): "true",
              ("canGetAndSetFMUState" if fmi3 else "canGetAndSetFMUstate"): "true",
              ("canSerializeFMUState" if fmi3 else "canSerializeFMUstate"): "true"}
    if "ModelExchange" in kinds:
        me = ET.SubElement(root, "ModelExchange", dict(common))
        if fmi3:
            me.set("needsCompletedIntegratorStep", "false")
        else:
            me.set("completedIntegratorStepNotNeeded", "true")
            files = ET.SubElement(me, "SourceFiles")
            for f in source_files:
                ET.SubElement(files, "File", name=f)
    if "CoSimulation" in kinds:
        cs = ET.SubElement(root, "CoSimulation", dict(common))
        cs.set("canHandleVariableCommunicationStepSize", "true")
        if fmi3:
            cs.set("hasEventMode", "true")
        else:
            cs.set("canInterpolateInputs", "false")
            cs.set("maxOutputDerivativeOrder", "0")
            files = ET.SubElement(cs, "SourceFiles")
            for f in source_files:
                ET.SubElement(files, "File", name=f)
    exported = [v for v in model.variables if fmi3 or v.role != "time"]
    _unit_definitions(root, _units(exported))
    cats = ET.SubElement(root, "LogCategories")
    ET.SubElement(cats, "Category", name="logStatusError", description="errors: failed evaluations, wrong calls")
    ET.SubElement(cats, "Category", name="logStatusWarning",
                  description="warnings: a discontinuity crossed with a forced step, no event times")
    exp = {"startTime": "0.0", "tolerance": _fmt(rtol)}
    if stop_time is not None:
        exp["stopTime"] = _fmt(stop_time)
    ET.SubElement(root, "DefaultExperiment", exp)

    variables = ET.SubElement(root, "ModelVariables")
    nominal = np.asarray(model.system.x_nominal, dtype=float).reshape(-1)
    if fmi3:  # the independent variable first
        exported = [v for v in exported if v.role == "time"] + [v for v in exported if v.role != "time"]
    ref: dict[int, int] = {}
    for pos, v in enumerate(exported):
        ref[v.vr] = v.vr if fmi3 else pos + 1
    for v in exported:
        attrs = {"name": v.name, "valueReference": str(v.vr)}
        if v.description:
            attrs["description"] = v.description
        attrs["causality"] = v.causality
        attrs["variability"] = v.variability
        if v.initial is not None:
            attrs["initial"] = v.initial
        typed: dict[str, str] = {}
        if v.start is not None:
            typed["start"] = _fmt(v.start)
        if v.unit and v.unit != "1":
            typed["unit"] = v.unit
        if v.min is not None:
            typed["min"] = _fmt(v.min)
        if v.max is not None:
            typed["max"] = _fmt(v.max)
        if v.role == "state" and nominal.size > v.index and nominal[v.index] > 0:
            typed["nominal"] = _fmt(abs(nominal[v.index]))
        if v.role == "derivative":
            state = next(s for s in model.variables if s.role == "state" and s.index == v.derivative_of)
            typed["derivative"] = str(state.vr if fmi3 else ref[state.vr])
        if fmi3:
            ET.SubElement(variables, "Float64", {**attrs, **typed})
        else:
            sv = ET.SubElement(variables, "ScalarVariable", attrs)
            ET.SubElement(sv, "Real", typed)

    outputs, derivatives, initial = _structure(model, deps, ref)
    structure = ET.SubElement(root, "ModelStructure")

    def dep_attr(items: list[int]) -> dict[str, str]:
        return {"dependencies": " ".join(str(i) for i in items)}

    if fmi3:
        for r, d in outputs:
            ET.SubElement(structure, "Output", {"valueReference": str(r), **dep_attr(d)})
        for r, d in derivatives:
            ET.SubElement(structure, "ContinuousStateDerivative", {"valueReference": str(r), **dep_attr(d)})
        for r, d in initial:
            ET.SubElement(structure, "InitialUnknown", {"valueReference": str(r), **dep_attr(d)})
        for v in model.variables:
            if v.role == "indicator":
                ET.SubElement(structure, "EventIndicator", {"valueReference": str(v.vr)})
    else:
        for tag, items in (("Outputs", outputs), ("Derivatives", derivatives), ("InitialUnknowns", initial)):
            if items:
                el = ET.SubElement(structure, tag)
                for r, d in items:
                    ET.SubElement(el, "Unknown", {"index": str(r), **dep_attr(d)})
    return _to_text(root)


def build_description_xml(model: ExportModel, source_files: list[str]) -> str:
    """Text of ``sources/buildDescription.xml`` (FMI 3.0)."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    bc = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model.identifier)
    sfs = ET.SubElement(bc, "SourceFileSet", language="C99")
    for f in source_files:
        ET.SubElement(sfs, "SourceFile", name=f)
    ET.SubElement(bc, "Library", name="m", description="C math library")
    return _to_text(root)
