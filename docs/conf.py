"""Sphinx configuration of the hydronet documentation site.

Build: ``python -m sphinx -W -b html docs docs/_build/html`` (warnings are errors) and
``python -m sphinx -W -b doctest docs docs/_build/doctest`` (runs the ``doctest`` blocks of the guide).
The component catalogue and the API reference pages are generated at build time from the code
(``docs/_ext``), so a component added to ``hydronet.components.__all__`` appears without editing
the docs.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent))
os.environ.setdefault("MPLBACKEND", "Agg")        # gallery scripts and doctests draw off-screen

import warnings  # noqa: E402

import hydronet  # noqa: E402

# numpydoc parses class docstrings once more for signatures and warns (Python warning, not a Sphinx
# one) about the components' "Ports" section; hydronet_docs renders that section itself
warnings.filterwarnings("ignore", message="Unknown section Ports", category=UserWarning)

project = "hydronet"
author = "the hydronet developers"
copyright = "2026, the hydronet developers"
release = version = hydronet.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.doctest",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "myst_parser",
    "hydronet_docs",              # docs/_ext: the component catalogue and the API pages, from the code
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "**.ipynb_checkpoints", "gallery/GALLERY_HEADER.rst", "thesis_gallery/GALLERY_HEADER.rst"]
# a Markdown page whose headings skip a level (the design pages are written by several people) must
# not fail the -W build; everything else stays an error
suppress_warnings = ["myst.header"]

# -- MyST: the guide is Markdown, like the existing architecture pages and the README ----------
myst_enable_extensions = ["colon_fence", "deflist", "dollarmath"]
myst_heading_anchors = 3

# -- autodoc / autosummary / numpydoc ------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"members": True}
autodoc_typehints = "none"            # numpydoc's Parameters sections carry the types
autodoc_member_order = "bysource"
numpydoc_show_class_members = False   # autosummary lists members; avoids duplicate tables
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

# -- doctest: only the explicit ``doctest`` blocks of the guide run (library docstrings are
# tested by pytest where their owners put them) --------------------------------------------------
doctest_test_doctest_blocks = ""
doctest_global_setup = """
import numpy as np
import hydronet as hn
"""

# -- sphinx-gallery: getting-started examples, executed at every build --------------------------
sphinx_gallery_conf = {
    "examples_dirs": ["gallery", "thesis_gallery"],
    "gallery_dirs": ["getting-started", "thesis"],
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
    "abort_on_example_error": True,
    "show_memory": False,
    "min_reported_time": 1e9,          # the build-time table is noise in the pages
    "write_computation_times": False,
}

# -- HTML ------------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"hydronet {release}"
html_static_path = ["_static"]
html_css_files = ["hydronet.css"]
html_theme_options = {
    "navigation_depth": 3,
    "show_toc_level": 2,
    "navbar_align": "left",
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_sidebars = {"**": ["sidebar-nav-bs"]}
html_show_sourcelink = False
