"""Property-based tests (hypothesis): the loader round-trips, linear stacks agree with their
closed forms by every method, and the parser and the loader raise nothing but a ProblemError
that names where: the expression or its offending piece; the file, the table and the key."""

import keyword
import math
import re
import unicodedata

import casadi
import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import mechtol
from mechtol.analysis.montecarlo import monte_carlo
from mechtol.analysis.worstcase import optimize, vertices
from mechtol.errors import ProblemError
from mechtol.model.expression import RESERVED, parse

names = st.from_regex(r"[a-z][a-z0-9_]{0,6}", fullmatch=True).filter(
    lambda n: n not in RESERVED and not keyword.iskeyword(n) and not keyword.issoftkeyword(n))
finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
positive = st.floats(1e-3, 10.0, allow_nan=False, allow_infinity=False)


@st.composite
def stacks(draw, max_size=5):
    """A linear stack: gap = sum_j a_j x_j, with random coefficients, nominals and tolerances."""
    n = draw(st.integers(1, max_size))
    chosen = draw(st.lists(names, min_size=n, max_size=n, unique=True).filter(lambda xs: "gap" not in xs))
    coef = draw(st.lists(st.floats(-5, 5, allow_nan=False).filter(lambda v: abs(v) > 0.05), min_size=n, max_size=n))
    nominal = draw(st.lists(finite, min_size=n, max_size=n))
    tol = draw(st.lists(positive, min_size=n, max_size=n))
    return list(zip(chosen, coef, nominal, tol))


def toml(stack, guess=0.0):
    params = "\n".join(f"{x} = {{ nominal = {v!r}, tol = {t!r} }}" for x, _, v, t in stack)
    rhs = " + ".join(f"({a!r})*{x}" for x, a, _, _ in stack)
    return (f"[problem]\nname = \"random stack\"\n\n[parameters]\n{params}\n\n[unknowns]\ngap = {guess!r}\n\n"
            f"[equations]\nclosure = \"gap = {rhs}\"\n\n[outputs]\ngap = \"gap\"\n")


@settings(max_examples=60, deadline=None)
@given(stacks())
@example([("a", 1.0, 2.2250738585e-313, 1.0)])     # a subnormal nominal once overflowed condition()
def test_problem_files_round_trip(stack):
    model = mechtol.loads(toml(stack))
    assert list(model.parameters) == [x for x, _, _, _ in stack]
    for x, _, v, t in stack:
        p = model.parameters[x]
        assert (p.nominal, p.tol) == (v, t) and p.sigma == pytest.approx(t / 3, rel=1e-15)
    s = mechtol.sensitivity(mechtol.solve(model))
    assert s.S[0] == pytest.approx([a for _, a, _, _ in stack], rel=1e-12, abs=1e-12)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stacks(max_size=4), st.integers(0, 2**31 - 1))
def test_every_method_agrees_on_a_linear_stack(stack, seed):
    model = mechtol.loads(toml(stack, guess=sum(a * v for _, a, v, _ in stack)))
    a = np.array([c for _, c, _, _ in stack])
    t = np.array([tt for _, _, _, tt in stack])
    wc, rss = float(np.abs(a) @ t), float(math.sqrt(np.sum((a * t / 3) ** 2)))
    s = mechtol.sensitivity(mechtol.solve(model))
    assert s.worst_case[0] == pytest.approx(wc, rel=1e-10)
    assert s.rss[0] == pytest.approx(rss, rel=1e-10)
    v = vertices(model)
    assert v.high[0] == pytest.approx(wc, rel=1e-9) and v.low[0] == pytest.approx(-wc, rel=1e-9)
    assert optimize(model).magnitude == pytest.approx(wc, rel=1e-7)
    n = 20_000
    mc = monte_carlo(model, samples=n, seed=seed)
    # the mean within 5 standard errors and sigma within 5 of its ~1/sqrt(2n) relative error
    assert abs(mc.mean[0] - mc.nominal[0]) < 5 * rss / math.sqrt(n)
    assert abs(mc.std[0] / rss - 1) < 5 / math.sqrt(2 * n)


symbols = {"x": casadi.SX.sym("x"), "y": casadi.SX.sym("y")}


def _parsed_or_named(text):
    """parse() gives a CasADi expression, or a ProblemError whose message quotes the expression or the
    offending piece of it (as written, or as Python normalises names, NFKC), or says it is empty."""
    try:
        expression = parse(text, symbols)
    except ProblemError as err:
        message, normal = str(err), unicodedata.normalize("NFKC", text)
        if not text.strip():
            assert "empty" in message
            return
        quoted = re.findall(r"'([^']+)'", message)
        assert text.strip() in message or normal.strip() in message or any(q in normal for q in quoted), message
    else:
        assert isinstance(expression, casadi.SX) and expression.shape == (1, 1)


@settings(max_examples=400, deadline=None)
@given(st.text(max_size=60))
def test_the_parser_gives_an_expression_or_names_the_fault(text):
    _parsed_or_named(text)


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="xy+-*/^()0123456789.@= sincoqrtpdeg,_[]'\"", max_size=40))
def test_the_parser_on_near_miss_expressions(text):
    _parsed_or_named(text)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_the_loader_names_the_file_of_any_text(text):
    try:
        mechtol.loads(text, source="random.toml")
    except ProblemError as err:
        assert str(err).startswith("random.toml: ")


TABLES = ["problem", "parameters", "inputs", "unknowns", "derived", "equations", "outputs", "specs", "clearances",
          "allocation", "correlation"]
_keys = st.sampled_from(["r1", "r2", "theta", "x", "y", "name", "nominal", "tol", "guess", "value", "unit", "expr"])
_scalars = st.one_of(st.integers(-3, 10), st.floats(-10, 10, allow_nan=False),
                     st.sampled_from(['"r1"', '"deg"', '"r1 + x"', '"sqrt("', '"x = r1"', '"r1 @ theta"', "true"]))
_values = st.one_of(_scalars, st.dictionaries(_keys, _scalars, max_size=3))


def _toml_value(v):
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    return v if isinstance(v, str) else repr(v)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(st.sampled_from(TABLES), st.dictionaries(_keys, _values, min_size=1, max_size=3),
                       min_size=1, max_size=4))
def test_the_loader_names_the_table_and_key_at_fault(tables):
    # valid TOML with the format's own tables and plausible keys: most such files are wrong, and the
    # message must name the file and, where it blames a table and key, ones the file has
    text = "\n".join(f"[{name}]\n" + "\n".join(f"{k} = {_toml_value(v)}" for k, v in entries.items())
                     for name, entries in tables.items())
    try:
        mechtol.loads(text, source="random.toml")
    except ProblemError as err:
        message = str(err)
        assert message.startswith("random.toml: ")
        if err.table is not None:
            assert f"[{err.table}]" in message and err.table in tables, message
            if err.key is not None:
                assert err.key.split(".")[0] in tables[err.table] and err.key in message, message


@pytest.mark.parametrize("name", ["or", "lambda", "if", "None", "match"])
def test_keywords_are_not_names(name):
    with pytest.raises(ProblemError, match="reserved"):
        mechtol.loads(f"[parameters]\n{name} = 1\n")
