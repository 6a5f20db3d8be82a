"""A Sphinx directive that prints the matrix of model kinds x analyses from tests/matrix/matrix.toml,
the table tests/test_matrix.py runs, so the page "What works with what" cannot drift from it.

``.. mechtol-matrix::`` prints the table (one row a kind, one column an analysis) and, below it, each
analysis' cross-check, each refusal with its reason, and each open cell with what was found.
"""

import re
import tomllib
from pathlib import Path

from docutils import nodes
from sphinx.util.docutils import SphinxDirective

TABLE = Path(__file__).resolve().parents[2] / "tests" / "matrix" / "matrix.toml"
MARKS = {"works": "✓", "refused": "refused", "open": "open", "n/a": "n/a"}


def _paragraph(text: str):
    """A paragraph of ``text`` with each command-line option (``--at``, ``--tol``) set as literal code:
    as plain text Sphinx's smart quotes would print its two hyphens as a dash."""
    para = nodes.paragraph()
    for part in re.split(r"(--[a-z][\w-]*)", text):
        if part.startswith("--"):
            para += nodes.literal(text=part)
        elif part:
            para += nodes.Text(part)
    return para


def _fnmatch(name, pattern):
    import fnmatch
    return fnmatch.fnmatch(name, pattern)


def cell(table, kind, analysis):
    """('works' | 'refused' | 'open' | 'n/a', why)."""
    key = f"{kind}.{analysis}"
    if key in table.get("not_applicable", {}):
        return "n/a", table["not_applicable"][key]["reason"]
    if key in table.get("open", {}):
        return "open", table["open"][key]["found"]
    for pattern, r in table.get("refused", {}).items():
        if _fnmatch(key, pattern) and kind not in r.get("except", ()):
            return "refused", r["reason"]
    return "works", table["analyses"][analysis]["check"]


class MechtolMatrix(SphinxDirective):
    has_content = False

    def run(self):
        self.env.note_dependency(str(TABLE))
        table = tomllib.loads(TABLE.read_text(encoding="utf-8"))
        kinds, analyses = table["kinds"], table["analyses"]
        grid = nodes.table()
        group = nodes.tgroup(cols=1 + len(analyses))
        grid += group
        for _ in range(1 + len(analyses)):
            group += nodes.colspec(colwidth=1)

        def row(cells):
            r = nodes.row()
            for text in cells:
                entry = nodes.entry()
                entry += _paragraph(text)
                r += entry
            return r

        head = nodes.thead()
        head += row(["model kind"] + [a["what"] for a in analyses.values()])
        group += head
        body = nodes.tbody()
        notes = []
        for kind, spec in kinds.items():
            marks = []
            for analysis in analyses:
                status, why = cell(table, kind, analysis)
                marks.append(MARKS[status])
                if status != "works":
                    notes.append(f"{spec['what']} × {analyses[analysis]['what']} ({status}): {why}")
            body += row([spec["what"]] + marks)
        group += body
        checks = nodes.bullet_list()
        for a in analyses.values():
            item = nodes.list_item()
            item += _paragraph(f"{a['what']}: checked against {a['check']}.")
            checks += item
        others = nodes.bullet_list()
        for text in notes:
            item = nodes.list_item()
            item += _paragraph(text)
            others += item
        return [grid, nodes.rubric(text="How each analysis is checked"), checks,
                nodes.rubric(text="Refused, open and not applicable cells"), others]


def setup(app):
    app.add_directive("mechtol-matrix", MechtolMatrix)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
