"""Sphinx configuration: ``python -m sphinx -W -b html docs docs/_build/html``.

The gallery (sphinx-gallery) runs every script of ``examples/`` and ``docs/studies/`` in
the build; the studies run at the size their pages state, full size with
``PNEUMADRIVE_DOCS_FULL=1``.
"""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
# the studies' campaign folders go to the build tree, not the sources, afresh each build
# (a study resumes its own campaigns, and a campaign of another size is another one)
if "PNEUMADRIVE_STUDY_OUT" not in os.environ:
    import shutil

    _out = Path(__file__).parent / "_build" / "studies-out"
    shutil.rmtree(_out, ignore_errors=True)
    os.environ["PNEUMADRIVE_STUDY_OUT"] = str(_out)

import pneumadrive  # noqa: E402

project = "pneumadrive"
author = "the pneumadrive developers"
copyright = "the pneumadrive developers, MIT licence"
release = version = pneumadrive.__version__

extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "figures/README.md", "studies/README.txt"]
myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3

autosummary_generate = True
templates_path = ["_templates"]
autodoc_default_options = {"members": True, "inherited-members": False}
autodoc_typehints = "none"  # numpydoc puts the types in the parameter lists
numpydoc_show_class_members = False
numpydoc_validation_checks: set = set()
numpydoc_xref_param_type = False

intersphinx_mapping = {
    "python": ("https://docs.python.org/3", None),
    "numpy": ("https://numpy.org/doc/stable/", None),
    "scipy": ("https://docs.scipy.org/doc/scipy/", None),
    "control": ("https://python-control.readthedocs.io/en/latest/", None),
}
intersphinx_timeout = 5


def _online(host: str = "numpy.org") -> bool:
    import socket

    try:
        socket.getaddrinfo(host, 443)
        return True
    except OSError:
        return False


if not _online():  # a build without a network (CI here): the links render as plain text
    print("docs: no network, so no intersphinx links to NumPy, SciPy, python-control")
    intersphinx_mapping = {}
suppress_warnings = ["myst.header"]

_full = os.environ.get("PNEUMADRIVE_DOCS_FULL") == "1"
sphinx_gallery_conf = {
    "examples_dirs": ["../examples", "studies"],
    "gallery_dirs": ["examples", "results"],
    "filename_pattern": r"\.py$",          # run every script, not only plot_*
    "ignore_pattern": r"(^|/)_",           # helpers
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "show_memory": False,
    "min_reported_time": 1,
    "image_scrapers": ("matplotlib",),
    "matplotlib_animations": False,
    "reset_modules": ("matplotlib",),
    "capture_repr": (),
    # the examples and studies run two at a time (joblib, in the docs extra): most of a
    # study's time is one process's (a calibration's fit, compiling a plug-in's kernels)
    "parallel": 2,
}

html_theme = "pydata_sphinx_theme"
html_title = f"pneumadrive {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "icon_links": [],
}
html_static_path: list = []
