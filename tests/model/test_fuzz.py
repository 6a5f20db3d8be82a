"""A fuzzed problem format (issue 20): mutations of the shipped problem files either load, solve and
linearise to finite numbers, or end in mechtol's own error. Hypothesis, seeded and derandomised
(conftest.py): the same few hundred cases on every run, more behind the heavy marker."""

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mechtol
from conftest import PROBLEMS
from mechtol.errors import MechtolError, ProblemError

FILES = sorted(p.name for p in PROBLEMS.glob("*.toml") if p.name not in ("stewart.toml",))   # the largest: slow
TEXTS = {name: (PROBLEMS / name).read_text() for name in FILES}
NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?(?![\w.])")
STRING = re.compile(r'"[^"\n]*"')
NUMBERS = ["0", "-1", "1e308", "nan", "inf", "-inf", "1e-320", '"x"', "true", "[1, 2]"]
EXPRESSIONS = ['"sqrt(-1)"', '"acos(2)"', '"log(0)"', '"1/0"', '"x"', '"theta"', '"1e308*1e308"', '"r1 @ 0"', '""']


def _mutate(text: str, kind: str, k: int, value: str) -> str:
    lines = text.splitlines(keepends=True)
    if kind == "delete":
        return "".join(lines[:k % len(lines)] + lines[k % len(lines) + 1:])
    if kind == "duplicate":
        i = k % len(lines)
        return "".join(lines[:i + 1] + [lines[i]] + lines[i + 1:])
    pattern = NUMBER if kind == "number" else STRING
    spans = [m.span() for m in pattern.finditer(text)]
    if not spans:
        return text
    a, b = spans[k % len(spans)]
    return text[:a] + value + text[b:]


def _check(text: str, name: str = "mutated.toml") -> None:
    """Loads, solves and linearises to finite numbers, or raises mechtol's own error in one line,
    naming the file when the file is at fault."""
    try:
        model = mechtol.loads(text, source=name)
        sol = mechtol.solve(model)
        assert np.all(np.isfinite(sol.y)) and np.all(np.isfinite(sol.U))
        sens = mechtol.sensitivity(sol)
        assert np.all(np.isfinite(sens.S))
        assert np.all(np.isfinite(sens.worst_case)) and np.all(np.isfinite(sens.rss))
    except ProblemError as err:
        assert str(err).startswith(f"{name}: ") and len(str(err)) > len(name) + 2, str(err)
    except MechtolError as err:
        assert str(err).strip() and "Traceback" not in str(err), repr(err)


MUTATION = st.tuples(st.sampled_from(FILES), st.sampled_from(["delete", "duplicate", "number", "string"]),
                     st.integers(0, 10_000), st.sampled_from(NUMBERS + EXPRESSIONS))


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(MUTATION)
def test_mutated_problem_files(mutation):
    name, kind, k, value = mutation
    if kind == "number" and value not in NUMBERS:
        value = "0"
    _check(_mutate(TEXTS[name], kind, k, value))


@pytest.mark.heavy
@settings(max_examples=4000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(MUTATION)
def test_mutated_problem_files_heavy(mutation):
    name, kind, k, value = mutation
    _check(_mutate(TEXTS[name], kind, k, value))


def test_the_mutations_do_something():
    text = TEXTS["slider_crank.toml"]
    assert _mutate(text, "number", 0, "nan") != text and _mutate(text, "string", 3, '"sqrt(-1)"') != text
    assert _mutate(text, "delete", 5, "") != text and _mutate(text, "duplicate", 5, "") != text
