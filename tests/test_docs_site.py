"""The documentation site covers the public API and the component declarations carry units.

The site itself is built by ``.ci/run`` (``python -m sphinx -W``), not here: these tests check the
generated pages' text (``docs/_ext/hydronet_docs.py``) and the declarations directly, in seconds.
"""
from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import sys
from pathlib import Path

import pytest

import hydronet as hn
import hydronet.components as comps

DOCS = Path(__file__).resolve().parents[1] / "docs"
sys.path.insert(0, str(DOCS / "_ext"))
import hydronet_docs as site  # noqa: E402

API = site.api_pages()
API_MODULES = [m for m, _ in site.available_api_modules()]

#: SI unit symbols a declaration may use (products, quotients, powers and parentheses of them)
SI = {"1", "m", "s", "kg", "N", "Pa", "Hz", "rad", "K", "degC", "W", "J", "A", "V", "mol"}
_TOKEN = re.compile(r"\s*(?:([A-Za-z]+|1)(?:\^(-?\d+))?|([*/()]))")


def unit_problem(unit: object) -> str | None:
    """Why ``unit`` is not an SI unit text (None when it is)."""
    if not isinstance(unit, str) or not unit.strip():
        return f"no unit ({unit!r})"
    pos, depth, expect_term = 0, 0, True
    while pos < len(unit):
        m = _TOKEN.match(unit, pos)
        if not m or m.end() == pos:
            return f"cannot read {unit!r} at {unit[pos:]!r}"
        sym, _, op = m.groups()
        if sym is not None:
            if not expect_term:
                return f"{unit!r}: two symbols without an operator"
            if sym not in SI:
                return f"{unit!r}: '{sym}' is not an SI symbol ({', '.join(sorted(SI))})"
            expect_term = False
        elif op == "(":
            depth += 1
        elif op == ")":
            depth -= 1
            if depth < 0:
                return f"{unit!r}: unbalanced parentheses"
        else:
            expect_term = True
        pos = m.end()
    return None if depth == 0 and not expect_term else f"{unit!r}: incomplete expression"


def _documented_names(module_name: str) -> set[str]:
    """Names a generated API page lists (autosummary entries and the constants table)."""
    text = API[f"{module_name}.rst"]
    listed = set(re.findall(r"^   (\w+)$", text, re.M))
    constants = set(re.findall(r"^   \* - ``(\w+)``$", text, re.M))
    return listed | constants


def _component_classes():
    for name in comps.__all__:
        obj = getattr(comps, name)
        if inspect.isclass(obj) and issubclass(obj, hn.Component):
            yield obj


# -- API reference --------------------------------------------------------------------------------
@pytest.mark.parametrize("module_name", API_MODULES)
def test_every_public_name_is_in_the_reference(module_name):
    mod = importlib.import_module(module_name)
    expected = {n for n in getattr(mod, "__all__", []) if not inspect.ismodule(getattr(mod, n))}
    missing = expected - _documented_names(module_name)
    assert not missing, f"{module_name}: public names missing from the API reference: {sorted(missing)}"


@pytest.mark.parametrize("module_name", API_MODULES)
def test_every_documented_name_has_a_docstring(module_name):
    mod = importlib.import_module(module_name)
    empty = [n for n in site.public_names(module_name)
             if (inspect.isclass(getattr(mod, n)) or inspect.isroutine(getattr(mod, n)))
             and not (inspect.getdoc(getattr(mod, n)) or "").strip()]
    assert not empty, f"{module_name}: reference entries without a docstring: {empty}"


def test_every_public_subpackage_has_a_page():
    """A module of hydronet/ that is not an implementation layer must be in the reference."""
    found = {f"hydronet.{m.name}" for m in pkgutil.iter_modules(hn.__path__) if not m.name.startswith("_")}
    unlisted = sorted(found - set(API_MODULES) - site.INTERNAL_MODULES)
    assert not unlisted, (f"public modules without an API page: {unlisted}; add them to API_MODULES "
                          "(or to INTERNAL_MODULES) in docs/_ext/hydronet_docs.py")
    submodules = [n for n in hn.__all__ if inspect.ismodule(getattr(hn, n))]
    assert {f"hydronet.{n}" for n in submodules} <= set(API_MODULES)


def test_the_api_index_links_every_module_page():
    index = API["index.rst"]
    for m in API_MODULES:
        assert re.search(rf"^   {re.escape(m)}$", index, re.M), m


# -- units and the catalogue --------------------------------------------------------------------------
def test_the_unit_grammar():
    for ok in ("1", "m^3/(s*Pa)", "N*s/m", "kg/m^3", "1/K", "Pa*s", "m^2"):
        assert unit_problem(ok) is None, ok
    for bad in ("", " ", None, "bar", "m^3/", "m m", "(m", "l/min"):
        assert unit_problem(bad) is not None, bad


@pytest.mark.parametrize("cls", list(_component_classes()), ids=lambda c: c.__name__)
def test_component_declarations_have_si_units(cls):
    problems = [f"parameter {n}: {why}" for n, p in cls._parameters.items() if (why := unit_problem(p.unit))]
    problems += [f"variable {n}: {why}" for n, v in cls._variables.items() if (why := unit_problem(v.unit))]
    problems += [f"port {n}.{v.name}: {why}" for n, d in cls._port_decls.items() for v in d.variables()
                 if (why := unit_problem(v.unit))]
    problems += [f"parameter {n}: no description" for n, p in cls._parameters.items() if not p.description.strip()]
    assert not problems, f"{cls.__name__}: " + "; ".join(problems)


def test_catalogue_lists_every_component_from_its_declarations():
    pages = site.catalogue_pages()
    text = "\n".join(pages.values())
    for cls in _component_classes():
        assert f".. _catalogue-{cls.__name__}:" in text, cls.__name__
        page = pages[f"{cls.__module__.rsplit('.', 1)[-1]}.rst"]
        section = page.split(f".. _catalogue-{cls.__name__}:", 1)[1].split(".. _catalogue-", 1)[0]
        for name, decl in cls._parameters.items():
            row = re.search(rf"   \* - ``{re.escape(name)}``\n     - (.*)\n     - (.*)\n     - (.*)\n", section)
            assert row, f"{cls.__name__}.{name} missing from its catalogue entry"
            unit, default, bounds = row.groups()
            assert unit.replace("\\", "") == site.format_unit(decl.unit)
            assert float(default) == pytest.approx(decl.value, rel=1e-5, abs=0)
            assert bounds.replace("\\", "") == site.format_bounds(decl)
        for port in cls._port_decls:
            assert f"   * - ``{port}``" in section, f"{cls.__name__}.{port}"
    index = pages["index.rst"]
    assert index.count(":ref:`") == len(list(_component_classes()))


def test_bounds_text():
    P = hn.Parameter
    assert site.format_bounds(P(1.0, "m", positive=True)) == "> 0"
    assert site.format_bounds(P(0.5, "1", bounds=(0.0, 1.0))) == "[0, 1]"
    assert site.format_bounds(P(3.0, "1", bounds=(2.0, None))) == ">= 2"
    assert site.format_bounds(P(1.0, "1", bounds=(None, 5.0))) == "<= 5"
    assert site.format_bounds(P(1.0, "1")) == "any"
    assert site.format_bounds(P(1e-3, "1", bounds=(0.0, 0.1), positive=True)) == "> 0, <= 0.1"


def test_docstring_preprocessing_keeps_ports_and_escapes_prose():
    lines = ["Summary.", "", "Ports", "-----", "a, b : HydraulicPort", "    Flow from a to b.",
             "", "Parameters", "----------", "A : float", "    Area |x| [m^2]; see ConnectionError_."]
    out = site.move_ports_section(lines)
    assert out.index(".. rubric:: Ports") < out.index("Parameters")
    assert "- ``a, b`` (HydraulicPort) -- Flow from a to b." in out
    escaped = site._escape_prose(out[-1])
    assert "\\|x\\|" in escaped and "ConnectionError\\_." in escaped
    assert site._escape_prose("``|x|`` and ``name_``") == "``|x|`` and ``name_``"


def test_qualified_section_headings_are_kept():
    lines = ["Summary.", "", "Other Parameters (tunable)", "--------------------------", "k : float", "    Gain."]
    out = site.plain_section_headings(lines)
    assert out[2:4] == ["Other Parameters", "----------------"]
    assert out[4:] == lines[4:]


# -- the hand-written pages ---------------------------------------------------------------------------
def test_every_guide_page_is_in_the_index_toctree():
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    entries = set(re.findall(r"^([\w/.-]+)$", index, re.M))
    pages = {p.relative_to(DOCS).with_suffix("").as_posix() for folder in ("guide", "howto")
             for p in (DOCS / folder).glob("*.md")}
    pages |= {"architecture", "system-interface", "cosimulation"}
    assert pages <= entries, f"pages not in docs/index.md: {sorted(pages - entries)}"
    assert {"getting-started/index", "thesis/index", "catalogue/index", "api/index"} <= entries


@pytest.mark.parametrize("script", sorted((DOCS / "gallery").glob("plot_*.py")) +
                         sorted((DOCS / "thesis_gallery").glob("plot_*.py")), ids=lambda p: p.name)
def test_gallery_scripts_have_a_title_and_say_what_they_check(script):
    """sphinx-gallery needs an RST title in the module docstring; the pages check results (assert)
    or, for the thesis pages, say what is reconstructed."""
    import ast
    doc = ast.get_docstring(ast.parse(script.read_text(encoding="utf-8"))) or ""
    lines = doc.splitlines()
    assert len(lines) >= 2 and lines[1] and set(lines[1]) == {"="} and len(lines[1]) >= len(lines[0]), script.name
    if script.parent.name == "thesis_gallery":
        assert re.search(r"\[[^\]]*\b[TFRI]\b[^\]]*\]", lines[0]), f"{script.name}: title without its [T]/[F]/[R]/[I] tag"
