"""Sphinx configuration of the hrg-symbolic documentation.

Build: ``sphinx-build -W -b html docs docs/_build/html`` (warnings are errors).
The pages are Markdown (MyST); their ``>>>`` examples run under pytest
(``--doctest-glob`` in ``pyproject.toml``).
"""
import os
import sys

sys.path.insert(0, os.path.abspath(".."))
os.environ.setdefault("MPLBACKEND", "Agg")

import hrg_symbolic  # noqa: E402

project = "hrg-symbolic"
author = "hrg-symbolic contributors"
copyright = "hrg-symbolic contributors"
release = version = hrg_symbolic.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinxarg.ext",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "conftest.py"]
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3

autosummary_generate = True
autodoc_default_options = {"members": False}
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_validation_checks = set()

html_theme = "alabaster"
html_static_path = []
html_title = f"hrg-symbolic {release}"

# Help texts and docstrings write absolute values as |x|, which reStructuredText reads as a
# substitution: each such name stands for itself.
rst_prolog = "\n".join(rf".. |{name}| replace:: \|{name}\|"
                       for name in ("x", "gamma", "r", "r1", "r2", "difference", "u", "eps"))
