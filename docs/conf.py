"""Sphinx configuration of the reboundfit documentation.

Build (CI does it with warnings as errors):

    pip install -e ".[docs]"
    sphinx-build -W --keep-going -b html docs docs/_build/html

The tutorial is executed at build time (myst-nb), and the CLI reference is generated from the Typer app
before the build reads its sources (``_ext/cli_reference.py``).
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

from reboundfit.provenance import version as _version

project = "reboundfit"
author = "the reboundfit developers"
copyright = "the reboundfit developers, MIT licence"
release = _version()
version = release

extensions = [
    "myst_nb",  # Markdown pages (MyST) and executed notebooks
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",  # numpydoc-style docstrings
    "sphinx.ext.mathjax",
    "cli_reference",  # writes cli.md from the Typer app
]

exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "**.ipynb_checkpoints", "jupyter_execute"]
source_suffix = {".md": "myst-nb", ".rst": "restructuredtext"}
root_doc = "index"

# MyST
myst_enable_extensions = ["colon_fence", "dollarmath", "deflist"]
myst_heading_anchors = 4

# myst-nb: execute the notebook pages at every build, in a temporary folder, and fail on an error.
nb_execution_mode = "force"
nb_execution_in_temp = True
nb_execution_timeout = 300
nb_execution_raise_on_error = True
nb_merge_streams = True

# autodoc + napoleon (numpydoc sections)
autodoc_typehints = "description"
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
# Attributes sections as fields, so a dataclass field that autodoc also documents is not described twice.
napoleon_use_ivar = True
# The type hints name numpy and pandas aliases that have no page in this site.
nitpicky = False

html_theme = "alabaster"
html_title = f"reboundfit {release}"
html_static_path = ["_static"]
html_theme_options = {
    "description": "Ball-rebound experiments on rubber, after Barquins & Charmet",
    "fixed_sidebar": True,
    # The CLI's tables are up to 120 characters wide: room for them without a scroll bar.
    "page_width": "1280px",
    "body_max_width": "none",
}
