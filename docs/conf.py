"""Sphinx configuration of the sklearn-mocap documentation.

Build (from the repository root, the package installed with ``pip install -e ".[docs]"``)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

The gallery scripts under ``docs/examples`` run during the build on synthetic
data (no file needed); ``-D plot_gallery=0`` skips running them.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
# Import the package from this checkout when the docs sit in it (an
# editable install points there anyway).
if (HERE.parent / "sklearn_mocap" / "__init__.py").is_file():
    sys.path.insert(0, str(HERE.parent))

import sklearn_mocap  # noqa: E402

# -- Project -----------------------------------------------------------------

project = "sklearn-mocap"
author = "sklearn-mocap developers"
copyright = "sklearn-mocap developers, BSD-3-Clause"
release = sklearn_mocap.__version__
version = release

# -- General -----------------------------------------------------------------

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

templates_path = ["_templates"]
exclude_patterns = [
    "_build",
    "Thumbs.db",
    ".DS_Store",
    # sphinx-gallery writes these next to the scripts; only the generated
    # auto_examples/ pages are documents.
    "examples",
]
root_doc = "index"
default_role = "py:obj"
# No intersphinx: the build must work offline.

# -- autodoc / autosummary / numpydoc ----------------------------------------

autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "inherited-members": False}
autodoc_typehints = "none"  # numpydoc sections already give the types
autodoc_member_order = "groupwise"
autoclass_content = "class"

numpydoc_show_class_members = False
numpydoc_show_inherited_class_members = False
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = True
numpydoc_xref_param_type = False
numpydoc_validation_checks: set = set()

# -- HTML --------------------------------------------------------------------

html_theme = "alabaster"
html_title = f"sklearn-mocap {release}"
html_static_path: list = []
html_theme_options = {
    "description": "Label motion-capture point clouds from geometry alone",
    "fixed_sidebar": True,
    "page_width": "1100px",
    "sidebar_width": "240px",
}
html_sidebars = {"**": ["about.html", "navigation.html", "relations.html", "searchbox.html"]}

# -- sphinx-gallery ----------------------------------------------------------

# The gallery scripts draw with matplotlib's non-interactive backend.
os.environ.setdefault("MPLBACKEND", "agg")

sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"__init__\.py",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "doc_module": ("sklearn_mocap",),
    "backreferences_dir": os.path.join("generated", "backreferences"),
    "show_memory": False,
    "min_reported_time": 1,
    # With ``sphinx-build -j N`` the examples run in N processes (tests/test_docs.py
    # builds with -j 2); a plain build runs them one after the other.
    "parallel": True,
    # Every example runs; a failing one fails the build at the end.
    "abort_on_example_error": False,
    "only_warn_on_example_error": False,
}


def _skip_member(app, what, name, obj, skip, options):
    """Leave out the ``set_*_request`` methods scikit-learn generates for metadata routing.

    Their docstrings point into scikit-learn's own glossary, which this
    offline build cannot link to; ``BaseEstimator`` documents them.
    """
    if name.startswith("set_") and name.endswith("_request"):
        return True
    return None


def setup(app):
    app.connect("autodoc-skip-member", _skip_member)
