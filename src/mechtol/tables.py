"""How a result shows itself: HTML tables (the report page and the notebook display) and the short
repr a plain Python prompt prints.

Every result a user holds (:class:`~mechtol.solver.assembly.Solution`, :class:`~mechtol.analysis.dlm.Sensitivity`,
:class:`~mechtol.analysis.montecarlo.MonteCarlo`, :class:`~mechtol.analysis.comparison.Comparison`,
:class:`~mechtol.analysis.allocation.Allocation`) shows itself in Jupyter through ``_repr_html_`` with
these tables, and the report page (:mod:`mechtol.present.page`) is built of them too.

In a plain prompt a result record (a dataclass whose fields hold arrays, dicts of arrays and other
records) would print all of it with the repr a dataclass is given (148 lines for one Monte Carlo
run). :func:`summarized` gives it a summary instead, like a pandas summary (issue 42): its class, then
one line per field with the key numbers (a number to 6 digits, a short array or dict in full, a long
one by its shape or its keys), at most :data:`MAX_LINES` lines of at most :data:`WIDTH` characters.
The full repr stays a call away: ``record.full_repr()``. Arrays are duck-typed (``shape`` and
``dtype``): a foundation imports nothing of mechtol, nor numpy.

Examples
--------
>>> print(html_table(["a", "b"], [[1, "x<y"]], caption="t"))
<table class="mechtol"><caption>t</caption><thead><tr><th>a</th><th>b</th></tr></thead><tbody><tr><td>1</td><td>x&lt;y</td></tr></tbody></table>

>>> import dataclasses
>>> import numpy as np
>>> @summarized
... @dataclasses.dataclass
... class Result:
...     name: str
...     value: float
...     samples: np.ndarray
...     by_output: dict
>>> r = Result("x", 1 / 3, np.arange(1000.0), {"P.x": 0.25, "P.y": 0.5})
>>> print(repr(r))
Result
  name            'x'
  value           0.333333
  samples         array (1000,) from 0 to 999
  by_output       {'P.x': 0.25, 'P.y': 0.5}
  (every field in full: .full_repr())
>>> r.full_repr().startswith("Result(name='x', value=0.3333333333333333")
True
"""

from __future__ import annotations

import dataclasses
import html
import math

__all__ = ["html_table", "cell", "summarized", "summary", "short", "MAX_LINES", "MAX_CHARS", "WIDTH"]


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


# -- the short repr of a result record -------------------------------------------------------------

#: a summary has at most this many lines (its class, its fields, the pointer to the full repr)
MAX_LINES = 25
#: ... each at most this wide
WIDTH = 100
#: ... so at most this many characters
MAX_CHARS = MAX_LINES * (WIDTH + 1)
#: a sequence or dict of at most this many short items is shown in full
SHORT = 6

_FOOTER = "  (every field in full: .full_repr())"


def summarized(cls):
    """Class decorator, above ``@dataclass``: the record's repr is its :func:`summary`; the repr the
    dataclass generated stays as the method ``full_repr()``."""
    cls.full_repr = cls.__repr__
    cls.__repr__ = summary
    return cls


def summary(record) -> str:
    """The record's class and one line per field (those the dataclass shows: ``field(repr=False)``
    are left out), at most :data:`MAX_LINES` lines of :data:`WIDTH` characters. A record with a method
    ``_summary_items()`` (a dict) shows those items first."""
    # the record's own key numbers first (a Solution's outputs by name: properties, not fields)
    items = list(getattr(record, "_summary_items", dict)().items())
    items += [(f.name, getattr(record, f.name, None)) for f in dataclasses.fields(record) if f.repr]
    room = MAX_LINES - 2
    shown = items if len(items) <= room else items[:room - 1]
    lines = [type(record).__name__]
    for name, value in shown:
        lines.append(_clip(f"  {name:<15} {short(value)}"))
    if len(shown) < len(items):
        rest = [name for name, _ in items[len(shown):]]
        lines.append(_clip(f"  ... {len(rest)} more fields: {', '.join(rest)}"))
    lines.append(_FOOTER)
    return "\n".join(lines)


def short(value) -> str:
    """One value in a few words: numbers to 6 digits, short containers in full, long ones by size."""
    if value is None or isinstance(value, (bool, int)):
        return repr(value)
    if isinstance(value, float):
        return _number(value)
    if isinstance(value, str):
        return repr(value) if len(value) <= 60 else repr(value[:57]) + "..."
    if hasattr(value, "shape") and hasattr(value, "dtype"):
        return _array(value)
    if isinstance(value, dict):
        return _dict(value)
    if isinstance(value, (list, tuple)):
        return _sequence(value)
    name = getattr(value, "name", None)
    kind = type(value).__name__
    return f"{kind} {name!r}" if isinstance(name, str) else kind


def _number(v: float) -> str:
    return f"{v:.6g}" if math.isfinite(v) else repr(v)


def _scalar(value, nested: bool = True) -> bool:
    """A number, a string, None, or (``nested``) a tuple of at most three of them: an estimate with its
    interval."""
    if isinstance(value, tuple) and nested:
        return len(value) <= 3 and all(_scalar(v, False) for v in value)
    return value is None or isinstance(value, (bool, int, float, str)) or (
        hasattr(value, "shape") and getattr(value, "shape", None) == ())


def _array(a) -> str:
    if a.shape == ():
        try:
            return _number(float(a))
        except (TypeError, ValueError):
            return repr(a.item())
    shape = "(" + ", ".join(str(n) for n in a.shape) + ("," if len(a.shape) == 1 else "") + ")"
    if a.dtype.kind not in "biuf":
        return f"array {shape} of {a.dtype}"
    if a.size <= SHORT:
        return "[" + ", ".join(_number(float(v)) for v in a.ravel()) + "]"
    values = [float(v) for v in a.ravel() if math.isfinite(float(v))]
    if not values:
        return f"array {shape}, none finite"
    return f"array {shape} from {_number(min(values))} to {_number(max(values))}"


def _dict(d: dict) -> str:
    if not d:
        return "{}"
    if len(d) <= SHORT and all(_scalar(v) for v in d.values()):
        return "{" + ", ".join(f"{k!r}: {short(v)}" for k, v in d.items()) + "}"
    return f"{len(d)} {'entry' if len(d) == 1 else 'entries'}: " + ", ".join(str(k) for k in d)


def _sequence(s) -> str:
    open_, close = ("[", "]") if isinstance(s, list) else ("(", ")")
    if len(s) <= SHORT and all(_scalar(v) for v in s):
        return open_ + ", ".join(short(v) for v in s) + ("," if len(s) == 1 and close == ")" else "") + close
    kinds = {type(v).__name__ for v in s}
    of = f" {kinds.pop()}" if len(kinds) == 1 else ""
    return f"{type(s).__name__} of {len(s)}{of}"


def _clip(line: str) -> str:
    return line if len(line) <= WIDTH else line[:WIDTH - 3] + "..."
