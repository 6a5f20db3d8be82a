"""HTML tables, the one way mechtol writes them: the report page and the notebook display.

Every result a user holds (:class:`~mechtol.solver.assembly.Solution`, :class:`~mechtol.analysis.dlm.Sensitivity`,
:class:`~mechtol.analysis.montecarlo.MonteCarlo`, :class:`~mechtol.analysis.comparison.Comparison`,
:class:`~mechtol.analysis.allocation.Allocation`) shows itself in Jupyter through ``_repr_html_`` with
these tables, and the report page (:mod:`mechtol.present.page`) is built of them too.

Examples
--------
>>> print(html_table(["a", "b"], [[1, "x<y"]], caption="t"))
<table class="mechtol"><caption>t</caption><thead><tr><th>a</th><th>b</th></tr></thead><tbody><tr><td>1</td><td>x&lt;y</td></tr></tbody></table>
"""

from __future__ import annotations

import html
import math

__all__ = ["html_table", "cell"]


def cell(value, digits: int = 6) -> str:
    """A value as table text: numbers to ``digits`` significant digits, None and NaN as '-'."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)) or hasattr(value, "__float__") and not isinstance(value, str):
        v = float(value)
        if not math.isfinite(v):
            return "-"
        return f"{v:.{digits}g}"
    return str(value)


def html_table(headers, rows, *, caption: str | None = None, digits: int = 6) -> str:
    """A table with a header row (every cell escaped)."""
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(cell(v, digits))}</td>" for v in row) + "</tr>"
                   for row in rows)
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    return f'<table class="mechtol">{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'
