"""A Sphinx directive that draws the gallery's thumbnails: one per reproduction, its first figure, linked
to its gallery page (issue 42).

``.. mechtol-gallery::`` reads each page of docs/gallery/ (but the index), the results folder it
includes (``{include} ../../results/TARGET/README.md``) and that folder's first figure by name; a
page whose folder has no figure (a table) shows the target's name alone. The grid stays in step with
the pages and results/ by construction.
"""

import re
from pathlib import Path

from docutils import nodes
from sphinx.util.docutils import SphinxDirective

GALLERY = Path(__file__).resolve().parents[1] / "gallery"
RESULTS = Path(__file__).resolve().parents[2] / "results"
INCLUDE = re.compile(r"\{include\}\s+\.\./\.\./results/([\w.-]+)/README\.md")


def entries():
    """(page name, target, figure path relative to docs/gallery or None), in the pages' order by name."""
    out = []
    for page in sorted(GALLERY.glob("*.md")):
        if page.stem == "index":
            continue
        m = INCLUDE.search(page.read_text())
        if not m:
            continue
        target = m.group(1)
        figures = sorted((RESULTS / target).glob("*.png"))
        out.append((page.stem, target, f"../../results/{target}/{figures[0].name}" if figures else None))
    return out


class MechtolGallery(SphinxDirective):
    has_content = False

    def run(self):
        grid = nodes.container(classes=["mechtol-gallery"])
        for page, target, figure in entries():
            thumb = nodes.container(classes=["mechtol-thumb"])
            if figure:
                link = nodes.reference(refuri=f"{page}.html")
                link += nodes.image(uri=figure, alt=target)
                thumb += link
                self.env.note_dependency(str((GALLERY / figure).resolve()))
            caption = nodes.paragraph()
            caption += nodes.reference(text=target, refuri=f"{page}.html")
            thumb += caption
            grid += thumb
        return [grid]


def setup(app):
    app.add_directive("mechtol-gallery", MechtolGallery)
    app.add_css_file("gallery.css")
    return {"parallel_read_safe": True}
