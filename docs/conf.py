"""Sphinx configuration of mechtol's documentation site (issue 32).

Build it, offline, nitpicky (every reference must resolve) and with warnings as errors::

    pip install '.[docs]'
    python -m sphinx -n -W -b html docs docs/_build/html

The Markdown pages are read by MyST; the API reference is generated from the installed package's
docstrings (numpydoc renders them; the types in them link to mechtol's pages and, through the
inventories committed in docs/_inventories, to Python's, NumPy's, SciPy's and matplotlib's); the gallery includes each results/ folder's README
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
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.viewcode",
    "numpydoc",
    "sphinx_copybutton",
    "sphinx-mathjax-offline",
    "mechtol_cli",
    "mechtol_matrix",
    "mechtol_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb"}
root_doc = "index"
exclude_patterns = ["_build", "_ext", "_templates", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]   # a module page documents what the module defines, not what it imports

# Executed pages (MyST-NB, issue 42): a page with `file_format: mystnb` front matter is run when the site
# is built, its cells' output and figures are what they printed and drew then; executions are cached
# (jupyter-cache, beside the build), so a page runs again only when its code changes; a cell that
# raises fails the build. MECHTOL_DOCS_EXECUTE=off builds without running them (the suite's site test).
# Chosen over jupyter-sphinx (no cache) and sphinx-gallery (made for .py example scripts, not Markdown
# guides): the pages are MyST Markdown already, and stay Markdown, diffable, without .ipynb files.
nb_execution_mode = os.environ.get("MECHTOL_DOCS_EXECUTE", "cache")
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_execution_timeout = 900
nb_merge_streams = True
nb_execution_excludepatterns = ["_ext/*"]

# MyST: anchors for the headings, so that page.md#a-heading links resolve
myst_heading_anchors = 3
# $...$ and $$...$$ are math, rendered by MathJax 3 served from the site itself (sphinx-mathjax-offline
# copies its files into _static/mathjax: no CDN, the site reads offline)
myst_enable_extensions = ["colon_fence", "deflist", "dollarmath", "amsmath"]

# the API reference: one page per exported name, written by autosummary into api/generated/
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"          # the numpydoc sections state the types, with their units
autoclass_content = "class"

# copy buttons on code blocks copy the commands and code, not the prompts (">>> ", "... ", "$ ") nor the
# output lines of a doctest
copybutton_prompt_text = r">>> |\.\.\. |\$ "
copybutton_prompt_is_regexp = True
copybutton_only_copy_prompt_lines = True

# numpydoc renders the docstrings' sections; the types in them link where a word names something
# (mechtol's exports and classes, Python's and NumPy's types), and every other word of a type
# ("optional", "shape (n, 2)", "default 0", "str to float") is plain text, deliberately
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = True
numpydoc_xref_ignore = "all"


def _aliases():
    """Type words -> their targets: numpydoc's Python and NumPy ones, every name mechtol exports, and
    every class a module of mechtol defines, by its bare name where that is unique."""
    import importlib
    import inspect
    import pkgutil
    from numpydoc.xref import DEFAULT_LINKS
    out = dict(DEFAULT_LINKS)
    out.update({"Path": "pathlib.Path", "Mapping": "collections.abc.Mapping", "mapping": "collections.abc.Mapping",
                "Sequence": "collections.abc.Sequence", "Figure": "matplotlib.figure.Figure",
                "Axes": "matplotlib.axes.Axes", "Generator": "numpy.random.Generator", "object": "object",
                "Exception": "Exception"})
    seen = {}
    for m in pkgutil.walk_packages(mechtol.__path__, "mechtol."):
        if m.name.endswith("__main__") or m.name.endswith("dask_backend"):
            continue
        module = importlib.import_module(m.name)
        for name, obj in vars(module).items():
            if inspect.isclass(obj) and obj.__module__ == m.name and not name.startswith("_"):
                seen.setdefault(name, set()).add(f"{m.name}.{name}")
    out.update({name: targets.pop() for name, targets in seen.items() if len(targets) == 1})
    out.update({name: f"mechtol.{name}" for name in mechtol.__all__ if name != "__version__"})
    return out


numpydoc_xref_aliases = _aliases()

# intersphinx from inventories committed under docs/_inventories (the build stays offline): each lists
# the names of its project that mechtol's pages use, with their addresses on the project's site
# (docs/_inventories/make.py writes them)
intersphinx_mapping = {
    "python": ("https://docs.python.org/3/", str(HERE / "_inventories" / "python.inv")),
    "numpy": ("https://numpy.org/doc/stable/", str(HERE / "_inventories" / "numpy.inv")),
    "scipy": ("https://docs.scipy.org/doc/scipy/", str(HERE / "_inventories" / "scipy.inv")),
    "matplotlib": ("https://matplotlib.org/stable/", str(HERE / "_inventories" / "matplotlib.inv")),
}

html_theme = "alabaster"
html_title = f"mechtol {release}"
html_static_path = ["_static"]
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


def _in_defining_module(app, env, node, contnode):
    """A bare name in a docstring (``:data:`STOPPED```) is looked up where the docstring is rendered:
    on an export's own page (mechtol.Band) that is the package, not the module that defines it and the
    name (mechtol.analysis.bands). Try the defining module, and the class there, before giving up."""
    import importlib
    import inspect
    if node.get("refdomain") != "py" or node.get("reftarget", "").startswith(("mechtol.", "~")):
        return None
    target, module, cls = node["reftarget"], node.get("py:module"), node.get("py:class")
    homes = []
    # the object the page documents (its name is the page's: api/generated/mechtol.X), and the class
    # the reference sits in
    page = node.get("refdoc", "").rsplit("/", 1)[-1]
    for dotted in (f"{module}.{cls}" if module and cls else None, page):
        if not dotted or not dotted.startswith("mechtol"):
            continue
        parts, obj = dotted.split("."), None
        for k in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:k]))
            except ImportError:
                continue
            try:
                for part in parts[k:]:
                    obj = getattr(obj, part)
            except AttributeError:
                obj = None
            break
        if obj is None:
            continue
        home = obj.__name__ if inspect.ismodule(obj) else getattr(obj, "__module__", None)
        if home:
            if inspect.isclass(obj):
                homes.append(f"{home}.{obj.__qualname__}")
            homes.append(home)
    candidates = [f"{home}.{target}" for home in homes if home.startswith("mechtol")]
    py = env.domains["py"]
    for name in candidates:
        found = py.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], name, node, contnode)
        if found is not None:
            return found
    return None


def setup(app):
    app.connect("autodoc-process-docstring", _plain_text_markup)
    app.connect("missing-reference", _in_defining_module)
