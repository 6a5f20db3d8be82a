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


# issue 25: every number of the tables that only some commands read ([design], [allocation], [specs],
# [model_form], [clearances], [features]) replaced by a wrong one: the file loads, and the command
# that reads the table runs or ends in mechtol's own error naming the file and the table
WRONG = ['"pi/0"', '"x"', "true", "nan", "inf", "-1", "0", "[1, 2]", "1e308", "-1e-320"]
FEATURE = TEXTS["slider_crank_clearance.toml"].replace(
    '"-crank_pin"', '"-crank_pin", "zone"').replace("[inputs]", "[features]\nzone = { flatness = 0.01, normal = 30 }\n\n[inputs]")
RADIAL = TEXTS["slider_crank_clearance.toml"].replace('crank_pin = { pin = "d_pin", hole = "d_hole", model = "random" }',
                                                     'crank_pin = { radial = 0.025, model = "random" }')
TABLE_FILES = {"design": ("fourbar_fig41_design.toml", None), "allocation": ("slider_crank_clearance.toml", None),
               "specs": ("fourbar_fig41.toml", None), "model_form": ("parallel_compliant.toml", None),
               "clearances": ("radial", RADIAL), "features": ("features", FEATURE)}


def _numeric_mutations():
    cases = []
    for table, (name, text) in TABLE_FILES.items():
        text = text or TEXTS[name]
        found = re.search(r"^\[" + table + r"\]\n(.*?)(?=^\[|\Z)", text, re.S | re.M)
        head, section, tail = text[:found.start(1)], found.group(1), text[found.end(1):]
        for line in (line for line in section.splitlines() if "=" in line and not line.startswith("#")):
            code = line.split("#")[0]
            for k, m in enumerate(NUMBER.finditer(code)):
                for wrong in WRONG:
                    mutated = code[:m.start()] + wrong + code[m.end():]
                    cases.append(pytest.param(table, head + section.replace(line, mutated, 1) + tail,
                                              id=f"{table}-{line.split('=')[0].strip()}-{k}-{wrong}"))
    return cases


def _read_the_table(model, table):
    """Run what reads the table: allocation for [allocation] and [specs], the design's own check,
    a solve and a sensitivity for the others (a clearance, a zone and a model-form band are in them)."""
    if table in ("allocation", "specs"):
        mechtol.allocate(model)
    elif table == "design":
        model.check_design(model.design_spec)
    else:
        mechtol.compare(mechtol.solve(model), methods=("dlm",))


@pytest.mark.parametrize("table, text", _numeric_mutations())
def test_a_wrong_number_in_a_table_is_mechtols_own_error(table, text):
    try:
        _read_the_table(mechtol.loads(text, source="mutated.toml"), table)
    except ProblemError as err:
        # found while loading: the file named; found by the analysis (the API has no file, the CLI
        # adds it): the table
        assert f"[{table}]" in str(err) and (str(err).startswith("mutated.toml: ") or err.source is None), str(err)
    except MechtolError as err:
        assert str(err).strip(), repr(err)


def test_the_numeric_mutations_reach_every_table():
    tables = {p.values[0] for p in _numeric_mutations()}
    assert tables == set(TABLE_FILES)
    assert mechtol.loads(FEATURE).features["zone"].kind == "flatness"
