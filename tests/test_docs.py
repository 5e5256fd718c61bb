"""Every public keyword is documented (python-control style): functions' parameters and components'
parameters appear in the numpydoc docstrings."""
from __future__ import annotations

import inspect
import re

import pytest

import hydronet as hn
import hydronet.components as comps

import hydronet.analysis as an
import hydronet.fmu as fmu

PUBLIC_FUNCTIONS = [hn.compile, hn.simulate, hn.steady_state, an.linearize, an.follow_branch, an.stability_map,
                    an.bode, an.forced_response, an.detect_limit_cycle, an.nondimensionalize, fmu.export,
                    fmu.compare, fmu.check_model_description]


def _documented(doc: str, name: str) -> bool:
    return re.search(rf"^\s*{re.escape(name)}\b[^\n]*:", doc, re.M) is not None or \
        re.search(rf"^\s*[\w, ]*\b{re.escape(name)}\b[\w, ]*:", doc, re.M) is not None


@pytest.mark.parametrize("fn", PUBLIC_FUNCTIONS, ids=lambda f: f.__name__)
def test_function_keywords_documented(fn):
    doc = inspect.getdoc(fn) or ""
    missing = [n for n in inspect.signature(fn).parameters if not _documented(doc, n)]
    assert not missing, f"{fn.__name__}: undocumented parameters {missing}"


def _component_classes():
    for name in comps.__all__:
        obj = getattr(comps, name)
        if inspect.isclass(obj) and issubclass(obj, hn.Component) and not obj.partial:
            yield obj


@pytest.mark.parametrize("cls", list(_component_classes()), ids=lambda c: c.__name__)
def test_component_parameters_documented(cls):
    doc = inspect.getdoc(cls) or ""
    assert doc, f"{cls.__name__} has no docstring"
    missing = [n for n in cls._parameters if not _documented(doc, n)]
    assert not missing, f"{cls.__name__}: parameters missing from the docstring: {missing}"
