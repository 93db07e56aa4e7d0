"""Sphinx configuration of the pitchbot documentation (API reference from the numpy-style docstrings).

Build (fails on any warning, as the tests do)::

    bash scripts/docs.sh            # -> docs/_build/html/index.html
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "src"))

project = "pitchbot"
author = "the pitchbot engineers"
copyright = "2026, the pitchbot engineers"  # noqa: A001

import pitchbot  # noqa: E402

release = version = pitchbot.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "numpydoc",
]

# numpydoc: the docstrings document the members; no autosummary stubs, no member tables
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
autodoc_default_options = {"members": False, "undoc-members": False}
autodoc_typehints = "none"  # the docstrings give types with units
autodoc_member_order = "bysource"
autoclass_content = "class"

intersphinx_mapping: dict[str, tuple[str, None]] = {}  # offline builds: no inventories fetched

exclude_patterns = ["_build", "img/README*"]
templates_path: list[str] = []
html_theme = "alabaster"
html_static_path: list[str] = []
html_theme_options = {"description": "the one-joint pitching robot of Mori, Ueda and Ogasawara"}
nitpicky = False
