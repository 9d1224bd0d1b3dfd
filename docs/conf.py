"""Sphinx configuration of the beam workbench's documentation.

Build with ``pip install -e '.[docs]'`` and ``sphinx-build -W -b html docs OUT``. The study-file,
command-line and API references are generated at build time (``_ext/references.py``) into
``docs/generated/``, which is not committed.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))

import workbench  # noqa: E402

project = "beam workbench"
author = "the beam workbench authors"
copyright = "the beam workbench authors"
release = version = workbench.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_nb",
    "references",
]
source_suffix = {".rst": "restructuredtext", ".ipynb": "myst-nb", ".md": "myst-nb"}
exclude_patterns = ["_build", "_ext", "**.ipynb_checkpoints", "generated/assumptions.rst"]
root_doc = "index"
smartquotes = False  # a study value "top" is written as TOML writes it

# autodoc + numpydoc: signatures with their type hints, class members listed by autodoc
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_default_options = {"undoc-members": False}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# Two classes share the short name WorstCase (the study section and the result record); a type
# hint naming it unqualified is ambiguous to Sphinx, which resolves it to the first and warns.
suppress_warnings = ["ref.python"]

# the tutorial is executed in CI (examples/tutorial.ipynb, nbclient), not at docs build time
nb_execution_mode = "off"
myst_enable_extensions = ["dollarmath"]

html_theme = "alabaster"
html_static_path: list[str] = []
html_theme_options = {
    "description": "PZT beam, adaptive control, certified worst cases",
    "page_width": "1180px",
}
