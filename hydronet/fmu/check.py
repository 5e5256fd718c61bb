"""hydronet's own structural checks of a ``modelDescription.xml`` (FMI 2.0 and 3.0).

These complement ``fmpy.validate_fmu`` (schema, names, legal attribute combinations) with checks
that fmpy does not make:

* value references are unique (FMI 2: per base type, except for plain aliases);
* every ``derivative=`` points at a continuous Real state, and the derivatives are exactly the
  ModelStructure derivatives;
* outputs and derivatives depend only on states, inputs and parameters; initial unknowns only on
  knowns of initialization (variables with ``initial="exact"``, parameters, inputs);
* every output is listed in ModelStructure/Outputs exactly once;
* the initial unknowns are complete (outputs, derivatives and states that are calculated or
  approx, calculated parameters), listed once, and sorted (FMI 2);
* the dependency lists are sorted, free of duplicates, refer to existing variables and match
  ``dependenciesKind`` in length.
"""
from __future__ import annotations

import io
import re
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

from .errors import NotAnFMUError

__all__ = ["check_model_description", "read_model_description_xml", "unsafe_entry", "require_fmi_root"]

_DRIVE = re.compile(r"^[A-Za-z]:")


def unsafe_entry(name: str) -> str | None:
    """Why the ZIP entry ``name`` would land outside the folder it is unpacked into, or None.

    An entry is refused when it is absolute (a leading slash or backslash), starts with a drive
    letter (``C:x``) or has a ``..`` component; an FMU is only ever unpacked inside its own folder.
    """
    if name.startswith(("/", "\\")):
        return "an absolute path"
    if _DRIVE.match(name):
        return "a path with a drive letter"
    if ".." in re.split(r"[\\/]", name):
        return "a path with a '..' component"
    return None


def _check_entries(p: Path, zf: zipfile.ZipFile) -> None:
    for name in zf.namelist():
        why = unsafe_entry(name)
        if why:
            raise NotAnFMUError(f"{p}: the archive entry {name!r} is {why}, which would be unpacked outside the "
                                "FMU's folder; refusing the file (rebuild the FMU with relative entry paths)")


def require_fmi_root(root: ET.Element, p: str | PathLike) -> None:
    """Refuse an XML document whose root element is not ``fmiModelDescription``, saying what it is."""
    if root.tag != "fmiModelDescription":
        raise NotAnFMUError(f"{p}: modelDescription.xml is not an FMI model description: its root element is "
                            f"<{root.tag}>, an FMI 2.0/3.0 model description has <fmiModelDescription>")


@dataclass
class _Var:
    ref: int            # FMI 2: 1-based index; FMI 3: value reference
    name: str
    vr: int
    type: str
    causality: str
    variability: str
    initial: str | None
    derivative: int | None   # reference of the state
    has_start: bool


def read_model_description_xml(path: str | PathLike) -> bytes:
    """The bytes of ``modelDescription.xml`` from an FMU file, an extracted FMU folder or the XML itself.

    Raises
    ------
    NotAnFMUError
        When the file is neither an XML file, a folder with one, nor a ZIP archive containing one, or
        when an archive entry would be unpacked outside the FMU's folder (names the entry).
    FileNotFoundError
        When the path does not exist.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file or folder")
    if p.is_dir():
        xml = p / "modelDescription.xml"
        if not xml.is_file():
            raise NotAnFMUError(f"{p}: folder without modelDescription.xml is not an extracted FMU")
        return xml.read_bytes()
    if p.suffix.lower() == ".xml":
        return p.read_bytes()
    if not zipfile.is_zipfile(p):
        raise NotAnFMUError(f"{p}: not an FMU (an FMU is a ZIP archive with a modelDescription.xml)")
    try:
        zf = zipfile.ZipFile(p)
    except (zipfile.BadZipFile, OSError) as exc:
        raise NotAnFMUError(f"{p}: not a readable ZIP archive ({exc})") from None
    with zf:
        _check_entries(p, zf)
        if "modelDescription.xml" not in zf.namelist():
            raise NotAnFMUError(f"{p}: ZIP archive without modelDescription.xml is not an FMU")
        return zf.read("modelDescription.xml")


def _variables(root: ET.Element, fmi3: bool) -> list[_Var]:
    mv = root.find("ModelVariables")
    out: list[_Var] = []
    if mv is None:
        return out
    for pos, el in enumerate(list(mv), start=1):
        if fmi3:
            typ = el.tag
            attrs = el.attrib
            deriv = attrs.get("derivative")
            has_start = "start" in attrs or el.find("Start") is not None
        else:
            if el.tag != "ScalarVariable":
                continue
            typed = next((c for c in el if c.tag in ("Real", "Integer", "Boolean", "String", "Enumeration")), None)
            typ = typed.tag if typed is not None else "?"
            attrs = el.attrib
            deriv = typed.get("derivative") if typed is not None else None
            has_start = typed is not None and "start" in typed.attrib
        vr = int(attrs.get("valueReference", "-1"))
        out.append(_Var(ref=vr if fmi3 else pos, name=attrs.get("name", f"#{pos}"), vr=vr, type=typ,
                        causality=attrs.get("causality", "local"),
                        variability=attrs.get("variability", "continuous" if typ in ("Real", "Float64", "Float32")
                                              else "discrete"),
                        initial=attrs.get("initial"), derivative=int(deriv) if deriv is not None else None,
                        has_start=has_start))
    return out


def _effective_initial(v: _Var) -> str | None:
    if v.initial is not None:
        return v.initial
    if v.causality in ("parameter", "structuralParameter"):
        return "exact"
    if v.causality == "calculatedParameter":
        return "calculated"
    if v.causality in ("input", "independent"):
        return None
    if v.variability == "constant":
        return "exact"
    return "calculated"


def _unknowns(structure: ET.Element | None, fmi3: bool, kind: str) -> list[tuple[int, list[int] | None, list[str] | None, str]]:
    """(reference, dependencies, dependenciesKind, label) of one ModelStructure list."""
    if structure is None:
        return []
    if fmi3:
        tag = {"outputs": "Output", "derivatives": "ContinuousStateDerivative",
               "initial": "InitialUnknown"}[kind]
        elements = structure.findall(tag)
        key = "valueReference"
    else:
        tag = {"outputs": "Outputs", "derivatives": "Derivatives", "initial": "InitialUnknowns"}[kind]
        parent = structure.find(tag)
        elements = parent.findall("Unknown") if parent is not None else []
        key = "index"
    out = []
    for i, el in enumerate(elements, start=1):
        deps = el.get("dependencies")
        kinds = el.get("dependenciesKind")
        out.append((int(el.get(key, "-1")), [int(d) for d in deps.split()] if deps is not None else None,
                    kinds.split() if kinds is not None else None, f"{tag} #{i}"))
    return out


def check_model_description(path: str | PathLike) -> list[str]:
    """Check the structure of an FMU's model description beyond what fmpy validates.

    Parameters
    ----------
    path : str or path-like
        An ``.fmu`` file, an extracted FMU folder, or a ``modelDescription.xml``.

    Returns
    -------
    list of str
        One line per problem; empty when the model description passes every check.

    Raises
    ------
    NotAnFMUError
        When ``path`` is not an FMU, has an archive entry outside its folder (absolute, drive letter,
        ``..``) or an XML that is not an FMI model description (the message says its root element).
    """
    data = read_model_description_xml(path)
    try:
        root = ET.parse(io.BytesIO(data)).getroot()
    except ET.ParseError as exc:
        return [f"modelDescription.xml is not well-formed XML: {exc}"]
    require_fmi_root(root, path)
    version = root.get("fmiVersion", "")
    if not (version.startswith("2.") or version.startswith("3.")):
        return [f"fmiVersion {version!r}: only FMI 2.0 and 3.0 are checked"]
    fmi3 = version.startswith("3.")
    problems: list[str] = []
    variables = _variables(root, fmi3)
    by_ref: dict[int, _Var] = {}
    for v in variables:
        if v.ref in by_ref and fmi3:
            problems.append(f'value reference {v.vr} of "{v.name}" is also used by "{by_ref[v.ref].name}"')
        by_ref.setdefault(v.ref, v)

    # value references
    if not fmi3:
        seen: dict[tuple[str, int], _Var] = {}
        for v in variables:
            key = (v.type, v.vr)
            if key in seen:
                other = seen[key]
                settable = {"parameter", "input", "structuralParameter"}
                if (v.causality in settable or other.causality in settable or (v.has_start and other.has_start)
                        or v.variability != other.variability):
                    problems.append(f'value reference {v.vr} ({v.type}) of "{v.name}" is also used by '
                                    f'"{other.name}" and they are not plain aliases')
            else:
                seen[key] = v

    # states and derivatives
    structure = root.find("ModelStructure")
    derivatives = _unknowns(structure, fmi3, "derivatives")
    states: set[int] = set()
    derivative_vars = [v for v in variables if v.derivative is not None]
    for v in derivative_vars:
        target = by_ref.get(v.derivative)
        if target is None:
            problems.append(f'"{v.name}": derivative="{v.derivative}" does not refer to a variable')
            continue
        if target.type not in ("Real", "Float64", "Float32") or target.variability != "continuous":
            problems.append(f'"{v.name}": derivative="{v.derivative}" points at "{target.name}", which is not a '
                            f'continuous Real variable (variability={target.variability})')
        elif target.causality in ("parameter", "calculatedParameter", "structuralParameter", "independent"):
            problems.append(f'"{v.name}": derivative="{v.derivative}" points at "{target.name}" with causality '
                            f'{target.causality}, not a state')
        elif target.derivative is not None and not any(w.derivative == target.ref for w in derivative_vars):
            problems.append(f'"{v.name}": derivative="{v.derivative}" points at "{target.name}", a derivative '
                            'variable that is not itself a state')
        else:
            states.add(target.ref)
    listed = [r for r, _, _, _ in derivatives]
    for r, _, _, label in derivatives:
        v = by_ref.get(r)
        if v is None:
            problems.append(f"ModelStructure {label}: {r} does not refer to a variable")
        elif v.derivative is None:
            problems.append(f'ModelStructure {label}: "{v.name}" has no derivative attribute')
    for v in derivative_vars:
        if listed.count(v.ref) != 1:
            problems.append(f'"{v.name}" (a derivative) must be listed once in the ModelStructure derivatives, '
                            f'found {listed.count(v.ref)}')

    inputs = {v.ref for v in variables if v.causality == "input"}
    params = {v.ref for v in variables if v.causality in ("parameter", "structuralParameter")}
    exact = {v.ref for v in variables if _effective_initial(v) == "exact"}

    def check_deps(entries, label_kind: str, allowed: set[int], allowed_text: str) -> None:
        for r, deps, kinds, label in entries:
            owner = by_ref.get(r)
            name = owner.name if owner else str(r)
            if deps is None:
                continue
            if kinds is not None and len(kinds) != len(deps):
                problems.append(f'ModelStructure {label} ("{name}"): {len(deps)} dependencies but '
                                f'{len(kinds)} dependenciesKind')
            if len(set(deps)) != len(deps):
                problems.append(f'ModelStructure {label} ("{name}"): duplicate dependencies')
            if not fmi3 and deps != sorted(deps):
                problems.append(f'ModelStructure {label} ("{name}"): dependencies are not sorted')
            for d in deps:
                target = by_ref.get(d)
                if target is None:
                    problems.append(f'ModelStructure {label} ("{name}"): dependency {d} does not refer to a variable')
                elif d not in allowed:
                    problems.append(f'ModelStructure {label_kind} "{name}" depends on "{target.name}" '
                                    f'(causality {target.causality}), which is not {allowed_text}')

    # outputs
    outputs = _unknowns(structure, fmi3, "outputs")
    out_refs = [r for r, _, _, _ in outputs]
    for v in variables:
        if v.causality == "output" and out_refs.count(v.ref) != 1:
            problems.append(f'output "{v.name}" must be listed once in ModelStructure outputs, '
                            f'found {out_refs.count(v.ref)}')
    for r, _, _, label in outputs:
        v = by_ref.get(r)
        if v is None or v.causality != "output":
            problems.append(f"ModelStructure {label}: {r} is not a variable with causality output")
    if not fmi3 and out_refs != sorted(out_refs):
        problems.append("ModelStructure/Outputs are not sorted by index")
    if not fmi3 and listed != sorted(listed):
        problems.append("ModelStructure/Derivatives are not sorted by index")
    check_deps(outputs, "output", states | inputs | params, "a state, an input or a parameter")
    check_deps(derivatives, "derivative", states | inputs | params, "a state, an input or a parameter")

    # initial unknowns
    initial = _unknowns(structure, fmi3, "initial")
    init_refs = [r for r, _, _, _ in initial]
    expected = set()
    for v in variables:
        eff = _effective_initial(v)
        if v.causality == "output" and eff in ("approx", "calculated"):
            expected.add(v.ref)
        if v.causality == "calculatedParameter":
            expected.add(v.ref)
    for v in derivative_vars:
        for ref in (v.ref, v.derivative):
            w = by_ref.get(ref)
            if w is not None and _effective_initial(w) in ("approx", "calculated"):
                expected.add(ref)
    missing = sorted(expected - set(init_refs))
    extra = sorted(set(init_refs) - expected)
    if missing:
        problems.append("ModelStructure initial unknowns are incomplete: missing "
                        + ", ".join(f'"{by_ref[r].name}"' for r in missing))
    if extra:
        problems.append("ModelStructure initial unknowns list variables that are not initial unknowns: "
                        + ", ".join(f'"{by_ref[r].name}"' if r in by_ref else str(r) for r in extra))
    if len(set(init_refs)) != len(init_refs):
        problems.append("ModelStructure initial unknowns list a variable more than once")
    if not fmi3 and init_refs != sorted(init_refs):
        problems.append("ModelStructure/InitialUnknowns are not sorted by index")
    check_deps(initial, "initial unknown", (exact | inputs | params) - set(init_refs),
               "known at initialization (initial=exact, a parameter or an input)")

    # start values of settable variables
    for v in variables:
        if (v.causality in ("input", "parameter") or _effective_initial(v) in ("exact", "approx")) \
                and v.causality != "independent" and not v.has_start:
            problems.append(f'"{v.name}" (causality {v.causality}) needs a start value')
    return problems


def require_binary(path: str | PathLike) -> list[str]:
    """Check that an FMU has a binary for this platform; return its model identifiers.

    Raises
    ------
    NotAnFMUError
        ``path`` is not an FMU.
    PlatformError
        No ``binaries/<platform>/<modelIdentifier>.so`` for this platform.
    """
    import fmpy

    from .errors import PlatformError
    try:
        root = ET.parse(io.BytesIO(read_model_description_xml(path))).getroot()
    except ET.ParseError as exc:
        raise NotAnFMUError(f"{path}: modelDescription.xml is not well-formed XML ({exc})") from None
    require_fmi_root(root, path)
    fmi3 = root.get("fmiVersion", "").startswith("3")
    folder = fmpy.platform_tuple if fmi3 else fmpy.platform
    idents = [el.get("modelIdentifier", "") for el in root if el.tag in ("ModelExchange", "CoSimulation")]
    p = Path(path)
    if p.is_dir():
        names = {str(f.relative_to(p)).replace("\\", "/") for f in p.rglob("*") if f.is_file()}
    elif p.suffix.lower() == ".xml":
        names = {str(f.relative_to(p.parent)) for f in p.parent.rglob("*") if f.is_file()}
    else:
        with zipfile.ZipFile(p) as zf:
            names = set(zf.namelist())
    missing = [i for i in dict.fromkeys(idents) if f"binaries/{folder}/{i}{fmpy.sharedLibraryExtension}" not in names]
    if missing or not idents:
        have = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
        hint = " It ships sources/: rebuild it with fmpy.build.build_platform_binary." \
            if any(n.startswith("sources/") for n in names) else ""
        raise PlatformError(f"{p.name} has no binary for this platform ({folder}/"
                            f"{(missing or ['?'])[0]}{fmpy.sharedLibraryExtension}); binaries: "
                            f"{', '.join(have) or 'none'}.{hint}")
    return list(dict.fromkeys(idents))
