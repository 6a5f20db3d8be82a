"""The expression language: what it accepts, what it computes, what it refuses."""

import math

import casadi
import pytest

from mechtol.errors import ProblemError
from mechtol.model.expression import parse, parse_equation, parse_vector_term

x, y = casadi.SX.sym("x"), casadi.SX.sym("y")
SYMBOLS = {"x": x, "y": y, "theta2": casadi.SX.sym("theta2")}


def value(text, xv=2.0, yv=3.0):
    f = casadi.Function("f", [x, y], [parse(text, SYMBOLS)])
    return float(f(xv, yv))


@pytest.mark.parametrize("text, expected", [
    ("x + y*2", 8.0),
    ("x^2", 4.0),
    ("x**2", 4.0),
    ("2*x^2", 8.0),          # ^ binds tighter than * (not Python's xor precedence)
    ("-x^2", -4.0),          # and tighter than unary minus
    ("x^y^2", 2.0**9),       # right-associative
    ("90deg", math.pi / 2),
    ("1.5e1deg", math.radians(15)),
    ("x*deg", math.radians(2)),
    ("pi", math.pi),
    ("atan2(y, x)", math.atan2(3, 2)),
    ("sqrt(abs(-x))", math.sqrt(2)),
    ("exp(log(y))", 3.0),
    ("+x - -y", 5.0),
    ("7", 7.0),
])
def test_arithmetic(text, expected):
    assert value(text) == pytest.approx(expected, rel=1e-15)


def test_numbers_are_expressions():
    assert float(parse(2.5, SYMBOLS)) == 2.5


def test_vector_term_splits_magnitude_and_angle():
    mag, ang = parse_vector_term("-x @ y + 90deg", SYMBOLS)
    f = casadi.Function("f", [x, y], [mag, ang])
    m, a = f(2.0, 0.0)
    assert float(m) == -2.0 and float(a) == pytest.approx(math.pi / 2)


def test_equation_forms():
    f = casadi.Function("f", [x, y], [parse_equation("x = y + 1", SYMBOLS), parse_equation("x - y", SYMBOLS)])
    assert [float(v) for v in f(5.0, 3.0)] == [1.0, 2.0]


@pytest.mark.parametrize("text, fragment", [
    ("x.real", "attribute access"),
    ("x[0]", "indexing"),
    ("lambda: 1", "lambda"),
    ("[x for x in y]", "comprehension"),
    ("'abc'", "a string"),
    ("__import__('os')", "not a function of the expression language"),
    ("__x", "may not start with '_'"),
    ("open('f')", "not a function of the expression language"),
    ("x < y", "comparison"),
    ("x and y", "logical operator"),
    ("x if y else 1", "conditional"),
    ("x % y", "operator not allowed"),
    ("x // y", "operator not allowed"),
    ("x @ y", "'@' builds a vector"),
    ("sin(x, y)", "takes 1 argument"),
    ("atan2(x)", "takes 2 arguments"),
    ("sin(x=1)", "plain arguments"),
    ("x / 0", "division by zero"),
    ("x / (y - y)", "division by zero"),
    ("(x +", "cannot parse"),
    ("", "empty expression"),
    ("True", "not allowed"),
    ("sin", "is a function"),
    ("2x", "invalid decimal literal"),
    ("1if x else 2", "invalid decimal literal"),     # Python itself only warns
])
def test_refused(text, fragment, recwarn):
    with pytest.raises(ProblemError) as err:
        parse(text, SYMBOLS)
    assert not recwarn.list                             # the user sees the ProblemError alone
    assert fragment in str(err.value)


def test_undeclared_name_gets_a_hint():
    with pytest.raises(ProblemError) as err:
        parse("2*theta3", SYMBOLS)
    assert "undeclared name 'theta3'" in str(err.value)
    assert "did you mean 'theta2'?" in str(err.value)


def test_misspelt_function_gets_a_hint():
    with pytest.raises(ProblemError) as err:
        parse("sine(x)", SYMBOLS)
    assert "did you mean 'sin'" in str(err.value)


@pytest.mark.parametrize("text", ["x @ y @ 1", "x", "@ y", "x @"])
def test_bad_vector_terms(text):
    with pytest.raises(ProblemError, match="MAG @ ANGLE"):
        parse_vector_term(text, SYMBOLS)


def test_equation_with_two_equals_is_refused():
    with pytest.raises(ProblemError, match="at most one '='"):
        parse_equation("x == y", SYMBOLS)
