"""Sphinx configuration of the tiremodels documentation site (decision 0016).

Build (warnings are errors, as in CI)::

    sphinx-build -W --keep-going -b html docs build/docs/html

The pages are the Markdown files of ``docs/`` (MyST), the teaching notebooks of
``docs/tutorials/*.py`` (jupytext percent scripts, executed by myst-nb in their fast mode and
cached), and an API reference generated from the numpydoc docstrings.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

from tiremodels import __version__  # noqa: E402

project = "tiremodels"
author = "tiremodels developers"
copyright = "tiremodels developers"
version = release = __version__

extensions = [
    "myst_nb",  # MyST Markdown pages and notebooks (it includes myst_parser)
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax 3 copied into _static: the equations render offline
    "sphinx.ext.viewcode",
    "numpydoc",
    "tiremodels_tables",  # docs/_ext: result-column and rig tables generated from the code
]

# ------------------------------------------------------------------------------ sources
source_suffix = {".md": "myst-nb", ".py": "myst-nb"}
# Only docs/tutorials/*.py are pages (notebooks); conf.py and the extension are not.
exclude_patterns = ["_build", "_ext", "conf.py", "**/.ipynb_checkpoints", "figures/**/*.csv"]
root_doc = "index"

# ------------------------------------------------------------------------------ MyST
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3  # `[text](page.md#a-heading)` links resolve to the heading
# Links to files outside docs/ (the source, the test suite, ../shared) are written as plain paths
# in the Markdown (they read the same on GitHub); they are not pages of this site.
myst_url_schemes = ["http", "https", "mailto"]

# ------------------------------------------------------------------------------ notebooks
# The tutorials are jupytext percent scripts; myst-nb reads them through jupytext.
nb_custom_formats = {".py": ["jupytext.reads", {"fmt": "py:percent"}]}
# Executed at build time in the tutorials' fast mode (about a minute for all four on one core),
# cached by jupyter-cache so an unchanged notebook is not run again on the next build.
os.environ.setdefault("TIREMODELS_TUTORIAL_FAST", "1")
# The kernel shows figures inline only under its default backend (a test run may set Agg).
os.environ.pop("MPLBACKEND", None)
nb_execution_mode = "cache"
nb_execution_in_temp = True  # the tutorials save their PNGs in the working directory
nb_execution_timeout = 600  # s per cell
nb_execution_raise_on_error = True  # a tutorial that fails fails the build
nb_execution_show_tb = True
nb_merge_streams = True

# ------------------------------------------------------------------------------ API
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
numpydoc_show_class_members = False  # autodoc lists the members; no autosummary stubs
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# ------------------------------------------------------------------------------ HTML
html_theme = "furo"
html_title = f"tiremodels {version}"
html_static_path: list[str] = []
html_show_sourcelink = False
