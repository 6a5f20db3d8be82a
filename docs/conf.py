"""Sphinx configuration of mechtol's documentation site (issue 32).

Build it, offline, with warnings as errors::

    pip install '.[docs]'
    python -m sphinx -W -b html docs docs/_build/html

The Markdown pages are read by MyST; the API reference is generated from the installed package's
docstrings (numpydoc style, read by napoleon); the gallery includes each results/ folder's README
with its figures; ``docs/_ext/mechtol_cli.py`` prints the command line's own ``--help``.
"""

import os
import sys
from pathlib import Path

import mechtol

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
os.environ.setdefault("COLUMNS", "100")          # argparse wraps --help to the terminal's width

project = "mechtol"
author = "the mechtol developers"
copyright = "2026, the mechtol developers"
release = version = mechtol.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "mechtol_cli",
    "mechtol_matrix",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_ext", "_templates", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]   # a module page documents what the module defines, not what it imports

# MyST: anchors for the headings, so that page.md#a-heading links resolve
myst_heading_anchors = 3
myst_enable_extensions = ["colon_fence", "deflist"]

# the API reference: one page per exported name, written by autosummary into api/generated/
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"          # the numpydoc sections state the types, with their units
autoclass_content = "class"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = True

html_theme = "alabaster"
html_title = f"mechtol {release}"
html_static_path = []
html_theme_options = {
    "description": "tolerance analysis of mechanisms and compliant mechanisms",
    "fixed_sidebar": True,
    "page_width": "1100px",
    "sidebar_width": "240px",
}

# A name mechtol exports is documented twice: as mechtol.X (its own page) and in its module's page.
# A type in a docstring (``Sweep``) then matches both, and Sphinx links the first, mechtol.X, after
# a warning for every such reference; that choice is the one wanted, so the warning is not shown.
suppress_warnings = ["ref.python"]


def _plain_text_markup(app, what, name, obj, options, lines):
    """Docstrings are written to be read as plain text (``help()``, a notebook): |S_ij| is an absolute
    value, not a reStructuredText substitution. Escape the bars outside literals, doctests and
    literal blocks so that the page shows what the text says."""
    literal_indent = None
    for i, line in enumerate(lines):
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if literal_indent is not None:
            if stripped and indent <= literal_indent:
                literal_indent = None
            else:
                continue
        if stripped.startswith((">>>", "...")) or "|" not in line:
            if line.rstrip().endswith("::"):
                literal_indent = indent
            continue
        parts = line.split("``")
        parts[::2] = [part.replace("|", "\\|") for part in parts[::2]]
        lines[i] = "``".join(parts)
        if line.rstrip().endswith("::"):
            literal_indent = indent


def setup(app):
    app.connect("autodoc-process-docstring", _plain_text_markup)
