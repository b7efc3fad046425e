"""Sphinx configuration of the safe_deepc_gym documentation.

Build (warnings are errors, as in CI)::

    python -m pip install -c requirements/cpu-torch.txt -e ".[docs]"
    sphinx-build -W --keep-going -b html docs docs/_build/html

Why Sphinx + MyST: the narrative pages already are Markdown (read on GitHub as they are), MyST lets
Sphinx build them unchanged, and autodoc/autosummary + napoleon read the library's numpy-style
docstrings into an API reference -- the stack Gymnasium (Sphinx + MyST, furo-based theme) and
Stable-Baselines3 (Sphinx + autodoc) use. Theme: furo (maintained, readable, light/dark).
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))          # document this checkout, not an installed copy
sys.path.insert(0, str(DOCS / "_ext"))

import safe_deepc_gym  # noqa: E402

project = "safe_deepc_gym"
author = "safe_deepc_gym developers"
copyright = "2026, safe_deepc_gym developers"  # noqa: A001
release = safe_deepc_gym.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "api_pages",        # docs/_ext: one API page per public name (each package's __all__)
    "results_tables",   # docs/_ext: the benchmark JSON files in docs/results rendered as tables
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "api/generated/*.md"]
templates_path = ["_templates"]

# --- MyST: the existing Markdown pages are sources as they are --------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# --- autodoc / autosummary / napoleon ------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_param = False     # types as text: "shape (n_u,)" is no cross-reference
napoleon_use_keyword = False

# Sphinx searches the targets of type references by suffix (its ``refspecific`` quirk, see
# docs/_ext/api_pages.ExactTypeReferences): a shape in an attribute's type, ``ndarray (n_u,)``,
# then matches IOData.n_u, EnvInterface.n_u, ... and warns "more than one target". The
# transform fixes the pages; five such references in class docstrings still reach the
# resolver late in the build, so this one warning subtype (Sphinx emits no other
# ``ref.python`` warning) is off. Unresolved references are still silent, as without it.
suppress_warnings = ["ref.python"]

# --- HTML ----------------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"safe_deepc_gym {release}"
html_static_path: list[str] = []
