"""The documentation site builds offline with no warning, and covers what it must (issue 32).

A broken link, a docstring that is not valid reStructuredText or an exported name without its page
fails here: Sphinx runs nitpicky with ``-n -W`` (every reference resolves; warnings are errors), as the
README tells a user to run it (issue 42).
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import mechtol

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    pytest.importorskip("sphinx", reason="the docs extra (sphinx, myst-parser) is not installed")
    pytest.importorskip("myst_parser", reason="the docs extra (sphinx, myst-parser) is not installed")
    pytest.importorskip("numpydoc", reason="the docs extra (numpydoc) is not installed")
    pytest.importorskip("myst_nb", reason="the docs extra (myst-nb) is not installed")
    out = tmp_path_factory.mktemp("site")
    # -n: nitpicky, every reference resolves (a type, a constant, a module named in a docstring)
    run = subprocess.run([sys.executable, "-m", "sphinx", "-n", "-W", "--keep-going", "-b", "html", "-q",
                          "-d", str(out / "doctrees"), str(DOCS), str(out / "html")],
                         capture_output=True, text=True, timeout=600,
                         # the executed pages (getting started, the tutorial) are built without running them
                         # here: tests/test_tutorial.py runs the tutorial's cells; the site's own build runs
                         # them all (issue 42)
                         env={**os.environ, "MECHTOL_DOCS_EXECUTE": "off"})
    assert run.returncode == 0, f"the site does not build without warnings:\n{run.stderr[-6000:]}"
    return out / "html"


def test_site_builds_without_warnings(site):
    assert (site / "index.html").is_file()


def test_every_export_has_its_reference_page(site):
    # every name mechtol exports, with its parameters rendered (numpydoc's field list)
    for name in mechtol.__all__:
        if name == "__version__":
            continue
        page = site / "api" / "generated" / f"mechtol.{name}.html"
        assert page.is_file(), f"no reference page for mechtol.{name}"
        html = page.read_text()
        assert "Parameters" in html, f"mechtol.{name}'s page shows no parameters"
        # issue 42: its source a click away (sphinx.ext.viewcode)
        assert "viewcode-link" in html, f"mechtol.{name}'s page has no [source] link"


def test_every_module_has_its_page(site):
    import pkgutil
    for m in pkgutil.walk_packages(mechtol.__path__, "mechtol."):
        if not m.name.endswith("__main__"):
            assert (site / "api" / "generated" / f"{m.name}.html").is_file(), f"no page for {m.name}"


def test_every_reproduction_is_in_the_gallery(site):
    # each results/ folder has its page, with its figures copied beside it
    for folder in sorted(p for p in (ROOT / "results").iterdir() if p.is_dir()):
        page = site / "gallery" / f"{folder.name}.html"
        assert page.is_file(), f"results/{folder.name} is not in the gallery"
        html = page.read_text()
        for png in folder.glob("*.png"):
            assert png.name in html, f"the gallery's {folder.name} page lacks {png.name}"


def test_every_command_is_on_the_cli_page(site):
    from mechtol.cli import _parser
    sub = next(a for a in _parser()._actions if a.dest == "command")
    text = (DOCS / "cli.md").read_text()
    for name in sub.choices:
        assert f"{{mechtol-help}} {name}\n" in text, f"docs/cli.md lacks mechtol {name}"


def test_every_problem_is_in_the_problems_guide():
    text = (DOCS / "guides" / "problems.md").read_text()
    listed = set(re.findall(r"`problems/([\w.]+\.toml)`", text))
    shipped = {p.name for p in (ROOT / "problems").glob("*.toml")}
    assert shipped <= listed, f"docs/guides/problems.md does not list {sorted(shipped - listed)}"


def test_code_blocks_have_copy_buttons(site):
    # issue 42: sphinx-copybutton, copying the commands and code without their prompts
    page = (site / "getting-started.html").read_text()
    assert "copybutton.js" in page and (site / "_static" / "copybutton.js").is_file()


def test_gallery_index_shows_a_thumbnail_per_reproduction(site):
    # issue 42: the gallery's index is a grid of thumbnails, each its reproduction's first figure, linked to
    # its page (docs/_ext/mechtol_gallery.py)
    index = (site / "gallery" / "index.html").read_text()
    for folder in sorted(p for p in (ROOT / "results").iterdir() if p.is_dir()):
        page = DOCS / "gallery" / f"{folder.name}.md"
        if not page.is_file():
            continue
        assert f'href="{folder.name}.html"' in index, f"the gallery's index does not link {folder.name}"
        figures = sorted(folder.glob("*.png"))
        if figures:
            assert figures[0].stem in index, f"the gallery's index has no thumbnail of {folder.name}"


def test_no_role_shows_as_text_and_math_is_served_by_the_site(site):
    # a MyST role written twice or outside its syntax ({func}{func}`x`) shows on the page as "{func}"; math
    # is rendered by MathJax from the site's own _static (issue 42: no CDN, the site reads offline)
    shown = [str(p.relative_to(site)) for p in site.rglob("*.html")
             if re.search(r"\{(func|class|mod|meth|data)\}", p.read_text())]
    assert not shown, shown
    page = (site / "guides" / "worst-case-and-statistics.html").read_text()
    assert 'src="../_static/mathjax/tex-chtml.js"' in page and "cdn." not in page.lower()
    assert (site / "_static" / "mathjax" / "tex-chtml.js").is_file()
