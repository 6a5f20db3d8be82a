"""The expression language of problem files, parsed with :mod:`ast` into CasADi.

An expression is arithmetic on numbers and declared names::

    "T2 + gamma*Ktheta*E*w2*h2^3/(12*L2)*((theta2-theta2o)-(theta3-theta3o))"

- operators ``+ - * /``, power as ``^`` or ``**``, unary ``-`` and ``+``;
- the constant ``pi``, and ``deg`` (= pi/180), so that a literal ``90deg`` is 90
  degrees in radians (every angle inside mechtol is in radians);
- the functions in :data:`FUNCTIONS`.

A vector term of a loop or a vector output is ``MAG @ ANGLE``: the vector
MAG (cos ANGLE, sin ANGLE); ``-r4 @ theta4`` is its negative.

Nothing is ever evaluated by Python: the syntax tree is walked and only the
node types above become CasADi operations; anything else (attribute access,
calls of other functions, lambdas, comparisons, strings ...) is a
:class:`~mechtol.errors.ProblemError` that quotes the offending token.

Examples
--------
>>> import casadi
>>> x = casadi.SX.sym("x")
>>> e = parse("2*x^2 + 90deg", {"x": x})
>>> round(float(casadi.substitute(e, x, 3.0)), 12)  # 18 + pi/2
19.570796326795
"""

from __future__ import annotations

import ast
import keyword
import math
import re
import warnings
from collections.abc import Callable, Mapping

import casadi

from ..errors import ProblemError, did_you_mean
from .prbm_fits import gamma_of_n, k_theta_of_n

__all__ = ["FUNCTIONS", "CONSTANTS", "RESERVED", "parse", "parse_vector_term", "parse_equation",
           "check_name"]

#: name -> (number of arguments, CasADi operation)
FUNCTIONS: dict[str, tuple[int, Callable]] = {
    "sin": (1, casadi.sin),
    "cos": (1, casadi.cos),
    "tan": (1, casadi.tan),
    "asin": (1, casadi.asin),
    "acos": (1, casadi.acos),
    "atan": (1, casadi.atan),
    "atan2": (2, casadi.atan2),
    "sqrt": (1, casadi.sqrt),
    "exp": (1, casadi.exp),
    "log": (1, casadi.log),
    "abs": (1, casadi.fabs),
    # the fixed-pinned segment's pseudo-rigid-body constants at load ratio n (mechtol.model.prbm_fits)
    "prbm_gamma": (1, gamma_of_n),
    "prbm_ktheta": (1, k_theta_of_n),
}

#: constants every expression knows
CONSTANTS: dict[str, float] = {"pi": math.pi, "deg": math.pi / 180.0}

#: names a problem may not declare
RESERVED = frozenset(FUNCTIONS) | frozenset(CONSTANTS)

_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
# a number immediately followed by "deg": 90deg, 1.5e1 deg (not part of a name like x2deg)
_DEG_LITERAL = re.compile(r"(?<![\w.])((?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*deg\b")

_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}

# what a user most likely meant by a node type that is not arithmetic
_NOT_ARITHMETIC = {
    ast.Attribute: "attribute access",
    ast.Subscript: "indexing",
    ast.Lambda: "a lambda",
    ast.ListComp: "a comprehension",
    ast.SetComp: "a comprehension",
    ast.DictComp: "a comprehension",
    ast.GeneratorExp: "a comprehension",
    ast.Compare: "a comparison",
    ast.BoolOp: "a logical operator",
    ast.IfExp: "a conditional expression",
    ast.Tuple: "a tuple",
    ast.List: "a list",
    ast.Dict: "a dictionary",
    ast.Set: "a set",
    ast.JoinedStr: "a string",
    ast.NamedExpr: "an assignment",
    ast.Starred: "unpacking",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield",
}

Lookup = Callable[[str], "casadi.SX | None"]


def check_name(name: object) -> str:
    """Return ``name`` if it may be declared in a problem, else raise ProblemError."""
    if not isinstance(name, str) or not _IDENTIFIER.match(name):
        raise ProblemError(
            f"{name!r} is not a valid name: use letters, digits and '_', starting with a letter"
        )
    if name in RESERVED:
        raise ProblemError(f"'{name}' is reserved (a function or constant of the expression language)")
    if keyword.iskeyword(name) or keyword.issoftkeyword(name):
        raise ProblemError(f"'{name}' is reserved (a keyword of the expression syntax)")
    return name


def _prepare(text: str) -> str:
    """Rewrite the two spellings Python's grammar does not have: ``^`` and ``90deg``."""
    return _DEG_LITERAL.sub(r"(\1*deg)", text).replace("^", "**")


class _Builder:
    """Walks a syntax tree and builds the CasADi expression; rejects everything else."""

    def __init__(self, source: str, lookup: Lookup, candidates: Callable[[], list[str]], on_angle=None,
                 functions: Mapping | None = None):
        self.source = source
        self.lookup = lookup
        self.candidates = candidates
        self.on_angle = on_angle
        #: the functions that may be called: the language's, and the caller's (call-only: their
        #: names stay free for declarations, dt for a parameter say)
        self.functions = {**FUNCTIONS, **(functions or {})}

    def token(self, node: ast.AST) -> str:
        return ast.get_source_segment(self.source, node) or type(node).__name__

    def fail(self, node: ast.AST, message: str, hint: str | None = None):
        raise ProblemError(message.format(token=self.token(node)), hint=hint)

    def build(self, node: ast.AST):
        if isinstance(node, ast.Expression):
            return self.build(node.body)
        if isinstance(node, ast.Constant):
            value = node.value
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                kind = "a string" if isinstance(value, (str, bytes)) else f"'{value!r}'"
                self.fail(node, f"'{{token}}' is not arithmetic: {kind} is not allowed")
            return casadi.SX(float(value))
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.UnaryOp):
            operand = self.build(node.operand)
            if isinstance(node.op, ast.USub):
                return -operand
            if isinstance(node.op, ast.UAdd):
                return operand
            self.fail(node, "'{token}': only unary '-' and '+' are allowed")
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, ast.MatMult):
                self.fail(node, "'{token}': '@' builds a vector and is allowed only as "
                                "'MAG @ ANGLE' in a loop or a vector output")
            op = _BINARY.get(type(node.op))
            if op is None:
                self.fail(node, "'{token}': operator not allowed (use + - * / ^)")
            left, right = self.build(node.left), self.build(node.right)
            if isinstance(node.op, ast.Div) and right.is_zero():
                self.fail(node, "'{token}': division by zero")
            return op(left, right)
        if isinstance(node, ast.Call):
            return self.call(node)
        kind = _NOT_ARITHMETIC.get(type(node), f"'{type(node).__name__}'")
        self.fail(node, f"'{{token}}' is not arithmetic: {kind} is not allowed")

    def name(self, node: ast.Name):
        name = node.id
        if name.startswith("_"):
            self.fail(node, "'{token}': names may not start with '_'")
        if name in CONSTANTS:
            return casadi.SX(CONSTANTS[name])
        if name in FUNCTIONS:
            self.fail(node, f"'{name}' is a function: call it, e.g. {name}(x)")
        value = self.lookup(name)
        if value is None:
            self.fail(node, f"undeclared name '{name}'", did_you_mean(name, self.candidates()))
        return value

    def call(self, node: ast.Call):
        functions = self.functions
        if not isinstance(node.func, ast.Name):
            self.fail(node, "'{token}': only the functions " + ", ".join(functions) + " may be called")
        name = node.func.id
        if name not in functions:
            self.fail(
                node,
                f"'{name}' is not a function of the expression language (allowed: {', '.join(functions)})",
                did_you_mean(name, functions),
            )
        if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
            self.fail(node, "'{token}': functions take plain arguments only")
        nargs, op = functions[name]
        if len(node.args) != nargs:
            self.fail(node, f"'{{token}}': {name} takes {nargs} argument{'s' if nargs > 1 else ''}, "
                            f"got {len(node.args)}")
        args = [self.build(a) for a in node.args]
        if name in ("sin", "cos", "tan") and self.on_angle is not None:
            self.on_angle(args[0])
        return op(*args)


def _names(symbols: Mapping | Lookup) -> tuple[Lookup, Callable[[], list[str]]]:
    if isinstance(symbols, Mapping):
        return symbols.get, lambda: list(symbols)
    return symbols, list


def parse(text: object, symbols: Mapping | Lookup, *, candidates: Callable[[], list[str]] | None = None,
          on_angle: Callable | None = None, functions: Mapping | None = None):
    """Parse one scalar expression into a CasADi SX.

    Parameters
    ----------
    text : str or number
        The expression. A bare number is allowed.
    symbols : mapping or callable
        ``name -> casadi.SX``; a callable returns None for an undeclared name.
    candidates : callable, optional
        Returns the declared names, for "did you mean" hints (taken from a
        mapping's keys by default).
    on_angle : callable, optional
        Called with the argument of every sin, cos and tan (an angle, in radians).
    functions : mapping, optional
        More functions that may be called, ``name -> (number of arguments, operation)``: the
        outputs' time derivatives ``dt`` and ``dt2``, recognised only where they are called.

    Raises
    ------
    ProblemError
        With the offending token; the caller adds the file, table and key.
    """
    if isinstance(text, bool):
        raise ProblemError(f"expected an expression, got {text!r}")
    if isinstance(text, (int, float)):
        if not math.isfinite(text):
            raise ProblemError(f"expected a finite number, got {text!r}")
        return casadi.SX(float(text))
    if not isinstance(text, str):
        raise ProblemError(f"expected an expression (a string), got {type(text).__name__} {text!r}")
    if not text.strip():
        raise ProblemError("empty expression")
    lookup, default_candidates = _names(symbols)
    source = _prepare(text.strip())
    try:
        with warnings.catch_warnings():
            # Python only warns about "1if x else 2" or "2is x": in a problem file it is a typo
            warnings.simplefilter("error", SyntaxWarning)
            warnings.simplefilter("error", DeprecationWarning)
            tree = ast.parse(source, mode="eval")
    except (SyntaxWarning, DeprecationWarning) as err:
        raise ProblemError(f"cannot parse '{text.strip()}': {err}") from None
    except SyntaxError as err:
        column = f" at column {err.offset}" if err.offset else ""
        raise ProblemError(f"cannot parse '{text.strip()}'{column}: {err.msg}") from None
    except (ValueError, MemoryError, RecursionError) as err:  # null bytes, absurd nesting
        raise ProblemError(f"cannot parse '{text.strip()}': {err}") from None
    try:
        return _Builder(source, lookup, candidates or default_candidates, on_angle, functions).build(tree)
    except RecursionError:
        raise ProblemError(f"'{text.strip()[:40]}...' is nested too deeply") from None


def parse_vector_term(text: object, symbols: Mapping | Lookup, **kwargs):
    """Parse ``"MAG @ ANGLE"`` into the pair (MAG, ANGLE) of SX expressions.

    A leading ``-`` belongs to MAG and so negates the vector.
    """
    if not isinstance(text, str):
        raise ProblemError(f"expected a vector term 'MAG @ ANGLE', got {text!r}")
    count = text.count("@")
    if count != 1:
        raise ProblemError(
            f"'{text}' is not a vector term: write 'MAG @ ANGLE' with exactly one '@' "
            f"(found {count})"
        )
    magnitude, angle = text.split("@")
    if not magnitude.strip() or not angle.strip():
        raise ProblemError(f"'{text}': both MAG and ANGLE are needed in 'MAG @ ANGLE'")
    return parse(magnitude, symbols, **kwargs), parse(angle, symbols, **kwargs)


def parse_equation(text: object, symbols: Mapping | Lookup, **kwargs):
    """Parse a scalar equation, ``"expr"`` (meaning expr = 0) or ``"lhs = rhs"``; return lhs - rhs."""
    if isinstance(text, str) and "=" in text:
        if text.count("=") > 1 or re.search(r"[<>!]=", text):
            raise ProblemError(f"'{text}': an equation has at most one '=' and no comparisons")
        lhs, rhs = text.split("=")
        return parse(lhs, symbols, **kwargs) - parse(rhs, symbols, **kwargs)
    return parse(text, symbols, **kwargs)
